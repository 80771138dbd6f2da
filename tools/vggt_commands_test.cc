// End-to-end tests of `vggt-slam infer`, `match_score` and `model_info` on
// the tiny fixture model (../shared/fixtures/vggt): the CLI must write
// exactly what the library computes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/nn/vggt.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {

namespace fs = std::filesystem;
using testing::CliPath;
using testing::RunCommand;
using testing::SharedPath;

const fs::path kConfig = "models/configs/vggt-tiny-test.json";

fs::path TinyWeights() {
  return SharedPath("fixtures/vggt/vggt_tiny.weights.safetensors");
}

std::string ModelFlags() {
  return " --model_path " + TinyWeights().string() + " --model_config " +
         kConfig.string() + " --device cpu --precision fp32";
}

VggtOptions TinyOptions() {
  VggtOptions options;
  options.model_path = TinyWeights();
  options.model_config = kConfig;
  options.device = ComputeDevice::kCpu;
  options.precision = Precision::kFp32;
  return options;
}

// Deterministic textured images already at network size (518 wide, height a
// multiple of 14), so that the crop preprocessing is the identity. Short
// (140 rows) to keep the test fast.
constexpr int kHeight = 140;
std::vector<fs::path> WriteNetworkSizedPngs(const fs::path& dir, int count) {
  std::vector<fs::path> paths;
  for (int i = 0; i < count; ++i) {
    ImageU8 image(518, kHeight, 3);
    for (int y = 0; y < image.height; ++y) {
      for (int x = 0; x < image.width; ++x) {
        for (int c = 0; c < 3; ++c) {
          image.at(x, y, c) =
              static_cast<uint8_t>((x * (3 + c) + y * (5 + i) + 40 * i +
                                    ((x / 16 + y / 16) % 2) * 60) %
                                   256);
        }
      }
    }
    paths.push_back(dir / ("frame_" + std::to_string(i) + ".png"));
    WriteImage(paths.back(), image);
  }
  return paths;
}

void ExpectSameFloats(const SafetensorsFile& file,
                      const std::string& name,
                      const std::vector<float>& expected,
                      const std::vector<int64_t>& shape) {
  ASSERT_TRUE(file.Contains(name)) << name;
  const TensorView& view = file.Get(name);
  EXPECT_EQ(view.dtype, DType::kF32) << name;
  EXPECT_EQ(view.shape, shape) << name;
  ASSERT_EQ(view.num_bytes, expected.size() * sizeof(float)) << name;
  EXPECT_EQ(std::memcmp(view.data, expected.data(), view.num_bytes), 0)
      << name << " differs from the library call";
}

TEST(InferCommandTest, WritesExactlyWhatTheLibraryComputes) {
  const fs::path dir = testing::MakeTempDir("infer_e2e");
  const std::vector<fs::path> pngs = WriteNetworkSizedPngs(dir, 3);
  const fs::path out = dir / "preds.safetensors";
  const auto result = RunCommand(
      CliPath().string() + " infer" + ModelFlags() + " --image_path " +
      dir.string() + " --output_path " + out.string() + " --heads depth,point");
  ASSERT_EQ(result.exit_code, 0) << result.err;

  std::vector<ImageU8> images;
  for (const auto& png : pngs) images.push_back(ReadImage(png));
  const ImageBatch batch = PreprocessImages(images);
  ASSERT_EQ(batch.height, kHeight);
  VggtOptions options = TinyOptions();
  options.point_head = true;
  const VggtPrediction p = VggtPredictor(options).Predict(batch);

  const auto file = SafetensorsFile::Open(out);
  const int64_t s = 3, h = kHeight, w = 518;
  ExpectSameFloats(*file, "images", batch.pixels, {s, 3, h, w});
  // The identity preprocessing: pixel value / 255.
  EXPECT_EQ(batch.pixels[2 * h * w + 10 * w + 20],
            static_cast<float>(images[0].at(20, 10, 2)) / 255.0f);
  ExpectSameFloats(*file, "pose_enc", p.pose_enc, {s, 9});
  ExpectSameFloats(*file, "extrinsic", p.extrinsic, {s, 3, 4});
  ExpectSameFloats(*file, "intrinsic", p.intrinsic, {s, 3, 3});
  ExpectSameFloats(*file, "depth", p.depth, {s, h, w, 1});
  ExpectSameFloats(*file, "depth_conf", p.depth_conf, {s, h, w});
  ExpectSameFloats(*file, "world_points", p.world_points, {s, h, w, 3});
  ExpectSameFloats(*file, "world_points_conf", p.world_points_conf, {s, h, w});
}

