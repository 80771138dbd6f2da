#include "vggt_slam/io/safetensors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "vggt_slam/testing/testing.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace {

std::vector<float> Floats(const TensorView& view) {
  EXPECT_EQ(view.dtype, DType::kF32);
  std::vector<float> values(view.num_bytes / sizeof(float));
  std::memcpy(values.data(), view.data, view.num_bytes);
  return values;
}

// A safetensors byte string from a header text and a data block; the header
// length field is taken from the text unless `length` overrides it.
std::string Bytes(const std::string& header,
                  const std::string& data,
                  std::optional<uint64_t> length = std::nullopt) {
  const uint64_t n = length.value_or(header.size());
  std::string bytes(8, '\0');
  for (int i = 0; i < 8; ++i)
    bytes[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return bytes + header + data;
}

// Expects FromBuffer to throw InputError whose message contains the label
// and every one of `parts`.
void ExpectRejected(const std::string& bytes,
                    std::initializer_list<const char*> parts) {
  try {
    SafetensorsFile::FromBuffer(bytes, "hostile.safetensors");
    ADD_FAILURE() << "accepted a malformed file";
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("hostile.safetensors"), std::string::npos)
        << message;
    for (const char* part : parts) {
      EXPECT_NE(message.find(part), std::string::npos)
          << "'" << part << "' not in: " << message;
    }
  }
}

TEST(SafetensorsFixtures, Dinov2IoHoldsExactlyTheTensorsItsJsonLists) {
  const auto file = SafetensorsFile::Open(
      testing::SharedPath("fixtures/vggt/dinov2_tiny.io.safetensors"));
  std::ifstream json_in(testing::SharedPath("fixtures/vggt/dinov2_tiny.json"));
  const nlohmann::json listing = nlohmann::json::parse(json_in);
  std::set<std::string> expected;
  for (const char* group : {"inputs", "outputs"}) {
    for (const auto& [name, shape] : listing[group].items()) {
      expected.insert(name);
      ASSERT_TRUE(file->Contains(name)) << name;
      const TensorView& view = file->Get(name);
      EXPECT_EQ(view.dtype, DType::kF32) << name;
      EXPECT_EQ(view.shape, shape.get<std::vector<int64_t>>()) << name;
      EXPECT_EQ(view.num_bytes, 4u * view.NumElements()) << name;
    }
  }
  EXPECT_EQ(std::set<std::string>(file->names().begin(), file->names().end()),
            expected);
  EXPECT_TRUE(file->metadata().empty());
  // Names come back in data-offset order, so consecutive views abut.
  for (size_t i = 1; i < file->names().size(); ++i) {
    const TensorView& previous = file->Get(file->names()[i - 1]);
    EXPECT_EQ(previous.data + previous.num_bytes,
              file->Get(file->names()[i]).data);
  }
}

