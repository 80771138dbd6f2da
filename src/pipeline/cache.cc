#include "vggt_slam/pipeline/cache.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>

#include "float_matrix_tensor.h"
#include "loop_attempt_json.h"
#include "vggt_slam/io/safetensors.h"
#include "vggt_slam/pipeline/options_json.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"

namespace vggt_slam {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

constexpr const char* kFormat = "vggt-slam-submap/2";
constexpr const char* kLoopFormat = "vggt-slam-loops/1";

float RoundToHalf(float value) {
  const float clamped = std::clamp(value, -kMaxHalfFloat, kMaxHalfFloat);
  return static_cast<float>(Eigen::half(clamped));
}

template <typename T>
NamedTensor MakeTensor(const std::string& name,
                       DType dtype,
                       std::vector<int64_t> shape,
                       const T* values,
                       size_t count) {
  NamedTensor tensor;
  tensor.name = name;
  tensor.dtype = dtype;
  tensor.shape = std::move(shape);
  tensor.bytes.resize(count * sizeof(T));
  if (count > 0) std::memcpy(tensor.bytes.data(), values, count * sizeof(T));
  return tensor;
}

NamedTensor HalfTensor(const std::string& name, const ImageF& image) {
  std::vector<Eigen::half> halves(static_cast<size_t>(image.size()));
  for (Eigen::Index i = 0; i < image.size(); ++i) {
    halves[static_cast<size_t>(i)] =
        Eigen::half(std::clamp(image.data()[i], -kMaxHalfFloat, kMaxHalfFloat));
  }
  return MakeTensor(name,
                    DType::kF16,
                    {image.rows(), image.cols()},
                    halves.data(),
                    halves.size());
}

void AppendFrame(const std::string& prefix,
                 const FramePrediction& frame,
                 std::vector<NamedTensor>* tensors) {
  tensors->push_back(HalfTensor(prefix + "depth", frame.depth));
  tensors->push_back(HalfTensor(prefix + "confidence", frame.confidence));
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> pose =
      frame.cam_from_world.matrix();
  tensors->push_back(MakeTensor(
      prefix + "cam_from_world", DType::kF64, {4, 4}, pose.data(), 16));
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> intrinsics =
      frame.intrinsics;
  tensors->push_back(MakeTensor(
      prefix + "intrinsics", DType::kF64, {3, 3}, intrinsics.data(), 9));
}

json FrameJson(const FramePrediction& frame) {
  return {{"keyframe_index", frame.keyframe_index},
          {"image_name", frame.image_name},
          {"timestamp_s", frame.timestamp_s}};
}

std::string FramePrefix(int frame) {
  return "frames." + std::to_string(frame) + ".";
}

std::string PairPrefix(int pair) {
  return "pairs." + std::to_string(pair) + ".";
}

[[noreturn]] void ThrowCorrupt(const fs::path& path, const std::string& what) {
  VGGT_SLAM_THROW_INPUT("cache file " << path.string() << " is corrupt ("
                                      << what
                                      << "); delete it to recompute that "
                                         "submap, or start over with "
                                         "--overwrite 1");
}

const TensorView& Expect(const SafetensorsFile& file,
                         const std::string& name,
                         DType dtype,
                         const std::vector<int64_t>& shape) {
  if (!file.Contains(name)) ThrowCorrupt(file.path(), "no tensor " + name);
  const TensorView& view = file.Get(name);
  if (view.dtype != dtype) {
    ThrowCorrupt(file.path(), name + " is not " + DTypeName(dtype));
  }
  bool shape_ok = view.shape.size() == shape.size();
  for (size_t i = 0; shape_ok && i < shape.size(); ++i) {
    shape_ok = shape[i] < 0 || view.shape[i] == shape[i];
  }
  if (!shape_ok) ThrowCorrupt(file.path(), name + " has the wrong shape");
  return view;
}

ImageF ReadHalfImage(const SafetensorsFile& file, const std::string& name) {
  const TensorView& view = Expect(file, name, DType::kF16, {-1, -1});
  ImageF image(view.shape[0], view.shape[1]);
  for (Eigen::Index i = 0; i < image.size(); ++i) {
    Eigen::half value;
    std::memcpy(&value, view.data + 2 * i, 2);
    image.data()[i] = static_cast<float>(value);
  }
  return image;
}

template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> ReadMatrix(const SafetensorsFile& file,
                                             const std::string& name) {
  const TensorView& view = Expect(file, name, DType::kF64, {Rows, Cols});
  Eigen::Matrix<double, Rows, Cols, Eigen::RowMajor> matrix;
  std::memcpy(matrix.data(), view.data, sizeof(double) * Rows * Cols);
  if (!matrix.allFinite()) ThrowCorrupt(file.path(), name + " is not finite");
  return matrix;
}

FramePrediction ReadFrame(const SafetensorsFile& file,
                          const std::string& prefix,
                          const json& meta) {
  FramePrediction frame;
  frame.keyframe_index = meta.at("keyframe_index").get<int>();
  frame.image_name = meta.at("image_name").get<std::string>();
  frame.timestamp_s = meta.at("timestamp_s").get<double>();
  frame.depth = ReadHalfImage(file, prefix + "depth");
  frame.confidence = ReadHalfImage(file, prefix + "confidence");
  if (frame.depth.rows() != frame.confidence.rows() ||
      frame.depth.cols() != frame.confidence.cols()) {
    ThrowCorrupt(file.path(), prefix + "depth and confidence differ in size");
  }
  frame.cam_from_world.matrix() =
      ReadMatrix<4, 4>(file, prefix + "cam_from_world");
  frame.intrinsics = ReadMatrix<3, 3>(file, prefix + "intrinsics");
  return frame;
}

json ReadRecordJson(const SafetensorsFile& file, const char* format = kFormat) {
  const auto found = file.metadata().find("record");
  if (found == file.metadata().end()) ThrowCorrupt(file.path(), "no record");
  json record = json::parse(found->second, nullptr, false);
  if (record.is_discarded() || !record.is_object() ||
      record.value("format", "") != format) {
    ThrowCorrupt(file.path(), "unreadable record");
  }
  return record;
}

}  // namespace