TEST(InferCommandTest, FixtureImagesGiveTheReferencePreprocessing) {
  const fs::path dir = testing::MakeTempDir("infer_list");
  const fs::path list = dir / "images.txt";
  {
    std::ofstream out(list);
    const fs::path images = SharedPath("fixtures/vggt/preprocess_images");
    out << "# three shapes: padded with white to 518x518\n"
        << (images / "img_a_640x480.png").string() << "\n"
        << (images / "img_b_400x600.png").string() << "\n\n"
        << (images / "img_c_500x281.png").string() << "\n";
  }
  const fs::path out = dir / "preds.safetensors";
  const auto result = RunCommand(
      CliPath().string() + " infer" + ModelFlags() + " --image_list " +
      list.string() + " --output_path " + out.string() + " --heads none");
  ASSERT_EQ(result.exit_code, 0) << result.err;
  const auto file = SafetensorsFile::Open(out);
  const auto fixture = SafetensorsFile::Open(
      SharedPath("fixtures/vggt/preprocess.io.safetensors"));
  const TensorView& expected = fixture->Get("crop.batch_abc.u8");
  const TensorView& images = file->Get("images");
  ASSERT_EQ(images.shape, expected.shape);
  const auto* u8 = reinterpret_cast<const uint8_t*>(expected.data);
  const auto* f32 = reinterpret_cast<const float*>(images.data);
  int64_t mismatches = 0;
  for (int64_t i = 0; i < expected.NumElements(); ++i) {
    mismatches += f32[i] != static_cast<float>(u8[i]) / 255.0f;
  }
  EXPECT_EQ(mismatches, 0);
  // --heads none: no dense outputs, the camera head still runs.
  EXPECT_FALSE(file->Contains("depth"));
  EXPECT_EQ(file->Get("pose_enc").shape, (std::vector<int64_t>{3, 9}));
}

TEST(InferCommandTest, UsageErrorsExitTwo) {
  const std::string cli = CliPath().string();
  EXPECT_EQ(RunCommand(cli + " infer --image_path x").exit_code, 2);
  EXPECT_EQ(RunCommand(cli + " infer --output_path o.safetensors").exit_code,
            2);
  EXPECT_EQ(RunCommand(cli + " infer --image_path a --image_list b "
                             "--output_path o.safetensors")
                .exit_code,
            2);
  EXPECT_EQ(RunCommand(cli + " infer --image_path a --output_path o "
                             "--precision int8")
                .exit_code,
            2);
}

bool MachineHasAGpu() { return RunCommand("nvidia-smi -L").exit_code == 0; }

// Without a GPU (CI): cuda fails in one line and auto says it took the CPU;
// with one, both run.
TEST(InferCommandTest, DeviceCudaAndAutoFollowTheMachine) {
  const bool gpu = MachineHasAGpu();
  const fs::path dir = testing::MakeTempDir("infer_device");
  WriteNetworkSizedPngs(dir, 2);
  const std::string base = CliPath().string() + " infer --model_path " +
                           TinyWeights().string() + " --model_config " +
                           kConfig.string() + " --image_path " + dir.string() +
                           " --output_path " + (dir / "p.safetensors").string();
  const auto cuda = RunCommand(base + " --device cuda");
  if (gpu) {
    EXPECT_EQ(cuda.exit_code, 0) << cuda.err;
  } else {
    EXPECT_EQ(cuda.exit_code, 1);
    EXPECT_EQ(std::count(cuda.err.begin(), cuda.err.end(), '\n'), 1)
        << cuda.err;
    EXPECT_NE(cuda.err.find("--device cuda: "), std::string::npos) << cuda.err;
    EXPECT_FALSE(fs::exists(dir / "p.safetensors"));
  }
  const auto automatic = RunCommand(base + " --device auto");
  ASSERT_EQ(automatic.exit_code, 0) << automatic.err;
  EXPECT_EQ((automatic.out + automatic.err).find("running on the CPU") !=
                std::string::npos,
            !gpu)
      << automatic.out << automatic.err;
  EXPECT_TRUE(fs::exists(dir / "p.safetensors"));
}

