// Model flags shared by the commands that run VGGT (infer, match_score,
// reconstruct), bound to the fields of VggtOptions.
#pragma once

#include "cli.h"
#include "vggt_slam/nn/vggt.h"

namespace vggt_slam::cli {

inline void AddModelFlags(CLI::App& app, VggtOptions* options) {
  app.add_option("--model_path",
                 options->model_path,
                 "VGGT checkpoint (safetensors) [default: the config's "
                 "weights file in $VGGT_SLAM_HOME or ~/.cache/vggt-slam]");
  app.add_option("--model_config",
                 options->model_config,
                 "Model config JSON (models/configs/*.json) [default: "
                 "built-in VGGT-1B]");
  AddNamedOption(app,
                 "--device",
                 &options->device,
                 ParseComputeDevice,
                 ComputeDeviceName,
                 "auto, cpu or cuda");
  AddNamedOption(app,
                 "--precision",
                 &options->precision,
                 ParsePrecision,
                 PrecisionName,
                 "auto (bf16 on CUDA cc >= 8 or bf16-capable CPUs, fp16 on "
                 "older GPUs, else fp32), fp32, bf16 or fp16");
  AddNamedOption(app,
                 "--heads_precision",
                 &options->heads_precision,
                 ParseHeadPrecision,
                 HeadPrecisionName,
                 "Camera and DPT heads: auto (the --precision on the CPU "
                 "where libtorch has its convolutions, i.e. 2.x; fp32 on "
                 "CUDA, as the reference), fp32, or compute (always the "
                 "--precision)");
  app.add_option("--num_threads",
                 options->num_threads,
                 "CPU threads for libtorch (0: its default)")
      ->check(CLI::NonNegativeNumber);
}

}  // namespace vggt_slam::cli