TEST(SafetensorsFixtures, SaladVprIoMatchesItsReadme) {
  const auto file = SafetensorsFile::Open(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.io.safetensors"));
  const TensorView& input = file->Get("input224");
  EXPECT_EQ(input.shape, (std::vector<int64_t>{3, 3, 224, 224}));
  const TensorView& image = file->Get("image0.uint8_hwc");
  EXPECT_EQ(image.dtype, DType::kU8);
  EXPECT_EQ(image.shape, (std::vector<int64_t>{240, 320, 3}));
  EXPECT_EQ(image.num_bytes, 240u * 320u * 3u);

  // README §4(c): pairwise_l2 to 6 digits, and the descriptors it came from
  // are unit vectors.
  const std::vector<float> pairwise = Floats(file->Get("pairwise_l2"));
  const std::vector<float> expected = {0,
                                       0.298796f,
                                       0.209143f,
                                       0.298796f,
                                       0,
                                       0.301763f,
                                       0.209143f,
                                       0.301763f,
                                       0};
  ASSERT_EQ(pairwise.size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_NEAR(pairwise[i], expected[i], 1e-6) << i;
  }
  const TensorView& descriptors_view = file->Get("descriptors");
  ASSERT_EQ(descriptors_view.shape, (std::vector<int64_t>{3, 152}));
  const std::vector<float> descriptors = Floats(descriptors_view);
  for (int row = 0; row < 3; ++row) {
    double norm2 = 0;
    for (int k = 0; k < 152; ++k)
      norm2 += std::pow(descriptors[row * 152 + k], 2);
    EXPECT_NEAR(norm2, 1.0, 1e-5);
  }
  double d01 = 0;
  for (int k = 0; k < 152; ++k) {
    d01 += std::pow(descriptors[k] - descriptors[152 + k], 2);
  }
  EXPECT_NEAR(std::sqrt(d01), pairwise[1], 1e-6);
  EXPECT_FALSE(file->metadata().empty());
}

TEST(SafetensorsFixtures, SaladWeightsUseTheFullModelKeyNames) {
  // The tiny model has 4 of the 12 blocks; otherwise its keys are exactly
  // those of the full model listed in salad_keys.tsv.
  const auto file = SafetensorsFile::Open(
      testing::SharedPath("fixtures/salad/salad_vpr_tiny.weights.safetensors"));
  std::set<std::string> expected;
  for (const std::string& line :
       ReadLines(testing::SharedPath("fixtures/salad/salad_keys.tsv"))) {
    const std::vector<std::string> fields = Split(line, '\t');
    if (fields.empty() || fields[0] == "name") continue;
    const std::string& name = fields[0];
    const std::string blocks = "backbone.model.blocks.";
    if (StartsWith(name, blocks) &&
        std::stoi(name.substr(blocks.size())) >= 4) {
      continue;
    }
    expected.insert(name);
  }
  EXPECT_EQ(expected.size(), 76u);
  EXPECT_EQ(std::set<std::string>(file->names().begin(), file->names().end()),
            expected);
  const TensorView& dust_bin = file->Get("aggregator.dust_bin");
  EXPECT_TRUE(dust_bin.shape.empty());
  EXPECT_EQ(dust_bin.NumElements(), 1);
  EXPECT_EQ(dust_bin.num_bytes, 4u);
  // README §4: dust_bin ~ U(0.5, 1.5).
  const float value = Floats(dust_bin)[0];
  EXPECT_GE(value, 0.5f);
  EXPECT_LE(value, 1.5f);
}

TEST(Safetensors, RoundTripsEveryDtypeWithMetadata) {
  std::vector<NamedTensor> tensors;
  const std::vector<DType> dtypes = {DType::kU8,
                                     DType::kF32,
                                     DType::kBool,
                                     DType::kF64,
                                     DType::kBF16,
                                     DType::kI64,
                                     DType::kI32,
                                     DType::kI16,
                                     DType::kI8,
                                     DType::kF16,
                                     DType::kC64};
  for (size_t i = 0; i < dtypes.size(); ++i) {
    NamedTensor tensor;
    tensor.name = std::string("t") + DTypeName(dtypes[i]);
    tensor.dtype = dtypes[i];
    tensor.shape = {2, static_cast<int64_t>(i + 1)};
    tensor.bytes.resize(DTypeSize(dtypes[i]) * 2 * (i + 1));
    for (size_t b = 0; b < tensor.bytes.size(); ++b) {
      tensor.bytes[b] = static_cast<std::byte>((b * 7 + i) & 0xff);
    }
    tensors.push_back(tensor);
  }
  tensors.push_back({"scalar", DType::kF32, {}, std::vector<std::byte>(4)});
  tensors.push_back({"empty", DType::kF64, {0, 3}, {}});
  const std::map<std::string, std::string> metadata = {{"format", "pt"},
                                                       {"note", "ünïcode"}};

  const auto dir = testing::MakeTempDir("safetensors_roundtrip");
  const auto path = dir / "out.safetensors";
  WriteSafetensors(path, tensors, metadata);
  const auto file = SafetensorsFile::Open(path);
  EXPECT_EQ(file->names().size(), tensors.size());
  EXPECT_EQ(file->metadata(), metadata);
  for (const NamedTensor& tensor : tensors) {
    const TensorView& view = file->Get(tensor.name);
    EXPECT_EQ(view.dtype, tensor.dtype) << tensor.name;
    EXPECT_EQ(view.shape, tensor.shape) << tensor.name;
    ASSERT_EQ(view.num_bytes, tensor.bytes.size()) << tensor.name;
    EXPECT_EQ(std::memcmp(view.data, tensor.bytes.data(), view.num_bytes), 0);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(view.data) % DTypeSize(view.dtype),
              0u)
        << tensor.name << " is not aligned";
  }
  std::ifstream in(path, std::ios::binary);
  uint64_t header_bytes = 0;
  in.read(reinterpret_cast<char*>(&header_bytes), 8);
  EXPECT_EQ(header_bytes % 8, 0u);

  // The file is independent of the writer's memory: a second write of the
  // same content gives identical bytes.
  WriteSafetensors(dir / "again.safetensors", tensors, metadata);
  std::ifstream a(path, std::ios::binary),
      b(dir / "again.safetensors", std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
            std::string(std::istreambuf_iterator<char>(b), {}));
}

