// End-to-end tests of `vggt-slam reconstruct` (issue 6 acceptance 1-4): the
// built binary on the real 7-Scenes colour frames, with the tiny
// random-weight VGGT and with the submap simulator as predictor. Outputs are
// checked with the real `colmap` binary and `vggt-slam evaluate`.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "vggt_slam/io/image.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/io/trajectory.h"
#include "vggt_slam/nn/pe_core.h"
#include "vggt_slam/sim/noise.h"
#include "vggt_slam/testing/testing.h"

namespace vggt_slam {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

std::string Quoted(const fs::path& path) { return "'" + path.string() + "'"; }

testing::CommandResult Cli(const std::string& arguments) {
  return testing::RunCommand(Quoted(testing::CliPath()) + " " + arguments);
}

json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return json::parse(in);
}

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

int CountLines(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

fs::path SevenScenes() {
  return testing::SharedPath("data/sevenscenes_redkitchen");
}

fs::path ColourFrame(int frame) {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06d.color.jpg", frame);
  return SevenScenes() / name;
}

// A folder of links to 7-Scenes colour frames first..last (step), the way a
// user's image folder looks (the dataset folder also holds depth PNGs).
fs::path ColourFolder(const std::string& label, int first, int last, int step) {
  const fs::path folder = testing::MakeTempDir(label);
  for (int frame = first; frame <= last; frame += step) {
    fs::create_symlink(ColourFrame(frame),
                       folder / ColourFrame(frame).filename());
  }
  return folder;
}

std::string TinyVggt() {
  return " --model_config " +
         Quoted(testing::SourceDir() / "models/configs/vggt-tiny-test.json") +
         " --model_path " +
         Quoted(testing::SharedPath(
             "fixtures/vggt/vggt_tiny.weights.safetensors")) +
         " --device cpu --precision fp32";
}

std::string TinySalad() {
  return " --retrieval_model_config " +
         Quoted(testing::SourceDir() / "models/configs/salad-tiny-test.json") +
         " --retrieval_model_path " +
         Quoted(testing::SharedPath(
             "fixtures/salad/salad_vpr_tiny.weights.safetensors"));
}

std::string SimPredictor(const std::string& noise) {
  return " --predictor sim --sim_dataset_path " + Quoted(SevenScenes()) +
         " --sim_noise " + noise;
}

// The COLMAP binary's view of a model: "Images: N" etc. of model_analyzer.
std::map<std::string, double> AnalyzeModel(const fs::path& sparse) {
  const testing::CommandResult result =
      testing::RunCommand("colmap model_analyzer --path " + Quoted(sparse));
  EXPECT_EQ(result.exit_code, 0) << result.out << result.err;
  std::map<std::string, double> values;
  std::istringstream lines(result.out + result.err);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t colon = line.rfind(':');
    if (colon == std::string::npos) continue;
    size_t start = line.rfind(']');
    start = start == std::string::npos ? 0 : start + 1;
    std::string key = line.substr(start, colon - start);
    key.erase(0, key.find_first_not_of(' '));
    try {
      values[key] = std::stod(line.substr(colon + 1));
    } catch (const std::exception&) {
    }
  }
  return values;
}

int PlyVertexCount(const fs::path& ply) {
  std::ifstream in(ply, std::ios::binary);
  std::string line;
  EXPECT_TRUE(std::getline(in, line) && line == "ply") << ply;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0)
      return std::stoi(line.substr(15));
  }
  return -1;
}

// Acceptance 1: the tiny random-weight VGGT on real frames goes through
// every stage and writes outputs other tools open.
TEST(ReconstructCommandTest, TinyVggtRunsEveryStageOnSevenScenes) {
  const fs::path images = ColourFolder("reconstruct_tiny_in", 0, 399, 1);
  const fs::path out = testing::MakeTempDir("reconstruct_tiny_out");
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(out) + TinyVggt() + TinySalad() +
          " --image_stride 10 --max_image_count 14 --submap_size 2"
          " --output_type TXT");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json report = ReadJson(out / "report.json");
  const int keyframes = report["counts"]["keyframes"].get<int>();
  EXPECT_GE(keyframes, 6);
  EXPECT_GE(report["counts"]["submaps"].get<int>(), 3);
  // Retrieval found candidates, the network scored every one of them.
  ASSERT_GE(report["loops"].size(), 1u);
  for (const json& loop : report["loops"]) {
    EXPECT_TRUE(std::isfinite(loop["alpha"].get<double>()));
    EXPECT_FALSE(loop["outcome"].get<std::string>().empty());
  }
  // METHOD.md §5 defaults, recorded for reproduction.
  EXPECT_EQ(report["options"]["match_layer"], 21);
  EXPECT_EQ(report["options"]["match_formula"], "released");
  EXPECT_EQ(report["options"]["lc_rerank_topk"], 1);
  EXPECT_EQ(report["options"]["salad_input"], "vggt_crop");
  for (const char* stage : {"keyframe_selection",
                            "preprocessing",
                            "network",
                            "retrieval",
                            "verification",
                            "optimisation",
                            "export",
                            "total"}) {
    EXPECT_GT(report["timings"]["total_s"][stage].get<double>(), 0.0) << stage;
  }
  // COLMAP opens the model and sees every keyframe.
  std::map<std::string, double> model = AnalyzeModel(out / "sparse" / "0");
  EXPECT_EQ(model["Images"], keyframes);
  EXPECT_EQ(model["Registered images"], keyframes);
  EXPECT_TRUE(fs::exists(out / "sparse" / "0" / "images.txt"));
  EXPECT_EQ(PlyVertexCount(out / "dense" / "points.ply"),
            report["outputs"]["dense_points"].get<int>());
  const Trajectory trajectory = ReadTumTrajectory(out / "trajectory_tum.txt");
  EXPECT_EQ(static_cast<int>(trajectory.size()), keyframes);
  // 7-Scenes names give the frame numbers as stamps.
  EXPECT_EQ(trajectory.timestamps_s.front(), 0.0);
}

