// Reading and writing image files (PNG, JPEG, and whatever else OpenImageIO
// can decode) as plain 8-bit pixels (vggt_slam/util/image.h).
#pragma once

#include <filesystem>
#include <vector>

#include "vggt_slam/util/image.h"

namespace vggt_slam {

// Decodes the first subimage of `path` with its channels as stored (1 gray,
// 2 gray+alpha, 3 RGB, 4 RGBA; more channels keep the first four). Alpha is
// returned unassociated, as in the file. 16-bit samples keep their high byte,
// which is what Pillow does for 16-bit RGB PNGs. The EXIF orientation is not
// applied (Pillow's Image.open does not either). Throws InputError naming the
// file when it is missing or cannot be decoded.
ImageU8 ReadImage(const std::filesystem::path& path);

// The 1-channel grey image that keyframe selection tracks (METHOD.md §2),
// without decoding colour where the file allows it. A JPEG stored as YCbCr or
// grey yields its decoded luma plane (libjpeg's grey output: no chroma
// decoding, about 3x faster than ReadImage); luma and the BT.601 weighting of
// the decoded RGB differ by a rounding step on a few percent of the pixels.
// Every other file (and a JPEG that libjpeg warns about, e.g. truncated) is
// ToGray(ReadImage(path)). Throws as ReadImage.
ImageU8 ReadGrayImage(const std::filesystem::path& path);

// 1-channel grey of any decoded image: ToRgbOnWhite, then OpenCV's RGB2GRAY
// (BT.601 weights in fixed point), as the authors' cv2.cvtColor.
ImageU8 ToGray(const ImageU8& image);

// Writes `image` in the format given by the extension of `path`, atomically
// (a temporary sibling, then a rename); PNGs at zlib level 1 (speed over the
// last few percent of size). Throws InputError on failure.
void WriteImage(const std::filesystem::path& path, const ImageU8& image);

// The image files directly inside `folder` (extensions png, jpg, jpeg, bmp,
// tif, tiff, webp, any case), sorted by name. Throws InputError when the
// folder does not exist or holds no image.
std::vector<std::filesystem::path> ListImageFiles(
    const std::filesystem::path& folder);

// The images named in a text file, one path per line (relative paths are
// relative to the list file's folder; blank lines and lines starting with #
// are skipped). Throws InputError naming the file and line of a missing
// image, or when the list is empty.
std::vector<std::filesystem::path> ReadImageList(
    const std::filesystem::path& list_file);

}  // namespace vggt_slam
