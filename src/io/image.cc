#include "vggt_slam/io/image.h"

#include <OpenImageIO/imageio.h>
#include <unistd.h>

// jpeglib.h needs FILE and size_t declared first.
#include <jpeglib.h>

#include <algorithm>
#include <atomic>
#include <csetjmp>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <opencv2/imgproc.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/file.h"
#include "vggt_slam/util/string.h"

namespace vggt_slam {
namespace fs = std::filesystem;
namespace {

// libjpeg reports errors through a callback that must not return.
struct JpegErrorManager {
  jpeg_error_mgr base;
  std::jmp_buf jump;
  int num_warnings;
};

void OnJpegError(j_common_ptr info) {
  std::longjmp(reinterpret_cast<JpegErrorManager*>(info->err)->jump, 1);
}

// Counts warnings (level < 0) instead of printing them.
void OnJpegMessage(j_common_ptr info, int level) {
  if (level < 0) ++reinterpret_cast<JpegErrorManager*>(info->err)->num_warnings;
}

// The luma plane of a YCbCr or grey JPEG held in `bytes`. False, with `gray`
// unspecified, for anything else or when libjpeg reports an error or a
// warning: ReadImage then decides, so that both readers accept and refuse the
// same files with the same messages.
bool DecodeJpegLuma(const std::vector<unsigned char>& bytes, ImageU8* gray) {
  jpeg_decompress_struct info;
  JpegErrorManager error;
  info.err = jpeg_std_error(&error.base);
  error.base.error_exit = OnJpegError;
  error.base.emit_message = OnJpegMessage;
  error.num_warnings = 0;
  jpeg_create_decompress(&info);
  if (setjmp(error.jump) != 0) {
    jpeg_destroy_decompress(&info);
    return false;
  }
  jpeg_mem_src(&info, bytes.data(), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&info, TRUE);
  const bool has_luma = info.jpeg_color_space == JCS_YCbCr ||
                        info.jpeg_color_space == JCS_GRAYSCALE;
  if (has_luma) {
    info.out_color_space = JCS_GRAYSCALE;
    jpeg_start_decompress(&info);
    *gray = ImageU8(static_cast<int>(info.output_width),
                    static_cast<int>(info.output_height),
                    1);
    while (info.output_scanline < info.output_height) {
      JSAMPROW row = gray->pixels.data() +
                     static_cast<size_t>(info.output_scanline) * gray->width;
      jpeg_read_scanlines(&info, &row, 1);
    }
    jpeg_finish_decompress(&info);
  }
  jpeg_destroy_decompress(&info);
  return has_luma && error.num_warnings == 0;
}

}  // namespace

ImageU8 ReadImage(const fs::path& path) {
  RequireFile(path, "image");
  // PNG alpha is unassociated; OpenImageIO would premultiply it on read
  // unless asked not to, which would break compositing onto white.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto input = OIIO::ImageInput::open(path.string(), &config);
  if (!input) {
    VGGT_SLAM_THROW_INPUT("cannot decode image " << path.string() << ": "
                                                 << OIIO::geterror());
  }
  const OIIO::ImageSpec& spec = input->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 ||
      spec.depth > 1) {
    VGGT_SLAM_THROW_INPUT("image " << path.string()
                                   << " is not a 2-D image with channels");
  }
  const int channels = std::min(spec.nchannels, 4);
  ImageU8 image(spec.width, spec.height, channels);
  bool ok = false;
  if (spec.format == OIIO::TypeDesc::UINT16) {
    std::vector<uint16_t> wide(image.pixels.size());
    ok = input->read_image(
        0, 0, 0, channels, OIIO::TypeDesc::UINT16, wide.data());
    std::transform(
        wide.begin(), wide.end(), image.pixels.begin(), [](uint16_t v) {
          return static_cast<uint8_t>(v >> 8);
        });
  } else {
    ok = input->read_image(
        0, 0, 0, channels, OIIO::TypeDesc::UINT8, image.pixels.data());
  }
  if (!ok) {
    VGGT_SLAM_THROW_INPUT("cannot decode image " << path.string() << ": "
                                                 << input->geterror());
  }
  // libjpeg only warns about a truncated file and fills the missing rows
  // with grey; Pillow refuses it ("image file is truncated"), and so do we.
  if (input->has_error()) {
    const std::string message = input->geterror();
    if (message.find("Premature end") != std::string::npos) {
      VGGT_SLAM_THROW_INPUT("cannot decode image " << path.string()
                                                   << ": truncated (" << message
                                                   << ")");
    }
  }
  input->close();
  return image;
}