// --match_formula paper and --lc_rerank_topk 2 reach the pipeline: recorded
// in report.json, at most 2 candidates scored and 1 kept per submap, and the
// paper formula's scores differ from the released formula's on the same
// pairs (the default run above uses the same images).
TEST(ReconstructCommandTest, TinyVggtMatchFormulaAndRerankingOptions) {
  const fs::path images = ColourFolder("reconstruct_rerank_in", 0, 399, 1);
  const std::string common = TinyVggt() + TinySalad() +
                             " --image_stride 10 --max_image_count 14"
                             " --submap_size 2 --match_threshold 0";
  const fs::path released = testing::MakeTempDir("reconstruct_released_out");
  ASSERT_EQ(Cli("reconstruct --image_path " + Quoted(images) +
                " --output_path " + Quoted(released) + common)
                .exit_code,
            0);
  const fs::path paper = testing::MakeTempDir("reconstruct_paper_out");
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(paper) + common +
          " --match_formula paper --lc_rerank_topk 2 --export_loop_plots 1");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json report = ReadJson(paper / "report.json");
  EXPECT_EQ(report["options"]["match_formula"], "paper");
  EXPECT_EQ(report["options"]["lc_rerank_topk"], 2);
  // Per submap: the candidates' alphas and those re-ranked out.
  std::map<int, std::vector<double>> alphas, reranked_out;
  std::map<std::pair<int, int>, double> paper_alpha;
  for (const json& loop : report["loops"]) {
    const int submap = loop["query_submap"].get<int>();
    const double alpha = loop["alpha"].get<double>();
    alphas[submap].push_back(alpha);
    if (loop["outcome"].get<std::string>().find("re-ranked") !=
        std::string::npos) {
      reranked_out[submap].push_back(alpha);
    }
    paper_alpha[{loop["query_keyframe"].get<int>(),
                 loop["retrieved_keyframe"].get<int>()}] = alpha;
  }
  ASSERT_FALSE(alphas.empty());
  bool reranked = false;
  for (const auto& [submap, scores] : alphas) {
    ASSERT_LE(scores.size(), 2u) << "submap " << submap;
    if (scores.size() < 2) continue;
    // Threshold 0: both pass, the lower one is re-ranked out.
    reranked = true;
    ASSERT_EQ(reranked_out[submap].size(), 1u) << "submap " << submap;
    EXPECT_EQ(reranked_out[submap][0], std::min(scores[0], scores[1]));
  }
  EXPECT_TRUE(reranked);
  int compared = 0;
  const json released_report = ReadJson(released / "report.json");
  for (const json& loop : released_report["loops"]) {
    const auto found =
        paper_alpha.find({loop["query_keyframe"].get<int>(),
                          loop["retrieved_keyframe"].get<int>()});
    if (found == paper_alpha.end()) continue;
    EXPECT_NE(found->second, loop["alpha"].get<double>());
    ++compared;
  }
  EXPECT_GE(compared, 1);
  // --export_loop_plots 1: one PNG per scored candidate, named by keyframes.
  int plots = 0;
  for (const json& loop : report["loops"]) {
    char name[64];
    std::snprintf(name,
                  sizeof(name),
                  "kf%06d_kf%06d.png",
                  loop["query_keyframe"].get<int>(),
                  loop["retrieved_keyframe"].get<int>());
    EXPECT_TRUE(fs::is_regular_file(paper / "loops" / name)) << name;
    ++plots;
  }
  EXPECT_EQ(
      static_cast<int>(std::distance(fs::directory_iterator(paper / "loops"),
                                     fs::directory_iterator())),
      plots);
  EXPECT_FALSE(fs::exists(released / "loops"));
}

// Acceptance (issue 15): --options_from OUT/report.json reruns with exactly
// the recorded options: the same trajectory byte for byte, the same options
// in the new report (but the output folder), and the same model files.
TEST(ReconstructCommandTest, OptionsFromReportRerunsByteIdentically) {
  const fs::path images = ColourFolder("reconstruct_replay_in", 0, 399, 1);
  const fs::path first = testing::MakeTempDir("reconstruct_replay_a");
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(first) + TinyVggt() + TinySalad() +
          " --image_stride 20 --max_image_count 10 --submap_size 3"
          " --min_disparity 35 --conf_threshold 30 --match_threshold 0.2"
          " --output_type TXT --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json recorded = ReadJson(first / "report.json");
  ASSERT_EQ(recorded["model_files"].size(), 4u);  // weights and configs
  for (const json& file : recorded["model_files"]) {
    EXPECT_EQ(file["sha256"].get<std::string>().size(), 64u) << file;
  }
  EXPECT_EQ(recorded["resolved"]["vggt.device"], "cpu");
  EXPECT_EQ(recorded["resolved"]["vggt.model_config"], "vggt-tiny-test");

  const fs::path second = testing::MakeTempDir("reconstruct_replay_b");
  const testing::CommandResult rerun =
      Cli("reconstruct --options_from " + Quoted(first / "report.json") +
          " --output_path " + Quoted(second));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.err;
  EXPECT_EQ(Slurp(second / "trajectory_tum.txt"),
            Slurp(first / "trajectory_tum.txt"));
  EXPECT_EQ(Slurp(second / "sparse" / "0" / "images.txt"),
            Slurp(first / "sparse" / "0" / "images.txt"));
  json replayed = ReadJson(second / "report.json");
  EXPECT_EQ(replayed["options"]["output_path"], second.string());
  replayed["options"]["output_path"] = first.string();
  EXPECT_EQ(replayed["options"], recorded["options"]);
  EXPECT_EQ(replayed["model_files"], recorded["model_files"]);
  EXPECT_EQ(replayed["loops"], recorded["loops"]);
}

TEST(ReconstructCommandTest, OptionsFromRefusesOtherModelsAndOtherFiles) {
  const fs::path dir = testing::MakeTempDir("reconstruct_replay_refuse");
  const fs::path weights = dir / "vggt.safetensors";
  fs::copy_file(
      testing::SharedPath("fixtures/vggt/vggt_tiny.weights.safetensors"),
      weights);
  const fs::path images =
      ColourFolder("reconstruct_replay_refuse_in", 0, 399, 1);
  const fs::path first = dir / "a";
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(first) + " --model_config " +
          Quoted(testing::SourceDir() / "models/configs/vggt-tiny-test.json") +
          " --model_path " + Quoted(weights) +
          " --device cpu --precision fp32 --image_stride 20 --max_image_count 6"
          " --submap_size 2 --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // The same file name with one weight changed (the last byte of the data).
  {
    std::fstream file(weights, std::ios::in | std::ios::out | std::ios::binary);
    file.seekg(-1, std::ios::end);
    const char last = static_cast<char>(file.get());
    file.seekp(-1, std::ios::end);
    file.put(static_cast<char>(last ^ 1));
  }
  const testing::CommandResult changed =
      Cli("reconstruct --options_from " + Quoted(first / "report.json") +
          " --output_path " + Quoted(dir / "b"));
  EXPECT_EQ(changed.exit_code, 1);
  EXPECT_EQ(CountLines(changed.err), 1) << changed.err;
  EXPECT_NE(changed.err.find("the vggt_weights file " + weights.string() +
                             " has SHA-256"),
            std::string::npos)
      << changed.err;
  EXPECT_FALSE(fs::exists(dir / "b" / "trajectory_tum.txt"));

  const testing::CommandResult missing =
      Cli("reconstruct --options_from " + Quoted(dir / "none.json"));
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_EQ(CountLines(missing.err), 1) << missing.err;
  EXPECT_NE(missing.err.find("none.json"), std::string::npos) << missing.err;
  std::ofstream(dir / "other.json") << R"({"format": "vggt-slam-simulate/1"})";
  const testing::CommandResult other =
      Cli("reconstruct --options_from " + Quoted(dir / "other.json"));
  EXPECT_EQ(other.exit_code, 2);
  EXPECT_NE(other.err.find("has format vggt-slam-simulate/1"),
            std::string::npos)
      << other.err;
}

// Ground truth of the 7-Scenes frames, by frame number (= timestamp).
Trajectory GroundTruth() { return ReadSevenScenesPoses(SevenScenes()); }

Eigen::Vector3d CentreOf(const Trajectory& truth, double frame) {
  const auto it =
      std::find(truth.timestamps_s.begin(), truth.timestamps_s.end(), frame);
  EXPECT_NE(it, truth.timestamps_s.end()) << frame;
  return truth.world_from_cam[it - truth.timestamps_s.begin()].translation();
}

