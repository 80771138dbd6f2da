// CLIP embeddings of images and texts with a Perception Encoder model
// (PE-Core, facebookresearch/perception_models; any config of
// pe_core_config.h), for open-set queries on the map (METHOD.md §7): every
// keyframe's image embedding is compared with a text's by cosine similarity.
// Both embeddings are L2-normalised, so the cosine is their dot product. No
// libtorch types cross this header.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/nn/clip_tokenizer.h"
#include "vggt_slam/nn/pe_core_config.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

// Which towers to materialise. The checkpoint is always validated whole (and
// the model id covers both towers), so an image embedding made with kVision
// and a text embedding made with kText carry the same ModelId().
enum class PeCoreTowers { kBoth, kVision, kText };

struct PeCoreOptions {
  // The checkpoint: the official PE-Core-*.pt (torch.save of the CLIP
  // state_dict; {"state_dict": ...}, {"weights": ...} and "module." prefixes
  // are unwrapped as the official loader does) or a safetensors file with
  // the same keys. Required.
  std::filesystem::path model_path;
  // Model config JSON; empty = the built-in PE-Core-L14-336
  // (models/configs/pe-core-l14-336.json).
  std::filesystem::path model_config;
  // The BPE vocabulary; empty = DefaultClipVocabPath().
  std::filesystem::path vocab_path;
  ComputeDevice device = ComputeDevice::kAuto;  // auto: CUDA if available
  // fp32 reproduces the reference's float32 embeddings; bf16/fp16 run the
  // matmuls in the lower precision (norms, RoPE, pooling and projections
  // stay float32). auto resolves as in precision.h.
  Precision precision = Precision::kFp32;
  PeCoreTowers towers = PeCoreTowers::kBoth;
  int batch_size = 8;   // images or texts per network pass
  int num_threads = 0;  // CPU threads for libtorch (0 = its default)

  bool Check(std::string* why) const;
};

// The reference's image transform (core/vision_encoder/transforms.py,
// get_image_transform without centre crop): Pillow BILINEAR resize of the
// whole image to image_size x image_size (aspect ratio not kept; Pillow
// antialiases when shrinking), RGB, ToTensor (/255), Normalize(0.5, 0.5), so
// values lie in [-1, 1]. Gray is replicated; alpha is dropped before the
// resize (the reference resizes RGBA premultiplied, then drops alpha: the
// same wherever alpha is 255). Returns (N, 3, image_size, image_size).
// Throws InputError for an empty list or an empty image.
ImageBatch PeCorePreprocess(const std::vector<ImageU8>& images, int image_size);

// One embedding per row, L2-normalised, EmbeddingDim() wide.
using PeCoreEmbeddings = std::vector<std::vector<float>>;

class PeCoreEncoder {
 public:
  // Loads the config, the vocabulary and the checkpoint (every key, shape
  // and dtype validated; nothing unexpected). Throws InputError, one line
  // naming the file and the problem, for a bad config, a missing, corrupt or
  // mismatching checkpoint, a bad vocabulary or an unavailable device.
  explicit PeCoreEncoder(const PeCoreOptions& options);
  ~PeCoreEncoder();
  PeCoreEncoder(const PeCoreEncoder&) = delete;
  PeCoreEncoder& operator=(const PeCoreEncoder&) = delete;

  // Image embeddings of decoded images (any size, 1 to 4 channels), in
  // order, through PeCorePreprocess at the config's image size. Throws
  // InputError when the vision tower was not loaded.
  PeCoreEmbeddings EmbedImages(const std::vector<ImageU8>& images) const;
  // The image tower alone on transformed inputs (N, 3, H, W) in [-1, 1], H
  // and W multiples of the patch size (other sizes than the training one
  // resample the learned positions).
  PeCoreEmbeddings EmbedPreprocessed(const ImageBatch& inputs) const;
  // Text embeddings of UTF-8 texts, through tokenizer(). Throws InputError
  // for invalid UTF-8 or when the text tower was not loaded.
  PeCoreEmbeddings EmbedTexts(const std::vector<std::string>& texts) const;
  // The text tower alone on token rows of context_length ids.
  PeCoreEmbeddings EmbedTokens(
      const std::vector<std::vector<int64_t>>& tokens) const;

  // The tokenizer with the model's context length (for --print_tokens).
  const ClipTokenizer& tokenizer() const;
  int EmbeddingDim() const { return config().embedding_dim(); }
  // "<config name>@<16 hex digits>": the config name and a 64-bit FNV-1a
  // fingerprint of every checkpoint tensor's name, dtype, shape and a sample
  // of its bytes (all of a tensor up to 64 KiB, else 16 spread 4 KiB
  // blocks), so it costs milliseconds even for L14. The same weights give the
  // same id whichever file format holds them; embeddings whose ids differ
  // come from different models and must not be compared.
  const std::string& ModelId() const;
  const PeCoreConfig& config() const;
  ComputeDevice device() const;  // resolved (never kAuto)
  Precision precision() const;   // resolved (never kAuto)
  const std::filesystem::path& weights_path() const;
  // One line for logs and reports, e.g. "pe-core-l14-336, cpu, fp32".
  std::string Summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vggt_slam
