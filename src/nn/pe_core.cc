#include "vggt_slam/nn/pe_core.h"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "pe_core_model.h"
#include "renamed_tensors.h"
#include "torch_device.h"
#include "vggt_slam/io/tensor_source.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"
#include "weights.h"

namespace vggt_slam {
namespace {

// The official loader's key clean-up (pe.py load_ckpt): tensors under a
// top-level "weights" entry ("state_dict" is unwrapped by TorchCheckpoint
// already), and every "module." removed from the names.
std::shared_ptr<const TensorSource> OfficialKeys(
    std::shared_ptr<const TensorSource> file) {
  const bool nested = nn::AllNamesStartWith(*file, "weights.");
  return std::make_shared<const nn::RenamedTensors>(
      std::move(file),
      [nested](const std::string& original) {
        std::string name = nested ? original.substr(8) : original;
        for (size_t at; (at = name.find("module.")) != std::string::npos;) {
          name.erase(at, 7);
        }
        return name;
      },
      "'module.' is removed");
}

// 64-bit FNV-1a.
class Fnv1a {
 public:
  void Add(const void* data, size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < size; ++i) {
      hash_ = (hash_ ^ bytes[i]) * 0x100000001b3ULL;
    }
  }
  void Add(const std::string& text) { Add(text.data(), text.size() + 1); }
  uint64_t hash() const { return hash_; }

 private:
  uint64_t hash_ = 0xcbf29ce484222325ULL;
};

// See PeCoreEncoder::ModelId.
std::string Fingerprint(const nn::ParamList& params, const TensorSource& file) {
  constexpr size_t kWhole = size_t{64} << 10;
  constexpr size_t kBlock = size_t{4} << 10;
  constexpr size_t kBlocks = 16;
  Fnv1a hash;
  for (const nn::ParamSlot& slot : params) {
    const TensorView& view = file.Get(slot.name);
    hash.Add(slot.name);
    hash.Add(DTypeName(view.dtype));
    for (const int64_t d : view.shape) hash.Add(&d, sizeof(d));
    if (view.num_bytes <= kWhole) {
      hash.Add(view.data, view.num_bytes);
      continue;
    }
    for (size_t b = 0; b < kBlocks; ++b) {
      hash.Add(view.data + (view.num_bytes - kBlock) * b / (kBlocks - 1),
               kBlock);
    }
  }
  char hex[17];
  std::snprintf(hex,
                sizeof(hex),
                "%016llx",
                static_cast<unsigned long long>(hash.hash()));
  return hex;
}

PeCoreEmbeddings ToRows(const at::Tensor& embeddings) {
  const at::Tensor cpu = embeddings.to(at::kCPU, at::kFloat).contiguous();
  const int64_t rows = cpu.size(0), dim = cpu.size(1);
  const float* data = cpu.data_ptr<float>();
  PeCoreEmbeddings out;
  out.reserve(rows);
  for (int64_t i = 0; i < rows; ++i) {
    out.emplace_back(data + i * dim, data + (i + 1) * dim);
  }
  return out;
}

}  // namespace

bool PeCoreOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(batch_size >= 1, batch_size, ">= 1");
  VGGT_SLAM_CHECK_OPTION(num_threads >= 0, num_threads, ">= 0 (0: default)");
  return true;
}

ImageBatch PeCorePreprocess(const std::vector<ImageU8>& images,
                            int image_size) {
  return BilinearNormalizedBatch(images,
                                 image_size,
                                 image_size,
                                 {0.5f, 0.5f, 0.5f},
                                 {0.5f, 0.5f, 0.5f},
                                 "PE-Core");
}

struct PeCoreEncoder::Impl {
  PeCoreOptions options;
  PeCoreConfig config;
  nn::TorchPlacement placement;
  std::unique_ptr<nn::PeCoreModel> model;
  std::unique_ptr<ClipTokenizer> tokenizer;
  std::string model_id;

  void RequireTower(PeCoreTowers tower, const char* what) const {
    if (options.towers != PeCoreTowers::kBoth && options.towers != tower) {
      VGGT_SLAM_THROW_INPUT("PE-Core: the " << what << " tower was not loaded");
    }
  }
};

PeCoreEncoder::PeCoreEncoder(const PeCoreOptions& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("PE-Core options: " << why);
  Impl& impl = *impl_;
  impl.options = options;
  impl.config = LoadPeCoreConfigOrDefault(options.model_config);
  nn::RequireCheckpointFile(options.model_path,
                            "PE-Core",
                            "--semantic_model_path",
                            impl.config.weights.file_name,
                            impl.config.weights.url);
  ClipTokenizerOptions tokenizer;
  tokenizer.vocab_path = options.vocab_path;
  tokenizer.context_length = impl.config.text.context_length;
  impl.tokenizer = std::make_unique<ClipTokenizer>(tokenizer);
  if (options.num_threads > 0) at::set_num_threads(options.num_threads);
  impl.placement = nn::ResolvePlacement(options.device, options.precision);
  impl.model = std::make_unique<nn::PeCoreModel>(impl.config);
  const auto file = OfficialKeys(OpenTensorFile(options.model_path));
  const nn::ParamList& params = impl.model->params();
  nn::ValidateCheckpoint(
      params, *file, impl.config.ignored_weight_prefixes, impl.config.name);
  impl.model_id = impl.config.name + "@" + Fingerprint(params, *file);
  // One tower: the other's slots stay empty and count as ignored.
  std::vector<std::string> skipped = impl.config.ignored_weight_prefixes;
  nn::ParamList loaded;
  for (const nn::ParamSlot& slot : params) {
    const bool vision = StartsWith(slot.name, "visual.");
    const bool keep = options.towers == PeCoreTowers::kBoth ||
                      slot.name == "logit_scale" ||
                      vision == (options.towers == PeCoreTowers::kVision);
    if (keep) {
      loaded.push_back(slot);
    } else {
      skipped.push_back(slot.name);
    }
  }
  const nn::LoadStats stats =
      nn::LoadCheckpoint(loaded,
                         file,
                         skipped,
                         impl.config.name,
                         nn::PeCorePlacement(impl.placement.compute_dtype,
                                             impl.placement.torch_device));
  LogVerbose("PE-Core '" + impl.config.name + "' from " +
             options.model_path.string() + ": " +
             std::to_string(stats.num_tensors) + " tensors, " +
             std::to_string(stats.num_zero_copy) + " mapped without copy, " +
             std::to_string(stats.bytes_copied >> 20) + " MiB converted; " +
             Summary() + "; id " + impl.model_id);
}

