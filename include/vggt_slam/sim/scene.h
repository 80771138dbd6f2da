// Synthetic scenes for the simulator when only camera poses are known: a room
// (a box seen from inside), solid boxes in it or against its walls, and
// infinite planes, ray-cast into pinhole depth maps.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "vggt_slam/frontend/submap.h"
#include "vggt_slam/geometry/rigid.h"

namespace vggt_slam {

// Axis-aligned box.
struct SceneBox {
  Eigen::Vector3d min_corner = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_corner = Eigen::Vector3d::Zero();
};

// Plane normal . x = offset (both sides reflect rays).
struct ScenePlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit length
  double offset = 0.0;
};

class SyntheticScene {
 public:
  // The room: rays from inside hit its walls from inside.
  void SetEnclosure(const SceneBox& room);
  // A solid box: rays hit it from outside.
  void AddSolidBox(const SceneBox& box);
  // An infinite plane; `normal` need not be unit length (it is normalised).
  void AddPlane(const Eigen::Vector3d& normal, double offset);

  const std::vector<SceneBox>& solid_boxes() const { return solid_boxes_; }
  const std::vector<ScenePlane>& planes() const { return planes_; }
  bool has_enclosure() const { return has_enclosure_; }
  const SceneBox& enclosure() const { return enclosure_; }

  // Distance along the unit direction `direction_unit` from `origin` to the
  // nearest surface beyond 1e-9 m; +infinity when the ray hits nothing.
  double CastRay(const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& direction_unit) const;

  // z-depth (metres along the camera's optical axis) of the nearest surface
  // seen through the centre of every pixel (u, v) of a pinhole camera with
  // intrinsics K (pixel centres at integer coordinates); 0 where the ray hits
  // nothing. Rows = height.
  ImageF RenderDepth(const Rigid3d& world_from_cam,
                     const Eigen::Matrix3d& intrinsics,
                     int width,
                     int height) const;

 private:
  bool has_enclosure_ = false;
  SceneBox enclosure_;
  std::vector<SceneBox> solid_boxes_;
  std::vector<ScenePlane> planes_;
};

// A furnished room around a trajectory, so that every camera sees a
// non-planar scene at indoor distances.
struct RoomOptions {
  // Free space between the trajectory's bounding box and the walls, metres.
  double margin_m = 1.5;
  // Boxes standing free inside the room (furniture).
  int num_interior_boxes = 6;
  // Edge length range of the interior boxes, metres.
  double interior_box_min_m = 0.3;
  double interior_box_max_m = 0.8;
  // Panels against each of the six walls (shelves, doors, pictures): their
  // depth into the room varies so that no wall is a single plane.
  int panels_per_wall = 10;
  double panel_max_depth_m = 0.3;
  // No box comes closer than this to any camera centre, metres.
  double camera_clearance_m = 0.4;
  // Seed of the layout (independent of the noise seed: the scene stays the
  // same when only the noise changes).
  uint64_t seed = 0;

  bool Check(std::string* why) const;
};

// Throws InputError when `world_from_cam` is empty or the options are bad.
SyntheticScene MakeRoomAroundTrajectory(
    const std::vector<Rigid3d>& world_from_cam,
    const RoomOptions& options = RoomOptions());

}  // namespace vggt_slam
