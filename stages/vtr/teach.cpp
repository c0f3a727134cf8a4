#include "teach.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace sgflow::vtr {

const Line* Map::line(int number) const {
  for (const auto& l : lines) {
    if (l.number == number) return &l;
  }
  return nullptr;
}

const Row* Map::row(int number) const {
  for (const auto& r : rows) {
    if (r.number == number) return &r;
  }
  return nullptr;
}

std::vector<Pose2> route_path(const Farm& farm, const RouteSpec& route) {
  const auto rows = farm.row_x();
  if (route.rows.empty()) throw std::invalid_argument("the route names no row");
  for (int r : route.rows) {
    if (r < 0 || r >= static_cast<int>(rows.size())) {
      throw std::invalid_argument("the route names row " + std::to_string(r) + " but the farm has rows 0 to " + std::to_string(rows.size() - 1));
    }
  }
  const double step = 0.05, y_lo = -route.margin, y_hi = farm.options().line_length + route.margin;
  std::vector<Pose2> path;
  auto straight = [&](double x, double from, double to) {
    const double d = to > from ? 1 : -1;
    for (double y = from; d * (to - y) > -1e-9; y += d * step) path.push_back(Pose2{x, y, d * M_PI / 2});
  };
  auto turn = [&](double xa, double xb, double ye, double d) {
    const double s = xb > xa ? 1 : -1, r = std::abs(xb - xa) / 2, cx = (xa + xb) / 2;
    const int n = std::max(8, static_cast<int>(M_PI * r / step));
    for (int k = 1; k < n; ++k) {
      const double phi = M_PI * k / n;
      path.push_back(Pose2{cx - s * r * std::cos(phi), ye + d * r * std::sin(phi), std::atan2(d * std::cos(phi), s * std::sin(phi))});
    }
  };
  for (std::size_t i = 0; i < route.rows.size(); ++i) {
    const double x = rows[route.rows[i]];
    const bool up = i % 2 == 0;
    if (i > 0) turn(rows[route.rows[i - 1]], x, up ? y_lo : y_hi, up ? -1 : 1);
    up ? straight(x, y_lo, y_hi) : straight(x, y_hi, y_lo);
  }
  if (route.close_loop && route.rows.size() % 2 == 0) {
    const double x0 = rows[route.rows.front()];
    turn(rows[route.rows.back()], x0, y_lo, -1);
    straight(x0, y_lo, y_lo + 4.0);
  }
  return path;
}

double pure_pursuit(const Pose2& robot, const std::vector<Pose2>& path, std::size_t& index, double lookahead) {
  // Advance to the nearest point within a window ahead.
  double best = 1e30;
  std::size_t best_i = index;
  for (std::size_t i = index; i < std::min(path.size(), index + 60); ++i) {
    const double d = std::hypot(path[i].x - robot.x, path[i].y - robot.y);
    if (d < best) {
      best = d;
      best_i = i;
    }
  }
  index = best_i;
  std::size_t goal = index;
  while (goal + 1 < path.size() && std::hypot(path[goal].x - robot.x, path[goal].y - robot.y) < lookahead) ++goal;
  const Pose2 local = between(robot, Pose2{path[goal].x, path[goal].y, 0});
  const double l2 = local.x * local.x + local.y * local.y;
  return l2 < 1e-9 ? 0.0 : 2 * local.y / l2;
}