PeCoreEncoder::~PeCoreEncoder() = default;

PeCoreEmbeddings PeCoreEncoder::EmbedImages(
    const std::vector<ImageU8>& images) const {
  impl_->RequireTower(PeCoreTowers::kVision, "image");
  return EmbedPreprocessed(
      PeCorePreprocess(images, impl_->config.vision.image_size));
}

PeCoreEmbeddings PeCoreEncoder::EmbedPreprocessed(
    const ImageBatch& inputs) const {
  const Impl& impl = *impl_;
  impl.RequireTower(PeCoreTowers::kVision, "image");
  const int patch = impl.config.vision.patch_size;
  if (inputs.num_images <= 0 || inputs.height <= 0 || inputs.width <= 0 ||
      inputs.height % patch != 0 || inputs.width % patch != 0 ||
      inputs.pixels.size() != inputs.FrameSize() * inputs.num_images) {
    VGGT_SLAM_THROW_INPUT(
        "PE-Core needs >= 1 image of 3 x H x W values with "
        "H and W positive multiples of "
        << patch << "; got " << inputs.num_images << " of " << inputs.height
        << "x" << inputs.width);
  }
  c10::InferenceMode guard;
  const at::Tensor all =
      at::from_blob(const_cast<float*>(inputs.pixels.data()),
                    {inputs.num_images, 3, inputs.height, inputs.width},
                    at::TensorOptions().dtype(at::kFloat));
  PeCoreEmbeddings out;
  for (int begin = 0; begin < inputs.num_images;
       begin += impl.options.batch_size) {
    const int count =
        std::min(impl.options.batch_size, inputs.num_images - begin);
    const at::Tensor batch =
        all.narrow(0, begin, count).to(impl.placement.torch_device, at::kFloat);
    for (auto& row : ToRows(impl.model->EncodeImages(batch))) {
      out.push_back(std::move(row));
    }
  }
  return out;
}

PeCoreEmbeddings PeCoreEncoder::EmbedTexts(
    const std::vector<std::string>& texts) const {
  std::vector<std::vector<int64_t>> tokens;
  tokens.reserve(texts.size());
  for (const std::string& text : texts) {
    tokens.push_back(impl_->tokenizer->Tokenize(text));
  }
  return EmbedTokens(tokens);
}

PeCoreEmbeddings PeCoreEncoder::EmbedTokens(
    const std::vector<std::vector<int64_t>>& tokens) const {
  const Impl& impl = *impl_;
  impl.RequireTower(PeCoreTowers::kText, "text");
  const int length = impl.config.text.context_length;
  const int vocab = impl.config.text.vocab_size;
  std::vector<int64_t> flat;
  for (const auto& row : tokens) {
    const bool in_range = std::all_of(row.begin(), row.end(), [&](int64_t id) {
      return id >= 0 && id < vocab;
    });
    if (static_cast<int>(row.size()) != length || !in_range) {
      VGGT_SLAM_THROW_INPUT("PE-Core token rows must hold "
                            << length << " ids in [0, " << vocab
                            << "); got one of " << row.size());
    }
    flat.insert(flat.end(), row.begin(), row.end());
  }
  if (tokens.empty()) VGGT_SLAM_THROW_INPUT("PE-Core: no texts to embed");
  c10::InferenceMode guard;
  const at::Tensor all =
      at::from_blob(flat.data(),
                    {static_cast<int64_t>(tokens.size()), length},
                    at::TensorOptions().dtype(at::kLong));
  PeCoreEmbeddings out;
  const int total = static_cast<int>(tokens.size());
  for (int begin = 0; begin < total; begin += impl.options.batch_size) {
    const int count = std::min(impl.options.batch_size, total - begin);
    const at::Tensor batch =
        all.narrow(0, begin, count).to(impl.placement.torch_device);
    for (auto& row : ToRows(impl.model->EncodeTokens(batch))) {
      out.push_back(std::move(row));
    }
  }
  return out;
}

const ClipTokenizer& PeCoreEncoder::tokenizer() const {
  return *impl_->tokenizer;
}
const std::string& PeCoreEncoder::ModelId() const { return impl_->model_id; }
const PeCoreConfig& PeCoreEncoder::config() const { return impl_->config; }
ComputeDevice PeCoreEncoder::device() const { return impl_->placement.device; }
Precision PeCoreEncoder::precision() const {
  return impl_->placement.precision;
}
const std::filesystem::path& PeCoreEncoder::weights_path() const {
  return impl_->options.model_path;
}

std::string PeCoreEncoder::Summary() const {
  return impl_->config.name + ", " + ComputeDeviceName(device()) + ", " +
         PrecisionName(precision());
}

}  // namespace vggt_slam