// Median valid depth (metres) of a 7-Scenes frame.
double MedianDepthM(int frame) {
  char name[64];
  std::snprintf(name, sizeof(name), "frame-%06d.depth.png", frame);
  const cv::Mat depth =
      cv::imread((SevenScenes() / name).string(), cv::IMREAD_ANYDEPTH);
  std::vector<double> valid;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const uint16_t d = depth.at<uint16_t>(v, u);
      if (d > 0 && d < 65535) valid.push_back(d / 1000.0);
    }
  }
  std::nth_element(
      valid.begin(), valid.begin() + valid.size() / 2, valid.end());
  return valid[valid.size() / 2];
}

// A first-order prediction of the RMS keyframe position error that the
// simulator's noise (sim/noise.h, docs/simulator.md) causes when the submaps
// are chained without loop closures, from the true keyframe positions C_i
// and the submaps' keyframe ranges [a_k, b_k] (report.json):
//  * pose drift inside submap k: the centre of its j-th frame moves by a
//    random walk of j steps of sigma_t m_k per axis (m_k: median true depth
//    of its frame 0, the submap unit); left-multiplied drift rotates about
//    the camera centre, so rotation drift does not move that frame;
//  * each earlier overlap frame b_k' anchors everything after it with its
//    own errors: its centre (3 sigma_t^2 n m^2), its rotation (sigma_r^2 n
//    per axis, lever arm L = C_i - C_b: 2 sigma_r^2 n |L|^2), the relative
//    scale of the inter edge (depth bias of both copies and the median of
//    their smooth depth fields: 2 (sigma_b^2 + sigma_S^2 / cells) |L|^2) and
//    the focal ratio K_p^-1 K_c of the two copies (2 sigma_ff^2 per axis, two
//    axes);
//  * the calibration distortion G (focal and aspect errors) stretches each
//    submap laterally about its frame 0 and, through the chain, the whole
//    trajectory about its centroid: 2 sigma_G^2 |.|^2 each.
// Sim(3) alignment can only lower the RMS below that of the anchored
// estimate (it removes the best-fitting similarity, much of a random walk),
// and loop closures usually lower it further, so this is an upper estimate
// of the expected ATE; the bound allows twice it for the randomness of one
// draw.
constexpr double kBoundFactor = 2.0;
double PredictedAteRmsM(const Trajectory& truth,
                        const Trajectory& estimate,
                        const json& submaps) {
  const SimNoiseOptions noise = SimNoiseOptions::Vggt();
  const double deg = M_PI / 180.0;
  const double var_t = std::pow(noise.translation_step_sigma, 2);
  const double var_r = std::pow(noise.rotation_step_sigma_deg * deg, 2);
  // The median of a smooth field over the image is close to the mean of its
  // control values: about cells_x * cells_y independent ones.
  const double var_s =
      2 * (std::pow(noise.depth_frame_log_sigma, 2) +
           std::pow(noise.depth_smooth_log_sigma, 2) /
               (noise.depth_field_cells_x * noise.depth_field_cells_y));
  const double var_ff = 2 * std::pow(noise.focal_frame_log_sigma, 2);
  const double var_g = std::pow(noise.focal_log_sigma, 2) +
                       std::pow(noise.focal_aspect_log_sigma, 2) / 4;
  std::vector<Eigen::Vector3d> centres;
  for (double stamp : estimate.timestamps_s)
    centres.push_back(CentreOf(truth, stamp));
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& c : centres) centroid += c / centres.size();
  std::vector<int> first;
  std::vector<int> last;
  std::vector<double> unit_m;
  for (const json& submap : submaps) {
    first.push_back(submap["first_keyframe"].get<int>());
    last.push_back(submap["last_keyframe"].get<int>());
    unit_m.push_back(
        MedianDepthM(static_cast<int>(estimate.timestamps_s[first.back()])));
  }
  double sum = 0.0;
  for (int i = 0; i < static_cast<int>(centres.size()); ++i) {
    size_t k = 0;
    while (k + 1 < first.size() && first[k + 1] < i) ++k;
    const int j = i - first[k];
    double var = 3 * var_t * j * unit_m[k] * unit_m[k] +
                 2 * var_g * (centres[i] - centres[first[k]]).squaredNorm() +
                 2 * var_g * (centres[i] - centroid).squaredNorm();
    for (size_t e = 0; e < k; ++e) {
      const int n = last[e] - first[e];
      const double lever = (centres[i] - centres[last[e]]).squaredNorm();
      var += 3 * var_t * n * unit_m[e] * unit_m[e] + 2 * var_r * n * lever +
             var_s * lever + 2 * var_ff * lever;
    }
    sum += var;
  }
  return std::sqrt(sum / centres.size());
}

double EvaluatedAte(const fs::path& out) {
  const testing::CommandResult result =
      Cli("evaluate --groundtruth_path " + Quoted(SevenScenes()) +
          " --groundtruth_format 7scenes --format tum --estimate_path " +
          Quoted(out / "trajectory_tum.txt") +
          " --alignment sim3 --output_path " + Quoted(out / "ate.json"));
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return ReadJson(out / "ate.json")["rmse"].get<double>();
}

// Small submaps so that the 29 keyframes make 5 submaps and the revisit lies
// beyond the excluded previous submap; the simulator's match score is the
// true view overlap, and this revisit's views share a third of their points.
constexpr const char* kSimLoops =
    " --submap_size 6 --max_loops 3 --match_threshold 0.3";

// Acceptance 2: the simulator as predictor on the real frames. Without noise
// the pipeline is exact up to the cache's half-float depth; with VGGT-like
// noise the ATE stays within the bound derived above, and the revisit of the
// start (frames ~250-300 return within 0.4 m of frames 0-60) closes a loop.
TEST(ReconstructCommandTest, SimulatorOnSevenScenesIsAccurateAndClosesTheLoop) {
  const fs::path images = ColourFolder("reconstruct_sim_in", 0, 399, 1);
  const Trajectory truth = GroundTruth();
  {
    const fs::path out = testing::MakeTempDir("reconstruct_sim_exact");
    const testing::CommandResult run =
        Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
            Quoted(out) + SimPredictor("none") + kSimLoops);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const double ate = EvaluatedAte(out);
    std::printf("noise none: ATE %.3g m\n", ate);
    EXPECT_LT(ate, 1e-3);
  }
  const fs::path out = testing::MakeTempDir("reconstruct_sim_vggt");
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(out) + SimPredictor("vggt") + kSimLoops);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json report = ReadJson(out / "report.json");
  const Trajectory estimate = ReadTumTrajectory(out / "trajectory_tum.txt");
  ASSERT_EQ(static_cast<int>(estimate.size()),
            report["counts"]["keyframes"].get<int>());
  const double ate = EvaluatedAte(out);
  const double bound =
      kBoundFactor * PredictedAteRmsM(truth, estimate, report["submaps"]);
  int revisits = 0;
  for (const json& loop : report["loops"]) {
    if (!loop["accepted"].get<bool>()) continue;
    const double query =
        estimate.timestamps_s[loop["query_keyframe"].get<int>()];
    const double retrieved =
        estimate.timestamps_s[loop["retrieved_keyframe"].get<int>()];
    const double distance =
        (CentreOf(truth, query) - CentreOf(truth, retrieved)).norm();
    std::printf(
        "loop accepted: frame %.0f -> frame %.0f (%.2f m apart, alpha %.3f)\n",
        query,
        retrieved,
        distance,
        loop["alpha"].get<double>());
    EXPECT_LT(distance, 1.0);
    if (query - retrieved > 100) ++revisits;
  }
  std::printf(
      "noise vggt: %zu keyframes, %d submaps, ATE %.4f m, bound %.4f m\n",
      estimate.size(),
      report["counts"]["submaps"].get<int>(),
      ate,
      bound);
  EXPECT_LT(ate, bound);
  EXPECT_GE(revisits, 1);
}

