#include "vggt_slam/nn/sam3.h"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>

#include <algorithm>

#include "renamed_tensors.h"
#include "sam3_model.h"
#include "torch_compat.h"
#include "torch_device.h"
#include "vggt_slam/io/tensor_source.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/logging.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"
#include "weights.h"

namespace vggt_slam {
namespace {

// The official loader's view of sam3.pt (model_builder.py _load_checkpoint):
// the "model" dict when there is one, and of it only the detector's entries.
// The tracker's weights and the recomputed RoPE tables (freqs_cis buffers)
// are left out.
std::shared_ptr<const TensorSource> DetectorKeys(
    std::shared_ptr<const TensorSource> file) {
  const bool nested = nn::AllNamesStartWith(*file, "model.");
  return std::make_shared<const nn::RenamedTensors>(
      std::move(file),
      [nested](const std::string& original) {
        const std::string name = nested ? original.substr(6) : original;
        const bool keep = StartsWith(name, nn::Sam3Model::kPrefix) &&
                          name.find(".freqs_cis") == std::string::npos;
        return keep ? name : std::string();
      },
      "the \"model\" dict is unwrapped");
}

// A (1, size) row of logits as sigmoid probabilities.
std::vector<float> Probabilities(const at::Tensor& logits) {
  const at::Tensor p = logits.sigmoid().to(at::kCPU, at::kFloat).contiguous();
  return std::vector<float>(p.data_ptr<float>(),
                            p.data_ptr<float>() + p.numel());
}

}  // namespace

bool Sam3Options::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(num_threads >= 0, num_threads, ">= 0 (0: default)");
  return true;
}

ImageBatch Sam3Preprocess(const std::vector<ImageU8>& images, int image_size) {
#if TORCH_VERSION_MAJOR >= 2
  // torchvision resizes 8-bit tensors with ATen's own uint8 antialiased
  // kernel, whose rounding differs from Pillow's in about 0.2 % of the
  // values; calling it reproduces the reference exactly.
  if (images.empty() || image_size <= 0) {
    VGGT_SLAM_THROW_INPUT("SAM 3: no images to preprocess (or size "
                          << image_size << ")");
  }
  ImageBatch batch;
  batch.num_images = static_cast<int>(images.size());
  batch.height = batch.width = image_size;
  batch.pixels.reserve(batch.FrameSize() * images.size());
  c10::InferenceMode guard;
  for (const ImageU8& image : images) {
    if (image.empty()) VGGT_SLAM_THROW_INPUT("SAM 3: an image is empty");
    ImageU8 rgb = ToRgbDroppingAlpha(image);
    const at::Tensor u8 = at::from_blob(rgb.pixels.data(),
                                        {1, rgb.height, rgb.width, 3},
                                        at::TensorOptions().dtype(at::kByte))
                              .permute({0, 3, 1, 2});
    const at::Tensor resized =
        at::_upsample_bilinear2d_aa(u8, {image_size, image_size}, false)
            .to(at::kFloat)
            .mul(1.0 / 255)
            .sub(0.5)
            .div(0.5)
            .contiguous();
    batch.pixels.insert(batch.pixels.end(),
                        resized.data_ptr<float>(),
                        resized.data_ptr<float>() + resized.numel());
  }
  return batch;
#else
  // libtorch 1.13 has no uint8 antialiased resize: Pillow's bilinear, one
  // 8-bit level away from the reference in about 0.2 % of the values.
  return BilinearNormalizedBatch(images,
                                 image_size,
                                 image_size,
                                 {0.5f, 0.5f, 0.5f},
                                 {0.5f, 0.5f, 0.5f},
                                 "SAM 3");
#endif
}

struct Sam3Detector::Impl {
  Sam3Options options;
  Sam3Config config;
  nn::TorchPlacement placement;
  std::unique_ptr<nn::Sam3Model> model;
  std::unique_ptr<ClipTokenizer> tokenizer;
};

