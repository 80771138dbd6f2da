#include "vggt_slam/pipeline/query.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vggt_slam/io/image.h"
#include "vggt_slam/pipeline/sam3_segmenter.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"
#include "vggt_slam/util/timer.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kFormat = "vggt-slam-query/1";
// Contact sheet layout, pixels.
constexpr int kTileWidth = 256;
constexpr int kTileHeight = 192;
constexpr int kLabel = 44;  // text band under each tile
constexpr int kMargin = 8;
constexpr int kMaxColumns = 5;
const cv::Scalar kBlack(0, 0, 0);

// The keyframe image fitted into a tile (aspect kept), RGB; grey when its
// file cannot be read any more.
cv::Mat Tile(const EmbeddedKeyframe& keyframe) {
  cv::Mat tile(kTileHeight, kTileWidth, CV_8UC3, cv::Scalar(128, 128, 128));
  ImageU8 image;
  try {
    image = ToRgbOnWhite(ReadImage(keyframe.image_path));
  } catch (const InputError& error) {
    LogWarning("query: contact sheet without " + keyframe.image_path.string() +
               ": " + error.what());
    return tile;
  }
  const cv::Mat view(image.height, image.width, CV_8UC3, image.pixels.data());
  const double scale =
      std::min(static_cast<double>(kTileWidth) / image.width,
               static_cast<double>(kTileHeight) / image.height);
  const int width = std::max(1, static_cast<int>(image.width * scale));
  const int height = std::max(1, static_cast<int>(image.height * scale));
  cv::Mat fitted;
  cv::resize(view, fitted, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  fitted.copyTo(tile(cv::Rect(
      (kTileWidth - width) / 2, (kTileHeight - height) / 2, width, height)));
  return tile;
}

void WriteContactSheet(const fs::path& path,
                       const std::vector<QueryMatch>& matches) {
  const int count = static_cast<int>(matches.size());
  const int columns = std::min(count, kMaxColumns);
  const int rows = (count + columns - 1) / columns;
  const int width = kMargin + columns * (kTileWidth + kMargin);
  const int height = kMargin + rows * (kTileHeight + kLabel + kMargin);
  ImageU8 sheet(width, height, 3, 255);
  // The cv::Mat draws straight into the RGB pixels.
  cv::Mat canvas(height, width, CV_8UC3, sheet.pixels.data());
  for (int i = 0; i < count; ++i) {
    const QueryMatch& match = matches[i];
    const int x = kMargin + (i % columns) * (kTileWidth + kMargin);
    const int y = kMargin + (i / columns) * (kTileHeight + kLabel + kMargin);
    Tile(match.keyframe)
        .copyTo(canvas(cv::Rect(x, y, kTileWidth, kTileHeight)));
    cv::putText(
        canvas,
        "#" + std::to_string(match.rank) + "  " + FormatFixed(match.score, 4),
        cv::Point(x, y + kTileHeight + 18),
        cv::FONT_HERSHEY_SIMPLEX,
        0.55,
        kBlack,
        1,
        cv::LINE_AA);
    std::string name = match.keyframe.image_name;
    if (name.size() > 34) name = "..." + name.substr(name.size() - 31);
    cv::putText(canvas,
                name,
                cv::Point(x, y + kTileHeight + 37),
                cv::FONT_HERSHEY_SIMPLEX,
                0.4,
                kBlack,
                1,
                cv::LINE_AA);
  }
  WriteImage(path, sheet);
}

json MatchJson(const QueryMatch& match) {
  return {{"rank", match.rank},
          {"score", match.score},
          {"image_name", match.keyframe.image_name},
          {"image_path", match.keyframe.image_path.string()},
          {"keyframe_index", match.keyframe.keyframe_index},
          {"submap", match.keyframe.submap},
          {"frame", match.keyframe.frame}};
}

// The 3-D half: the best matches segmented with the text, each kept
// instance boxed.
void Detect(const QueryOptions& options, QueryResult* result) {
  const Timer timer;
  Sam3Options sam3 = options.segmenter;
  sam3.device = options.device;
  sam3.num_threads = options.num_threads;
  Sam3ObjectSegmenter segmenter(sam3);
  result->segmenter_load_s = timer.ElapsedSeconds();
  DetectOptions detect;
  detect.input_path = options.input_path;
  detect.text = options.text;
  for (const QueryMatch& match : result->matches) {
    if (static_cast<int>(detect.keyframes.size()) == options.detect_top_k) {
      break;
    }
    detect.keyframes.push_back(match.keyframe.image_name);
  }
  detect.box = options.box;
  detect.instances = options.instances;
  detect.merge_overlap = options.merge_overlap;
  if (!options.output_path.empty()) {
    detect.output_path =
        result->json_path.parent_path() /
        (result->json_path.stem().string() + "_detections.json");
  }
  result->detection = RunDetect(detect, segmenter);
}

}  // namespace