// --camera_model known: the given K (7-Scenes' own) is in every output
// camera, and the trajectory stays within the bound of the simulated noise
// (the predicted poses keep their calibration distortion).
TEST(ReconstructCommandTest, KnownIntrinsicsAreFixedInTheOutputCameras) {
  const fs::path images = ColourFolder("reconstruct_known_in", 0, 399, 1);
  const fs::path out = testing::MakeTempDir("reconstruct_known_out");
  const testing::CommandResult run = Cli(
      "reconstruct --image_path " + Quoted(images) + " --output_path " +
      Quoted(out) + SimPredictor("vggt") + kSimLoops +
      " --camera_model known --intrinsics 585,585,320,240 --output_type TXT");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::ifstream cameras(out / "sparse" / "0" / "cameras.txt");
  std::string line;
  int count = 0;
  while (std::getline(cameras, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    int id = 0;
    int width = 0;
    int height = 0;
    std::string model;
    double fx = 0, fy = 0, cx = 0, cy = 0;
    fields >> id >> model >> width >> height >> fx >> fy >> cx >> cy;
    EXPECT_EQ(model, "PINHOLE");
    EXPECT_NEAR(fx, 585.0, 1e-9);
    EXPECT_NEAR(fy, 585.0, 1e-9);
    EXPECT_NEAR(cx, 320.0, 1e-9);
    EXPECT_NEAR(cy, 240.0, 1e-9);
    ++count;
  }
  const json report = ReadJson(out / "report.json");
  EXPECT_EQ(count, report["counts"]["keyframes"].get<int>());
  const Trajectory estimate = ReadTumTrajectory(out / "trajectory_tum.txt");
  const double ate = EvaluatedAte(out);
  const double bound =
      kBoundFactor *
      PredictedAteRmsM(GroundTruth(), estimate, report["submaps"]);
  std::printf("known intrinsics: ATE %.4f m (bound %.4f m)\n", ate, bound);
  EXPECT_LT(ate, bound);
}

fs::path CachedSubmap(const fs::path& out, int submap) {
  char name[64];
  std::snprintf(name, sizeof(name), "submap_%06d.safetensors", submap);
  return out / "cache" / name;
}

// Acceptance 3: SIGKILL in the middle of a run, --resume 1, and the outputs
// are byte for byte those of an uninterrupted run.
TEST(ReconstructCommandTest, ResumeAfterSigkillGivesTheUninterruptedResult) {
  const fs::path images = ColourFolder("reconstruct_resume_in", 0, 399, 1);
  const auto arguments = [&](const std::string& submap_size) {
    return std::vector<std::string>{"reconstruct",
                                    "--image_path",
                                    images.string(),
                                    "--predictor",
                                    "sim",
                                    "--sim_dataset_path",
                                    SevenScenes().string(),
                                    "--sim_noise",
                                    "vggt",
                                    "--submap_size",
                                    submap_size,
                                    "--max_loops",
                                    "3",
                                    "--match_threshold",
                                    "0.3",
                                    "--output_type",
                                    "BIN"};
  };
  const auto joined = [&](const std::vector<std::string>& words) {
    std::string text;
    for (const std::string& word : words) text += " " + Quoted(word);
    return text;
  };
  const std::string common = joined(arguments("3"));
  const fs::path reference = testing::MakeTempDir("reconstruct_resume_ref");
  const testing::CommandResult full =
      Cli(common + " --output_path " + Quoted(reference));
  ASSERT_EQ(full.exit_code, 0) << full.err;
  const json reference_report = ReadJson(reference / "report.json");
  const int num_submaps = reference_report["counts"]["submaps"].get<int>();
  ASSERT_GE(num_submaps, 8);
  EXPECT_GE(reference_report["counts"]["loops_accepted"].get<int>(), 1);

  const fs::path out = testing::MakeTempDir("reconstruct_resume_out");
  std::vector<std::string> spawned = {testing::CliPath().string()};
  for (const std::string& argument : arguments("3")) {
    spawned.push_back(argument);
  }
  spawned.insert(spawned.end(), {"--output_path", out.string()});
  const pid_t pid = testing::Spawn(spawned);
  ASSERT_GT(pid, 0);
  // Submap 3 is complete once its loop file is written (cache.h).
  fs::path marker = CachedSubmap(out, 3);
  marker.replace_filename("loops_000003.safetensors");
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!fs::exists(marker) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it was killed";
  EXPECT_FALSE(fs::exists(out / "report.json"));
  EXPECT_FALSE(fs::exists(CachedSubmap(out, num_submaps - 1)));

  const testing::CommandResult resumed =
      Cli(common + " --output_path " + Quoted(out) + " --resume 1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const json report = ReadJson(out / "report.json");
  EXPECT_GE(report["counts"]["resumed_submaps"].get<int>(), 4);
  EXPECT_EQ(report["counts"]["submaps"].get<int>(), num_submaps);
  for (const char* file : {"trajectory_tum.txt",
                           "sparse/0/cameras.bin",
                           "sparse/0/images.bin",
                           "sparse/0/points3D.bin",
                           "dense/points.ply"}) {
    EXPECT_EQ(Slurp(out / file), Slurp(reference / file)) << file;
    EXPECT_FALSE(Slurp(out / file).empty()) << file;
  }
  // Resuming with other options is refused, in one line.
  const testing::CommandResult changed =
      Cli(joined(arguments("5")) + " --output_path " + Quoted(out) +
          " --resume 1 --quiet");
  EXPECT_EQ(changed.exit_code, 1);
  EXPECT_EQ(CountLines(changed.err), 1) << changed.err;
  EXPECT_NE(changed.err.find("submap_size"), std::string::npos) << changed.err;
}

// Issue 16 item 1: decoding and keyframe selection on their own thread,
// ahead of the network (--prefetch_submaps, default 2), with several frames
// decoded and tracked at once (--reading_threads), give byte for byte the
// one-thread result, with a queue of one submap as with the default. An
// undecodable file among the frames is skipped alike.
TEST(ReconstructCommandTest, ReadAheadGivesTheSequentialResult) {
  const fs::path images = ColourFolder("reconstruct_read_ahead_in", 0, 399, 1);
  std::ofstream(images / "frame-000150.broken.jpg") << "not a jpeg";
  const std::string common =
      "reconstruct --quiet --image_path " + Quoted(images) +
      SimPredictor("vggt") +
      " --submap_size 4 --max_loops 3 --match_threshold 0.3 --output_type BIN";
  std::vector<fs::path> outs;
  for (const char* threads : {"--prefetch_submaps 0 --reading_threads 1",
                              "--prefetch_submaps 0 --reading_threads 5",
                              "--prefetch_submaps 1 --reading_threads 3",
                              "--prefetch_submaps 2 --reading_threads 0"}) {
    outs.push_back(
        testing::MakeTempDir("read_ahead_" + std::to_string(outs.size())));
    const testing::CommandResult run =
        Cli(common + " " + threads + " --output_path " + Quoted(outs.back()));
    ASSERT_EQ(run.exit_code, 0) << run.err;
  }
  const json sequential = ReadJson(outs[0] / "report.json");
  EXPECT_EQ(sequential["timings"]["total_s"]["input_wait"], 0.0);
  EXPECT_GE(sequential["counts"]["loops_accepted"].get<int>(), 1);
  EXPECT_EQ(sequential["counts"]["unreadable_images"], 1);
  for (size_t i = 1; i < outs.size(); ++i) {
    for (const char* file : {"trajectory_tum.txt",
                             "sparse/0/images.bin",
                             "sparse/0/points3D.bin",
                             "dense/points.ply"}) {
      EXPECT_TRUE(Slurp(outs[i] / file) == Slurp(outs[0] / file))
          << outs[i] / file;
    }
    const json report = ReadJson(outs[i] / "report.json");
    EXPECT_EQ(report["loops"], sequential["loops"]);
    EXPECT_EQ(report["counts"], sequential["counts"]);
  }
}

// Issue 17 item 1: plan, predict and verify in shards (in any order), then
// finish, give byte for byte what one process gives; each stage refuses
// what would break that, in one line.
TEST(ReconstructCommandTest, StagedRunGivesTheSingleProcessResult) {
  const fs::path images = ColourFolder("reconstruct_staged_in", 0, 399, 1);
  const std::string common =
      "reconstruct --quiet --image_path " + Quoted(images) +
      SimPredictor("vggt") +
      " --submap_size 3 --max_loops 3 --match_threshold 0.3 --output_type BIN";
  const fs::path reference = testing::MakeTempDir("reconstruct_staged_ref");
  const testing::CommandResult full =
      Cli(common + " --output_path " + Quoted(reference));
  ASSERT_EQ(full.exit_code, 0) << full.err;
  const json reference_report = ReadJson(reference / "report.json");
  ASSERT_GE(reference_report["counts"]["loops_accepted"].get<int>(), 1);
  const int num_submaps = reference_report["counts"]["submaps"].get<int>();

  const fs::path out = testing::MakeTempDir("reconstruct_staged_out");
  const std::string staged = common + " --output_path " + Quoted(out);
  const auto stage = [&](const std::string& arguments) {
    return Cli(staged + " --stage " + arguments);
  };
  const auto expect_refusal = [](const testing::CommandResult& result,
                                 const std::string& part) {
    EXPECT_EQ(result.exit_code, 1) << result.err;
    EXPECT_EQ(CountLines(result.err), 1) << result.err;
    EXPECT_NE(result.err.find(part), std::string::npos) << result.err;
  };
  expect_refusal(stage("predict --shard 0/2"), "run --stage plan first");
  const testing::CommandResult plan = stage("plan");
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_NE(plan.out.find(std::to_string(num_submaps) + " submaps planned"),
            std::string::npos)
      << plan.out;
  ASSERT_EQ(stage("predict --shard 1/2").exit_code, 0);
  // Verification needs every prediction; another shard count would write
  // the other shards' submaps.
  expect_refusal(stage("verify --shard 0/2"), "needs every submap");
  expect_refusal(stage("predict --shard 0/3"), "has 2 shards");
  // A duplicate of a running shard waits for it, then does its work. The
  // holder outlasts the duplicate's start-up on a loaded machine.
  const fs::path lock = out / "cache/locks/predict_0_of_2.lock";
  const pid_t holder =
      testing::Spawn({"/usr/bin/flock", lock.string(), "sleep", "6"});
  ASSERT_GT(holder, 0);
  while (!fs::exists(lock)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const testing::CommandResult duplicate = stage("predict --shard 0/2");
  int status = 0;
  waitpid(holder, &status, 0);
  EXPECT_EQ(duplicate.exit_code, 0) << duplicate.err;
  EXPECT_NE(duplicate.out.find("after waiting for another task"),
            std::string::npos)
      << duplicate.out;
  EXPECT_TRUE(fs::exists(CachedSubmap(out, 0)));
  ASSERT_EQ(stage("predict --shard 0/2").exit_code, 0);
  // A resubmitted shard with --resume finds its work done.
  const testing::CommandResult again = stage("predict --shard 0/2 --resume 1");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find(": 0 submaps computed"), std::string::npos)
      << again.out;
  expect_refusal(stage("finish"), "needs every submap through --stage verify");
  ASSERT_EQ(stage("verify --shard 1/2").exit_code, 0);
  ASSERT_EQ(stage("verify --shard 0/2").exit_code, 0);
  // Other options than the plan's are refused.
  expect_refusal(Cli(staged + " --conf_threshold 30 --stage finish"),
                 "conf_threshold_percent");
  const testing::CommandResult usage = stage("finish --shard 0/2");
  EXPECT_EQ(usage.exit_code, 2) << usage.err;
  const testing::CommandResult finish = stage("finish");
  ASSERT_EQ(finish.exit_code, 0) << finish.err;

  for (const char* file : {"trajectory_tum.txt",
                           "sparse/0/cameras.bin",
                           "sparse/0/images.bin",
                           "sparse/0/points3D.bin",
                           "dense/points.ply"}) {
    EXPECT_FALSE(Slurp(reference / file).empty()) << file;
    EXPECT_EQ(Slurp(out / file), Slurp(reference / file)) << file;
  }
  json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["loops"], reference_report["loops"]);
  EXPECT_EQ(report["counts"]["submaps"], num_submaps);
  report["options"].erase("output_path");
  json reference_options = reference_report["options"];
  reference_options.erase("output_path");
  EXPECT_EQ(report["options"], reference_options);
}

// Issue 13 item 4: --semantic_model_path embeds every keyframe once, in
// keyframe order, as PeCoreEncoder embeds the image file itself; a resumed
// run replays the cached embeddings and writes the same file.
TEST(ReconstructCommandTest, SemanticEmbeddingsOfEveryKeyframeAreResumable) {
  const fs::path images = ColourFolder("reconstruct_semantic_in", 0, 200, 4);
  PeCoreOptions pe_core;
  pe_core.model_path =
      testing::SourceDir() / "tests/fixtures/pe_core/pe_core_tiny.weights.pt";
  pe_core.model_config =
      testing::SourceDir() / "models/configs/pe-core-tiny-test.json";
  pe_core.device = ComputeDevice::kCpu;
  const std::string common =
      "reconstruct --quiet --device cpu --image_path " + Quoted(images) +
      SimPredictor("none") + " --submap_size 3 --semantic_model_path " +
      Quoted(pe_core.model_path) + " --semantic_model_config " +
      Quoted(pe_core.model_config);
  const fs::path out = testing::MakeTempDir("reconstruct_semantic_out");
  const testing::CommandResult run =
      Cli(common + " --output_path " + Quoted(out));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json report = ReadJson(out / "report.json");
  const int keyframes = report["counts"]["keyframes"].get<int>();
  ASSERT_GE(report["counts"]["submaps"].get<int>(), 3);
  EXPECT_GT(report["timings"]["total_s"]["semantic"].get<double>(), 0.0);
  EXPECT_GT(report["timings"]["per_keyframe_s"]["semantic"].get<double>(), 0.0);
  EXPECT_EQ(report["semantic"]["embeddings"], keyframes);
  std::set<std::string> roles;
  for (const json& file : report["model_files"]) roles.insert(file["role"]);
  EXPECT_EQ(roles,
            (std::set<std::string>{"semantic_config", "semantic_weights"}));

  const fs::path path = out / "semantic" / "keyframe_embeddings.safetensors";
  const std::string bytes = Slurp(path);
  {
    const auto file = SafetensorsFile::Open(path);
    const json meta = json::parse(file->metadata().at("semantic"));
    const PeCoreEncoder encoder(pe_core);
    EXPECT_EQ(meta["model_id"], encoder.ModelId());
    EXPECT_EQ(report["semantic"]["model_id"], encoder.ModelId());
    const TensorView& view = file->Get("embeddings");
    ASSERT_EQ(view.shape, (std::vector<int64_t>{keyframes, 32}));
    ASSERT_EQ(meta["keyframes"].size(), static_cast<size_t>(keyframes));
    const auto* rows = reinterpret_cast<const float*>(view.data);
    for (int k = 0; k < keyframes; ++k) {
      const json& row = meta["keyframes"][k];
      EXPECT_EQ(row["keyframe_index"], k);
      const std::vector<float> expected =
          encoder
              .EmbedImages(
                  {ReadImage(images / row["image_name"].get<std::string>())})
              .front();
      double norm = 0.0;
      for (int d = 0; d < 32; ++d) {
        EXPECT_NEAR(rows[k * 32 + d], expected[d], 1e-6) << k << " " << d;
        norm += rows[k * 32 + d] * rows[k * 32 + d];
      }
      EXPECT_NEAR(norm, 1.0, 1e-5) << k;
    }
  }
  // The last submap is recomputed, the others replayed from the cache.
  const int submaps = report["counts"]["submaps"].get<int>();
  char last[64];
  std::snprintf(last, sizeof(last), "submap_%06d.safetensors", submaps - 1);
  ASSERT_TRUE(fs::remove(out / "cache" / last));
  const testing::CommandResult resumed =
      Cli(common + " --output_path " + Quoted(out) + " --resume 1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(ReadJson(out / "report.json")["counts"]["resumed_submaps"],
            submaps - 1);
  EXPECT_EQ(Slurp(path), bytes);
}

// Acceptance 4: bad inputs. Errors are one line naming the file, exit 1;
// skippable files give a warning naming them and a normal run.
void ExpectOneLineError(const testing::CommandResult& result,
                        const std::string& named) {
  EXPECT_EQ(result.exit_code, 1) << result.err;
  EXPECT_EQ(CountLines(result.err), 1) << result.err;
  EXPECT_EQ(result.err.rfind("vggt-slam reconstruct: error: ", 0), 0u)
      << result.err;
  EXPECT_NE(result.err.find(named), std::string::npos) << result.err;
}

TEST(ReconstructCommandTest, EmptyFolderIsAnError) {
  const fs::path images = testing::MakeTempDir("reconstruct_empty");
  ExpectOneLineError(Cli("reconstruct --quiet --image_path " + Quoted(images) +
                         " --output_path " + Quoted(images / "out")),
                     images.string());
}

TEST(ReconstructCommandTest, FolderOfNonImagesIsAnError) {
  const fs::path images = testing::MakeTempDir("reconstruct_non_images");
  std::ofstream(images / "notes.txt") << "not an image\n";
  std::ofstream(images / "poses.csv") << "1,2,3\n";
  ExpectOneLineError(Cli("reconstruct --quiet --image_path " + Quoted(images) +
                         " --output_path " + Quoted(images / "out")),
                     images.string());
}

TEST(ReconstructCommandTest, OneImageIsAnError) {
  const fs::path images = ColourFolder("reconstruct_one", 0, 0, 1);
  ExpectOneLineError(Cli("reconstruct --quiet --image_path " + Quoted(images) +
                         " --output_path " + Quoted(images / "out")),
                     (images / "frame-000000.color.jpg").string());
}

// A folder of frames 0..80 (step 2) in which `replaced` is a bad file.
testing::CommandResult RunWithOneBadFile(const fs::path& images,
                                         const fs::path& bad,
                                         const fs::path& out) {
  EXPECT_TRUE(fs::exists(bad));
  return Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
             Quoted(out) + SimPredictor("none") + " --submap_size 4 --quiet");
}

