// ORB features of a view with their 3D points in the robot frame (from depth), matching, and the planar
// rigid transform between two keyframes from matched 3D points (RANSAC over point pairs, then least
// squares on the inliers): the relative pose that localization and loop closure need.
#pragma once

#include "farm.hpp"

#include <cstdint>
#include <vector>

namespace sgflow::vtr {

struct Features {
  std::vector<std::uint8_t> descriptors;  // 32 bytes per feature
  std::vector<float> keypoints;           // x, y per feature
  std::vector<float> points;              // x, y, z per feature in the robot frame
  [[nodiscard]] std::size_t size() const { return descriptors.size() / 32; }
};

/// ORB on the view's grey image; features without depth (sky, beyond range) are dropped.
Features extract(const View& view, int max_features = 1000);

struct Alignment {
  bool ok = false;
  Pose2 relative;  // pose of the query's robot frame in the reference's robot frame
  int matches = 0;
  int inliers = 0;
};

/// Matches query against reference (Hamming, mutual best with a ratio test) and estimates the planar
/// transform; ok when at least `min_inliers` agree within `inlier_m`.
Alignment align(const Features& reference, const Features& query, int min_inliers = 25, double inlier_m = 0.06,
                std::uint64_t seed = 7);

/// Guided matching: with a prior for the relative pose, each query feature is compared only with the
/// reference features within `radius_m` of where the prior puts it, under a looser descriptor test.
/// Across lighting changes (shadows, overcast) this keeps several times more correct matches.
Alignment align_guided(const Features& reference, const Features& query, const Pose2& prior, double radius_m, int min_inliers = 25,
                       double inlier_m = 0.06, std::uint64_t seed = 7);

}  // namespace sgflow::vtr
