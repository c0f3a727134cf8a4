#include "features.hpp"

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <random>

namespace sgflow::vtr {

namespace {

// An illumination-invariant image (log-chromaticity, after Maddern et al.'s shadow-invariant imaging for
// visual localization): a change of light intensity (a shadow, a cloud) adds the same constant to every
// log channel and cancels; alpha weighs blue against red.
cv::Mat invariant_image(const world::RgbdImage& im, double alpha) {
  cv::Mat out(im.height, im.width, CV_8UC1);
  for (int y = 0; y < im.height; ++y) {
    auto* row = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = &im.rgb[3 * (static_cast<std::size_t>(y) * im.width + x)];
      const double r = std::log(p[0] + 1.0), g = std::log(p[1] + 1.0), b = std::log(p[2] + 1.0);
      row[x] = static_cast<std::uint8_t>(std::clamp(128 + 120 * (g - alpha * b - (1 - alpha) * r), 0.0, 255.0));
    }
  }
  return out;
}

void add_features(const cv::Mat& grey, int max_features, const View& view, Features& f) {
  const auto& im = view.image;
  const auto& cam = view.camera;
  auto orb = cv::ORB::create(max_features, 1.2F, 6, 15, 0, 2, cv::ORB::HARRIS_SCORE, 15, 10);
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  orb->detectAndCompute(grey, cv::noArray(), kps, desc);
  for (std::size_t i = 0; i < kps.size(); ++i) {
    const int u = std::clamp(static_cast<int>(std::lround(kps[i].pt.x)), 0, im.width - 1);
    const int v = std::clamp(static_cast<int>(std::lround(kps[i].pt.y)), 0, im.height - 1);
    const float z = im.depth[static_cast<std::size_t>(v) * im.width + u];
    if (!(z > 0.2F && z < 7.0F)) continue;
    const Eigen::Vector3d pc((kps[i].pt.x - cam.cx) * z / cam.fx, (kps[i].pt.y - cam.cy) * z / cam.fy, z);
    const Eigen::Vector3d pr = cam.pose * pc;
    // Only the ground's texture: a corner on a curved canopy moves with the light (the shading's
    // gradient shifts it across the leaf), which biases the relative pose under a low sun.
    if (pr.z() > 0.04) continue;
    f.descriptors.insert(f.descriptors.end(), desc.ptr<std::uint8_t>(static_cast<int>(i)), desc.ptr<std::uint8_t>(static_cast<int>(i)) + 32);
    f.keypoints.push_back(kps[i].pt.x);
    f.keypoints.push_back(kps[i].pt.y);
    for (int k = 0; k < 3; ++k) f.points.push_back(static_cast<float>(pr[k]));
  }
}

}  // namespace

Features extract(const View& view, int max_features) {
  const auto& im = view.image;
  cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<std::uint8_t*>(im.rgb.data()));
  cv::Mat grey, normalized;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  // Local contrast normalization: in shadow or under overcast sky the texture has a few grey levels.
  cv::createCLAHE(3.0, cv::Size(8, 6))->apply(grey, normalized);
  Features f;
  // Corners of the grey image localize precisely in similar light; those of the invariant image still
  // match under another sun. Both go into one set: a descriptor of one rarely resembles the other's,
  // and what does is rejected by the geometric check.
  add_features(normalized, max_features * 3 / 5, view, f);
  add_features(invariant_image(im, 0.3), max_features * 2 / 5, view, f);
  return f;
}

namespace {

int hamming(const std::uint8_t* a, const std::uint8_t* b) {
  int d = 0;
  for (int i = 0; i < 32; i += 8) {
    std::uint64_t x, y;
    std::memcpy(&x, a + i, 8);
    std::memcpy(&y, b + i, 8);
    d += __builtin_popcountll(x ^ y);
  }
  return d;
}

// Least-squares planar rigid transform taking q onto r (2D Kabsch).
Pose2 fit(const std::vector<Eigen::Vector2d>& r, const std::vector<Eigen::Vector2d>& q, const std::vector<int>& idx) {
  Eigen::Vector2d mr = Eigen::Vector2d::Zero(), mq = Eigen::Vector2d::Zero();
  for (int i : idx) {
    mr += r[i];
    mq += q[i];
  }
  mr /= static_cast<double>(idx.size());
  mq /= static_cast<double>(idx.size());
  double sxx = 0, sxy = 0;
  for (int i : idx) {
    const Eigen::Vector2d a = q[i] - mq, b = r[i] - mr;
    sxx += a.dot(b);
    sxy += a.x() * b.y() - a.y() * b.x();
  }
  const double theta = std::atan2(sxy, sxx);
  const double c = std::cos(theta), s = std::sin(theta);
  const Eigen::Vector2d t = mr - Eigen::Vector2d(c * mq.x() - s * mq.y(), s * mq.x() + c * mq.y());
  return Pose2{t.x(), t.y(), theta};
}

}  // namespace