TEST(ReconstructCommandTest, TruncatedJpegInTheMiddleIsSkippedWithAWarning) {
  const fs::path images = ColourFolder("reconstruct_truncated", 0, 80, 2);
  const fs::path bad = images / ColourFrame(40).filename();
  const std::string bytes = Slurp(ColourFrame(40));
  fs::remove(bad);
  std::ofstream(bad, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  std::ofstream(images / "notes.txt") << "not an image\n";
  const fs::path out = testing::MakeTempDir("reconstruct_truncated_out");
  const testing::CommandResult run = RunWithOneBadFile(images, bad, out);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(CountLines(run.err), 1) << run.err;
  EXPECT_EQ(run.err.rfind("warning: ", 0), 0u) << run.err;
  EXPECT_NE(run.err.find(bad.string()), std::string::npos) << run.err;
  const json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["counts"]["unreadable_images"].get<int>(), 1);
  EXPECT_EQ(report["counts"]["non_image_files"].get<int>(), 1);
  EXPECT_EQ(report["counts"]["frames_read"].get<int>(), 40);
  EXPECT_LT(EvaluatedAte(out), 1e-3);
}

TEST(ReconstructCommandTest, OneByOneImageIsSkippedWithAWarning) {
  const fs::path images = ColourFolder("reconstruct_tiny_image", 0, 80, 2);
  const fs::path bad = images / "frame-000041.color.png";
  cv::imwrite(bad.string(), cv::Mat(1, 1, CV_8UC3, cv::Scalar(10, 20, 30)));
  const fs::path out = testing::MakeTempDir("reconstruct_tiny_image_out");
  const testing::CommandResult run = RunWithOneBadFile(images, bad, out);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(CountLines(run.err), 1) << run.err;
  EXPECT_NE(run.err.find(bad.string()), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("1x1"), std::string::npos) << run.err;
  EXPECT_EQ(ReadJson(out / "report.json")["counts"]["frames_read"].get<int>(),
            41);
}

