// The submap simulator behind the pipeline's predictor interfaces
// (frontend/submap_predictor.h): `vggt-slam reconstruct --predictor sim`
// reads the real images of an RGB-D dataset for keyframe selection, and every
// submap and loop pair it asks for is simulated from that dataset's true
// depth and poses with the error model of noise.h. This makes the whole
// pipeline testable with known truth and without network weights.
//
// Stand-ins for the networks of METHOD.md §5 (docs/pipeline.md):
//  * descriptor: [C / descriptor_position_scale_m, z / descriptor_axis_scale]
//    from the true camera centre C (metres) and optical axis z (unit vector),
//    so that the L2 distance of two keyframes grows with how far apart they
//    are and how differently they look;
//  * match score alpha: the loop search's view overlap (simulator.h), the
//    smaller fraction of each frame's scene points the other frame sees, in
//    [0, 1].
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <unordered_map>

#include "vggt_slam/frontend/submap_predictor.h"
#include "vggt_slam/sim/noise.h"
#include "vggt_slam/sim/sequence.h"
#include "vggt_slam/sim/simulator.h"

namespace vggt_slam {

struct SimPredictorOptions {
  // RGB-D dataset folder whose images the pipeline reads.
  std::filesystem::path dataset_path;
  DatasetFormat dataset_format = DatasetFormat::kSevenScenes;
  // Error model of the simulated predictions.
  SimNoiseOptions noise = SimNoiseOptions::None();
  // Seed of every random stream.
  uint64_t seed = 0;
  // Pixel stride of the view-overlap grid (the match score).
  int overlap_stride_px = 16;
  // Descriptor: metres of camera displacement per unit of L2 distance.
  double descriptor_position_scale_m = 0.5;
  // Descriptor: weight of the optical axis (unit of its chord length).
  double descriptor_axis_scale = 1.0;
  // Wall seconds every regular submap's pass takes: a stand-in for a GPU's
  // network time (the paper: 1.248 s per 16-keyframe submap on a 3090), to
  // measure what the rest of the pipeline costs beside it. Results do not
  // depend on it.
  double network_s = 0.0;
  // For a video made from the dataset's colour frames (--video_path): frame
  // N of the video ("frame_NNNNNN.png") is the dataset's frame
  // N * video_frame_step, in the dataset's order. 0: input images are
  // matched to the dataset by file name.
  int video_frame_step = 0;

  bool Check(std::string* why) const;
};

class SimSubmapPredictor : public SubmapPredictor {
 public:
  // Reads the dataset. Throws InputError for bad options or a bad dataset.
  explicit SimSubmapPredictor(const SimPredictorOptions& options);
  ~SimSubmapPredictor() override;

  std::string Describe() const override;
  // Throws InputError naming the image when a frame is not one of the
  // dataset's colour images (matched by file name, or by video frame index
  // with video_frame_step).
  SubmapPrediction PredictSubmap(
      const std::vector<const KeyframeImage*>& frames,
      int submap_index,
      bool is_loop_closure,
      PredictorTiming* timing) override;
  double MatchScore(const KeyframeImage& query,
                    const KeyframeImage& retrieved,
                    PredictorTiming* timing) override;
  LoopPairPrediction PredictLoopPair(const KeyframeImage& query,
                                     const KeyframeImage& retrieved,
                                     int submap_index,
                                     PredictorTiming* timing) override;

  const SimPredictorOptions& options() const { return options_; }
  const SimSequence& sequence() const { return *sequence_; }
  // The sequence frame of an input image (matched by file name, or by
  // video frame index).
  int SequenceFrame(const KeyframeImage& frame) const;

 private:
  SimPredictorOptions options_;
  std::unique_ptr<SimSequence> sequence_;
  std::unique_ptr<SubmapSimulator> simulator_;
  std::unordered_map<std::string, int> frame_by_file_name_;
};

// Ground-truth descriptors of the images of `predictor`'s dataset (see the
// top of this file).
class SimDescriptorExtractor : public DescriptorExtractor {
 public:
  // `predictor` must outlive the extractor.
  explicit SimDescriptorExtractor(const SimSubmapPredictor& predictor);

  std::string Describe() const override;
  int dimension() const override { return 6; }
  DescriptorMatrix Extract(
      const std::vector<const KeyframeImage*>& frames) override;

 private:
  const SimSubmapPredictor& predictor_;
};

}  // namespace vggt_slam
