#include "frame.hpp"

#include <algorithm>
#include <cmath>

namespace sgflow::vision {

Eigen::Isometry3d to_isometry(const msg::Pose& pose) {
  Eigen::Quaterniond q(pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z);
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = q.normalized().toRotationMatrix();
  iso.translation() = to_eigen(pose.position);
  return iso;
}

msg::Pose to_pose(const Eigen::Isometry3d& iso, const std::string& parent, const std::string& child) {
  msg::Pose p;
  p.parent = parent;
  p.child = child;
  p.position = to_msg(iso.translation());
  const Eigen::Quaterniond q(iso.linear());
  p.orientation = {q.w(), q.x(), q.y(), q.z()};
  return p;
}

std::string check_frame(const msg::RgbdFrame& f, bool need_depth) {
  const auto& k = f.intrinsics;
  const std::size_t n = static_cast<std::size_t>(k.width) * k.height;
  if (n == 0) return "the frame is empty (intrinsics " + std::to_string(k.width) + "x" + std::to_string(k.height) + ")";
  if (f.rgb.size() != 3 * n) {
    return "rgb has " + std::to_string(f.rgb.size()) + " bytes, expected " + std::to_string(3 * n) + " for " + std::to_string(k.width) + "x" +
           std::to_string(k.height);
  }
  if (f.depth.size() != n && (need_depth || !f.depth.empty())) {
    return "depth has " + std::to_string(f.depth.size()) + " values, expected " + std::to_string(n) + " for " + std::to_string(k.width) + "x" +
           std::to_string(k.height);
  }
  if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.cx) || !std::isfinite(k.cy)) return "the intrinsics need positive fx, fy and finite cx, cy";
  const auto& q = f.camera_in_base.orientation;
  const double norm = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  if (!(std::abs(norm - 1.0) < 1e-3)) return "camera_in_base.orientation is not a unit quaternion (norm " + std::to_string(norm) + ")";
  if (!f.instance_mask.empty() && f.instance_mask.size() != n) return "instance_mask does not match the image size";
  return "";
}

CameraModel CameraModel::of(const msg::RgbdFrame& f) {
  CameraModel c;
  c.width = static_cast<int>(f.intrinsics.width);
  c.height = static_cast<int>(f.intrinsics.height);
  c.fx = f.intrinsics.fx;
  c.fy = f.intrinsics.fy;
  c.cx = f.intrinsics.cx;
  c.cy = f.intrinsics.cy;
  c.camera_in_base = to_isometry(f.camera_in_base);
  return c;
}

std::optional<Eigen::Vector3d> CameraModel::project(const Eigen::Vector3d& p_base) const {
  const Eigen::Vector3d p = camera_in_base.inverse() * p_base;
  if (p.z() <= 1e-6) return std::nullopt;
  return Eigen::Vector3d(fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy, p.z());
}

double iou(const msg::Box2& a, const msg::Box2& b) {
  const double x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
  const double x1 = std::min(a.x + a.width, b.x + b.width), y1 = std::min(a.y + a.height, b.y + b.height);
  const double inter = std::max(0.0, x1 - x0) * std::max(0.0, y1 - y0);
  const double uni = a.width * a.height + b.width * b.height - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace sgflow::vision