// Three image sizes, two aspect ratios, in one run with the network.
TEST(ReconstructCommandTest, ImagesOfDifferentSizesAreHandled) {
  const fs::path images = testing::MakeTempDir("reconstruct_sizes");
  const cv::Size sizes[] = {{640, 480}, {480, 360}, {640, 400}};
  // Submap 0 mixes two sizes of one aspect ratio (one grid), submap 1 two
  // aspect ratios (a padded batch).
  for (int i = 0; i < 9; ++i) {
    const cv::Mat colour =
        cv::imread(ColourFrame(i * 10).string(), cv::IMREAD_COLOR);
    const cv::Size size = sizes[i / 3];
    cv::Mat resized;
    if (size.height == 400) {
      resized =
          colour(cv::Rect(0, 40, 640, 400)).clone();  // a crop: new aspect
    } else {
      cv::resize(colour, resized, size, 0, 0, cv::INTER_AREA);
    }
    char name[64];
    std::snprintf(name, sizeof(name), "img_%03d.png", i);
    ASSERT_TRUE(cv::imwrite((images / name).string(), resized));
  }
  const fs::path out = testing::MakeTempDir("reconstruct_sizes_out");
  const testing::CommandResult run =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(out) + TinyVggt() +
          " --submap_size 4 --min_disparity 20 --output_type TXT");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const int keyframes =
      ReadJson(out / "report.json")["counts"]["keyframes"].get<int>();
  EXPECT_GE(keyframes, 3);  // every size change starts a keyframe
  std::map<std::string, double> model = AnalyzeModel(out / "sparse" / "0");
  EXPECT_EQ(model["Images"], keyframes);
  // Every camera has the size of its own image.
  std::ifstream cameras(out / "sparse" / "0" / "cameras.txt");
  std::set<std::pair<int, int>> seen;
  std::string line;
  while (std::getline(cameras, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    int id = 0;
    int width = 0;
    int height = 0;
    std::string model_name;
    fields >> id >> model_name >> width >> height;
    seen.insert({width, height});
  }
  EXPECT_EQ(
      seen,
      (std::set<std::pair<int, int>>{{640, 480}, {480, 360}, {640, 400}}));
}