bool QueryOptions::Check(std::string* why) const {
  if (why != nullptr) why->clear();
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !input_path.empty(), "--input_path", "nothing", "given");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      !Trim(text).empty(), "--text", "'" + text + "'", "a non-empty text");
  VGGT_SLAM_CHECK_OPTION_NAMED(top_k >= 1, "--top_k", top_k, ">= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      num_threads >= 0, "--num_threads", num_threads, ">= 0");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      detect_top_k >= 1, "--detect_top_k", detect_top_k, ">= 1");
  // Checked again by RunDetect; here before any model is loaded.
  if (!CheckMergeOverlap(merge_overlap, why)) return false;
  VGGT_SLAM_CHECK_OPTION_NAMED(
      segmenter.model_config.empty() || !segmenter.model_path.empty(),
      "--segmenter_model_config",
      segmenter.model_config.string(),
      "given with --segmenter_model_path");
  return instances.Check(why) && segmenter.Check(why);
}

std::vector<std::pair<int, float>> RankByCosine(
    const DescriptorMatrix& embeddings,
    const std::vector<float>& query,
    int top_k) {
  VGGT_SLAM_CHECK(static_cast<Eigen::Index>(query.size()) == embeddings.cols(),
                  "query and embeddings differ in width");
  const Eigen::VectorXf scores = embeddings * Eigen::Map<const Eigen::VectorXf>(
                                                  query.data(), query.size());
  std::vector<int> order(static_cast<size_t>(scores.size()));
  std::iota(order.begin(), order.end(), 0);
  const int count = std::min<int>(top_k, static_cast<int>(order.size()));
  std::partial_sort(
      order.begin(), order.begin() + count, order.end(), [&](int a, int b) {
        return scores[a] > scores[b] || (scores[a] == scores[b] && a < b);
      });
  std::vector<std::pair<int, float>> ranked;
  for (int i = 0; i < count; ++i)
    ranked.emplace_back(order[i], scores[order[i]]);
  return ranked;
}

QueryResult RunQuery(const QueryOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  const fs::path embeddings_path = KeyframeEmbeddingsPath(options.input_path);
  const KeyframeEmbeddings embeddings = ReadKeyframeEmbeddings(embeddings_path);
  if (embeddings.keyframes.empty()) {
    VGGT_SLAM_THROW_INPUT(embeddings_path.string() << " holds no keyframe");
  }
  QueryResult result;
  result.text = options.text;
  result.model_id = embeddings.model_id;
  result.num_keyframes = static_cast<int>(embeddings.keyframes.size());
  result.json_path = options.output_path.empty()
                         ? options.input_path / "semantic" / "query.json"
                         : options.output_path;
  result.contact_sheet_path =
      fs::path(result.json_path).replace_extension(".png");

  Timer timer;
  PeCoreOptions pe_core;
  pe_core.model_path = options.semantic_model_path.empty()
                           ? embeddings.model_path
                           : options.semantic_model_path;
  pe_core.model_config = options.semantic_model_config.empty()
                             ? embeddings.model_config
                             : options.semantic_model_config;
  pe_core.device = options.device;
  pe_core.num_threads = options.num_threads;
  pe_core.towers = PeCoreTowers::kText;
  const PeCoreEncoder encoder(pe_core);
  if (encoder.ModelId() != embeddings.model_id) {
    VGGT_SLAM_THROW_INPUT(
        "the keyframe embeddings in "
        << embeddings_path.string() << " come from model "
        << embeddings.model_id << ", the text tower of "
        << pe_core.model_path.string() << " is " << encoder.ModelId()
        << "; give the --semantic_model_path the reconstruction used");
  }
  result.load_s = timer.ElapsedSeconds();

  timer.Restart();
  result.tokens = encoder.tokenizer().Tokenize(options.text);
  const std::vector<float> text = encoder.EmbedTexts({options.text}).front();
  result.text_s = timer.ElapsedSeconds();

  timer.Restart();
  const std::vector<std::pair<int, float>> ranked =
      RankByCosine(embeddings.embeddings, text, options.top_k);
  result.rank_s = timer.ElapsedSeconds();
  for (size_t i = 0; i < ranked.size(); ++i) {
    result.matches.push_back({static_cast<int>(i) + 1,
                              ranked[i].second,
                              embeddings.keyframes[ranked[i].first]});
  }

  if (result.json_path.has_parent_path()) {
    CreateWritableDirectory(result.json_path.parent_path());
  }
  timer.Restart();
  WriteContactSheet(result.contact_sheet_path, result.matches);
  result.contact_sheet_s = timer.ElapsedSeconds();
  const std::string text_json = QueryResultJson(result);
  WriteFileAtomically(result.json_path,
                      [&](std::ostream& out) { out << text_json; });
  if (!options.segmenter.model_path.empty()) Detect(options, &result);
  return result;
}

std::string QueryResultJson(const QueryResult& result) {
  json matches = json::array();
  for (const QueryMatch& match : result.matches) {
    matches.push_back(MatchJson(match));
  }
  const json out = {{"format", kFormat},
                    {"text", result.text},
                    {"model_id", result.model_id},
                    {"tokens", result.tokens},
                    {"keyframes", result.num_keyframes},
                    {"matches", matches},
                    {"contact_sheet", result.contact_sheet_path.string()},
                    {"timings",
                     {{"load_s", result.load_s},
                      {"text_s", result.text_s},
                      {"rank_s", result.rank_s},
                      {"contact_sheet_s", result.contact_sheet_s}}}};
  return out.dump(2) + "\n";
}

}  // namespace vggt_slam
