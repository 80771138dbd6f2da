// Text-prompted instance segmentation with SAM 3's image detector
// (facebookresearch/sam3; any config of sam3_config.h), for open-set object
// queries on a keyframe: every instance of the text's concept gets a mask, a
// box and a score, and the image a presence score for the concept. No
// libtorch types cross this header.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vggt_slam/nn/clip_tokenizer.h"
#include "vggt_slam/nn/precision.h"
#include "vggt_slam/nn/preprocess.h"
#include "vggt_slam/nn/sam3_config.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {

struct Sam3Options {
  // The checkpoint: the official sam3.pt (gated on Hugging Face,
  // models/download_sam3.sh; {"model": ...} is unwrapped and entries outside
  // "detector." are ignored) or a safetensors file with the detector's keys.
  // Required.
  std::filesystem::path model_path;
  // Model config JSON; empty = the released SAM 3 (models/configs/sam3.json).
  std::filesystem::path model_config;
  // The BPE vocabulary; empty = DefaultClipVocabPath().
  std::filesystem::path vocab_path;
  ComputeDevice device = ComputeDevice::kAuto;  // auto: CUDA if available
  // fp32 reproduces the reference; bf16/fp16 run the matmuls and
  // convolutions in the lower precision (norms and the residual streams
  // stay float32).
  Precision precision = Precision::kFp32;
  int num_threads = 0;  // CPU threads for libtorch (0 = its default)

  bool Check(std::string* why) const;
};

// Sam3Processor's transform: RGB (alpha dropped, gray replicated), the
// whole image resized to image_size x image_size (aspect ratio not kept;
// torchvision's antialiased bilinear resize of 8-bit images, exact with
// libtorch >= 2; on 1.13 Pillow's BILINEAR, one 8-bit level off in about
// 0.2 % of the values), / 255, then (x - 0.5) / 0.5, so values lie in
// [-1, 1]. Returns (N, 3, S, S). Throws InputError for an empty list or an
// empty image.
ImageBatch Sam3Preprocess(const std::vector<ImageU8>& images, int image_size);

// The detector's answer for one image and one text, every query kept (in
// query order; threshold them as the caller needs: the released code keeps
// score * presence > 0.5).
struct Sam3Detections {
  int num_instances = 0;  // the config's num_queries
  int mask_height = 0;    // 4x the patch grid (288 for the released model)
  int mask_width = 0;
  // Per instance, row-major mask_height x mask_width logits over the whole
  // (squashed) image: upsample bilinearly to the image size, then
  // sigmoid > 0.5 (Sam3Processor).
  std::vector<float> mask_logits;
  // Per instance (cx, cy, w, h), normalised to [0, 1] of the image's width
  // and height.
  std::vector<std::array<float, 4>> boxes;
  // Per instance, sigmoid of the score logit (a probability, not yet
  // multiplied by the presence probability).
  std::vector<float> scores;
  // Sigmoid of the presence logit: how likely the concept is in the image.
  float presence = 0;
};

class Sam3Detector {
 public:
  // Loads the config, the vocabulary and the checkpoint (every detector key,
  // shape and dtype validated). Throws InputError, one line naming the file
  // and the problem, for a bad config, a missing, corrupt or mismatching
  // checkpoint, a bad vocabulary or an unavailable device.
  explicit Sam3Detector(const Sam3Options& options);
  ~Sam3Detector();
  Sam3Detector(const Sam3Detector&) = delete;
  Sam3Detector& operator=(const Sam3Detector&) = delete;

  // A decoded image (any size, 1 to 4 channels) and a UTF-8 text.
  Sam3Detections Detect(const ImageU8& image, const std::string& text) const;
  // A transformed image (1, 3, S, S) and a row of context_length token ids
  // (0 = padding after the end token).
  Sam3Detections DetectPreprocessed(const ImageBatch& input,
                                    const std::vector<int64_t>& tokens) const;

  // The tokenizer with the model's context length.
  const ClipTokenizer& tokenizer() const;
  const Sam3Config& config() const;
  ComputeDevice device() const;  // resolved (never kAuto)
  Precision precision() const;   // resolved (never kAuto)
  // One line for logs and reports, e.g. "sam3, cpu, fp32".
  std::string Summary() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vggt_slam
