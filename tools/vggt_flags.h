// Model flags shared by the commands that run VGGT (infer, match_score).
#pragma once

#include <string>

#include "cli.h"
#include "vggt_slam/nn/vggt.h"

namespace vggt_slam::cli {

struct ModelFlags {
  std::string model_path;
  std::string model_config;
  std::string device = "auto";
  std::string precision = "auto";
  std::string heads_precision = "auto";
  int num_threads = 0;

  void Add(CLI::App& app) {
    app.add_option("--model_path",
                   model_path,
                   "VGGT checkpoint (safetensors) [default: the config's "
                   "weights file in $VGGT_SLAM_HOME or ~/.cache/vggt-slam]");
    app.add_option("--model_config",
                   model_config,
                   "Model config JSON (models/configs/*.json) [default: "
                   "built-in VGGT-1B]");
    app.add_option("--device", device, "auto, cpu or cuda")
        ->check(CLI::IsMember({"auto", "cpu", "cuda"}));
    app.add_option("--precision",
                   precision,
                   "auto (bf16 on CUDA cc >= 8 or bf16-capable CPUs, fp16 on "
                   "older GPUs, else fp32), fp32, bf16 or fp16")
        ->check(CLI::IsMember({"auto", "fp32", "bf16", "fp16"}));
    app.add_option("--heads_precision",
                   heads_precision,
                   "Camera and DPT heads: auto (the --precision on the CPU "
                   "where libtorch has its convolutions, i.e. 2.x; fp32 on "
                   "CUDA, as the reference), fp32, or compute (always the "
                   "--precision)")
        ->check(CLI::IsMember({"auto", "fp32", "compute"}));
    app.add_option("--num_threads",
                   num_threads,
                   "CPU threads for libtorch (0: its default)")
        ->check(CLI::NonNegativeNumber);
  }

  VggtOptions Options() const {
    VggtOptions options;
    options.model_path = model_path;
    options.model_config = model_config;
    options.device = ParseComputeDevice(device);
    options.precision = ParsePrecision(precision);
    options.heads_precision = ParseHeadPrecision(heads_precision);
    options.num_threads = num_threads;
    return options;
  }
};

}  // namespace vggt_slam::cli
