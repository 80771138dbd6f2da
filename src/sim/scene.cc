#include "vggt_slam/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include "vggt_slam/util/error.h"
#include "vggt_slam/util/options.h"

namespace vggt_slam {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr double kMinDistance = 1e-9;

// Slab intersection: the parameter interval [t_enter, t_exit] in which the
// ray is inside the box; empty (t_enter > t_exit) when it misses.
void SlabInterval(const SceneBox& box,
                  const Eigen::Vector3d& origin,
                  const Eigen::Vector3d& direction,
                  const Eigen::Vector3d& inverse_direction,
                  double* t_enter,
                  double* t_exit) {
  *t_enter = -kInfinity;
  *t_exit = kInfinity;
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = box.min_corner[axis];
    const double hi = box.max_corner[axis];
    if (direction[axis] == 0.0) {
      // Parallel to the slab: inside it everywhere or nowhere.
      if (origin[axis] < lo || origin[axis] > hi) {
        *t_enter = kInfinity;
        *t_exit = -kInfinity;
        return;
      }
      continue;
    }
    const double inverse = inverse_direction[axis];
    double t0 = (lo - origin[axis]) * inverse;
    double t1 = (hi - origin[axis]) * inverse;
    if (t0 > t1) std::swap(t0, t1);
    *t_enter = std::max(*t_enter, t0);
    *t_exit = std::min(*t_exit, t1);
  }
}

double DistanceToBox(const SceneBox& box, const Eigen::Vector3d& point) {
  const Eigen::Vector3d below = (box.min_corner - point).cwiseMax(0.0);
  const Eigen::Vector3d above = (point - box.max_corner).cwiseMax(0.0);
  return (below + above).norm();
}

bool ClearOfCameras(const SceneBox& box,
                    const std::vector<Eigen::Vector3d>& centres,
                    double clearance_m) {
  for (const Eigen::Vector3d& centre : centres) {
    if (DistanceToBox(box, centre) < clearance_m) return false;
  }
  return true;
}

}  // namespace

void SyntheticScene::SetEnclosure(const SceneBox& room) {
  enclosure_ = room;
  has_enclosure_ = true;
}

void SyntheticScene::AddSolidBox(const SceneBox& box) {
  solid_boxes_.push_back(box);
}

void SyntheticScene::AddPlane(const Eigen::Vector3d& normal, double offset) {
  const double norm = normal.norm();
  VGGT_SLAM_CHECK(norm > 0.0 && std::isfinite(norm),
                  "plane normal must be non-zero and finite");
  planes_.push_back({normal / norm, offset / norm});
}

double SyntheticScene::CastRay(const Eigen::Vector3d& origin,
                               const Eigen::Vector3d& direction_unit) const {
  const Eigen::Vector3d inverse = direction_unit.cwiseInverse();
  double nearest = kInfinity;
  double t_enter = 0.0;
  double t_exit = 0.0;
  if (has_enclosure_) {
    SlabInterval(
        enclosure_, origin, direction_unit, inverse, &t_enter, &t_exit);
    if (t_enter <= t_exit && t_exit > kMinDistance) nearest = t_exit;
  }
  for (const SceneBox& box : solid_boxes_) {
    SlabInterval(box, origin, direction_unit, inverse, &t_enter, &t_exit);
    if (t_enter <= t_exit && t_enter > kMinDistance && t_enter < nearest) {
      nearest = t_enter;
    }
  }
  for (const ScenePlane& plane : planes_) {
    const double along = plane.normal.dot(direction_unit);
    if (along == 0.0) continue;
    const double t = (plane.offset - plane.normal.dot(origin)) / along;
    if (t > kMinDistance && t < nearest) nearest = t;
  }
  return nearest;
}

ImageF SyntheticScene::RenderDepth(const Rigid3d& world_from_cam,
                                   const Eigen::Matrix3d& intrinsics,
                                   int width,
                                   int height) const {
  VGGT_SLAM_CHECK(width > 0 && height > 0, "bad render size");
  const Eigen::Matrix3d cam_from_pixel = intrinsics.inverse();
  const Eigen::Matrix3d rotation = world_from_cam.linear();
  const Eigen::Vector3d origin = world_from_cam.translation();
  // Only boxes that reach into the view frustum can be hit: culling the
  // others (behind the camera or beside the image) saves most of the cost
  // inside a furnished room. Each side of the frustum is a half-space
  // through the camera centre, n . p >= 0 in camera coordinates.
  const Eigen::Vector3d corner_rays[4] = {
      cam_from_pixel * Eigen::Vector3d(-0.5, -0.5, 1.0),
      cam_from_pixel * Eigen::Vector3d(width - 0.5, -0.5, 1.0),
      cam_from_pixel * Eigen::Vector3d(width - 0.5, height - 0.5, 1.0),
      cam_from_pixel * Eigen::Vector3d(-0.5, height - 0.5, 1.0)};
  std::vector<Eigen::Vector3d> inward_normals = {Eigen::Vector3d::UnitZ()};
  for (int side = 0; side < 4; ++side) {
    inward_normals.push_back(
        corner_rays[side].cross(corner_rays[(side + 1) % 4]));
  }
  SyntheticScene visible;
  visible.has_enclosure_ = has_enclosure_;
  visible.enclosure_ = enclosure_;
  visible.planes_ = planes_;
  const Eigen::Matrix3d cam_from_world_rotation = rotation.transpose();
  for (const SceneBox& box : solid_boxes_) {
    Eigen::Vector3d corners[8];
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d point(
          (corner & 1) ? box.max_corner.x() : box.min_corner.x(),
          (corner & 2) ? box.max_corner.y() : box.min_corner.y(),
          (corner & 4) ? box.max_corner.z() : box.min_corner.z());
      corners[corner] = cam_from_world_rotation * (point - origin);
    }
    bool outside = false;
    for (const Eigen::Vector3d& normal : inward_normals) {
      outside =
          std::all_of(corners, corners + 8, [&](const Eigen::Vector3d& p) {
            return normal.dot(p) < 0.0;
          });
      if (outside) break;
    }
    if (!outside) visible.solid_boxes_.push_back(box);
  }
  ImageF depth(height, width);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      Eigen::Vector3d ray = cam_from_pixel * Eigen::Vector3d(u, v, 1.0);
      ray /= ray.z();
      const double length = ray.norm();
      const double t = visible.CastRay(origin, rotation * ray / length);
      depth(v, u) = std::isfinite(t) ? static_cast<float>(t / length) : 0.0f;
    }
  }
  return depth;
}

