#include "vggt_slam/pipeline/options_json.h"

#include <initializer_list>
#include <nlohmann/json.hpp>

#include "vggt_slam/util/error.h"

namespace vggt_slam {
using nlohmann::json;

namespace {

// The value of `names` whose name is the JSON string; InputError otherwise.
template <class Enum, class NameOf>
Enum EnumFromJson(const json& value,
                  const char* type,
                  std::initializer_list<Enum> values,
                  NameOf name_of) {
  std::string valid;
  for (Enum candidate : values) {
    if (value.is_string() && value.get<std::string>() == name_of(candidate)) {
      return candidate;
    }
    valid += (valid.empty() ? "" : ", ") + std::string(name_of(candidate));
  }
  VGGT_SLAM_THROW_INPUT("unknown " << type << " " << value.dump()
                                   << "; valid: " << valid);
}

// Refuses keys of `given` that the defaults do not have, recursively, so a
// misspelt or foreign option never passes silently.
void CheckKnownKeys(const json& given,
                    const json& defaults,
                    const std::string& path,
                    const std::string& source) {
  if (!given.is_object()) {
    VGGT_SLAM_THROW_INPUT(
        source << ": "
               << (path.empty() ? "the options" : "option '" + path + "'")
               << " must be a JSON object, got " << given.dump());
  }
  for (auto it = given.begin(); it != given.end(); ++it) {
    const auto known = defaults.find(it.key());
    if (known == defaults.end()) {
      VGGT_SLAM_THROW_INPUT(source << ": unknown option '" << path
                                   << (path.empty() ? "" : ".") << it.key()
                                   << "'");
    }
    if (known->is_object()) {
      CheckKnownKeys(it.value(),
                     *known,
                     path + (path.empty() ? "" : ".") + it.key(),
                     source);
    }
  }
}

template <class Options>
Options OptionsFromJson(const json& given, const std::string& source) {
  const Options defaults;
  CheckKnownKeys(given, json(defaults), "", source);
  try {
    return given.get<Options>();
  } catch (const json::exception& error) {
    VGGT_SLAM_THROW_INPUT(source << ": " << error.what());
  } catch (const InputError& error) {
    VGGT_SLAM_THROW_INPUT(source << ": " << error.what());
  }
}

}  // namespace

// Enums by name: to_json/from_json must sit in the enums' namespace for
// nlohmann's lookup.
#define VGGT_SLAM_JSON_ENUM(Enum, name_of, ...)                              \
  void to_json(json& out, Enum value) { out = std::string(name_of(value)); } \
  void from_json(const json& in, Enum& value) {                              \
    value = EnumFromJson<Enum>(                                              \
        in, #Enum, {__VA_ARGS__}, [](Enum e) { return name_of(e); });        \
  }

VGGT_SLAM_JSON_ENUM(CameraModel,
                    CameraModelName,
                    CameraModel::kAuto,
                    CameraModel::kKnown)
VGGT_SLAM_JSON_ENUM(PredictorKind,
                    PredictorKindName,
                    PredictorKind::kVggt,
                    PredictorKind::kSim)
VGGT_SLAM_JSON_ENUM(AlignmentMethod,
                    AlignmentMethodName,
                    AlignmentMethod::kCalibScale,
                    AlignmentMethod::kSim3,
                    AlignmentMethod::kSl4Points)
VGGT_SLAM_JSON_ENUM(DegeneratePolicy,
                    DegeneratePolicyName,
                    DegeneratePolicy::kError,
                    DegeneratePolicy::kUseEstimate)
VGGT_SLAM_JSON_ENUM(Sl4Basis,
                    Sl4BasisName,
                    Sl4Basis::kOrthonormal,
                    Sl4Basis::kLegacy)
VGGT_SLAM_JSON_ENUM(BetweenChart,
                    BetweenChartName,
                    BetweenChart::kFirstOrder,
                    BetweenChart::kLog)
VGGT_SLAM_JSON_ENUM(JacobianMode,
                    JacobianModeName,
                    JacobianMode::kAnalytic,
                    JacobianMode::kAutoDiff)
VGGT_SLAM_JSON_ENUM(SolverEngine,
                    SolverEngineName,
                    SolverEngine::kBlockSparse,
                    SolverEngine::kCeres)
VGGT_SLAM_JSON_ENUM(ColmapFormat,
                    ColmapFormatName,
                    ColmapFormat::kBinary,
                    ColmapFormat::kText)
VGGT_SLAM_JSON_ENUM(TrajectoryFormat,
                    TrajectoryFormatName,
                    TrajectoryFormat::kTum,
                    TrajectoryFormat::kKitti,
                    TrajectoryFormat::kSevenScenes)
VGGT_SLAM_JSON_ENUM(ComputeDevice,
                    ComputeDeviceName,
                    ComputeDevice::kAuto,
                    ComputeDevice::kCpu,
                    ComputeDevice::kCuda)
VGGT_SLAM_JSON_ENUM(Precision,
                    PrecisionName,
                    Precision::kAuto,
                    Precision::kFp32,
                    Precision::kBf16,
                    Precision::kFp16)
VGGT_SLAM_JSON_ENUM(HeadPrecision,
                    HeadPrecisionName,
                    HeadPrecision::kAuto,
                    HeadPrecision::kFp32,
                    HeadPrecision::kCompute)
VGGT_SLAM_JSON_ENUM(MatchFormula,
                    MatchFormulaName,
                    MatchFormula::kReleased,
                    MatchFormula::kPaper)
VGGT_SLAM_JSON_ENUM(SaladInput,
                    SaladInputName,
                    SaladInput::kVggtCrop,
                    SaladInput::kOriginal)
VGGT_SLAM_JSON_ENUM(DatasetFormat,
                    DatasetFormatName,
                    DatasetFormat::kSevenScenes,
                    DatasetFormat::kTum)
VGGT_SLAM_JSON_ENUM(KeyframeRule,
                    KeyframeRuleName,
                    KeyframeRule::kAuto,
                    KeyframeRule::kDisparity,
                    KeyframeRule::kMotion,
                    KeyframeRule::kAll)
#undef VGGT_SLAM_JSON_ENUM

}  // namespace vggt_slam

namespace Eigen {

// Row by row, as a 3x3 matrix is read in the report.
void to_json(nlohmann::json& out, const Matrix3d& matrix) {
  out = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    out.push_back({matrix(r, 0), matrix(r, 1), matrix(r, 2)});
  }
}

void from_json(const nlohmann::json& in, Matrix3d& matrix) {
  if (!in.is_array() || in.size() != 3) {
    VGGT_SLAM_THROW_INPUT("a 3x3 matrix must be 3 rows, got " << in.dump());
  }
  for (int r = 0; r < 3; ++r) {
    const std::array<double, 3> row = in.at(r).get<std::array<double, 3>>();
    for (int c = 0; c < 3; ++c) matrix(r, c) = row[c];
  }
}

}  // namespace Eigen