TEST(Safetensors, WriterRejectsInconsistentTensors) {
  const auto path =
      testing::MakeTempDir("safetensors_bad_write") / "x.safetensors";
  NamedTensor tensor{"a", DType::kF32, {2}, std::vector<std::byte>(4)};
  EXPECT_THROW(WriteSafetensors(path, {tensor}), InputError);
  tensor.bytes.resize(8);
  EXPECT_THROW(WriteSafetensors(path, {tensor, tensor}), InputError);
  tensor.name = "__metadata__";
  EXPECT_THROW(WriteSafetensors(path, {tensor}), InputError);
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(Safetensors, AcceptsEmptyAndZeroSizeTensors) {
  EXPECT_TRUE(
      SafetensorsFile::FromBuffer(Bytes("{}      ", ""), "x")->names().empty());
  const auto file = SafetensorsFile::FromBuffer(
      Bytes(R"({"z":{"dtype":"F32","shape":[0],"data_offsets":[0,0]},)"
            R"("a":{"dtype":"U8","shape":[2],"data_offsets":[0,2]}})",
            "xy"),
      "x");
  EXPECT_EQ(file->names(), (std::vector<std::string>{"z", "a"}));
  EXPECT_EQ(file->Get("a").num_bytes, 2u);
  EXPECT_THROW(file->Get("missing"), InputError);
}

TEST(Safetensors, OpenRejectsMissingFile) {
  EXPECT_THROW(SafetensorsFile::Open("/nonexistent/file.safetensors"),
               InputError);
}

// One test per hostile-file case, each breaking one thing in an otherwise
// valid file whose data block is these 8 bytes.
const std::string kData8 = "01234567";

TEST(SafetensorsHostile, FileShorterThanTheLengthField) {
  ExpectRejected("abc", {"too small"});
  ExpectRejected("", {"too small"});
}

TEST(SafetensorsHostile, HeaderLengthBeyondTheFile) {
  ExpectRejected(Bytes("{}", "", 1000), {"past the end"});
}

TEST(SafetensorsHostile, AbsurdHeaderLength) {
  ExpectRejected(Bytes("{}", "", uint64_t{1} << 62), {"exceeds the limit"});
}

TEST(SafetensorsHostile, HeaderNotAnObject) {
  ExpectRejected(Bytes("[1, 2]", ""), {"'{'"});
}

TEST(SafetensorsHostile, TruncatedJson) {
  ExpectRejected(Bytes(R"({"a":{"dtype":"F32","shape":[2])", kData8),
                 {"unexpected end of input"});
}

TEST(SafetensorsHostile, NonUtf8Json) {
  ExpectRejected(Bytes("{\"a\xff\":{\"dtype\":\"F32\",\"shape\":[2],"
                       "\"data_offsets\":[0,8]}}",
                       kData8),
                 {"ill-formed UTF-8"});
}

TEST(SafetensorsHostile, TrailingGarbageAfterJson) {
  ExpectRejected(Bytes("{} {}", ""), {"expected end of input"});
}

TEST(SafetensorsHostile, DeeplyNestedJson) {
  ExpectRejected(Bytes("{\"a\":" + std::string(100000, '[') + "]}", ""),
                 {"nests deeper"});
}

TEST(SafetensorsHostile, TensorEntryNotAnObject) {
  ExpectRejected(Bytes(R"({"a":[1]})", ""), {"'a'", "not an object"});
}

TEST(SafetensorsHostile, MissingDtype) {
  ExpectRejected(Bytes(R"({"a":{"shape":[2],"data_offsets":[0,8]}})", kData8),
                 {"'a'", "dtype"});
}

TEST(SafetensorsHostile, MissingShape) {
  ExpectRejected(Bytes(R"({"a":{"dtype":"F32","data_offsets":[0,8]}})", kData8),
                 {"'a'", "shape"});
}

TEST(SafetensorsHostile, MissingDataOffsets) {
  ExpectRejected(Bytes(R"({"a":{"dtype":"F32","shape":[2]}})", kData8),
                 {"'a'", "data_offsets"});
}

TEST(SafetensorsHostile, UnknownField) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8],"x":1}})",
            kData8),
      {"'a'", "unknown field 'x'"});
}