ImageU8 ReadGrayImage(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(file)),
                                         std::istreambuf_iterator<char>());
  ImageU8 gray;
  const bool is_jpeg = bytes.size() > 2 && bytes[0] == 0xFF && bytes[1] == 0xD8;
  if (is_jpeg && DecodeJpegLuma(bytes, &gray)) return gray;
  return ToGray(ReadImage(path));
}

ImageU8 ToGray(const ImageU8& image) {
  const ImageU8 rgb = ToRgbOnWhite(image);
  ImageU8 gray(rgb.width, rgb.height, 1);
  const cv::Mat rgb_view(
      rgb.height, rgb.width, CV_8UC3, const_cast<uint8_t*>(rgb.pixels.data()));
  cv::Mat gray_view(gray.height, gray.width, CV_8UC1, gray.pixels.data());
  cv::cvtColor(rgb_view, gray_view, cv::COLOR_RGB2GRAY);
  return gray;
}

void WriteImage(const fs::path& path, const ImageU8& image) {
  if (image.empty() || image.channels < 1 || image.channels > 4) {
    VGGT_SLAM_THROW_INPUT("cannot write an empty image to " << path.string());
  }
  static std::atomic<unsigned> counter{0};
  // Keep the extension last so that OpenImageIO picks the format.
  fs::path temp =
      path.parent_path() /
      (path.stem().string() + ".tmp." + std::to_string(::getpid()) + "." +
       std::to_string(counter.fetch_add(1)) + path.extension().string());
  auto output = OIIO::ImageOutput::create(temp.string());
  if (!output) {
    VGGT_SLAM_THROW_INPUT("cannot write image " << path.string()
                                                << ": unsupported format ("
                                                << OIIO::geterror() << ")");
  }
  OIIO::ImageSpec spec(
      image.width, image.height, image.channels, OIIO::TypeDesc::UINT8);
  // Our pixels are unassociated (straight) alpha, as PNG stores them;
  // without this the writer would divide the colours by alpha.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  // zlib's fastest level: 2.5x faster than the default 6 (a query's contact
  // sheet, 1336x252: 28 against 72 ms) for files ~5 % larger.
  spec.attribute("png:compressionLevel", 1);
  const bool ok =
      output->open(temp.string(), spec) &&
      output->write_image(OIIO::TypeDesc::UINT8, image.pixels.data()) &&
      output->close();
  if (!ok) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    VGGT_SLAM_THROW_INPUT("cannot write image " << path.string() << ": "
                                                << output->geterror());
  }
  std::error_code error;
  fs::rename(temp, path, error);
  if (error) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    VGGT_SLAM_THROW_INPUT("cannot move " << temp.string() << " to "
                                         << path.string() << ": "
                                         << error.message());
  }
}

std::vector<fs::path> ListImageFiles(const fs::path& folder) {
  if (!fs::is_directory(folder)) {
    VGGT_SLAM_THROW_INPUT("image folder " << folder.string()
                                          << " does not exist");
  }
  static const char* const kExtensions[] = {
      ".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp"};
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file()) continue;
    const std::string extension = ToLower(entry.path().extension().string());
    for (const char* known : kExtensions) {
      if (extension == known) files.push_back(entry.path());
    }
  }
  if (files.empty()) {
    VGGT_SLAM_THROW_INPUT("image folder " << folder.string()
                                          << " holds no png/jpg/jpeg/bmp/"
                                             "tif/tiff/webp file");
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<fs::path> ReadImageList(const fs::path& list_file) {
  const std::vector<std::string> lines = ReadLines(list_file);
  std::vector<fs::path> files;
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = Trim(lines[i]);
    if (line.empty() || line.front() == '#') continue;
    fs::path path(std::string{line});
    if (path.is_relative()) path = list_file.parent_path() / path;
    if (!fs::is_regular_file(path)) {
      VGGT_SLAM_THROW_INPUT(list_file.string()
                            << ":" << i + 1 << ": image " << path.string()
                            << " does not exist");
    }
    files.push_back(path);
  }
  if (files.empty()) {
    VGGT_SLAM_THROW_INPUT("image list " << list_file.string()
                                        << " names no image");
  }
  return files;
}

}  // namespace vggt_slam
