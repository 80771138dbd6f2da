#include "vggt_slam/pipeline/submap_assembler.h"

namespace vggt_slam {

std::vector<std::vector<int>> GroupKeyframesIntoSubmaps(int num_keyframes,
                                                        int submap_size) {
  SubmapAssembler<int> assembler(submap_size);
  std::vector<std::vector<int>> submaps;
  for (int keyframe = 0; keyframe < num_keyframes; ++keyframe) {
    if (auto submap = assembler.Add(keyframe)) submaps.push_back(*submap);
  }
  if (auto submap = assembler.Finish()) submaps.push_back(*submap);
  return submaps;
}

}  // namespace vggt_slam