bool RoomOptions::Check(std::string* why) const {
  VGGT_SLAM_CHECK_OPTION(margin_m > 0.0, margin_m, "> 0");
  VGGT_SLAM_CHECK_OPTION(num_interior_boxes >= 0, num_interior_boxes, ">= 0");
  VGGT_SLAM_CHECK_OPTION(panels_per_wall >= 0, panels_per_wall, ">= 0");
  VGGT_SLAM_CHECK_OPTION(interior_box_min_m > 0.0, interior_box_min_m, "> 0");
  VGGT_SLAM_CHECK_OPTION(interior_box_max_m >= interior_box_min_m,
                         interior_box_max_m,
                         ">= interior_box_min_m");
  VGGT_SLAM_CHECK_OPTION(
      panel_max_depth_m > 0.0 && panel_max_depth_m < margin_m,
      panel_max_depth_m,
      "in (0, margin_m)");
  VGGT_SLAM_CHECK_OPTION(camera_clearance_m >= 0.0, camera_clearance_m, ">= 0");
  return true;
}

SyntheticScene MakeRoomAroundTrajectory(
    const std::vector<Rigid3d>& world_from_cam, const RoomOptions& options) {
  std::string why;
  if (!options.Check(&why)) VGGT_SLAM_THROW_INPUT("room options: " << why);
  if (world_from_cam.empty()) {
    VGGT_SLAM_THROW_INPUT("synthetic room: the trajectory has no poses");
  }
  std::vector<Eigen::Vector3d> centres;
  centres.reserve(world_from_cam.size());
  Eigen::Vector3d lo = world_from_cam.front().translation();
  Eigen::Vector3d hi = lo;
  for (const Rigid3d& pose : world_from_cam) {
    centres.push_back(pose.translation());
    lo = lo.cwiseMin(pose.translation());
    hi = hi.cwiseMax(pose.translation());
  }
  SceneBox room;
  room.min_corner = lo.array() - options.margin_m;
  room.max_corner = hi.array() + options.margin_m;
  SyntheticScene scene;
  scene.SetEnclosure(room);

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector3d room_size = room.max_corner - room.min_corner;
  constexpr int kTriesPerBox = 200;

  for (int axis = 0; axis < 3; ++axis) {
    for (int side = 0; side < 2; ++side) {
      for (int panel = 0; panel < options.panels_per_wall; ++panel) {
        for (int attempt = 0; attempt < kTriesPerBox; ++attempt) {
          SceneBox box;
          for (int other = 0; other < 3; ++other) {
            if (other == axis) continue;
            const double size =
                std::min(room_size[other], 0.3 + 0.9 * unit(rng));
            const double start =
                room.min_corner[other] + (room_size[other] - size) * unit(rng);
            box.min_corner[other] = start;
            box.max_corner[other] = start + size;
          }
          const double depth =
              options.panel_max_depth_m * (0.2 + 0.8 * unit(rng));
          if (side == 0) {
            box.min_corner[axis] = room.min_corner[axis];
            box.max_corner[axis] = room.min_corner[axis] + depth;
          } else {
            box.min_corner[axis] = room.max_corner[axis] - depth;
            box.max_corner[axis] = room.max_corner[axis];
          }
          if (ClearOfCameras(box, centres, options.camera_clearance_m)) {
            scene.AddSolidBox(box);
            break;
          }
        }
      }
    }
  }
  const double size_range =
      options.interior_box_max_m - options.interior_box_min_m;
  for (int index = 0; index < options.num_interior_boxes; ++index) {
    for (int attempt = 0; attempt < kTriesPerBox; ++attempt) {
      SceneBox box;
      for (int axis = 0; axis < 3; ++axis) {
        const double size =
            std::min(room_size[axis],
                     options.interior_box_min_m + size_range * unit(rng));
        const double start =
            room.min_corner[axis] + (room_size[axis] - size) * unit(rng);
        box.min_corner[axis] = start;
        box.max_corner[axis] = start + size;
      }
      if (ClearOfCameras(box, centres, options.camera_clearance_m)) {
        scene.AddSolidBox(box);
        break;
      }
    }
  }
  return scene;
}

}  // namespace vggt_slam