namespace {

std::vector<Eigen::Vector3f> canopy_points(const View& v) {
  std::vector<Eigen::Vector3f> out;
  const auto& im = v.image;
  const auto& cam = v.camera;
  for (int y = 0; y < im.height; y += 2) {
    for (int x = 0; x < im.width; x += 2) {
      const std::size_t i = static_cast<std::size_t>(y) * im.width + x;
      const float z = im.depth[i];
      if (!(z > 0.2F && z < 5.0F)) continue;
      const int r = im.rgb[3 * i], g = im.rgb[3 * i + 1], b = im.rgb[3 * i + 2];
      if (!(g > 1.12 * r && g > 1.12 * b && g > 20)) continue;
      const Eigen::Vector3d pc((x - cam.cx) * z / cam.fx, (y - cam.cy) * z / cam.fy, z);
      const Eigen::Vector3d p = cam.pose * pc;
      if (p.z() < 0.05 || std::abs(p.y()) > 1.3 || p.x() > 4.0) continue;  // the two lines beside the row
      out.emplace_back(p.cast<float>());
    }
  }
  return out;
}

// Every 8th pixel with depth: the surface the keyframe saw, for the spatial vertices.
std::vector<Eigen::Vector3f> surface_points(const View& v) {
  std::vector<Eigen::Vector3f> out;
  const auto& im = v.image;
  const auto& cam = v.camera;
  for (int y = 4; y < im.height; y += 8) {
    for (int x = 4; x < im.width; x += 8) {
      const float z = im.depth[static_cast<std::size_t>(y) * im.width + x];
      if (!(z > 0.2F && z < 5.0F)) continue;
      out.emplace_back((cam.pose * Eigen::Vector3d((x - cam.cx) * z / cam.fx, (y - cam.cy) * z / cam.fy, z)).cast<float>());
    }
  }
  return out;
}

std::vector<std::uint8_t> jpeg(const View& v) {
  cv::Mat rgb(v.image.height, v.image.width, CV_8UC3, const_cast<std::uint8_t*>(v.image.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> out;
  cv::imencode(".jpg", bgr, out, {cv::IMWRITE_JPEG_QUALITY, 85});
  return out;
}

}  // namespace

void build_spatial_vertices(Map& map, double voxel_m) {
  map.spatial.clear();
  std::map<std::tuple<int, int, int>, std::size_t> index;
  std::vector<Eigen::Vector3d> sums;
  for (int k = 0; k < map.privileged; ++k) {
    const auto& kf = map.keyframes[k];
    for (const auto& p : kf.geometry) {
      const Eigen::Vector2d m = apply(kf.pose, Eigen::Vector2d(p.x(), p.y()));
      const auto key = std::make_tuple(static_cast<int>(std::floor(m.x() / voxel_m)), static_cast<int>(std::floor(m.y() / voxel_m)),
                                       static_cast<int>(std::floor(p.z() / voxel_m)));
      auto [it, fresh] = index.try_emplace(key, map.spatial.size());
      if (fresh) {
        map.spatial.push_back(SpatialVertex{Eigen::Vector3d::Zero(), k, 0});
        sums.emplace_back(Eigen::Vector3d::Zero());
      }
      sums[it->second] += Eigen::Vector3d(m.x(), m.y(), p.z());
      ++map.spatial[it->second].points;
    }
  }
  for (std::size_t i = 0; i < map.spatial.size(); ++i) map.spatial[i].position = sums[i] / map.spatial[i].points;
}

Map teach(const Farm& farm, const TeachOptions& o) {
  Map map;
  const std::vector<Pose2> path = route_path(farm, o.route);
  Robot robot(path.front(), o.seed, o.odometry_noise);
  map.truth_path.push_back(robot.truth());  // where the expert actually drove (not the planned path)
  Pose2 odometry = path.front();  // the map frame is the teach start, as the robot knows it
  std::size_t index = 0;
  double since_keyframe = 1e9, turned = 0;
  const double dt = 0.1;
  std::uint64_t frame = 0;
  auto add_keyframe = [&] {
    KeyframeData k;
    k.id = static_cast<int>(map.keyframes.size());
    k.vertex = k.id;
    k.odometry = k.pose = odometry;
    k.truth = robot.truth();
    k.condition = o.condition;
    const View v = farm.render(robot.truth(), o.condition, o.seed * 1000003 + frame++);
    k.features = extract(v);
    k.canopy = canopy_points(v);
    k.geometry = surface_points(v);
    if (o.keep_images) k.image = jpeg(v);
    // Temporal edge from the previous keyframe (odometry), and loop closures to earlier places.
    if (k.id > 0) {
      const auto& prev = map.keyframes.back();
      map.constraints.push_back(Constraint{prev.id, k.id, between(prev.odometry, k.odometry), 400, 2000, false});
      for (const auto& j : map.keyframes) {
        if (k.id - j.id < 20) break;
        const Pose2 rel = between(j.odometry, k.odometry);
        if (std::hypot(rel.x, rel.y) > 2.5 || std::abs(rel.theta) > 0.8) continue;
        const Alignment a = align_guided(j.features, k.features, rel, 0.8, 40);
        if (!a.ok) continue;
        map.constraints.push_back(Constraint{j.id, k.id, a.relative, 2500, 5000, true});
        ++map.loop_closures;
      }
    }
    map.keyframes.push_back(std::move(k));
    since_keyframe = 0;
    turned = 0;
  };
  add_keyframe();
  for (int steps = 0; steps < 100000 && index + 2 < path.size(); ++steps) {
    const double kappa = pure_pursuit(robot.truth(), path, index, 0.4);
    const double v = o.speed, w = std::clamp(v * kappa, -1.2, 1.2);
    const Pose2 inc = robot.drive(v, w, dt);
    map.truth_path.push_back(robot.truth());
    odometry = compose(odometry, inc);
    since_keyframe += std::hypot(inc.x, inc.y);
    turned += std::abs(inc.theta);
    if (since_keyframe >= o.keyframe_spacing || turned > 0.3) add_keyframe();
  }
  map.privileged = static_cast<int>(map.keyframes.size());
  std::vector<Pose2> poses;
  double before = 0;
  for (const auto& k : map.keyframes) {
    poses.push_back(k.odometry);
    before += std::pow(k.odometry.x - k.truth.x, 2) + std::pow(k.odometry.y - k.truth.y, 2);
  }
  map.optimization = optimize(poses, map.constraints);
  double after = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    map.keyframes[i].pose = poses[i];
    after += std::pow(poses[i].x - map.keyframes[i].truth.x, 2) + std::pow(poses[i].y - map.keyframes[i].truth.y, 2);
  }
  map.drift_before_m = std::sqrt(before / static_cast<double>(poses.size()));
  map.drift_after_m = std::sqrt(after / static_cast<double>(poses.size()));
  build_spatial_vertices(map, o.voxel_m);
  build_scene_graph(map);
  return map;
}

void build_scene_graph(Map& map) {
  map.plants.clear();
  map.lines.clear();
  map.rows.clear();
  // Canopy points of every privileged keyframe in the map frame: the highest point of each 4 cm cell.
  constexpr double kCell = 0.04;
  struct Cell {
    float z = 0;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int n = 0;
    std::vector<int> seen_by;
  };
  std::map<std::pair<int, int>, Cell> grid;
  for (int k = 0; k < map.privileged; ++k) {
    const auto& kf = map.keyframes[k];
    for (const auto& p : kf.canopy) {
      const Eigen::Vector2d m = apply(kf.pose, Eigen::Vector2d(p.x(), p.y()));
      Cell& c = grid[{static_cast<int>(std::floor(m.x() / kCell)), static_cast<int>(std::floor(m.y() / kCell))}];
      c.z = std::max(c.z, p.z());
      c.sum += m;
      ++c.n;
      if (c.seen_by.empty() || c.seen_by.back() != k) c.seen_by.push_back(k);
    }
  }
  // Plant centres: canopy tops that are the highest within 0.2 m; the centroid of the canopy around.
  std::vector<std::pair<std::pair<int, int>, const Cell*>> cells;
  for (const auto& [key, c] : grid) {
    if (c.n >= 2) cells.push_back({key, &c});
  }
  std::sort(cells.begin(), cells.end(), [](const auto& a, const auto& b) { return a.second->z > b.second->z; });
  std::vector<Plant> found;
  const int reach = static_cast<int>(std::ceil(0.2 / kCell));
  for (const auto& [key, c] : cells) {
    if (c->z < 0.12F) break;
    const Eigen::Vector2d centre = c->sum / c->n;
    bool taken = false;
    for (const auto& p : found) {
      if ((p.position.head<2>() - centre).norm() < 0.32) {
        taken = true;
        break;
      }
    }
    if (taken) continue;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    int n = 0;
    std::vector<int> seen;
    for (int dx = -reach; dx <= reach; ++dx) {
      for (int dy = -reach; dy <= reach; ++dy) {
        auto it = grid.find({key.first + dx, key.second + dy});
        if (it == grid.end() || (it->second.sum / it->second.n - centre).norm() > 0.12) continue;
        sum += it->second.sum;
        n += it->second.n;
        seen.insert(seen.end(), it->second.seen_by.begin(), it->second.seen_by.end());
      }
    }
    std::sort(seen.begin(), seen.end());
    seen.erase(std::unique(seen.begin(), seen.end()), seen.end());
    if (seen.size() < 3) continue;  // a glimpse at the edge of a view is not a plant
    Plant p;
    p.position = Eigen::Vector3d((sum / n).x(), (sum / n).y(), c->z);
    p.observations = static_cast<int>(seen.size());
    found.push_back(p);
  }
  // Planting lines: RANSAC over plant pairs (lines run roughly along y), then least squares x = a + b y.
  std::vector<int> left(found.size());
  for (std::size_t i = 0; i < found.size(); ++i) left[i] = static_cast<int>(i);
  struct Fitted {
    double a, b;
    std::vector<int> members;
  };
  std::vector<Fitted> fitted;
  std::mt19937 rng(11);
  while (left.size() >= 5) {
    std::vector<int> best;
    double best_a = 0, best_b = 0;
    std::uniform_int_distribution<std::size_t> pick(0, left.size() - 1);
    for (int iter = 0; iter < 300; ++iter) {
      const auto& p = found[left[pick(rng)]].position;
      const auto& q = found[left[pick(rng)]].position;
      if (std::abs(q.y() - p.y()) < 1.0) continue;
      const double b = (q.x() - p.x()) / (q.y() - p.y());
      if (std::abs(b) > 0.3) continue;
      const double a = p.x() - b * p.y();
      std::vector<int> in;
      for (int i : left) {
        if (std::abs(found[i].position.x() - (a + b * found[i].position.y())) < 0.2) in.push_back(i);
      }
      if (in.size() > best.size()) {
        best = std::move(in);
        best_a = a;
        best_b = b;
      }
    }
    if (best.size() < 5) break;
    // Least squares refit on the inliers.
    double sy = 0, sx = 0, syy = 0, sxy = 0;
    for (int i : best) {
      const auto& p = found[i].position;
      sy += p.y();
      sx += p.x();
      syy += p.y() * p.y();
      sxy += p.x() * p.y();
    }
    const double n = static_cast<double>(best.size()), den = n * syy - sy * sy;
    if (std::abs(den) > 1e-9) {
      best_b = (n * sxy - sx * sy) / den;
      best_a = (sx - best_b * sy) / n;
    }
    fitted.push_back(Fitted{best_a, best_b, best});
    std::vector<int> rest;
    for (int i : left) {
      if (std::find(best.begin(), best.end(), i) == best.end()) rest.push_back(i);
    }
    left = std::move(rest);
  }
  // Lines by mean x ("Line 1" first), sections where consecutive lines are more than 2.5 m apart.
  std::vector<std::pair<double, int>> order;
  for (std::size_t i = 0; i < fitted.size(); ++i) {
    double mx = 0;
    for (int m : fitted[i].members) mx += found[m].position.x();
    order.push_back({mx / static_cast<double>(fitted[i].members.size()), static_cast<int>(i)});
  }
  std::sort(order.begin(), order.end());
  int section = 0;
  for (std::size_t li = 0; li < order.size(); ++li) {
    if (li > 0 && order[li].first - order[li - 1].first > 2.5) ++section;
    const Fitted& f = fitted[order[li].second];
    Line line;
    line.number = static_cast<int>(li) + 1;
    line.section = section;
    line.x = order[li].first;
    line.heading = std::atan2(1.0, f.b);
    // Plants by distance from the line origin O = (mean x, 0).
    std::vector<int> members = f.members;
    std::sort(members.begin(), members.end(), [&](int a, int b) {
      return (found[a].position.head<2>() - Eigen::Vector2d(line.x, 0)).norm() < (found[b].position.head<2>() - Eigen::Vector2d(line.x, 0)).norm();
    });
    for (std::size_t n = 0; n < members.size(); ++n) {
      Plant p = found[members[n]];
      p.number = static_cast<int>(n);
      p.line = line.number;
      // The keyframe beside it: the first privileged keyframe (in teach order) within 0.3 m of the
      // nearest one, so that a place driven twice is addressed by its first pass.
      double best = 1e30;
      for (int k = 0; k < map.privileged; ++k) {
        best = std::min(best, std::hypot(map.keyframes[k].pose.x - p.position.x(), map.keyframes[k].pose.y - p.position.y()));
      }
      for (int k = 0; k < map.privileged && p.keyframe < 0; ++k) {
        if (std::hypot(map.keyframes[k].pose.x - p.position.x(), map.keyframes[k].pose.y - p.position.y()) < best + 0.3) p.keyframe = k;
      }
      line.plants.push_back(static_cast<int>(map.plants.size()));
      map.plants.push_back(p);
    }
    map.lines.push_back(std::move(line));
  }
  map.sections = map.lines.empty() ? 0 : section + 1;
  // Rows: the corridor between two consecutive lines of a section, with the keyframes driven inside it.
  for (std::size_t li = 0; li + 1 < map.lines.size(); ++li) {
    const Line& a = map.lines[li];
    const Line& b = map.lines[li + 1];
    if (a.section != b.section) continue;
    Row r;
    r.number = static_cast<int>(map.rows.size());
    r.left_line = a.number;
    r.right_line = b.number;
    r.section = a.section;
    double y_lo = 1e30, y_hi = -1e30;
    for (const Line* l : {&a, &b}) {
      for (int p : l->plants) {
        y_lo = std::min(y_lo, map.plants[p].position.y());
        y_hi = std::max(y_hi, map.plants[p].position.y());
      }
    }
    for (int k = 0; k < map.privileged; ++k) {
      const auto& pose = map.keyframes[k].pose;
      if (pose.x > a.x + 0.2 && pose.x < b.x - 0.2 && pose.y > y_lo - 0.3 && pose.y < y_hi + 0.3) r.keyframes.push_back(k);
    }
    map.rows.push_back(std::move(r));
  }
  map.text = serialize(map);
}

std::string serialize(const Map& map) {
  std::ostringstream s;
  s << "nodes: ";
  bool first = true;
  auto entry = [&](const std::string& key, const std::string& value) {
    s << (first ? "" : ", ") << '"' << key << "\": \"" << value << '"';
    first = false;
  };
  for (int sec = 0; sec < map.sections; ++sec) {
    std::string rows;
    for (const auto& r : map.rows) {
      if (r.section == sec) rows += (rows.empty() ? "" : ", ") + ("Row " + std::to_string(r.number));
    }
    entry("Section " + std::to_string(sec), rows);
  }
  for (const auto& r : map.rows) entry("Row " + std::to_string(r.number), "Line " + std::to_string(r.left_line) + ", Line " + std::to_string(r.right_line));
  for (const auto& l : map.lines) {
    std::string plants;
    for (int p : l.plants) {
      plants += (plants.empty() ? "" : ", ") + ("Plant " + std::to_string(map.plants[p].number) + " Keyframe " + std::to_string(map.plants[p].keyframe));
    }
    entry("Line " + std::to_string(l.number), plants);
  }
  return s.str();
}

}  // namespace sgflow::vtr