static Alignment estimate(std::vector<Eigen::Vector2d> r, std::vector<Eigen::Vector2d> q, int min_inliers, double inlier_m, std::uint64_t seed);

// Each query feature's best reference (Hamming) among those within radius_m of where `prior` puts it,
// kept when it passes the distance and ratio tests and is also the reference's best; then RANSAC.
static Alignment match_and_estimate(const Features& reference, const Features& query, const Pose2& prior, double radius_m, int max_distance,
                                    double ratio, int min_inliers, double inlier_m, std::uint64_t seed) {
  const std::size_t nr = reference.size(), nq = query.size();
  if (nr < 3 || nq < 3) return Alignment{};
  std::vector<Eigen::Vector2d> rp(nr);
  for (std::size_t j = 0; j < nr; ++j) rp[j] = Eigen::Vector2d(reference.points[3 * j], reference.points[3 * j + 1]);
  std::vector<int> best_q(nq, -1), best_r(nr, -1), best_r_d(nr, 257);
  for (std::size_t i = 0; i < nq; ++i) {
    const Eigen::Vector2d predicted = apply(prior, Eigen::Vector2d(query.points[3 * i], query.points[3 * i + 1]));
    int b1 = 257, b2 = 257, arg = -1;
    for (std::size_t j = 0; j < nr; ++j) {
      if ((rp[j] - predicted).squaredNorm() > radius_m * radius_m) continue;
      const int d = hamming(&query.descriptors[32 * i], &reference.descriptors[32 * j]);
      if (d < b1) {
        b2 = b1;
        b1 = d;
        arg = static_cast<int>(j);
      } else if (d < b2) {
        b2 = d;
      }
    }
    if (arg >= 0 && b1 <= max_distance && b1 < ratio * b2) {
      best_q[i] = arg;
      if (b1 < best_r_d[arg]) {
        best_r_d[arg] = b1;
        best_r[arg] = static_cast<int>(i);
      }
    }
  }
  std::vector<Eigen::Vector2d> r, q;
  for (std::size_t i = 0; i < nq; ++i) {
    const int j = best_q[i];
    if (j < 0 || best_r[j] != static_cast<int>(i)) continue;
    r.push_back(rp[j]);
    q.emplace_back(query.points[3 * i], query.points[3 * i + 1]);
  }
  return estimate(std::move(r), std::move(q), min_inliers, inlier_m, seed);
}

Alignment align_guided(const Features& reference, const Features& query, const Pose2& prior, double radius_m, int min_inliers, double inlier_m,
                       std::uint64_t seed) {
  return match_and_estimate(reference, query, prior, radius_m, 90, 0.92, min_inliers, inlier_m, seed);
}

Alignment align(const Features& reference, const Features& query, int min_inliers, double inlier_m, std::uint64_t seed) {
  // Without a prior: every reference is a candidate, under stricter descriptor tests.
  return match_and_estimate(reference, query, Pose2{}, 1e9, 64, 0.85, min_inliers, inlier_m, seed);
}

static Alignment estimate(std::vector<Eigen::Vector2d> r, std::vector<Eigen::Vector2d> q, int min_inliers, double inlier_m, std::uint64_t seed) {
  Alignment out;
  out.matches = static_cast<int>(r.size());
  if (out.matches < std::max(min_inliers, 3)) return out;
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> pick(0, out.matches - 1);
  std::vector<int> best;
  for (int iter = 0; iter < 200; ++iter) {
    const int a = pick(rng), b = pick(rng);
    if (a == b) continue;
    const double dr = (r[a] - r[b]).norm(), dq = (q[a] - q[b]).norm();
    if (dr < 0.2 || std::abs(dr - dq) > 2 * inlier_m) continue;  // a rigid motion keeps distances
    const Pose2 t = fit(r, q, {a, b});
    std::vector<int> inliers;
    for (int k = 0; k < out.matches; ++k) {
      if ((apply(t, q[k]) - r[k]).norm() < inlier_m) inliers.push_back(k);
    }
    if (inliers.size() > best.size()) best = std::move(inliers);
  }
  if (static_cast<int>(best.size()) < min_inliers) {
    out.inliers = static_cast<int>(best.size());
    return out;
  }
  Pose2 t = fit(r, q, best);
  std::vector<int> refined;
  for (int k = 0; k < out.matches; ++k) {
    if ((apply(t, q[k]) - r[k]).norm() < inlier_m) refined.push_back(k);
  }
  if (refined.size() >= best.size()) t = fit(r, q, refined);
  out.inliers = static_cast<int>(std::max(refined.size(), best.size()));
  out.relative = t;
  out.ok = out.inliers >= min_inliers;
  return out;
}

}  // namespace sgflow::vtr
