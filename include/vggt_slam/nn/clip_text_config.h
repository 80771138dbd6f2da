// The shape of a CLIP text transformer (causal, pooled at the end token),
// shared by PE-Core's text tower (pe_core_config.h, which adds a projection)
// and SAM 3's text encoder (sam3_config.h). The defaults are the released
// models' (the CLIP BPE vocabulary, 24 blocks of width 1024).
#pragma once

#include <string>

namespace vggt_slam {

struct ClipTextConfig {
  int context_length = 32;       // tokens per text, start/end included
  int vocab_size = 49408;        // the CLIP BPE vocabulary
  int width = 1024;              // token width
  int layers = 24;               // transformer blocks
  int heads = 16;                // attention heads (width % heads == 0)
  double mlp_ratio = 4.0;        // MLP hidden width = int(width * ratio)
  double layer_norm_eps = 1e-5;  // eps of every LayerNorm

  bool Check(std::string* why) const;
};

}  // namespace vggt_slam