TEST(SafetensorsHostile, DtypeNotAString) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":4,"shape":[2],"data_offsets":[0,8]}})", kData8),
      {"'a'", "dtype"});
}

TEST(SafetensorsHostile, UnknownDtype) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F8_E4M3","shape":[8],"data_offsets":[0,8]}})",
            kData8),
      {"'a'", "unknown dtype 'F8_E4M3'", "BF16"});
}

TEST(SafetensorsHostile, ShapeNotAnArray) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":"2","data_offsets":[0,8]}})",
            kData8),
      {"'a'", "shape"});
}

TEST(SafetensorsHostile, NegativeDimension) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[-2],"data_offsets":[0,8]}})",
            kData8),
      {"'a'", "non-negative"});
}

TEST(SafetensorsHostile, FractionalDimension) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[2.0],"data_offsets":[0,8]}})",
            kData8),
      {"'a'", "non-negative"});
}

TEST(SafetensorsHostile, ShapeOverflowsByteCount) {
  // 2^31 * 2^31 * 4 bytes wraps to 0 in 64 bits, matching offsets [0,0].
  ExpectRejected(Bytes(R"({"a":{"dtype":"F32","shape":[2147483648,)"
                       R"(2147483648,4],"data_offsets":[0,0]}})",
                       ""),
                 {"'a'", "overflows"});
}

TEST(SafetensorsHostile, DataOffsetsWrongArity) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8,9]}})",
            kData8),
      {"'a'", "[begin, end]"});
}

TEST(SafetensorsHostile, NegativeDataOffset) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[-8,0]}})",
            kData8),
      {"'a'", "non-negative"});
}

TEST(SafetensorsHostile, DataOffsetsBeyondTheFile) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[8,16]}})",
            kData8),
      {"'a'", "beyond"});
}

TEST(SafetensorsHostile, BeginAfterEnd) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"U8","shape":[0],"data_offsets":[8,0]}})", kData8),
      {"'a'", "begin > end"});
}

TEST(SafetensorsHostile, ShapeDisagreesWithOffsets) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})",
            kData8),
      {"'a'", "needs 12"});
}

TEST(SafetensorsHostile, OverlappingTensors) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
            R"("b":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
            kData8),
      {"'b'", "overlaps tensor 'a'"});
}

TEST(SafetensorsHostile, GapBetweenTensors) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"U8","shape":[2],"data_offsets":[0,2]},)"
            R"("b":{"dtype":"U8","shape":[2],"data_offsets":[6,8]}})",
            kData8),
      {"'b'", "gap"});
}

TEST(SafetensorsHostile, TrailingBytesAfterTheLastTensor) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})",
            kData8),
      {"4 bytes after the last tensor"});
}

TEST(SafetensorsHostile, DuplicateTensorName) {
  ExpectRejected(
      Bytes(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
            R"("a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
            kData8),
      {"'a' twice"});
}

TEST(SafetensorsHostile, DuplicateFieldInsideATensor) {
  ExpectRejected(Bytes(R"({"a":{"dtype":"F32","dtype":"U8","shape":[2],)"
                       R"("data_offsets":[0,8]}})",
                       kData8),
                 {"'dtype' twice"});
}

TEST(SafetensorsHostile, MetadataNotAnObject) {
  ExpectRejected(Bytes(R"({"__metadata__":"x"})", ""), {"__metadata__"});
}

TEST(SafetensorsHostile, MetadataValueNotAString) {
  ExpectRejected(Bytes(R"({"__metadata__":{"epoch":3}})", ""),
                 {"__metadata__", "'epoch'"});
}

}  // namespace
}  // namespace vggt_slam