void ReduceForCache(SubmapPrediction* submap) {
  for (FramePrediction& frame : submap->frames) {
    for (ImageF* image : {&frame.depth, &frame.confidence}) {
      for (Eigen::Index i = 0; i < image->size(); ++i) {
        VGGT_SLAM_CHECK(std::isfinite(image->data()[i]),
                        "non-finite value reached the cache");
        image->data()[i] = RoundToHalf(image->data()[i]);
      }
    }
    frame.rgb.clear();
    frame.rgb.shrink_to_fit();
  }
}

fs::path SubmapCachePath(const fs::path& cache_dir, int submap_index) {
  char name[64];
  std::snprintf(name, sizeof(name), "submap_%06d.safetensors", submap_index);
  return cache_dir / name;
}

void WriteSubmapRecord(const fs::path& path, const SubmapRecord& record) {
  const SubmapPrediction& prediction = record.prediction;
  VGGT_SLAM_CHECK(record.frame_info.size() == prediction.frames.size(),
                  "frame info does not match the prediction");
  std::vector<NamedTensor> tensors;
  json frames = json::array();
  for (size_t f = 0; f < prediction.frames.size(); ++f) {
    const FramePrediction& frame = prediction.frames[f];
    AppendFrame(FramePrefix(static_cast<int>(f)), frame, &tensors);
    json meta = FrameJson(frame);
    meta["input_index"] = record.frame_info[f].input_index;
    meta["original_width"] = record.frame_info[f].original_width;
    meta["original_height"] = record.frame_info[f].original_height;
    frames.push_back(meta);
  }
  if (record.descriptors.rows() > 0) {
    tensors.push_back(FloatMatrixTensor("descriptors", record.descriptors));
  }
  if (record.semantic_embeddings.rows() > 0) {
    tensors.push_back(
        FloatMatrixTensor("semantic_embeddings", record.semantic_embeddings));
  }
  const json meta = {{"format", kFormat},
                     {"submap_index", prediction.submap_index},
                     {"frames", frames},
                     {"descriptor_dim", record.descriptors.cols()},
                     {"fallbacks", record.fallbacks},
                     {"timings",
                      {{"preprocess_s", record.preprocess_s},
                       {"network_s", record.network_s},
                       {"retrieval_s", record.retrieval_s},
                       {"semantic_s", record.semantic_s}}}};
  WriteSafetensors(path, tensors, {{"record", meta.dump()}});
}

