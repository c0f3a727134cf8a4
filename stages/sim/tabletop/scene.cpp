#include "scene.hpp"

#include <sgflow/text.hpp>

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <random>
#include <regex>
#include <set>
#include <sstream>

namespace sgflow::tabletop {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kContact = 0.015;   // on: bottom within this of the support's top
constexpr double kNextTo = 0.10;     // next_to: largest horizontal gap
constexpr double kUnderReach = 0.30; // under: largest vertical gap
constexpr double kPenetration = 0.003;

}  // namespace

const Kind& Object::info() const {
  const Kind* k = find_kind(kind);
  if (k == nullptr) throw std::logic_error("object '" + name + "' has unknown kind '" + kind + "'");
  return *k;
}

Object make_object(const std::string& kind, const std::string& color) {
  const Kind* k = find_kind(kind);
  if (k == nullptr) throw std::invalid_argument("unknown object class '" + kind + "'");
  Object o;
  o.kind = kind;
  o.color = k->colored ? (color.empty() ? "red" : color) : "";
  o.label = k->colored ? o.color + "_" + kind : kind;
  o.size = k->size;
  return o;
}

SceneError::SceneError(std::vector<std::string> problems)
    : std::runtime_error([&] {
        std::string s;
        for (const auto& p : problems) s += (s.empty() ? "" : "\n") + p;
        return s;
      }()),
      problems_(std::move(problems)) {}

// ---- footprints ------------------------------------------------------------------------------------

std::vector<Eigen::Vector2d> footprint(const Object& o) {
  const double c = std::cos(o.yaw), s = std::sin(o.yaw);
  const double hx = 0.5 * o.size.x(), hy = 0.5 * o.size.y();
  std::vector<Eigen::Vector2d> pts;
  for (const auto& [lx, ly] : {std::pair{-hx, -hy}, std::pair{hx, -hy}, std::pair{hx, hy}, std::pair{-hx, hy}}) {
    pts.emplace_back(o.position.x() + c * lx - s * ly, o.position.y() + s * lx + c * ly);
  }
  return pts;
}

namespace {

double point_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

// Separating-axis test on two convex polygons: the smallest overlap along their edge normals
// (negative: separated by that much along some axis).
double overlap_depth(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double depth = 1e9;
  for (const auto* poly : {&a, &b}) {
    for (std::size_t i = 0; i < poly->size(); ++i) {
      const Eigen::Vector2d e = (*poly)[(i + 1) % poly->size()] - (*poly)[i];
      const Eigen::Vector2d axis = Eigen::Vector2d(-e.y(), e.x()).normalized();
      double amin = 1e9, amax = -1e9, bmin = 1e9, bmax = -1e9;
      for (const auto& p : a) {
        amin = std::min(amin, p.dot(axis));
        amax = std::max(amax, p.dot(axis));
      }
      for (const auto& p : b) {
        bmin = std::min(bmin, p.dot(axis));
        bmax = std::max(bmax, p.dot(axis));
      }
      depth = std::min(depth, std::min(amax, bmax) - std::max(amin, bmin));
    }
  }
  return depth;
}

double z_overlap(const Object& a, const Object& b) { return std::min(a.top(), b.top()) - std::max(a.bottom(), b.bottom()); }

Eigen::Vector3d to_local(const Object& o, const Eigen::Vector3d& p) {
  const double c = std::cos(-o.yaw), s = std::sin(-o.yaw);
  const Eigen::Vector3d d = p - o.position;
  return {c * d.x() - s * d.y(), s * d.x() + c * d.y(), d.z()};
}

Eigen::Vector3d centre(const Object& o) { return o.position + Eigen::Vector3d(0, 0, 0.5 * o.size.z()); }

}  // namespace

double footprint_gap(const Object& a, const Object& b) {
  const auto pa = footprint(a), pb = footprint(b);
  if (overlap_depth(pa, pb) >= 0) return 0.0;
  double gap = 1e9;
  for (std::size_t i = 0; i < 4; ++i) {
    for (std::size_t j = 0; j < 4; ++j) {
      gap = std::min(gap, point_segment(pa[i], pb[j], pb[(j + 1) % 4]));
      gap = std::min(gap, point_segment(pb[i], pa[j], pa[(j + 1) % 4]));
    }
  }
  return gap;
}

