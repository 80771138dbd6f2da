// Global image descriptors for loop-closure retrieval (METHOD.md §5) with
// SALAD (serizba/salad: DINOv2 backbone + optimal-transport aggregation), on
// any config of salad_config.h. The released model gives 8448-d,
// L2-normalised descriptors of 224 x 224 inputs. No libtorch types cross this
// header.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/nn/salad_config.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

struct SaladOptions {
  // The checkpoint: the released dino_salad.ckpt (a bare state_dict), a
  // Lightning .ckpt, a torch.save .pt or a safetensors file. Required.
  std::filesystem::path model_path;
  // Model config JSON; empty = the built-in salad-dinov2-b14
  // (models/configs/salad-dinov2-b14.json).
  std::filesystem::path model_config;
  ComputeDevice device = ComputeDevice::kAuto;  // auto: CUDA if available
  // fp32 keeps descriptors at the reference's float32 values, which is what
  // a tuned lc_threshold assumes; auto/bf16/fp16 run the ViT and the MLPs in
  // the lower precision (transport and normalisation stay float32).
  Precision precision = Precision::kFp32;
  int batch_size = 16;  // images per network pass
  int num_threads = 0;  // CPU threads for libtorch (0 = its default)

  bool Check(std::string* why) const;
};

// SALAD's reference input transform (eval.py input_transform): Pillow's
// convert("RGB") (alpha dropped, gray replicated), Pillow BILINEAR resize to
// exactly width x height (aspect ratio not kept), ToTensor (/255) and the
// ImageNet mean/std normalisation. Returns (N, 3, height, width). Throws
// InputError for an empty list or an empty image.
ImageBatch SaladPreprocess(const std::vector<ImageU8>& images,
                           int height,
                           int width);

// One descriptor per row, L2-normalised.
using SaladDescriptors = std::vector<std::vector<float>>;

class SaladPredictor {
 public:
  // Loads the config and the checkpoint (every key, shape and dtype
  // validated; nothing unexpected). Throws InputError for a bad config, a
  // missing or mismatching checkpoint or an unavailable device.
  explicit SaladPredictor(const SaladOptions& options);
  ~SaladPredictor();
  SaladPredictor(const SaladPredictor&) = delete;
  SaladPredictor& operator=(const SaladPredictor&) = delete;

  // Descriptors of decoded images (any size, 1 to 4 channels), in order,
  // through SaladPreprocess at the config's input size.
  SaladDescriptors Describe(const std::vector<ImageU8>& images) const;
  // The network alone on already transformed inputs (N, 3, H, W), H and W
  // multiples of the patch size with more patches than clusters.
  SaladDescriptors DescribePreprocessed(const ImageBatch& inputs) const;

  const SaladConfig& config() const;
  int dimension() const { return config().descriptor_dim(); }
  ComputeDevice device() const;  // resolved (never kAuto)
  Precision precision() const;   // resolved (never kAuto)
  const std::filesystem::path& weights_path() const;
  // One line for logs and reports, e.g. "salad-dinov2-b14, cpu, fp32".
  std::string Summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vggt_slam