SubmapRecord ReadSubmapRecord(const fs::path& path) {
  const std::shared_ptr<const SafetensorsFile> file =
      SafetensorsFile::Open(path);
  const json meta = ReadRecordJson(*file);
  SubmapRecord record;
  try {
    record.prediction.submap_index = meta.at("submap_index").get<int>();
    const json& frames = meta.at("frames");
    for (size_t f = 0; f < frames.size(); ++f) {
      record.prediction.frames.push_back(
          ReadFrame(*file, FramePrefix(static_cast<int>(f)), frames[f]));
      CachedFrameInfo info;
      info.input_index = frames[f].at("input_index").get<int>();
      info.original_width = frames[f].at("original_width").get<int>();
      info.original_height = frames[f].at("original_height").get<int>();
      record.frame_info.push_back(info);
    }
    const int64_t dim = meta.at("descriptor_dim").get<int64_t>();
    if (file->Contains("descriptors")) {
      record.descriptors = FloatMatrixFromView(
          Expect(*file,
                 "descriptors",
                 DType::kF32,
                 {static_cast<int64_t>(frames.size()), dim}));
    }
    if (file->Contains("semantic_embeddings")) {
      record.semantic_embeddings = FloatMatrixFromView(
          Expect(*file, "semantic_embeddings", DType::kF32, {-1, -1}));
    }
    record.fallbacks = meta.at("fallbacks").get<std::vector<std::string>>();
    const json& timings = meta.at("timings");
    record.preprocess_s = timings.at("preprocess_s").get<double>();
    record.network_s = timings.at("network_s").get<double>();
    record.retrieval_s = timings.at("retrieval_s").get<double>();
    record.semantic_s = timings.at("semantic_s").get<double>();
  } catch (const json::exception& error) {
    ThrowCorrupt(path, error.what());
  }
  return record;
}

FramePrediction ReadCachedFrame(const fs::path& path, int frame) {
  const std::shared_ptr<const SafetensorsFile> file =
      SafetensorsFile::Open(path);
  const json meta = ReadRecordJson(*file);
  try {
    const json& frames = meta.at("frames");
    if (frame < 0 || frame >= static_cast<int>(frames.size())) {
      ThrowCorrupt(path, "no frame " + std::to_string(frame));
    }
    return ReadFrame(*file, FramePrefix(frame), frames[frame]);
  } catch (const json::exception& error) {
    ThrowCorrupt(path, error.what());
  }
}

DescriptorMatrix ReadCachedDescriptors(const fs::path& path) {
  const std::shared_ptr<const SafetensorsFile> file =
      SafetensorsFile::Open(path);
  ReadRecordJson(*file);
  if (!file->Contains("descriptors")) return DescriptorMatrix(0, 0);
  return FloatMatrixFromView(
      Expect(*file, "descriptors", DType::kF32, {-1, -1}));
}

fs::path LoopCachePath(const fs::path& cache_dir, int submap_index) {
  char name[64];
  std::snprintf(name, sizeof(name), "loops_%06d.safetensors", submap_index);
  return cache_dir / name;
}

void WriteLoopRecord(const fs::path& path, const LoopRecord& record) {
  std::vector<NamedTensor> tensors;
  json pairs = json::array();
  for (size_t j = 0; j < record.pairs.size(); ++j) {
    const SubmapPrediction& pair = record.pairs[j];
    json frames = json::array();
    for (size_t f = 0; f < pair.frames.size(); ++f) {
      AppendFrame(
          PairPrefix(static_cast<int>(j)) + FramePrefix(static_cast<int>(f)),
          pair.frames[f],
          &tensors);
      frames.push_back(FrameJson(pair.frames[f]));
    }
    pairs.push_back({{"submap_index", pair.submap_index}, {"frames", frames}});
  }
  const json meta = {{"format", kLoopFormat},
                     {"submap_index", record.submap_index},
                     {"attempts", record.attempts},
                     {"pairs", pairs},
                     {"fallbacks", record.fallbacks},
                     {"verification_s", record.verification_s}};
  WriteSafetensors(path, tensors, {{"record", meta.dump()}});
}

LoopRecord ReadLoopRecord(const fs::path& path) {
  const std::shared_ptr<const SafetensorsFile> file =
      SafetensorsFile::Open(path);
  const json meta = ReadRecordJson(*file, kLoopFormat);
  LoopRecord record;
  try {
    record.submap_index = meta.at("submap_index").get<int>();
    record.attempts = meta.at("attempts").get<std::vector<LoopAttempt>>();
    const json& pairs = meta.at("pairs");
    for (size_t j = 0; j < pairs.size(); ++j) {
      SubmapPrediction pair;
      pair.submap_index = pairs[j].at("submap_index").get<int>();
      pair.is_loop_closure = true;
      const json& frames = pairs[j].at("frames");
      for (size_t f = 0; f < frames.size(); ++f) {
        pair.frames.push_back(ReadFrame(
            *file,
            PairPrefix(static_cast<int>(j)) + FramePrefix(static_cast<int>(f)),
            frames[f]));
      }
      record.pairs.push_back(std::move(pair));
    }
    record.fallbacks = meta.at("fallbacks").get<std::vector<std::string>>();
    record.verification_s = meta.at("verification_s").get<double>();
  } catch (const json::exception& error) {
    ThrowCorrupt(path, error.what());
  }
  const auto passed = std::count_if(
      record.attempts.begin(),
      record.attempts.end(),
      [](const LoopAttempt& attempt) { return attempt.outcome.empty(); });
  if (static_cast<size_t>(passed) != record.pairs.size()) {
    ThrowCorrupt(path, "loop pairs do not match the attempts");
  }
  return record;
}