// The last non-empty line of `text` must be "alpha <value>"; returns value.
double LastAlpha(const std::string& text) {
  std::istringstream lines(text);
  std::string line, last;
  while (std::getline(lines, line)) {
    if (!line.empty()) last = line;
  }
  EXPECT_EQ(last.rfind("alpha ", 0), 0u) << text;
  return last.rfind("alpha ", 0) == 0 ? std::stod(last.substr(6)) : NAN;
}

TEST(MatchScoreCommandTest, PrintsTheLibraryAlphaLast) {
  const fs::path dir = testing::MakeTempDir("match_e2e");
  const std::vector<fs::path> pngs = WriteNetworkSizedPngs(dir, 2);
  const std::string command = CliPath().string() + " match_score" +
                              ModelFlags() + " --image1 " + pngs[0].string() +
                              " --image2 " + pngs[1].string();
  const ImageBatch pair =
      PreprocessImages({ReadImage(pngs[0]), ReadImage(pngs[1])});
  const VggtPredictor predictor(TinyOptions());
  // Defaults: block 21, the released formula.
  const auto defaults = RunCommand(command);
  ASSERT_EQ(defaults.exit_code, 0) << defaults.err;
  EXPECT_NE(defaults.out.find("layer 21\n"), std::string::npos) << defaults.out;
  EXPECT_NE(defaults.out.find("formula released\n"), std::string::npos);
  const VggtPredictor::MatchResult released = predictor.Match(pair, 21);
  EXPECT_FALSE(released.score.ratio.empty());  // the released formula's
  EXPECT_EQ(LastAlpha(defaults.out), released.score.alpha);
  EXPECT_GT(released.score.alpha, 0.0);
  // --layer and --match_formula paper.
  const auto paper = RunCommand(command + " --layer 22 --match_formula paper");
  ASSERT_EQ(paper.exit_code, 0) << paper.err;
  MatchScoreOptions options;
  options.formula = MatchFormula::kPaper;
  const MatchScore expected = predictor.Match(pair, 22, options).score;
  EXPECT_FALSE(expected.gamma.empty());
  EXPECT_EQ(LastAlpha(paper.out), expected.alpha);
  EXPECT_NE(expected.alpha, released.score.alpha);
  EXPECT_EQ(RunCommand(command + " --match_formula literal").exit_code, 2);
  // --plot_path: a PNG of both frames side by side under a title band.
  const fs::path plot = dir / "pair.png";
  const auto plotted = RunCommand(command + " --plot_path " + plot.string());
  ASSERT_EQ(plotted.exit_code, 0) << plotted.err;
  EXPECT_EQ(LastAlpha(plotted.out), released.score.alpha);
  const ImageU8 image = ReadImage(plot);
  EXPECT_GT(image.width, 2 * pair.width);
  EXPECT_GT(image.height, pair.height);
}

TEST(ModelInfoCommandTest, CountsParametersPerModule) {
  const auto result = RunCommand(
      CliPath().string() + " model_info --model_path " +
      TinyWeights().string() + " --model_config " + kConfig.string());
  ASSERT_EQ(result.exit_code, 0) << result.err;
  // Independent count: every tensor of the fixture file.
  const auto file = SafetensorsFile::Open(TinyWeights());
  int64_t total = 0, aggregator = 0;
  for (const std::string& name : file->names()) {
    total += file->Get(name).NumElements();
    if (name.rfind("aggregator.", 0) == 0)
      aggregator += file->Get(name).NumElements();
  }
  EXPECT_NE(result.out.find("total " + std::to_string(total) + " parameters"),
            std::string::npos)
      << result.out;
  EXPECT_NE(result.out.find("module aggregator " + std::to_string(aggregator) +
                            " parameters"),
            std::string::npos)
      << result.out;
}

TEST(ModelInfoCommandTest, MismatchAndMissingWeightsFailWithOneLine) {
  const std::string cli = CliPath().string();
  const auto wrong = RunCommand(
      cli + " model_info --model_config " + kConfig.string() +
      " --model_path " +
      SharedPath("fixtures/vggt/dinov2_tiny.weights.safetensors").string());
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.err.find("missing (aggregator.camera_token"),
            std::string::npos)
      << wrong.err;
  EXPECT_EQ(std::count(wrong.err.begin(), wrong.err.end(), '\n'), 1);
  const fs::path home = testing::MakeTempDir("empty_home");
  const auto missing =
      RunCommand("VGGT_SLAM_HOME=" + home.string() + " " + cli + " model_info");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find((home / "vggt-1b.safetensors").string()),
            std::string::npos)
      << missing.err;
}

}  // namespace
}  // namespace vggt_slam
