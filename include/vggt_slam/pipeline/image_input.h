// The input of `vggt-slam reconstruct`: which image files, in which order,
// with which timestamps.
//
//  * A folder of images (the extensions of io/image.h ListImageFiles) sorted
//    by the last number in the file name (util/string.h LastNumberInName:
//    TUM's "1305031102.175304.png", "frame_0012.jpg", 7-Scenes'
//    "frame-000012.color.jpg"), ties and names without a number by name
//    (names without a number after all numbered ones); the timestamp is that
//    number, or the position in the list when the name has none.
//  * A TUM-style dataset folder holding "rgb.txt" ("timestamp path" lines,
//    '#' comments): the listed images in file order, with their timestamps.
//
// Other regular files in the folder are counted, not read. Decoding happens
// later (a file that fails to decode is skipped there with a warning).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace vggt_slam {

struct ImageInputOptions {
  // Use every image_stride-th image of the sorted list (1: all).
  int image_stride = 1;
  // Of a video (--video_path), use every video_fps_stride-th frame (1: all).
  int video_fps_stride = 1;
  // Keep at most this many images (video frames) after the stride (0: no
  // limit).
  int max_image_count = 0;

  bool Check(std::string* why) const;
};

struct InputImage {
  std::filesystem::path path;  // the file
  std::string name;            // relative to the input folder
  double timestamp_s = 0.0;
};

struct ImageInputList {
  std::filesystem::path folder;
  bool from_rgb_txt = false;       // the order came from folder/rgb.txt
  std::vector<InputImage> images;  // after stride and count limit
  int num_listed = 0;              // images before stride and count limit
  int num_non_images = 0;          // other regular files in the folder
};

// Throws InputError naming the folder when it does not exist or lists no
// image, and naming the file and line of a malformed or dangling rgb.txt
// entry.
ImageInputList ListInputImages(const std::filesystem::path& image_path,
                               const ImageInputOptions& options = {});

}  // namespace vggt_slam
