// LoopAttempt <-> JSON, one field list shared by the per-submap cache (which
// reads it back on --resume) and report.json.
#pragma once

#include <nlohmann/json.hpp>

#include "vggt_slam/pipeline/cache.h"

namespace vggt_slam {

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(LoopAttempt,
                                   query_submap,
                                   query_frame,
                                   query_keyframe,
                                   query_image,
                                   retrieved_submap,
                                   retrieved_frame,
                                   retrieved_keyframe,
                                   retrieved_image,
                                   distance,
                                   alpha,
                                   accepted,
                                   outcome,
                                   loop_submap_index)

}  // namespace vggt_slam