TEST(ReconstructCommandTest, UnwritableOutputFolderIsAnError) {
  const fs::path images = ColourFolder("reconstruct_unwritable", 0, 20, 10);
  // Root may write anywhere, so make the output's parent a regular file.
  const fs::path file =
      images.parent_path() / (images.filename().string() + ".file");
  std::ofstream(file) << "x";
  ExpectOneLineError(Cli("reconstruct --quiet --image_path " + Quoted(images) +
                         " --output_path " + Quoted(file / "out") + TinyVggt()),
                     (file / "out").string());
}

std::string WithWeights(const fs::path& weights) {
  return " --model_config " +
         Quoted(testing::SourceDir() / "models/configs/vggt-tiny-test.json") +
         " --model_path " + Quoted(weights) + " --device cpu";
}

TEST(ReconstructCommandTest, MissingWeightsAreAnError) {
  const fs::path images = ColourFolder("reconstruct_no_weights", 0, 20, 10);
  const fs::path weights = images / "missing.safetensors";
  ExpectOneLineError(
      Cli("reconstruct --quiet --image_path " + Quoted(images) +
          " --output_path " + Quoted(images / "out") + WithWeights(weights)),
      weights.string());
}

TEST(ReconstructCommandTest, CorruptWeightsAreAnError) {
  const fs::path images =
      ColourFolder("reconstruct_corrupt_weights", 0, 20, 10);
  const fs::path weights =
      images.parent_path() / (images.filename().string() + ".safetensors");
  const std::string bytes =
      Slurp(testing::SharedPath("fixtures/vggt/vggt_tiny.weights.safetensors"));
  std::ofstream(weights, std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  ExpectOneLineError(
      Cli("reconstruct --quiet --image_path " + Quoted(images) +
          " --output_path " + Quoted(images / "out") + WithWeights(weights)),
      weights.string());
}

TEST(ReconstructCommandTest, WeightsOfAnotherModelAreAnError) {
  const fs::path images = ColourFolder("reconstruct_wrong_weights", 0, 20, 10);
  const fs::path weights =
      testing::SharedPath("fixtures/vggt/dinov2_tiny.weights.safetensors");
  ExpectOneLineError(
      Cli("reconstruct --quiet --image_path " + Quoted(images) +
          " --output_path " + Quoted(images / "out") + WithWeights(weights)),
      weights.string());
}

// Without a GPU (CI) --device cuda is a one-line error before any output;
// with one it runs.
TEST(ReconstructCommandTest, DeviceCudaRunsOnAGpuOrIsAnError) {
  const bool gpu = testing::RunCommand("nvidia-smi -L").exit_code == 0;
  const fs::path images = ColourFolder("reconstruct_cuda", 0, 20, 10);
  std::string weights = WithWeights(
      testing::SharedPath("fixtures/vggt/vggt_tiny.weights.safetensors"));
  weights.replace(weights.find("--device cpu"), 12, "--device cuda");
  const testing::CommandResult result =
      Cli("reconstruct --quiet --image_path " + Quoted(images) +
          " --output_path " + Quoted(images / "out") + weights);
  if (gpu) {
    EXPECT_EQ(result.exit_code, 0) << result.err;
    EXPECT_TRUE(fs::exists(images / "out" / "report.json"));
  } else {
    ExpectOneLineError(result, "--device cuda: ");
    EXPECT_FALSE(fs::exists(images / "out" / "report.json"));
  }
}

// Issue 16 item 3: --video_path. The videos are made by ffmpeg at test time
// from 7-Scenes colour frames 0, 3, 6, ... (MJPEG, full size); without
// ffmpeg these tests are skipped. The simulator cannot match video frames by
// file name, so --sim_video_frame_step 3 tells it that video frame N is
// dataset frame 3N: keyframes are still chosen from the video's own decoded
// pixels, only the predictions come from the dataset's truth.
constexpr int kVideoStep = 3;
constexpr int kVideoFrames = 120;
constexpr double kVideoFps = 15.0;

const fs::path& SevenScenesVideo() {
  static const fs::path video = [] {
    const fs::path path =
        testing::MakeTempDir("reconstruct_video") / "kitchen.avi";
    testing::MakeSevenScenesVideo(path, 0, kVideoStep, kVideoFrames, kVideoFps);
    return path;
  }();
  return video;
}

std::string VideoRun(const fs::path& video, const fs::path& out) {
  return "reconstruct --video_path " + Quoted(video) + " --output_path " +
         Quoted(out) + SimPredictor("none") + " --sim_video_frame_step " +
         std::to_string(kVideoStep) + " --submap_size 3 --output_type TXT";
}

// The video's frame index of a "frame_NNNNNN.png" name.
int VideoIndexOf(const std::string& name) {
  EXPECT_EQ(name.rfind("frame_", 0), 0u) << name;
  return std::stoi(name.substr(6, 6));
}

// The image names of a TXT model's images.txt, in its order.
std::vector<std::string> ModelImageNames(const fs::path& sparse) {
  std::ifstream in(sparse / "images.txt");
  std::vector<std::string> names;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string field;
    for (int i = 0; i < 10; ++i) fields >> field;
    names.push_back(field);
    std::getline(in, line);  // the point observations
  }
  return names;
}

// The 7-Scenes truth at the video's times: video frame N at N / fps.
fs::path VideoGroundTruth(const fs::path& folder) {
  const Trajectory all = GroundTruth();
  Trajectory truth;
  for (int n = 0; n < kVideoFrames; ++n) {
    const auto it = std::find(all.timestamps_s.begin(),
                              all.timestamps_s.end(),
                              static_cast<double>(n * kVideoStep));
    truth.timestamps_s.push_back(n / kVideoFps);
    truth.world_from_cam.push_back(
        all.world_from_cam[it - all.timestamps_s.begin()]);
  }
  const fs::path path = folder / "video_truth_tum.txt";
  WriteTumTrajectory(path, truth);
  return path;
}

double VideoAte(const fs::path& out) {
  const testing::CommandResult result =
      Cli("evaluate --groundtruth_path " + Quoted(VideoGroundTruth(out)) +
          " --groundtruth_format tum --format tum --estimate_path " +
          Quoted(out / "trajectory_tum.txt") +
          " --alignment sim3 --output_path " + Quoted(out / "ate.json"));
  EXPECT_EQ(result.exit_code, 0) << result.err;
  return ReadJson(out / "ate.json")["rmse"].get<double>();
}

