// Reading RGB-D recordings from disk: the TUM RGB-D benchmark layout (rgb.txt, depth.txt,
// groundtruth.txt) and a plain folder of colour and depth images matched by file stem. The list and
// pose parsers, the colour-depth association, pose interpolation and the image loading; errors are
// messages naming the file (and line), never exceptions. Used by vision.tum_rgbd and vision.rgbd_folder.
#pragma once

#include <sgflow/msg/perception.hpp>

#include <Eigen/Geometry>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace sgflow::vision::rgbd {

/// One line of a TUM list file (rgb.txt, depth.txt): `timestamp filename`.
struct Stamped {
  double t = 0;
  std::string file;  // as written (relative to the sequence folder)
  int line = 0;
};

/// A pose sample: `key tx ty tz qx qy qz qw` (key: a timestamp or a file stem).
struct PoseSample {
  double t = 0;
  std::string key;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  int line = 0;
};

/// Reads a TUM list file; "" on success, else "FILE:LINE: what is wrong" (or "FILE: cannot be read").
std::string read_list(const std::string& path, std::vector<Stamped>& out);

/// Reads a pose file with `KEY tx ty tz qx qy qz qw` lines (`#` comments, blank lines skipped). With
/// `numeric_key` the key must be a timestamp (TUM groundtruth.txt), else it is a file stem.
std::string read_poses(const std::string& path, bool numeric_key, std::vector<PoseSample>& out);

/// TUM-style association: every (colour, depth) pair with |t_c - t_d| <= max_dt, taken in increasing
/// |t_c - t_d| (ties: earlier colour, then earlier depth) while neither is used yet. Result: for each
/// colour entry, the index of its depth entry or -1.
std::vector<int> associate(const std::vector<Stamped>& colour, const std::vector<Stamped>& depth, double max_dt);

/// The pose at time t from samples sorted by time: interpolated (linear translation, slerp rotation)
/// between the samples just before and after t when both lie within max_dt of t, else the nearest sample
/// within max_dt, else nothing. With interpolate false, always the nearest within max_dt.
std::optional<Eigen::Isometry3d> pose_at(const std::vector<PoseSample>& sorted, double t, double max_dt, bool interpolate);

/// Loads a colour image (RGB8 into frame.rgb, width and height into frame.intrinsics) and, when
/// `depth_file` is not empty, a 16-bit single-channel depth PNG of the same size as metres (raw *
/// metres_per_unit; 0 stays 0: no measurement). "" on success, else the message naming the file.
std::string load_images(const std::string& colour_file, const std::string& depth_file, double metres_per_unit, msg::RgbdFrame& frame);

}  // namespace sgflow::vision::rgbd
