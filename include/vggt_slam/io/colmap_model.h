// COLMAP sparse models in memory, and readers and writers for the binary and
// text layouts of COLMAP 3.8 (cameras, images, points3D; newer COLMAP reads
// them too).
//
// Conventions are COLMAP's, stored exactly as the files hold them so that a
// read-write round trip is lossless:
//  * poses are cam_from_world, a unit quaternion scalar first (qw qx qy qz)
//    and a translation;
//  * image coordinates put the centre of the upper-left pixel at (0.5, 0.5);
//  * a 2-D point without a 3-D point has point3D_id kColmapInvalidPoint3DId
//    (uint64 max in .bin, "-1" in .txt);
//  * image names are paths relative to the image folder and may not contain
//    whitespace (images.txt separates fields by spaces).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

// COLMAP's camera model ids (src/base/camera_models.h of 3.8).
enum class ColmapCameraModel : int {
  kSimplePinhole = 0,
  kPinhole = 1,
  kSimpleRadial = 2,
  kRadial = 3,
  kOpenCv = 4,
  kOpenCvFisheye = 5,
  kFullOpenCv = 6,
  kFov = 7,
  kSimpleRadialFisheye = 8,
  kRadialFisheye = 9,
  kThinPrismFisheye = 10,
};

// "PINHOLE" etc. as COLMAP spells it.
const char* ColmapCameraModelName(ColmapCameraModel model);
// Number of parameters (PINHOLE: fx fy cx cy -> 4).
int ColmapCameraModelNumParams(ColmapCameraModel model);
// Throws InputError naming `context` for an unknown name or id.
ColmapCameraModel ColmapCameraModelFromName(const std::string& name,
                                            const std::string& context);
ColmapCameraModel ColmapCameraModelFromId(int id, const std::string& context);

inline constexpr uint64_t kColmapInvalidPoint3DId =
    std::numeric_limits<uint64_t>::max();

struct ColmapCamera {
  uint32_t camera_id = 0;
  ColmapCameraModel model = ColmapCameraModel::kPinhole;
  uint64_t width = 0;
  uint64_t height = 0;
  std::vector<double> params;  // COLMAP's order, e.g. PINHOLE: fx fy cx cy
};

struct ColmapPoint2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // pixels, centre at +0.5
  uint64_t point3D_id = kColmapInvalidPoint3DId;
};

struct ColmapImage {
  uint32_t image_id = 0;
  Eigen::Vector4d cam_from_world_qwxyz{1, 0, 0, 0};
  Eigen::Vector3d cam_from_world_translation = Eigen::Vector3d::Zero();
  uint32_t camera_id = 0;
  std::string name;
  std::vector<ColmapPoint2D> points2D;

  Rigid3d CamFromWorld() const;
  // Stores the rotation as a unit quaternion with qw >= 0.
  void SetCamFromWorld(const Rigid3d& cam_from_world);
};

struct ColmapTrackElement {
  uint32_t image_id = 0;
  uint32_t point2D_idx = 0;
};

struct ColmapPoint3D {
  uint64_t point3D_id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::array<uint8_t, 3> rgb{0, 0, 0};
  double error = -1.0;  // mean reprojection error in pixels; -1 = unknown
  std::vector<ColmapTrackElement> track;
};

// Ordered by id so that files are written deterministically.
struct ColmapModel {
  std::map<uint32_t, ColmapCamera> cameras;
  std::map<uint32_t, ColmapImage> images;
  std::map<uint64_t, ColmapPoint3D> points3D;

  // Track elements over all points (what model_analyzer calls observations).
  size_t NumObservations() const;
  double MeanTrackLength() const;  // 0 without points

  // Throws InputError naming the offending camera, image or point when the
  // model is inconsistent: a camera with the wrong number of parameters or a
  // zero size, an image with an unknown camera, an empty, duplicate or
  // whitespace-containing name, a non-unit or non-finite pose, a 2-D point
  // naming a missing 3-D point or one whose track does not list it back, a
  // track element naming a missing image or 2-D point, or a 3-D point
  // observed twice by the same 2-D point.
  void Validate() const;
};

enum class ColmapFormat { kBinary, kText };

// "BIN" or "TXT" (any case, as COLMAP's --output_type); throws InputError.
ColmapFormat ParseColmapFormat(const std::string& name);
const char* ColmapFormatName(ColmapFormat format);  // "BIN" / "TXT"

// Writes cameras, images and points3D (.bin or .txt) into the existing
// `folder`, each file through WriteFileAtomically. Validates first.
void WriteColmapModel(const std::filesystem::path& folder,
                      const ColmapModel& model,
                      ColmapFormat format);

// Reads the three files from `folder`: the .bin set when cameras.bin exists,
// else the .txt set. Throws InputError naming the file (and line for text)
// when a file is missing, truncated or malformed, or the model is
// inconsistent (see Validate).
ColmapModel ReadColmapModel(const std::filesystem::path& folder);
ColmapModel ReadColmapModel(const std::filesystem::path& folder,
                            ColmapFormat format);

}  // namespace vggt_slam