Sam3Detector::Sam3Detector(const Sam3Options& options)
    : impl_(std::make_unique<Impl>()) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("SAM 3 options: " << why);
  Impl& impl = *impl_;
  impl.options = options;
  impl.config = LoadSam3ConfigOrDefault(options.model_config);
  nn::RequireCheckpointFile(
      options.model_path,
      "SAM 3",
      "--segmenter_model_path",
      impl.config.weights.file_name,
      impl.config.weights.url + " (gated: models/download_sam3.sh)");
  ClipTokenizerOptions tokenizer;
  tokenizer.vocab_path = options.vocab_path;
  tokenizer.context_length = impl.config.text.context_length;
  impl.tokenizer = std::make_unique<ClipTokenizer>(tokenizer);
  if (options.num_threads > 0) at::set_num_threads(options.num_threads);
  impl.placement = nn::ResolvePlacement(options.device, options.precision);
  impl.model = std::make_unique<nn::Sam3Model>(impl.config);
  const auto file = DetectorKeys(OpenTensorFile(options.model_path));
  const nn::LoadStats stats =
      nn::LoadCheckpoint(impl.model->params(),
                         file,
                         impl.config.ignored_weight_prefixes,
                         impl.config.name,
                         nn::PeCorePlacement(impl.placement.compute_dtype,
                                             impl.placement.torch_device));
  LogVerbose("SAM 3 '" + impl.config.name + "' from " +
             options.model_path.string() + ": " +
             std::to_string(stats.num_tensors) + " tensors, " +
             std::to_string(stats.num_zero_copy) + " mapped without copy; " +
             Summary());
}

Sam3Detector::~Sam3Detector() = default;

Sam3Detections Sam3Detector::Detect(const ImageU8& image,
                                    const std::string& text) const {
  return DetectPreprocessed(
      Sam3Preprocess({image}, impl_->config.vision.image_size),
      impl_->tokenizer->Tokenize(text));
}

Sam3Detections Sam3Detector::DetectPreprocessed(
    const ImageBatch& input, const std::vector<int64_t>& tokens) const {
  const Impl& impl = *impl_;
  const int size = impl.config.vision.image_size;
  if (input.num_images != 1 || input.height != size || input.width != size ||
      input.pixels.size() != input.FrameSize()) {
    VGGT_SLAM_THROW_INPUT("SAM 3 needs one image of 3 x "
                          << size << " x " << size << "; got "
                          << input.num_images << " of " << input.height << "x"
                          << input.width);
  }
  const int length = impl.config.text.context_length;
  const int vocab = impl.config.text.vocab_size;
  const bool in_range =
      std::all_of(tokens.begin(), tokens.end(), [&](int64_t id) {
        return id >= 0 && id < vocab;
      });
  if (static_cast<int>(tokens.size()) != length || !in_range) {
    VGGT_SLAM_THROW_INPUT("SAM 3 token rows must hold "
                          << length << " ids in [0, " << vocab << "); got "
                          << tokens.size());
  }
  c10::InferenceMode guard;
  const at::Device device = impl.placement.torch_device;
  const at::Tensor pixels =
      at::from_blob(const_cast<float*>(input.pixels.data()),
                    {1, 3, size, size},
                    at::TensorOptions().dtype(at::kFloat))
          .to(device);
  const at::Tensor ids = at::from_blob(const_cast<int64_t*>(tokens.data()),
                                       {1, length},
                                       at::TensorOptions().dtype(at::kLong))
                             .to(device);
  const nn::Sam3Detection out =
      impl.model->Detect(impl.model->EncodeImage(pixels), ids);
  Sam3Detections result;
  const at::Tensor masks =
      out.mask.masks[0].to(at::kCPU, at::kFloat).contiguous();
  result.num_instances = static_cast<int>(masks.size(0));
  result.mask_height = static_cast<int>(masks.size(1));
  result.mask_width = static_cast<int>(masks.size(2));
  result.mask_logits.assign(masks.data_ptr<float>(),
                            masks.data_ptr<float>() + masks.numel());
  const at::Tensor boxes = out.boxes[0].to(at::kCPU, at::kFloat).contiguous();
  const float* b = boxes.data_ptr<float>();
  for (int i = 0; i < result.num_instances; ++i) {
    result.boxes.push_back(
        {b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]});
  }
  result.scores = Probabilities(out.logits[0]);
  result.presence = Probabilities(out.presence_logit)[0];
  return result;
}

const ClipTokenizer& Sam3Detector::tokenizer() const {
  return *impl_->tokenizer;
}
const Sam3Config& Sam3Detector::config() const { return impl_->config; }
ComputeDevice Sam3Detector::device() const { return impl_->placement.device; }
Precision Sam3Detector::precision() const { return impl_->placement.precision; }

std::string Sam3Detector::Summary() const {
  return impl_->config.name + ", " + ComputeDeviceName(device()) + ", " +
         PrecisionName(precision());
}

}  // namespace vggt_slam
