// The options of `reconstruct` and `simulate` as JSON: one field list per
// options struct (options_json.cc), used by report.json, the resume
// fingerprint, the simulate report and `reconstruct --options_from`.
//
// Keys are the struct's field names, nested structs are nested objects and
// enums are written by the names their flags take ("calib-scale", "bf16").
// Reading back, a missing key keeps its default (a report of an older
// version) and an unknown key or a value of the wrong type is refused with
// an InputError naming `source` and the key.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "vggt_slam/pipeline/reconstruct.h"
#include "vggt_slam/pipeline/simulate.h"

namespace vggt_slam {

// One for every options struct the two commands hold.
nlohmann::json ToJson(const ImageInputOptions& options);
nlohmann::json ToJson(const KeyframeSelectorOptions& options);
nlohmann::json ToJson(const AlignmentOptions& options);
nlohmann::json ToJson(const SolverOptions& options);
nlohmann::json ToJson(const BackendOptions& options);
nlohmann::json ToJson(const RetrievalOptions& options);
nlohmann::json ToJson(const NormalEstimationOptions& options);
nlohmann::json ToJson(const ExportOptions& options);
nlohmann::json ToJson(const VggtOptions& options);
nlohmann::json ToJson(const SimNoiseOptions& options);
nlohmann::json ToJson(const SimPredictorOptions& options);
nlohmann::json ToJson(const MotionKeyframeOptions& options);
nlohmann::json ToJson(const LoopSearchOptions& options);
nlohmann::json ToJson(const SubmapSimulatorOptions& options);
nlohmann::json ToJson(const RoomOptions& options);
nlohmann::json ToJson(const ReconstructOptions& options);
nlohmann::json ToJson(const SimulateOptions& options);

ReconstructOptions ReconstructOptionsFromJson(const nlohmann::json& json,
                                              const std::string& source);

SimulateOptions SimulateOptionsFromJson(const nlohmann::json& json,
                                        const std::string& source);

}  // namespace vggt_slam