bool over_footprint(const Object& o, const Eigen::Vector2d& p, double margin) {
  const Eigen::Vector3d l = to_local(o, {p.x(), p.y(), o.position.z()});
  return std::abs(l.x()) <= 0.5 * o.size.x() - margin && std::abs(l.y()) <= 0.5 * o.size.y() - margin;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> cavity(const Object& o) {
  const Eigen::Vector3d h = 0.5 * o.size;
  switch (o.info().shape) {
    case Shape::kBowl: {
      const double r = 0.84 * h.x() - 0.008;  // the inner radius at the floor (the wall flares out above)
      return {{-r, -r, 0.008}, {r, r, o.size.z()}};
    }
    case Shape::kOpenBox: return {{-h.x() + 0.008, -h.y() + 0.008, 0.008}, {h.x() - 0.008, h.y() - 0.008, o.size.z()}};
    case Shape::kMicrowave: return {{-h.x(), -h.y() + 0.02, 0.02}, {h.x() - 0.02, h.y() - 0.12, o.size.z() - 0.02}};
    default: return {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  }
}

bool inside_cavity(const Object& container, const Eigen::Vector3d& p) {
  if (!container.info().container) return false;
  const auto [lo, hi] = cavity(container);
  const Eigen::Vector3d l = to_local(container, p);
  if (l.z() < lo.z() - 1e-3 || l.z() > hi.z() + 0.02) return false;
  if (container.info().shape == Shape::kBowl) return std::hypot(l.x(), l.y()) <= hi.x();
  return l.x() >= lo.x() && l.x() <= hi.x() && l.y() >= lo.y() && l.y() <= hi.y();
}

// ---- relations ---------------------------------------------------------------------------------------

namespace {

bool is_on(const Object& a, const Object& b) {
  if (!b.info().support || &a == &b) return false;
  if (std::abs(a.bottom() - b.top()) > kContact) return false;
  return over_footprint(b, a.position.head<2>());
}

bool is_in(const Object& a, const Object& b) { return &a != &b && inside_cavity(b, centre(a)); }

const Object* container_of(const Object& a, const std::vector<Object>& all) {
  for (const auto& b : all) {
    if (is_in(a, b)) return &b;
  }
  return nullptr;
}

bool is_under(const Object& a, const Object& b, const Object* a_in, const Object* b_in) {
  if (&a == &b) return false;
  if (b.bottom() < a.top() - kContact || b.bottom() > a.top() + kUnderReach) return false;
  if (overlap_depth(footprint(a), footprint(b)) <= 0.005) return false;
  if (a_in != nullptr && a_in != b_in && a_in != &b) return false;  // A enclosed, B outside
  if (b_in == &a) return false;                                       // B inside A: in, not under
  return true;
}

}  // namespace

std::vector<Relation> relations(const std::vector<Object>& objects) {
  std::vector<Relation> out;
  std::vector<const Object*> inside(objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) inside[i] = container_of(objects[i], objects);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    for (std::size_t j = 0; j < objects.size(); ++j) {
      if (i == j) continue;
      const Object& a = objects[i];
      const Object& b = objects[j];
      if (inside[i] == &b) out.push_back({a.name, "in", b.name});
      else if (is_on(a, b)) out.push_back({a.name, "on", b.name});
      if (is_under(a, b, inside[i], inside[j])) out.push_back({a.name, "under", b.name});
    }
  }
  // next_to: symmetric, only between objects with no vertical or containment relation, in the same enclosure.
  std::set<std::pair<std::string, std::string>> related;
  for (const auto& r : out) {
    related.insert({r.subject, r.object});
    related.insert({r.object, r.subject});
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    for (std::size_t j = 0; j < objects.size(); ++j) {
      if (i == j || inside[i] != inside[j] || related.count({objects[i].name, objects[j].name}) != 0) continue;
      if (z_overlap(objects[i], objects[j]) <= 0.005) continue;
      if (footprint_gap(objects[i], objects[j]) <= kNextTo) out.push_back({objects[i].name, "next_to", objects[j].name});
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::string> check_layout(const Table& table, const std::vector<Object>& objects) {
  std::vector<std::string> problems;
  const Eigen::Vector2d lo = table.center - 0.5 * table.size, hi = table.center + 0.5 * table.size;
  std::vector<const Object*> inside(objects.size());
  for (std::size_t i = 0; i < objects.size(); ++i) inside[i] = container_of(objects[i], objects);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    for (const auto& p : footprint(o)) {
      if (p.x() < lo.x() - 1e-6 || p.x() > hi.x() + 1e-6 || p.y() < lo.y() - 1e-6 || p.y() > hi.y() + 1e-6) {
        problems.push_back(o.name + " is off the table (a corner at x=" + std::to_string(p.x()).substr(0, 5) +
                           ", y=" + std::to_string(p.y()).substr(0, 5) + " lies outside it)");
        break;
      }
    }
    const bool on_table = std::abs(o.bottom()) <= kContact;
    bool supported = on_table || inside[i] != nullptr;
    for (const auto& b : objects) supported = supported || is_on(o, b);
    if (!supported) problems.push_back(o.name + " is floating: it rests on nothing (bottom at z=" + std::to_string(o.bottom()).substr(0, 5) + ")");
    for (std::size_t j = i + 1; j < objects.size(); ++j) {
      const Object& b = objects[j];
      if (inside[i] == &b || inside[j] == &o) continue;  // contents and their container
      if (z_overlap(o, b) <= kPenetration) continue;
      if (overlap_depth(footprint(o), footprint(b)) > kPenetration) problems.push_back(o.name + " overlaps " + b.name);
    }
  }
  return problems;
}

// ---- scene files -----------------------------------------------------------------------------------

namespace {

class Parser {
 public:
  explicit Parser(std::string file) : file_(std::move(file)) {}

  Scene parse(const std::string& text) {
    try {
      return parse_unguarded(text);
    } catch (const YAML::Exception& e) {
      // The net under the kind checks below: a structure they did not foresee is still a positioned error.
      if (e.mark.is_null()) problems_.push_back(file_ + ":" + std::to_string(context_line_) + ":1: unexpected YAML structure (" + e.msg + ")");
      else error(e.mark, "unexpected YAML structure (" + e.msg + ")");
      throw SceneError(problems_);
    }
  }

 private:
  Scene parse_unguarded(const std::string& text) {
    Scene scene;
    scene.file = file_;
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::ParserException& e) {
      error(e.mark, "YAML syntax: " + e.msg);
      throw SceneError(problems_);
    }
    if (!root.IsMap()) {
      problems_.push_back(file_ + ":1:1: a scene file is a mapping with `objects:` (and optional table, camera, single_view, task)");
      throw SceneError(problems_);
    }
    keys(root, {"world", "name", "table", "objects", "camera", "single_view", "task", "randomize"}, "scene");
    if (root["world"]) {
      const std::string w = scalar_text(root["world"], "world");
      if (w != "tabletop") error(root["world"].Mark(), "this is the tabletop world's loader; world '" + w + "' is not tabletop");
    }
    scene.name = root["name"] ? scalar_text(root["name"], "name") : stem(file_);
    if (const auto t = root["table"]) parse_table(t, scene.table);
    if (!root["objects"] || !root["objects"].IsSequence() || root["objects"].size() == 0) {
      error(root.Mark(), "the scene has no `objects:` list");
    } else {
      for (const auto& n : root["objects"]) {
        if (auto o = parse_object(n, scene.objects)) scene.objects.push_back(*o);
      }
    }
    if (const auto c = root["camera"]) parse_camera(c, scene.camera);
    else scene.camera.look_at = {scene.table.center.x(), scene.table.center.y(), 0.05};
    if (const auto s = root["single_view"]) parse_single(s, scene);
    if (const auto t = root["task"]) parse_task(t, scene);
    if (const auto r = root["randomize"]; r && keys(r, {"fixed"}, "randomize")) {
      if (r["fixed"] && list(r["fixed"], "randomize.fixed")) {
        for (const auto& f : r["fixed"]) {
          const std::string n = scalar_text(f, "randomize.fixed entry");
          if (!has_object(scene.objects, n)) error(f.Mark(), "randomize.fixed: unknown object '" + n + "'" + did_you_mean(n, names(scene.objects)));
          scene.fixed.push_back(n);
        }
      }
    }
    if (problems_.empty()) {
      check_objects(scene.table, scene.objects, "");
      std::vector<Object> with_occluders = scene.objects;
      for (const auto& o : scene.single_view.occluders) with_occluders.push_back(o);
      if (!scene.single_view.occluders.empty()) check_objects(scene.table, with_occluders, " (with the single-view occluders)");
      check_views(scene);
    }
    if (!problems_.empty()) throw SceneError(problems_);
    return scene;
  }

  static std::string stem(const std::string& f) {
    const auto slash = f.find_last_of('/');
    std::string base = slash == std::string::npos ? f : f.substr(slash + 1);
    const auto dot = base.find_last_of('.');
    return dot == std::string::npos ? base : base.substr(0, dot);
  }

  void error(const YAML::Mark& m, const std::string& message) {
    problems_.push_back(file_ + ":" + std::to_string(m.line + 1) + ":" + std::to_string(m.column + 1) + ": " + message);
  }

  // False (and an error) when `map` is not a mapping: the caller then reads nothing from it.
  bool keys(const YAML::Node& map, const std::vector<std::string>& allowed, const std::string& where) {
    if (!map.IsMap()) {
      error(map.Mark(), where + " must be a mapping");
      return false;
    }
    context_line_ = static_cast<int>(map.Mark().line) + 1;
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>("");
      if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
        error(kv.first.Mark(), "unknown key '" + k + "' in " + where + did_you_mean(k, allowed));
      }
    }
    return true;
  }

  // A scalar's text; an error (and "") for a mapping, a list or a null.
  std::string scalar_text(const YAML::Node& n, const std::string& what) {
    if (n.IsScalar()) return n.Scalar();
    error(n.Mark(), what + " must be a single value, not " + (n.IsMap() ? "a mapping" : n.IsSequence() ? "a list" : "empty"));
    return "";
  }

  // False (and an error) when `n` is not a list.
  bool list(const YAML::Node& n, const std::string& what) {
    if (n.IsSequence()) return true;
    error(n.Mark(), what + " must be a list");
    return false;
  }

  std::optional<double> number(const YAML::Node& n, const std::string& what) {
    try {
      return n.as<double>();
    } catch (const YAML::Exception&) {
      error(n.Mark(), what + " must be a number");
      return std::nullopt;
    }
  }

  std::optional<Eigen::VectorXd> vec(const YAML::Node& n, const std::string& what, std::size_t min_len, std::size_t max_len) {
    if (!n.IsSequence() || n.size() < min_len || n.size() > max_len) {
      error(n.Mark(), what + " must be a list of " + std::to_string(min_len) + (min_len == max_len ? "" : " or " + std::to_string(max_len)) +
                          " numbers");
      return std::nullopt;
    }
    Eigen::VectorXd v(static_cast<Eigen::Index>(n.size()));
    for (std::size_t i = 0; i < n.size(); ++i) {
      const auto x = number(n[i], what);
      if (!x) return std::nullopt;
      v[static_cast<Eigen::Index>(i)] = *x;
    }
    return v;
  }

  static std::vector<std::string> names(const std::vector<Object>& objects) {
    std::vector<std::string> out;
    for (const auto& o : objects) out.push_back(o.name);
    return out;
  }
  static bool has_object(const std::vector<Object>& objects, const std::string& n) {
    return std::any_of(objects.begin(), objects.end(), [&](const Object& o) { return o.name == n; });
  }

  void parse_table(const YAML::Node& t, Table& table) {
    if (!keys(t, {"center", "size", "height"}, "table")) return;
    if (t["center"]) {
      if (auto v = vec(t["center"], "table.center", 2, 2)) table.center = v->head<2>();
    }
    if (t["size"]) {
      if (auto v = vec(t["size"], "table.size", 2, 2)) {
        if ((*v)[0] < 0.2 || (*v)[1] < 0.2) error(t["size"].Mark(), "table.size must be at least 0.2 m each way");
        else table.size = v->head<2>();
      }
    }
    if (t["height"]) {
      if (auto h = number(t["height"], "table.height")) table.height = *h;
    }
  }

  std::optional<Object> parse_object(const YAML::Node& n, const std::vector<Object>& before, const std::string& where = "object") {
    if (!n.IsMap()) {
      error(n.Mark(), where + " must be a mapping with at least `class:`");
      return std::nullopt;
    }
    keys(n, {"name", "class", "color", "at", "on", "in", "yaw_deg", "door"}, where);
    if (!n["class"]) {
      error(n.Mark(), where + " has no `class:`");
      return std::nullopt;
    }
    const std::string kind = scalar_text(n["class"], where + " class");
    const Kind* k = find_kind(kind);
    if (k == nullptr) {
      std::vector<std::string> known;
      for (const auto& c : catalog()) known.push_back(c.name);
      std::string list;
      for (const auto& c : known) list += (list.empty() ? "" : ", ") + c;
      error(n["class"].Mark(), "unknown class '" + kind + "'" + did_you_mean(kind, known) + " (known: " + list + ")");
      return std::nullopt;
    }
    std::string color;
    if (n["color"]) {
      color = scalar_text(n["color"], "color");
      if (!k->colored) {
        error(n["color"].Mark(), "class '" + kind + "' has its own colour; `color:` applies to block, cylinder and ball");
        return std::nullopt;
      }
      std::vector<std::string> known;
      for (const auto& [c, rgb] : palette()) known.push_back(c);
      if (std::find(known.begin(), known.end(), color) == known.end()) {
        error(n["color"].Mark(), "unknown color '" + color + "'" + did_you_mean(color, known));
        return std::nullopt;
      }
    }
    Object o = make_object(kind, color);
    o.line = static_cast<int>(n.Mark().line) + 1;
    if (n["name"]) {
      o.name = scalar_text(n["name"], "name");
      if (!std::regex_match(o.name, std::regex("^" + o.label + "_[0-9]+$"))) {
        error(n["name"].Mark(), "name '" + o.name + "' must be " + o.label + "_N (class_instance, as plans and scene graphs name objects)");
        return std::nullopt;
      }
    } else {
      int k_index = 1;
      while (has_object(before, o.label + "_" + std::to_string(k_index)) || used_names_.count(o.label + "_" + std::to_string(k_index)) != 0) {
        ++k_index;
      }
      o.name = o.label + "_" + std::to_string(k_index);
    }
    if (has_object(before, o.name) || used_names_.count(o.name) != 0) {
      error(n["name"] ? n["name"].Mark() : n.Mark(), "duplicate object name '" + o.name + "'");
      return std::nullopt;
    }
    used_names_.insert(o.name);
    if (n["yaw_deg"]) {
      if (auto y = number(n["yaw_deg"], "yaw_deg")) o.yaw = *y * kDeg;
    }
    if (n["door"]) {
      const std::string d = scalar_text(n["door"], "door");
      if (k->shape != Shape::kMicrowave) error(n["door"].Mark(), "only a microwave has a door");
      else if (d == "open") o.door = 90 * kDeg;
      else if (d == "closed") o.door = 0;
      else error(n["door"].Mark(), "door must be open or closed, not '" + d + "'");
    }
    const int placements = (n["on"] ? 1 : 0) + (n["in"] ? 1 : 0);
    if (placements > 1) error(n.Mark(), "an object is either `on:` or `in:` another, not both");
    std::optional<Eigen::VectorXd> at;
    if (n["at"]) at = vec(n["at"], "at", 2, 3);
    if (!n["at"] && placements == 0) {
      error(n.Mark(), o.name + " has no position: give `at: [x, y]` (metres, base frame) or `on:`/`in:` another object");
      return std::nullopt;
    }
    if (n["at"] && !at) return std::nullopt;
    if (at) {
      o.position.x() = (*at)[0];
      o.position.y() = (*at)[1];
      o.position.z() = at->size() == 3 ? (*at)[2] : 0.0;
    }
    for (const char* rel : {"on", "in"}) {
      if (!n[rel]) continue;
      const std::string target = scalar_text(n[rel], rel);
      const Object* t = nullptr;
      for (const auto& b : before) {
        if (b.name == target) t = &b;
      }
      if (t == nullptr) {
        error(n[rel].Mark(), std::string(rel) + ": unknown object '" + target + "' (objects must be defined before they are referenced)" +
                                 did_you_mean(target, names(before)));
        return std::nullopt;
      }
      if (std::string(rel) == "on") {
        if (!t->info().support) {
          error(n[rel].Mark(), "cannot put " + o.name + " on " + target + ": a " + t->kind + " has no flat top");
          return std::nullopt;
        }
        if (!at) o.position.head<2>() = t->position.head<2>();
        o.position.z() = t->top();
      } else {
        if (!t->info().container) {
          error(n[rel].Mark(), "cannot put " + o.name + " in " + target + ": a " + t->kind + " is not a container");
          return std::nullopt;
        }
        const auto [lo, hi] = cavity(*t);
        const Eigen::Vector3d mid = 0.5 * (lo + hi);
        if (!at) {
          const double c = std::cos(t->yaw), s = std::sin(t->yaw);
          o.position.x() = t->position.x() + c * mid.x() - s * mid.y();
          o.position.y() = t->position.y() + s * mid.x() + c * mid.y();
        }
        o.position.z() = t->position.z() + lo.z();
        if (o.size.x() > hi.x() - lo.x() || o.size.y() > hi.y() - lo.y() || o.size.z() > (hi.z() - lo.z()) + 0.03) {
          error(n[rel].Mark(), o.name + " does not fit in " + target);
          return std::nullopt;
        }
      }
    }
    return o;
  }

  void parse_camera(const YAML::Node& c, CameraPath& cam) {
    if (!keys(c, {"views", "radius", "height", "azimuth_deg", "look_at"}, "camera")) return;
    cam.line = static_cast<int>(c.Mark().line) + 1;
    if (c["views"]) {
      const auto v = number(c["views"], "camera.views");
      if (v && (*v < 1 || *v > 360 || *v != std::floor(*v))) error(c["views"].Mark(), "camera.views must be a whole number from 1 to 360");
      else if (v) cam.views = static_cast<int>(*v);
    }
    if (c["radius"]) {
      const auto r = number(c["radius"], "camera.radius");
      if (r && *r <= 0.05) error(c["radius"].Mark(), "camera.radius must be more than 0.05 m");
      else if (r) cam.radius = *r;
    }
    if (c["height"]) {
      if (auto h = number(c["height"], "camera.height")) cam.height = *h;
    }
    if (c["azimuth_deg"]) {
      if (auto a = vec(c["azimuth_deg"], "camera.azimuth_deg", 2, 2)) {
        cam.azimuth_from = (*a)[0];
        cam.azimuth_to = (*a)[1];
      }
    }
    if (c["look_at"]) {
      if (auto v = vec(c["look_at"], "camera.look_at", 3, 3)) cam.look_at = *v;
    }
  }

  void parse_single(const YAML::Node& s, Scene& scene) {
    if (!keys(s, {"eye", "look_at", "occluders"}, "single_view")) return;
    scene.single_view.line = static_cast<int>(s.Mark().line) + 1;
    has_single_ = true;
    if (s["eye"]) {
      if (auto v = vec(s["eye"], "single_view.eye", 3, 3)) scene.single_view.eye = *v;
    }
    if (s["look_at"]) {
      if (auto v = vec(s["look_at"], "single_view.look_at", 3, 3)) scene.single_view.look_at = *v;
    }
    if (s["occluders"] && list(s["occluders"], "single_view.occluders")) {
      std::vector<Object> all = scene.objects;
      for (const auto& n : s["occluders"]) {
        if (auto o = parse_object(n, all, "occluder")) {
          all.push_back(*o);
          scene.single_view.occluders.push_back(*o);
        }
      }
    }
  }

  void parse_task(const YAML::Node& t, Scene& scene) {
    if (!keys(t, {"id", "title", "instructions", "goal"}, "task")) return;
    scene.task.id = t["id"] ? scalar_text(t["id"], "task.id") : scene.name;
    scene.task.title = t["title"] ? scalar_text(t["title"], "task.title") : "";
    if (!t["instructions"] || !t["instructions"].IsSequence() || t["instructions"].size() == 0) {
      error(t.Mark(), "task needs `instructions:`, a list of phrasings");
    } else {
      for (const auto& i : t["instructions"]) scene.task.instructions.push_back(scalar_text(i, "an instruction"));
    }
    if (!t["goal"] || !t["goal"].IsSequence() || t["goal"].size() == 0) {
      error(t.Mark(), "task needs `goal:`, a list of [subject, relation, object]");
      return;
    }
    const std::vector<std::string> rels{"on", "in", "under", "next_to"};
    for (const auto& g : t["goal"]) {
      if (!g.IsSequence() || g.size() != 3) {
        error(g.Mark(), "a goal relation is [subject, relation, object]");
        continue;
      }
      Relation r{scalar_text(g[0], "a goal's subject"), scalar_text(g[1], "a goal's relation"), scalar_text(g[2], "a goal's object")};
      if (std::find(rels.begin(), rels.end(), r.relation) == rels.end()) {
        error(g[1].Mark(), "unknown relation '" + r.relation + "'" + did_you_mean(r.relation, rels) + " (on, in, under, next_to)");
      }
      for (int k : {0, 2}) {
        const std::string n = g[k].Scalar();
        if (!has_object(scene.objects, n)) error(g[k].Mark(), "goal names unknown object '" + n + "'" + did_you_mean(n, names(scene.objects)));
      }
      scene.task.goal.push_back(r);
    }
  }

  void check_objects(const Table& table, const std::vector<Object>& objects, const std::string& suffix) {
    for (const auto& p : check_layout(table, objects)) {
      // Name the line of the first object the sentence mentions.
      int line = 0;
      for (const auto& o : objects) {
        if (p.rfind(o.name + " ", 0) == 0) line = o.line;
      }
      problems_.push_back(file_ + ":" + std::to_string(line) + ":1: " + p + suffix);
    }
  }

  void check_views(const Scene& scene) {
    auto sees_any = [&](const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
      const Eigen::Vector3d z = (target - eye).normalized();
      Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
      if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitY());
      x.normalize();
      const Eigen::Vector3d y = z.cross(x);
      const double tan_h = std::tan(30.0 * kDeg), tan_v = tan_h * 0.75;
      for (const auto& o : scene.objects) {
        const Eigen::Vector3d d = centre(o) - eye;
        const double zc = d.dot(z);
        if (zc > 0.05 && std::abs(d.dot(x)) / zc < tan_h && std::abs(d.dot(y)) / zc < tan_v) return true;
      }
      return false;
    };
    bool any = false;
    for (int v = 0; v < scene.camera.views && !any; ++v) any = sees_any(view_eye(scene.camera, v), scene.camera.look_at);
    if (!any) {
      problems_.push_back(file_ + ":" + std::to_string(scene.camera.line) + ":1: the camera path sees none of the objects in any of its " +
                          std::to_string(scene.camera.views) + " views (check camera.look_at, radius, height and azimuth_deg)");
    }
    if (has_single_ && !sees_any(scene.single_view.eye, scene.single_view.look_at)) {
      problems_.push_back(file_ + ":" + std::to_string(scene.single_view.line) + ":1: the single-view camera sees none of the objects");
    }
  }

 public:
  static Eigen::Vector3d view_eye(const CameraPath& cam, int v) {
    const double t = cam.views == 1 ? 0.5 : static_cast<double>(v) / (cam.views - 1);
    const double az = (cam.azimuth_from + t * (cam.azimuth_to - cam.azimuth_from)) * kDeg;
    return {cam.look_at.x() - cam.radius * std::cos(az), cam.look_at.y() - cam.radius * std::sin(az), cam.height};
  }

 private:
  std::string file_;
  std::vector<std::string> problems_;
  std::set<std::string> used_names_;
  bool has_single_ = false;
  int context_line_ = 1;  // the mapping being read, for an error without a mark
};

}  // namespace

