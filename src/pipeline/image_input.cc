#include "vggt_slam/pipeline/image_input.h"

#include <algorithm>
#include <optional>
#include <set>
#include <sstream>
#include <tuple>

#include "vggt_slam/io/image.h"
#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/options.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;
namespace {

void RequireNoWhitespace(const std::string& name, const fs::path& path) {
  // COLMAP's image names (and our trajectory and report) cannot hold them.
  if (name.find_first_of(" \t\r\n") != std::string::npos) {
    VGGT_SLAM_THROW_INPUT("image " << path.string()
                                   << ": the name contains whitespace, which "
                                      "COLMAP models cannot store; rename it");
  }
}

std::vector<InputImage> ReadRgbTxt(const fs::path& folder) {
  const fs::path list = folder / "rgb.txt";
  const std::vector<std::string> lines = ReadLines(list);
  std::vector<InputImage> images;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = Trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    const std::vector<std::string_view> fields = SplitFields(line);
    const std::optional<double> stamp =
        fields.size() == 2 ? ParseDouble(fields[0]) : std::nullopt;
    if (!stamp) {
      VGGT_SLAM_THROW_INPUT(
          list.string() << ":" << i + 1 << ": expected 'timestamp path', got '"
                        << line << "'");
    }
    InputImage image;
    image.name = std::string(fields[1]);
    image.path = folder / image.name;
    image.timestamp_s = *stamp;
    if (!fs::is_regular_file(image.path)) {
      VGGT_SLAM_THROW_INPUT(list.string()
                            << ":" << i + 1 << ": image " << image.path.string()
                            << " does not exist");
    }
    RequireNoWhitespace(image.name, image.path);
    images.push_back(std::move(image));
  }
  if (images.empty()) {
    VGGT_SLAM_THROW_INPUT(list.string() << " lists no image");
  }
  return images;
}

std::vector<InputImage> ListFolder(const fs::path& folder,
                                   int* num_non_images) {
  const std::vector<fs::path> files = ListImageFiles(folder);
  const std::set<fs::path> image_set(files.begin(), files.end());
  *num_non_images = 0;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    if (entry.is_regular_file() && image_set.count(entry.path()) == 0) {
      ++*num_non_images;
    }
  }
  struct Keyed {
    bool has_number;
    double number;
    InputImage image;
  };
  std::vector<Keyed> keyed;
  for (const fs::path& file : files) {
    const std::string name = file.filename().string();
    RequireNoWhitespace(name, file);
    const std::optional<double> number = LastNumberInName(name);
    keyed.push_back({number.has_value(),
                     number.value_or(0.0),
                     InputImage{file, name, number.value_or(0.0)}});
  }
  std::stable_sort(
      keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) {
        return std::make_tuple(!a.has_number, a.number, a.image.name) <
               std::make_tuple(!b.has_number, b.number, b.image.name);
      });
  std::vector<InputImage> images;
  for (Keyed& entry : keyed) {
    // Without a number in the name, the position stands in for the time.
    if (!entry.has_number) {
      entry.image.timestamp_s = static_cast<double>(images.size());
    }
    images.push_back(std::move(entry.image));
  }
  return images;
}

}  // namespace

bool ImageInputOptions::Check(std::string* why) const {
  // Named by their flags: these options come from the command line.
  VGGT_SLAM_CHECK_OPTION_NAMED(
      image_stride >= 1, "--image_stride", image_stride, ">= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(
      video_fps_stride >= 1, "--video_fps_stride", video_fps_stride, ">= 1");
  VGGT_SLAM_CHECK_OPTION_NAMED(max_image_count >= 0,
                               "--max_image_count",
                               max_image_count,
                               ">= 0 (0: no limit)");
  return true;
}

ImageInputList ListInputImages(const fs::path& image_path,
                               const ImageInputOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT(why);
  if (!fs::is_directory(image_path)) {
    VGGT_SLAM_THROW_INPUT("--image_path " << image_path.string()
                                          << " is not a folder");
  }
  ImageInputList list;
  list.folder = image_path;
  list.from_rgb_txt = fs::is_regular_file(image_path / "rgb.txt");
  std::vector<InputImage> all =
      list.from_rgb_txt ? ReadRgbTxt(image_path)
                        : ListFolder(image_path, &list.num_non_images);
  list.num_listed = static_cast<int>(all.size());
  for (size_t i = 0; i < all.size(); i += options.image_stride) {
    if (options.max_image_count > 0 &&
        static_cast<int>(list.images.size()) >= options.max_image_count) {
      break;
    }
    list.images.push_back(std::move(all[i]));
  }
  return list;
}

}  // namespace vggt_slam