namespace {

constexpr const char* kRunManifest = "run.json";
constexpr const char* kRunFormat = "vggt-slam-run/3";

// Order-sensitive 64-bit FNV-1a: enough to notice another image list.
uint64_t Fnv1a(const std::string& text, uint64_t hash) {
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

// "backend.sigma (cached run: 0.05, now: 0.1)" for the first setting that
// differs, "" when none does.
std::string FirstDifference(const json& cached, const json& now) {
  const json flat_cached = cached.flatten();
  const json flat_now = now.flatten();
  for (auto it = flat_now.begin(); it != flat_now.end(); ++it) {
    const auto before = flat_cached.find(it.key());
    if (before == flat_cached.end() || *before != it.value()) {
      std::string key = it.key().substr(1);
      std::replace(key.begin(), key.end(), '/', '.');
      return key + " (cached run: " +
             (before == flat_cached.end() ? "none" : before->dump()) +
             ", now: " + it.value().dump() + ")";
    }
  }
  for (auto it = flat_cached.begin(); it != flat_cached.end(); ++it) {
    if (!flat_now.contains(it.key())) {
      return it.key().substr(1) + " (cached run: " + it.value().dump() +
             ", now: none)";
    }
  }
  return "";
}

}  // namespace

json RunFingerprint(const ReconstructOptions& options,
                    const std::vector<std::string>& image_names,
                    const std::vector<ModelFile>& model_files,
                    const std::string& predictor,
                    const std::string& retrieval,
                    const std::string& semantic) {
  json settings = ToJson(options);
  // Where the run reads and writes, what only the exports use, the thread
  // counts, the read-ahead and the simulator's stand-in network time may
  // change between a run and its resumption.
  for (const char* key : {"image_path",
                          "video_path",
                          "output_path",
                          "resume",
                          "prefetch_submaps",
                          "reading_threads",
                          "exports",
                          "export_loop_plots"}) {
    settings.erase(key);
  }
  settings["vggt"].erase("num_threads");
  settings["sim"].erase("network_s");
  uint64_t hash = 1469598103934665603ull;
  for (const std::string& name : image_names) hash = Fnv1a(name + "\n", hash);
  json models = json::object();
  for (const ModelFile& file : model_files) models[file.role] = file.sha256;
  return {{"options", settings},
          {"images", {{"count", image_names.size()}, {"names_fnv1a", hash}}},
          {"model_sha256", models},
          {"predictor", predictor},
          {"retrieval", retrieval},
          {"semantic", semantic}};
}

void WriteRunManifest(const fs::path& cache_dir, const json& fingerprint) {
  const json run = {{"format", kRunFormat}, {"fingerprint", fingerprint}};
  WriteFileAtomically(cache_dir / kRunManifest,
                      [&](std::ostream& out) { out << run.dump(2) << "\n"; });
}

bool HasRunManifest(const fs::path& cache_dir) {
  return fs::is_regular_file(cache_dir / kRunManifest);
}

void CheckRunManifest(const fs::path& cache_dir,
                      const json& fingerprint,
                      const fs::path& output) {
  const fs::path manifest = cache_dir / kRunManifest;
  const json cached = json::parse(ReadTextFile(manifest), nullptr, false);
  if (cached.is_discarded() || !cached.is_object() ||
      !cached.contains("fingerprint")) {
    VGGT_SLAM_THROW_INPUT("cannot resume: " << manifest.string()
                                            << " is unreadable; start over "
                                               "with --overwrite 1");
  }
  if (cached.value("format", "") != kRunFormat) {
    VGGT_SLAM_THROW_INPUT("cannot resume: "
                          << manifest.string() << " was written by another "
                          << "version of vggt-slam (format "
                          << cached.value("format", "none") << ", expected "
                          << kRunFormat << "); start over with --overwrite 1");
  }
  const std::string difference =
      FirstDifference(cached.at("fingerprint"), fingerprint);
  if (!difference.empty()) {
    VGGT_SLAM_THROW_INPUT("cannot resume the run in "
                          << output.string() << ": " << difference
                          << " differs; use the same options, or start "
                             "over with --overwrite 1");
  }
}

int CountCachedSubmaps(const fs::path& cache_dir) {
  int count = 0;
  while (fs::exists(SubmapCachePath(cache_dir, count)) &&
         fs::exists(LoopCachePath(cache_dir, count))) {
    ++count;
  }
  return count;
}

}  // namespace vggt_slam