TEST(ReconstructCommandTest, VideoKeyframesAreNamedByIndexAndTime) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path out = testing::MakeTempDir("reconstruct_video_out");
  const testing::CommandResult run =
      Cli(VideoRun(SevenScenesVideo(), out) + " --video_fps_stride 2");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json report = ReadJson(out / "report.json");
  EXPECT_EQ(report["input"]["kind"], "video");
  EXPECT_EQ(report["input"]["announced_frames"], kVideoFrames);
  EXPECT_EQ(report["input"]["ended_early"], false);
  EXPECT_EQ(report["options"]["input"]["video_fps_stride"], 2);
  EXPECT_EQ(report["counts"]["images"], kVideoFrames / 2);
  const int keyframes = report["counts"]["keyframes"].get<int>();
  EXPECT_GE(keyframes, 6);
  // Every keyframe is a kept (even) video frame, written once as a PNG under
  // OUT/frames; no other frame is written.
  const std::vector<std::string> names = ModelImageNames(out / "sparse" / "0");
  ASSERT_EQ(static_cast<int>(names.size()), keyframes);
  std::set<std::string> written;
  for (const auto& entry : fs::directory_iterator(out / "frames")) {
    written.insert(entry.path().filename().string());
  }
  EXPECT_EQ(written, std::set<std::string>(names.begin(), names.end()));
  const Trajectory trajectory = ReadTumTrajectory(out / "trajectory_tum.txt");
  ASSERT_EQ(static_cast<int>(trajectory.size()), keyframes);
  std::set<double> stamps;
  for (const std::string& name : names) {
    EXPECT_EQ(VideoIndexOf(name) % 2, 0) << name;
    stamps.insert(VideoIndexOf(name) / kVideoFps);
  }
  for (double stamp : trajectory.timestamps_s) {
    const auto nearest = stamps.lower_bound(stamp - 1e-4);
    ASSERT_NE(nearest, stamps.end()) << stamp;
    EXPECT_NEAR(*nearest, stamp, 1e-4);
  }
  // Noise-free predictions of the right dataset frames: exact.
  EXPECT_LT(VideoAte(out), 1e-3);
}

// A video cut at 60 % of its bytes: one warning line naming the last good
// frame, every output written, and keyframes only from before the cut.
TEST(ReconstructCommandTest,
     TruncatedVideoIsReconstructedUpToTheLastGoodFrame) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path folder = testing::MakeTempDir("reconstruct_video_cut");
  const fs::path cut = folder / "cut.avi";
  testing::WriteTruncatedCopy(SevenScenesVideo(), cut, 0.6);
  const fs::path out = folder / "out";
  const testing::CommandResult run = Cli(VideoRun(cut, out) + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(CountLines(run.err), 1) << run.err;
  EXPECT_EQ(
      run.err.rfind("warning: " + cut.string() + " ends early: frame ", 0), 0u)
      << run.err;
  const json report = ReadJson(out / "report.json");
  const json& input = report["input"];
  EXPECT_EQ(input["ended_early"], true);
  const int last_good = input["last_good_frame"].get<int>();
  EXPECT_GT(last_good, kVideoFrames / 3);
  EXPECT_LT(last_good, kVideoFrames * 6 / 10);
  EXPECT_NE(run.err.find("used frames 0-" + std::to_string(last_good)),
            std::string::npos)
      << run.err;
  EXPECT_EQ(input["warning"].get<std::string>() + "\n",
            run.err.substr(std::string("warning: ").size()));
  for (const char* file :
       {"trajectory_tum.txt", "sparse/0/images.txt", "dense/points.ply"}) {
    EXPECT_TRUE(fs::exists(out / file)) << file;
  }
  const std::vector<std::string> names = ModelImageNames(out / "sparse" / "0");
  EXPECT_EQ(static_cast<int>(names.size()),
            report["counts"]["keyframes"].get<int>());
  for (const std::string& name : names) {
    EXPECT_LE(VideoIndexOf(name), last_good) << name;
  }
  EXPECT_LT(VideoAte(out), 1e-3);
}

// An interrupted video run (its last cached submaps gone) resumes by
// decoding its way to the last cached keyframe, to the same result.
TEST(ReconstructCommandTest, VideoRunResumesToTheUninterruptedResult) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path out = testing::MakeTempDir("reconstruct_video_resume");
  const std::string run = VideoRun(SevenScenesVideo(), out) + " --quiet";
  ASSERT_EQ(Cli(run).exit_code, 0);
  const int num_submaps =
      ReadJson(out / "report.json")["counts"]["submaps"].get<int>();
  ASSERT_GE(num_submaps, 4);
  std::map<std::string, std::string> reference;
  for (const char* file : {"trajectory_tum.txt", "sparse/0/images.txt"}) {
    reference[file] = Slurp(out / file);
  }
  fs::remove(out / "report.json");
  for (int k = num_submaps / 2; k < num_submaps; ++k) {
    fs::remove(CachedSubmap(out, k));
  }
  const testing::CommandResult resumed = Cli(run + " --resume 1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_EQ(ReadJson(out / "report.json")["counts"]["resumed_submaps"],
            num_submaps / 2);
  for (const auto& [file, bytes] : reference) {
    EXPECT_EQ(Slurp(out / file), bytes) << file;
  }
  // Another video in its place is refused.
  const fs::path other = out.parent_path() / (out.filename().string() + ".avi");
  testing::WriteTruncatedCopy(SevenScenesVideo(), other, 0.9);
  const testing::CommandResult refused =
      Cli(VideoRun(other, out) + " --quiet --resume 1");
  EXPECT_EQ(refused.exit_code, 1) << refused.err;
  EXPECT_EQ(CountLines(refused.err), 1) << refused.err;
}

TEST(ReconstructCommandTest, BadVideoInputsAreOneLineErrors) {
  ASSERT_TRUE(testing::HaveFfmpeg())
      << "ffmpeg is missing; scripts/setup.sh installs it";
  const fs::path folder = testing::MakeTempDir("reconstruct_video_bad");
  std::ofstream(folder / "noise.mp4") << std::string(10000, 'x');
  ExpectOneLineError(
      Cli(VideoRun(folder / "noise.mp4", folder / "out1") + " --quiet"),
      (folder / "noise.mp4").string());
  ExpectOneLineError(
      Cli(VideoRun(folder / "missing.mp4", folder / "out2") + " --quiet"),
      (folder / "missing.mp4").string());
  EXPECT_FALSE(fs::exists(folder / "out1" / "report.json"));
  // Exactly one input, and each stride with its own input: usage errors.
  const fs::path images = ColourFolder("reconstruct_video_both", 0, 4, 1);
  for (const std::string& extra :
       {" --image_path " + Quoted(images), std::string(" --image_stride 2")}) {
    const testing::CommandResult both =
        Cli(VideoRun(SevenScenesVideo(), folder / "out3") + extra);
    EXPECT_EQ(both.exit_code, 2) << both.err;
    EXPECT_EQ(CountLines(both.err), 1) << both.err;
  }
  const testing::CommandResult stride =
      Cli("reconstruct --image_path " + Quoted(images) + " --output_path " +
          Quoted(folder / "out4") + " --video_fps_stride 2");
  EXPECT_EQ(stride.exit_code, 2) << stride.err;
  EXPECT_NE(stride.err.find("--video_fps_stride"), std::string::npos)
      << stride.err;
}

}  // namespace
}  // namespace vggt_slam
