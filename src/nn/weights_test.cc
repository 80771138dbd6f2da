#include "weights.h"

#include <gtest/gtest.h>

#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"

namespace vggt_slam::nn {
namespace {

// A two-layer tree: "a.weight" 2x3 (linear) and "a.bias" 2.
struct Tiny {
  Tiny() : linear(Scope(&params, "") / "a", 3, 2) {}
  ParamList params;
  Linear linear;
};

NamedTensor F32(const std::string& name, std::vector<int64_t> shape) {
  NamedTensor t;
  t.name = name;
  t.dtype = DType::kF32;
  t.shape = shape;
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  std::vector<float> values(n);
  for (int64_t i = 0; i < n; ++i) values[i] = 0.5f * i;
  t.bytes.resize(n * 4);
  std::memcpy(t.bytes.data(), values.data(), t.bytes.size());
  return t;
}

std::shared_ptr<const SafetensorsFile> Write(
    const std::vector<NamedTensor>& tensors) {
  static int counter = 0;
  const auto path = vggt_slam::testing::MakeTempDir("weights") /
                    ("w" + std::to_string(counter++) + ".safetensors");
  WriteSafetensors(path, tensors);
  return SafetensorsFile::Open(path);
}

std::string ValidationError(const ParamList& params,
                            const SafetensorsFile& file,
                            const std::vector<std::string>& ignored = {}) {
  try {
    ValidateCheckpoint(params, file, ignored, "tiny");
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(WeightsTest, AcceptsAnExactMatchAndIgnoredPrefixes) {
  Tiny tiny;
  const auto file =
      Write({F32("a.weight", {2, 3}), F32("a.bias", {2}), F32("track.x", {4})});
  EXPECT_EQ(ValidationError(tiny.params, *file, {"track."}), "");
  EXPECT_NE(ValidationError(tiny.params, *file).find("1 unexpected (track.x)"),
            std::string::npos);
}

TEST(WeightsTest, ListsMissingMisshapenAndUnexpectedEntries) {
  Tiny tiny;
  std::vector<NamedTensor> tensors = {F32("a.weight", {3, 2})};
  for (int i = 0; i < 7; ++i)
    tensors.push_back(F32("x" + std::to_string(i), {1}));
  NamedTensor ints = F32("a.bias", {2});
  ints.dtype = DType::kI32;
  tensors.push_back(ints);
  const std::string message = ValidationError(tiny.params, *Write(tensors));
  EXPECT_NE(message.find("'tiny'"), std::string::npos) << message;
  EXPECT_NE(
      message.find("with the wrong shape (a.weight: file 3x2, model 2x3)"),
      std::string::npos)
      << message;
  EXPECT_NE(message.find("not F32/F16/BF16 (a.bias: I32)"), std::string::npos)
      << message;
  // Only the first five of the seven unexpected keys are listed.
  EXPECT_NE(message.find("7 unexpected (x0, x1, x2, x3, x4, ...)"),
            std::string::npos)
      << message;
  Tiny other;
  const std::string missing =
      ValidationError(other.params, *Write({F32("a.weight", {2, 3})}));
  EXPECT_NE(missing.find("1 missing (a.bias)"), std::string::npos) << missing;
}

TEST(WeightsTest, MatchingDtypeIsAViewIntoTheMappedFile) {
  Tiny tiny;
  const auto file = Write({F32("a.weight", {2, 3}), F32("a.bias", {2})});
  const LoadStats stats =
      LoadCheckpoint(tiny.params, file, {}, "tiny", [](const ParamSlot&) {
        return Placement{};
      });
  EXPECT_EQ(stats.num_tensors, 2);
  EXPECT_EQ(stats.num_zero_copy, 2);
  EXPECT_EQ(stats.bytes_copied, 0);
  EXPECT_EQ(tiny.linear.weight.data_ptr(),
            static_cast<const void*>(file->Get("a.weight").data));
  EXPECT_EQ(tiny.linear.weight.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(tiny.linear.weight[1][2].item<float>(), 2.5f);
}

TEST(WeightsTest, ConvertsWhenTheDtypeDiffers) {
  Tiny tiny;
  const auto file = Write({F32("a.weight", {2, 3}), F32("a.bias", {2})});
  const LoadStats stats =
      LoadCheckpoint(tiny.params, file, {}, "tiny", [](const ParamSlot& slot) {
        return Placement{slot.low_precision_ok ? at::kBFloat16 : at::kFloat,
                         at::kCPU};
      });
  EXPECT_EQ(stats.num_zero_copy, 0);
  EXPECT_EQ(stats.bytes_copied, (6 + 2) * 2);
  EXPECT_EQ(tiny.linear.weight.scalar_type(), at::kBFloat16);
  EXPECT_EQ(tiny.linear.weight[1][2].item<float>(), 2.5f);
}

TEST(WeightsTest, RandomInitIsDeterministicAndScaled) {
  Tiny a, b;
  const auto fp32 = [](const ParamSlot&) { return Placement{}; };
  InitRandomWeights(a.params, 7, 0.01, fp32);
  InitRandomWeights(b.params, 7, 0.01, fp32);
  EXPECT_TRUE(at::equal(a.linear.weight, b.linear.weight));
  EXPECT_LE(a.linear.weight.abs().max().item<float>(), 1.0f / std::sqrt(3.0f));
  EXPECT_EQ(a.linear.bias.abs().max().item<float>(), 0.0f);
}

}  // namespace
}  // namespace vggt_slam::nn
