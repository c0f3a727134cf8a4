#include "convert.hpp"

#include <sstream>
#include <stdexcept>

namespace sgflow::vtr {

msg::Pose2 to_msg(const Pose2& p) { return msg::Pose2{p.x, p.y, p.theta}; }
Pose2 from_msg(const msg::Pose2& p) { return Pose2{p.x, p.y, p.theta}; }

std::string world_name(const FarmOptions& o) {
  std::ostringstream s;
  s << "farm seed=" << o.seed << " lines=";
  for (std::size_t i = 0; i < o.lines_per_section.size(); ++i) s << (i ? "," : "") << o.lines_per_section[i];
  s << " spacing=" << o.line_spacing << " length=" << o.line_length;
  return s.str();
}

msg::FarmSceneGraph to_msg(const Map& map, const std::string& world) {
  msg::FarmSceneGraph g;
  for (const auto& k : map.keyframes) {
    msg::Keyframe m;
    m.id = static_cast<std::uint32_t>(k.id);
    m.experience = static_cast<std::uint32_t>(k.experience);
    m.vertex = static_cast<std::uint32_t>(k.vertex);
    m.in_vertex = to_msg(k.in_vertex);
    m.pose = to_msg(k.pose);
    m.odometry = to_msg(k.odometry);
    m.condition = condition_name(k.condition);
    m.descriptors = k.features.descriptors;
    m.keypoints = k.features.keypoints;
    m.points = k.features.points;
    m.image = k.image;
    g.robot.vertices.push_back(std::move(m));
    g.truth.push_back(to_msg(k.truth));
  }
  for (const auto& v : map.spatial) {
    g.spatial.push_back(msg::SpatialVertex{msg::Vector3{v.position.x(), v.position.y(), v.position.z()}, static_cast<std::uint32_t>(v.keyframe),
                                           static_cast<std::uint32_t>(v.points)});
  }
  for (const auto& c : map.constraints) {
    g.robot.edges.push_back(msg::PoseGraphEdge{static_cast<std::uint32_t>(c.from), static_cast<std::uint32_t>(c.to), to_msg(c.relative), c.info_xy,
                                               c.info_theta, c.loop_closure});
  }
  for (const auto& p : map.plants) {
    g.plants.push_back(msg::FarmPlant{static_cast<std::uint32_t>(p.number), static_cast<std::uint32_t>(p.line), static_cast<std::uint32_t>(p.keyframe),
                                      msg::Vector3{p.position.x(), p.position.y(), p.position.z()}, static_cast<std::uint32_t>(p.observations)});
  }
  for (const auto& l : map.lines) g.lines.push_back(msg::FarmLine{static_cast<std::uint32_t>(l.number), l.x, l.heading, static_cast<std::uint32_t>(l.section)});
  for (const auto& r : map.rows) {
    msg::FarmRow m{static_cast<std::uint32_t>(r.number), static_cast<std::uint32_t>(r.left_line), static_cast<std::uint32_t>(r.right_line),
                   static_cast<std::uint32_t>(r.section), {}};
    for (int k : r.keyframes) m.keyframes.push_back(static_cast<std::uint32_t>(k));
    g.rows.push_back(std::move(m));
  }
  g.sections = static_cast<std::uint32_t>(map.sections);
  g.text = map.text;
  g.world = world;
  for (const auto& p : map.truth_path) g.truth_path.push_back(to_msg(p));
  return g;
}

Map from_msg(const msg::FarmSceneGraph& g) {
  Map map;
  const auto n = g.robot.vertices.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& m = g.robot.vertices[i];
    if (m.id != i) throw std::invalid_argument("keyframe " + std::to_string(i) + " of the scene graph has id " + std::to_string(m.id));
    if (m.descriptors.size() != 32 * (m.keypoints.size() / 2) || m.points.size() != 3 * (m.keypoints.size() / 2)) {
      throw std::invalid_argument("keyframe " + std::to_string(i) + " has " + std::to_string(m.descriptors.size()) + " descriptor bytes for " +
                                  std::to_string(m.keypoints.size() / 2) + " keypoints");
    }
    KeyframeData k;
    k.id = static_cast<int>(m.id);
    k.experience = static_cast<int>(m.experience);
    k.vertex = static_cast<int>(m.vertex);
    k.in_vertex = from_msg(m.in_vertex);
    k.pose = from_msg(m.pose);
    k.odometry = from_msg(m.odometry);
    k.condition = parse_condition(m.condition);
    k.features.descriptors = m.descriptors;
    k.features.keypoints = m.keypoints;
    k.features.points = m.points;
    k.image = m.image;
    if (i < g.truth.size()) k.truth = from_msg(g.truth[i]);
    if (k.experience == 0) ++map.privileged;
    map.experiences = std::max(map.experiences, k.experience + 1);
    map.keyframes.push_back(std::move(k));
  }
  for (const auto& k : map.keyframes) {
    if (k.vertex < 0 || k.vertex >= map.privileged) {
      throw std::invalid_argument("keyframe " + std::to_string(k.id) + " is localized against vertex " + std::to_string(k.vertex) +
                                  ", which is not a privileged keyframe (0 to " + std::to_string(map.privileged - 1) + ")");
    }
  }
  for (const auto& e : g.robot.edges) {
    if (e.from >= n || e.to >= n) {
      throw std::invalid_argument("pose graph edge " + std::to_string(e.from) + " -> " + std::to_string(e.to) + " names a keyframe that is not there");
    }
    map.constraints.push_back(Constraint{static_cast<int>(e.from), static_cast<int>(e.to), from_msg(e.relative), e.information_xy, e.information_theta,
                                         e.loop_closure});
    if (e.loop_closure) ++map.loop_closures;
  }
  for (const auto& v : g.spatial) {
    if (v.keyframe >= n) throw std::invalid_argument("a spatial vertex is joined to keyframe " + std::to_string(v.keyframe) + ", which is not there");
    map.spatial.push_back(SpatialVertex{Eigen::Vector3d(v.position.x, v.position.y, v.position.z), static_cast<int>(v.keyframe), static_cast<int>(v.points)});
  }
  for (const auto& l : g.lines) map.lines.push_back(Line{static_cast<int>(l.number), static_cast<int>(l.section), l.x, l.heading, {}});
  for (const auto& p : g.plants) {
    if (p.keyframe >= n) throw std::invalid_argument("Plant " + std::to_string(p.number) + " of Line " + std::to_string(p.line) + " names keyframe " + std::to_string(p.keyframe) + ", which is not there");
    Plant q;
    q.number = static_cast<int>(p.number);
    q.line = static_cast<int>(p.line);
    q.keyframe = static_cast<int>(p.keyframe);
    q.observations = static_cast<int>(p.observations);
    q.position = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
    Line* line = nullptr;
    for (auto& l : map.lines) {
      if (l.number == q.line) line = &l;
    }
    if (line == nullptr) throw std::invalid_argument("Plant " + std::to_string(p.number) + " is in Line " + std::to_string(p.line) + ", which the graph does not have");
    if (static_cast<int>(line->plants.size()) != q.number) {
      throw std::invalid_argument("the plants of Line " + std::to_string(p.line) + " are not numbered 0, 1, 2, ... in order");
    }
    line->plants.push_back(static_cast<int>(map.plants.size()));
    map.plants.push_back(q);
  }
  for (const auto& r : g.rows) {
    Row row{static_cast<int>(r.number), static_cast<int>(r.left_line), static_cast<int>(r.right_line), static_cast<int>(r.section), {}};
    for (auto k : r.keyframes) {
      if (k >= n) throw std::invalid_argument("Row " + std::to_string(r.number) + " names keyframe " + std::to_string(k) + ", which is not there");
      row.keyframes.push_back(static_cast<int>(k));
    }
    map.rows.push_back(std::move(row));
  }
  map.sections = static_cast<int>(g.sections);
  map.text = g.text;
  for (const auto& p : g.truth_path) map.truth_path.push_back(from_msg(p));
  return map;
}

}  // namespace sgflow::vtr
