#include "rgbd.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <tuple>

namespace sgflow::vision::rgbd {

namespace {

bool parse_double(const std::string& s, double& out) {
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, out);
  return ec == std::errc() && ptr == end && std::isfinite(out);
}

std::vector<std::string> tokens_of(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> tokens;
  for (std::string tok; in >> tok;) tokens.push_back(tok);
  return tokens;
}

// Calls `on_line(tokens, line_number)` for each line that is neither blank nor a `#` comment; stops at
// the first error it returns.
template <class F>
std::string for_each_line(const std::string& path, F on_line) {
  std::ifstream in(path);
  if (!in) return path + ": cannot be read";
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::string problem = on_line(tokens_of(line), number, line);
    if (!problem.empty()) return path + ":" + std::to_string(number) + ": " + problem;
  }
  return {};
}

std::string depth_kind(const cv::Mat& m) {
  static const char* const kDepths[] = {"8-bit unsigned", "8-bit signed", "16-bit unsigned", "16-bit signed", "32-bit integer", "32-bit float", "64-bit float", "16-bit float"};
  return std::string(kDepths[m.depth() & 7]) + ", " + std::to_string(m.channels()) + " channel" + (m.channels() == 1 ? "" : "s");
}

}  // namespace

std::string read_list(const std::string& path, std::vector<Stamped>& out) {
  out.clear();
  return for_each_line(path, [&](const std::vector<std::string>& tok, int number, const std::string& line) -> std::string {
    Stamped s;
    if (tok.size() != 2 || !parse_double(tok[0], s.t)) return "expected 'timestamp filename', got '" + line + "'";
    s.file = tok[1];
    s.line = number;
    out.push_back(std::move(s));
    return {};
  });
}

std::string read_poses(const std::string& path, bool numeric_key, std::vector<PoseSample>& out) {
  out.clear();
  const std::string expected = numeric_key ? "expected 'timestamp tx ty tz qx qy qz qw'" : "expected 'stem tx ty tz qx qy qz qw'";
  return for_each_line(path, [&](const std::vector<std::string>& tok, int number, const std::string& line) -> std::string {
    PoseSample s;
    s.line = number;
    s.key = tok.empty() ? std::string() : tok[0];
    double v[7];
    bool ok = tok.size() == 8 && (!numeric_key || parse_double(tok[0], s.t));
    for (std::size_t k = 0; ok && k < 7; ++k) ok = parse_double(tok[k + 1], v[k]);
    if (!ok) return expected + ", got '" + line + "'";
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (!(q.norm() > 1e-9)) return "the quaternion (qx qy qz qw) is zero";
    s.pose.linear() = q.normalized().toRotationMatrix();
    s.pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    out.push_back(std::move(s));
    return {};
  });
}

std::vector<int> associate(const std::vector<Stamped>& colour, const std::vector<Stamped>& depth, double max_dt) {
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
  for (std::size_t c = 0; c < colour.size(); ++c) {
    for (std::size_t d = 0; d < depth.size(); ++d) {
      const double dt = std::abs(colour[c].t - depth[d].t);
      if (dt <= max_dt) pairs.emplace_back(dt, c, d);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> match(colour.size(), -1);
  std::vector<bool> used(depth.size(), false);
  for (const auto& [dt, c, d] : pairs) {
    if (match[c] >= 0 || used[d]) continue;
    match[c] = static_cast<int>(d);
    used[d] = true;
  }
  return match;
}

std::optional<Eigen::Isometry3d> pose_at(const std::vector<PoseSample>& sorted, double t, double max_dt, bool interpolate) {
  if (sorted.empty()) return std::nullopt;
  const auto after = std::lower_bound(sorted.begin(), sorted.end(), t, [](const PoseSample& s, double x) { return s.t < x; });
  const PoseSample* next = after == sorted.end() ? nullptr : &*after;
  const PoseSample* prev = after == sorted.begin() ? nullptr : &*(after - 1);
  if (next != nullptr && next->t == t) return next->pose;
  const bool prev_ok = prev != nullptr && t - prev->t <= max_dt;
  const bool next_ok = next != nullptr && next->t - t <= max_dt;
  if (interpolate && prev_ok && next_ok) {
    const double a = (t - prev->t) / (next->t - prev->t);
    const Eigen::Quaterniond q0(prev->pose.linear()), q1(next->pose.linear());
    Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
    iso.linear() = q0.slerp(a, q1).toRotationMatrix();
    iso.translation() = (1 - a) * prev->pose.translation() + a * next->pose.translation();
    return iso;
  }
  if (prev_ok && (!next_ok || t - prev->t <= next->t - t)) return prev->pose;
  if (next_ok) return next->pose;
  return std::nullopt;
}

std::string load_images(const std::string& colour_file, const std::string& depth_file, double metres_per_unit, msg::RgbdFrame& frame) {
  const cv::Mat bgr = cv::imread(colour_file, cv::IMREAD_COLOR);
  if (bgr.empty()) return colour_file + ": cannot be decoded as an image";
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  frame.intrinsics.width = static_cast<std::uint32_t>(rgb.cols);
  frame.intrinsics.height = static_cast<std::uint32_t>(rgb.rows);
  frame.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  frame.depth.clear();
  if (depth_file.empty()) return {};
  const cv::Mat raw = cv::imread(depth_file, cv::IMREAD_UNCHANGED);
  if (raw.empty()) return depth_file + ": cannot be decoded as an image";
  if (raw.depth() != CV_16U || raw.channels() != 1) return depth_file + ": a depth image must be a 16-bit single-channel PNG, this one is " + depth_kind(raw);
  if (raw.cols != rgb.cols || raw.rows != rgb.rows) {
    return depth_file + ": depth is " + std::to_string(raw.cols) + "x" + std::to_string(raw.rows) + " but its colour image " + colour_file + " is " +
           std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows);
  }
  frame.depth.resize(raw.total());
  std::size_t k = 0;
  for (int v = 0; v < raw.rows; ++v) {
    const auto* row = raw.ptr<std::uint16_t>(v);
    for (int u = 0; u < raw.cols; ++u) frame.depth[k++] = static_cast<float>(row[u] * metres_per_unit);
  }
  return {};
}

}  // namespace sgflow::vision::rgbd