Scene parse_scene(const std::string& yaml, const std::string& file_name) { return Parser(file_name).parse(yaml); }

Scene load_scene(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw SceneError({path + ": cannot open the scene file"});
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_scene(ss.str(), path);
}

Eigen::Vector3d camera_eye(const CameraPath& cam, int view) { return Parser::view_eye(cam, view); }

// ---- random configurations -----------------------------------------------------------------------------

std::vector<Object> random_configuration(const Scene& scene, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Object> objects = scene.objects;
  // Who rests on or in whom, so that a stack or a filled bowl moves as one.
  std::vector<int> base(objects.size(), -1);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    for (std::size_t j = 0; j < objects.size(); ++j) {
      if (i != j && (is_on(objects[i], objects[j]) || is_in(objects[i], objects[j]))) base[i] = static_cast<int>(j);
    }
  }
  auto root = [&](std::size_t i) {
    std::size_t r = i;
    for (int guard = 0; base[r] >= 0 && guard < 64; ++guard) r = static_cast<std::size_t>(base[r]);
    return r;
  };
  std::vector<std::size_t> movers;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const bool fixed = std::find(scene.fixed.begin(), scene.fixed.end(), objects[i].name) != scene.fixed.end();
    if (base[i] < 0 && objects[i].info().movable && !fixed) movers.push_back(i);
  }
  const Eigen::Vector2d lo = scene.table.center - 0.5 * scene.table.size, hi = scene.table.center + 0.5 * scene.table.size;
  std::vector<bool> placed(objects.size(), true);
  for (auto i : movers) placed[i] = false;
  for (auto i : movers) {
    bool ok = false;
    const Object original = objects[i];
    for (int attempt = 0; attempt < 2000 && !ok; ++attempt) {
      const double margin = 0.5 * original.size.head<2>().norm() + 0.03;
      const Eigen::Vector2d p(std::uniform_real_distribution<double>(lo.x() + margin, hi.x() - margin)(rng),
                              std::uniform_real_distribution<double>(std::max(lo.y() + margin, -0.42), std::min(hi.y() - margin, 0.42))(rng));
      const double yaw = std::uniform_real_distribution<double>(-std::numbers::pi, std::numbers::pi)(rng);
      const Eigen::Vector2d delta = p - original.position.head<2>();
      const double dyaw = yaw - original.yaw;
      const double c = std::cos(dyaw), s = std::sin(dyaw);
      std::vector<Object> trial = objects;
      for (std::size_t k = 0; k < objects.size(); ++k) {
        if (root(k) != i) continue;
        const Eigen::Vector2d rel = objects[k].position.head<2>() - original.position.head<2>();
        trial[k].position.head<2>() = original.position.head<2>() + delta + Eigen::Vector2d(c * rel.x() - s * rel.y(), s * rel.x() + c * rel.y());
        trial[k].yaw = objects[k].yaw + dyaw;
      }
      ok = true;
      for (std::size_t k = 0; k < objects.size() && ok; ++k) {
        if (k == i || root(k) == i || !placed[root(k)]) continue;
        if (root(k) != k) continue;  // stacked objects are checked through their base
        double gap = footprint_gap(trial[i], trial[k]);
        if (trial[k].info().shape == Shape::kMicrowave || trial[i].info().shape == Shape::kMicrowave) {
          // Keep the microwave's door swing free.
          const Object& mw = trial[k].info().shape == Shape::kMicrowave ? trial[k] : trial[i];
          const Object& other = &mw == &trial[k] ? trial[i] : trial[k];
          Object swing = mw;
          swing.size = {0.3, mw.size.y(), mw.size.z()};
          const double cs = std::cos(mw.yaw), sn = std::sin(mw.yaw);
          swing.position.x() = mw.position.x() - cs * (0.5 * mw.size.x() + 0.15);
          swing.position.y() = mw.position.y() - sn * (0.5 * mw.size.x() + 0.15);
          gap = std::min(gap, footprint_gap(swing, other));
        }
        ok = gap >= 0.02;
      }
      if (ok) ok = check_layout(scene.table, trial).empty();
      if (ok) objects = trial;
    }
    if (!ok) throw std::runtime_error("random_configuration: no collision-free place found for " + original.name + " on the table");
    placed[i] = true;
  }
  return objects;
}

}  // namespace sgflow::tabletop
