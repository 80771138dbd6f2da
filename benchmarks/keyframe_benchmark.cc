// Decoding plus keyframe selection per input frame (issue 16, item 2), on one
// thread, over the first --num_frames images of a folder in name order:
//   ours    ReadGrayImage + KeyframeSelector for every frame, and ReadImage of
//           each keyframe (colour is needed only there, for the network)
//   colour  ToGray(ReadImage) + KeyframeSelector for every frame: how
//           reconstruct decoded before issue 16
// Prints process CPU ms per input frame, the median of --repeats passes (the
// development machine is shared), and the keyframes found.
// keyframe_benchmark.sh runs it beside the same rule through OpenCV's Python
// bindings (keyframe_reference.py) on one core.
//
//   keyframe_benchmark --image_dir DIR [--num_frames 221] [--repeats 5]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <string>
#include <vector>

#include "timing.h"
#include "vggt_slam/frontend/keyframes.h"
#include "vggt_slam/io/image.h"
#include "vggt_slam/util/image.h"

namespace vggt_slam {
namespace {

struct Pass {
  double cpu_s = 0.0;
  int num_keyframes = 0;
};

Pass RunPass(const std::vector<std::filesystem::path>& frames, bool ours) {
  Pass pass;
  const double start = bench::CpuSeconds();
  KeyframeSelector selector;
  size_t colour_bytes = 0;  // keeps the keyframes' decoding observable
  for (const std::filesystem::path& path : frames) {
    const ImageU8 gray = ours ? ReadGrayImage(path) : ToGray(ReadImage(path));
    const cv::Mat view(gray.height,
                       gray.width,
                       CV_8UC1,
                       const_cast<uint8_t*>(gray.pixels.data()));
    if (!selector.Process(view).is_keyframe) continue;
    ++pass.num_keyframes;
    if (ours) colour_bytes += ReadImage(path).pixels.size();
  }
  pass.cpu_s = bench::CpuSeconds() - start;
  if (ours && colour_bytes == 0) std::fprintf(stderr, "no keyframe decoded\n");
  return pass;
}

}  // namespace
}  // namespace vggt_slam

int main(int argc, char** argv) {
  using namespace vggt_slam;
  std::string image_dir;
  int num_frames = 221;
  int repeats = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--image_dir") {
      image_dir = argv[i + 1];
    } else if (flag == "--num_frames") {
      num_frames = std::atoi(argv[i + 1]);
    } else if (flag == "--repeats") {
      repeats = std::atoi(argv[i + 1]);
    } else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  if (image_dir.empty() || num_frames < 1 || repeats < 1) {
    std::fprintf(stderr,
                 "usage: keyframe_benchmark --image_dir DIR [--num_frames N] "
                 "[--repeats R]\n");
    return 2;
  }
  cv::setNumThreads(0);  // OpenCV's own loops run on the calling thread
  std::vector<std::filesystem::path> frames = ListImageFiles(image_dir);
  frames.resize(std::min(frames.size(), static_cast<size_t>(num_frames)));
  // Interleaved passes, so that a change of machine load hits both alike.
  std::vector<double> seconds[2];
  int num_keyframes[2] = {0, 0};
  for (int r = 0; r < repeats; ++r) {
    for (const bool ours : {false, true}) {
      const Pass pass = RunPass(frames, ours);
      seconds[ours].push_back(pass.cpu_s);
      num_keyframes[ours] = pass.num_keyframes;
    }
  }
  for (const bool ours : {false, true}) {
    std::vector<double>& s = seconds[ours];
    std::sort(s.begin(), s.end());
    std::printf("%s %.2f ms/frame (%zu frames, %d keyframes, median of %d)\n",
                ours ? "ours" : "colour",
                1e3 * s[s.size() / 2] / static_cast<double>(frames.size()),
                frames.size(),
                num_keyframes[ours],
                repeats);
  }
  return 0;
}