namespace vggt_slam {

// One list per struct: every field, in declaration order. The tests compare
// the number of keys with the number of fields of each struct.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ImageInputOptions,
                                                image_stride,
                                                video_fps_stride,
                                                max_image_count)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(KeyframeSelectorOptions,
                                                max_corners,
                                                corner_quality,
                                                corner_min_distance_px,
                                                corner_block_size,
                                                lk_window_px,
                                                lk_max_level,
                                                lk_max_iterations,
                                                lk_epsilon,
                                                min_tracked_corners,
                                                min_disparity_px)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(AlignmentOptions,
                                                method,
                                                min_confident_pixels,
                                                max_points,
                                                ransac_iterations,
                                                ransac_confidence,
                                                ransac_inlier_fraction,
                                                planarity_threshold,
                                                degenerate_policy,
                                                seed)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SolverOptions,
                                                engine,
                                                max_iterations,
                                                relative_function_tolerance,
                                                absolute_function_tolerance,
                                                parameter_tolerance,
                                                initial_lambda,
                                                skip_cost_tolerance,
                                                num_threads,
                                                restrict_to_cycles)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(BackendOptions,
                                                alignment,
                                                basis,
                                                chart,
                                                jacobians,
                                                sigma,
                                                conf_threshold_percent,
                                                solver)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(RetrievalOptions,
                                                lc_threshold,
                                                max_loops,
                                                exact_search_max_size,
                                                approximate_trees,
                                                approximate_checks)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(NormalEstimationOptions,
                                                step_px,
                                                smoothing_radius_px,
                                                max_relative_depth_jump)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ExportOptions,
                                                output_type,
                                                export_mvs,
                                                voxel_size,
                                                max_sparse_points,
                                                single_camera,
                                                trajectory_format,
                                                overwrite,
                                                track_grid_step_px,
                                                track_window_keyframes,
                                                track_depth_tolerance,
                                                normals)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(VggtOptions,
                                                model_path,
                                                model_config,
                                                device,
                                                precision,
                                                depth_head,
                                                point_head,
                                                dpt_frames_per_chunk,
                                                heads_precision,
                                                num_threads)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SimNoiseOptions,
                                                preset,
                                                scale_log_sigma,
                                                focal_log_sigma,
                                                focal_aspect_log_sigma,
                                                rotation_step_sigma_deg,
                                                translation_step_sigma,
                                                focal_frame_log_sigma,
                                                depth_frame_log_sigma,
                                                depth_smooth_log_sigma,
                                                depth_field_cells_x,
                                                depth_field_cells_y,
                                                depth_pixel_log_sigma,
                                                depth_outlier_fraction,
                                                depth_outlier_log_range,
                                                confidence_peak,
                                                confidence_depth_exponent,
                                                confidence_error_log_scale)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SimPredictorOptions,
                                                dataset_path,
                                                dataset_format,
                                                noise,
                                                seed,
                                                overlap_stride_px,
                                                descriptor_position_scale_m,
                                                descriptor_axis_scale,
                                                network_s,
                                                video_frame_step)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(ReconstructOptions,
                                                image_path,
                                                video_path,
                                                output_path,
                                                input,
                                                keyframes,
                                                submap_size,
                                                backend,
                                                retrieval,
                                                match_threshold,
                                                match_layer,
                                                match_formula,
                                                lc_rerank_topk,
                                                export_loop_plots,
                                                camera_model,
                                                intrinsics,
                                                exports,
                                                prefetch_submaps,
                                                reading_threads,
                                                resume,
                                                predictor,
                                                vggt,
                                                retrieval_model_path,
                                                retrieval_model_config,
                                                salad_input,
                                                sim,
                                                semantic_model_path,
                                                semantic_model_config)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(MotionKeyframeOptions,
                                                min_translation_m,
                                                min_rotation_deg)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(LoopSearchOptions,
                                                max_loops_per_submap,
                                                max_distance_m,
                                                max_angle_deg,
                                                min_view_overlap,
                                                overlap_stride_px)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SubmapSimulatorOptions,
                                                submap_size,
                                                keyframe_rule,
                                                motion,
                                                disparity,
                                                loops,
                                                noise,
                                                seed,
                                                with_rgb)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(RoomOptions,
                                                margin_m,
                                                num_interior_boxes,
                                                interior_box_min_m,
                                                interior_box_max_m,
                                                panels_per_wall,
                                                panel_max_depth_m,
                                                camera_clearance_m,
                                                seed)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE_WITH_DEFAULT(SimulateOptions,
                                                trajectory_path,
                                                dataset_path,
                                                dataset_format,
                                                output_path,
                                                overwrite,
                                                simulator,
                                                room,
                                                trajectory_intrinsics,
                                                trajectory_image_width,
                                                trajectory_image_height,
                                                backend,
                                                loop_closures)

