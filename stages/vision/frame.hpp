// Reading RGB-D frames: checks, camera geometry (back-projection to the base frame, projection), poses.
// Shared by the perception stages and their tools; Eigen only (OpenCV stays in the stages that use it).
#pragma once

#include <sgflow/msg/geometry.hpp>
#include <sgflow/msg/perception.hpp>

#include <Eigen/Geometry>

#include <optional>
#include <string>

namespace sgflow::vision {

Eigen::Isometry3d to_isometry(const msg::Pose& pose);
msg::Pose to_pose(const Eigen::Isometry3d& iso, const std::string& parent, const std::string& child);
inline Eigen::Vector3d to_eigen(const msg::Vector3& v) { return {v.x, v.y, v.z}; }
inline msg::Vector3 to_msg(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

/// What is wrong with a frame (sizes that do not match the intrinsics, non-positive focal lengths, a
/// pose that is not a rotation), or "" when it can be used. A frame with no pixels is reported too.
/// Without `need_depth`, a frame with no depth at all (an RGB camera) is fine.
std::string check_frame(const msg::RgbdFrame& frame, bool need_depth = true);

/// The pinhole camera of a frame and its pose in the base frame.
struct CameraModel {
  int width = 0, height = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0;
  Eigen::Isometry3d camera_in_base = Eigen::Isometry3d::Identity();

  static CameraModel of(const msg::RgbdFrame& frame);
  /// The base-frame point seen at pixel (u, v) with depth d (metres along the optical axis).
  [[nodiscard]] Eigen::Vector3d backproject(double u, double v, double d) const {
    return camera_in_base * Eigen::Vector3d((u - cx) * d / fx, (v - cy) * d / fy, d);
  }
  /// Pixel and depth of a base-frame point; nothing when it lies behind the camera.
  [[nodiscard]] std::optional<Eigen::Vector3d> project(const Eigen::Vector3d& p_base) const;
};

/// Intersection over union of two boxes (x, y, width, height).
double iou(const msg::Box2& a, const msg::Box2& b);

}  // namespace sgflow::vision
