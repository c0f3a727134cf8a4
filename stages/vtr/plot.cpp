#include "plot.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <filesystem>

namespace sgflow::vtr {

std::string plot_runs(const std::string& path, const Map& map, const std::vector<RepeatRun>& runs, const std::vector<int>& targets) {
  double x0 = 1e30, x1 = -1e30, y0 = 1e30, y1 = -1e30;
  auto extend = [&](double x, double y) {
    x0 = std::min(x0, x);
    x1 = std::max(x1, x);
    y0 = std::min(y0, y);
    y1 = std::max(y1, y);
  };
  for (const auto& p : map.truth_path) extend(p.x, p.y);
  for (const auto& p : map.plants) extend(p.position.x(), p.position.y());
  if (x0 > x1) return "nothing to plot";
  const double scale = 50;  // pixels per metre
  const int margin = 40;
  const int margin_x = std::max(margin, (420 - static_cast<int>((x1 - x0) * scale)) / 2);  // room for the legend
  const int w = static_cast<int>((x1 - x0) * scale) + 2 * margin_x, h = static_cast<int>((y1 - y0) * scale) + 2 * margin;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(245, 245, 245));
  auto px = [&](double x, double y) { return cv::Point(margin_x + static_cast<int>((x - x0) * scale), h - margin - static_cast<int>((y - y0) * scale)); };
  for (const auto& p : map.plants) cv::circle(img, px(p.position.x(), p.position.y()), 5, cv::Scalar(60, 160, 40), cv::FILLED, cv::LINE_AA);
  for (std::size_t i = 0; i + 1 < map.truth_path.size(); ++i) {
    cv::line(img, px(map.truth_path[i].x, map.truth_path[i].y), px(map.truth_path[i + 1].x, map.truth_path[i + 1].y), cv::Scalar(200, 90, 30), 2, cv::LINE_AA);
  }
  for (std::size_t r = 0; r < runs.size(); ++r) {
    const cv::Scalar colour(40, 40, 220 - static_cast<int>(30 * (r % 5)));
    for (std::size_t i = 0; i + 1 < runs[r].truth.size(); ++i) {
      cv::line(img, px(runs[r].truth[i].x, runs[r].truth[i].y), px(runs[r].truth[i + 1].x, runs[r].truth[i + 1].y), colour, 1, cv::LINE_AA);
    }
  }
  for (int t : targets) {
    if (t < 0 || t >= map.privileged) continue;
    cv::circle(img, px(map.keyframes[t].truth.x, map.keyframes[t].truth.y), 9, cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
    cv::putText(img, "K" + std::to_string(t), px(map.keyframes[t].truth.x, map.keyframes[t].truth.y) + cv::Point(10, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::line(img, cv::Point(10, h - 15), cv::Point(10 + static_cast<int>(scale), h - 15), cv::Scalar(0, 0, 0), 2);
  cv::putText(img, "1 m", cv::Point(16 + static_cast<int>(scale), h - 11), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "teach (blue), repeat (red), plants (green)", cv::Point(10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (!cv::imwrite(path, img)) return "cannot write " + path;
  return "";
}

}  // namespace sgflow::vtr