#define VGGT_SLAM_TO_JSON(Options) \
  json ToJson(const Options& options) { return options; }
VGGT_SLAM_TO_JSON(ImageInputOptions)
VGGT_SLAM_TO_JSON(KeyframeSelectorOptions)
VGGT_SLAM_TO_JSON(AlignmentOptions)
VGGT_SLAM_TO_JSON(SolverOptions)
VGGT_SLAM_TO_JSON(BackendOptions)
VGGT_SLAM_TO_JSON(RetrievalOptions)
VGGT_SLAM_TO_JSON(NormalEstimationOptions)
VGGT_SLAM_TO_JSON(ExportOptions)
VGGT_SLAM_TO_JSON(VggtOptions)
VGGT_SLAM_TO_JSON(SimNoiseOptions)
VGGT_SLAM_TO_JSON(SimPredictorOptions)
VGGT_SLAM_TO_JSON(MotionKeyframeOptions)
VGGT_SLAM_TO_JSON(LoopSearchOptions)
VGGT_SLAM_TO_JSON(SubmapSimulatorOptions)
VGGT_SLAM_TO_JSON(RoomOptions)
VGGT_SLAM_TO_JSON(ReconstructOptions)
VGGT_SLAM_TO_JSON(SimulateOptions)
#undef VGGT_SLAM_TO_JSON

ReconstructOptions ReconstructOptionsFromJson(const json& json,
                                              const std::string& source) {
  return OptionsFromJson<ReconstructOptions>(json, source);
}

SimulateOptions SimulateOptionsFromJson(const json& json,
                                        const std::string& source) {
  return OptionsFromJson<SimulateOptions>(json, source);
}

}  // namespace vggt_slam
