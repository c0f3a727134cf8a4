// The tabletop world's scene description: the object catalog, scene files (YAML under examples/scenes/),
// the geometric relations on / in / under / next_to, and the seeded random-configuration generator.
#pragma once

#include "catalog.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace sgflow::tabletop {

/// An object of the scene in its current state.
struct Object {
  std::string name;     // instance name: label_k (red_block_1, kiwi_2)
  std::string label;    // the class a detector reports: color_kind for colored kinds, else the kind
  std::string kind;
  std::string color;    // palette colour name, or "" for kinds with their own colour
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // bottom centre, base frame
  double yaw = 0;       // rotation about z, radians
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  double door = 0;      // microwave door opening angle, radians (0: closed)
  int line = 0;         // where the scene file defines it (1-based; 0: generated)

  [[nodiscard]] const Kind& info() const;
  [[nodiscard]] double bottom() const { return position.z(); }
  [[nodiscard]] double top() const { return position.z() + size.z(); }
  [[nodiscard]] bool door_open() const { return door > 1.2; }  // wide enough to pass an object (about 70 deg)
};

struct Relation {
  std::string subject, relation, object;
  bool operator==(const Relation&) const = default;
  auto operator<=>(const Relation&) const = default;
};

/// The table: its top is the plane z = 0 of the base frame.
struct Table {
  Eigen::Vector2d center{0.55, 0.0};
  Eigen::Vector2d size{0.8, 1.2};  // along x (away from the robot) and y
  double height = 0.75;            // floor at z = -height
};

/// The end-effector camera's sweep around the table (multi-view), or the fixed camera of the harsh
/// single-view setting.
struct CameraPath {
  int views = 8;
  double radius = 0.62;            // horizontal distance from look_at
  double height = 0.55;            // above the table top
  double azimuth_from = -70, azimuth_to = 70;  // degrees; 0 looks from the robot along +x
  Eigen::Vector3d look_at{0.55, 0.0, 0.05};
  int line = 0;
};

struct SingleView {
  Eigen::Vector3d eye{0.05, 0.0, 0.30};
  Eigen::Vector3d look_at{0.55, 0.0, 0.05};
  std::vector<Object> occluders;   // added to the world in single-view mode only
  int line = 0;
};

struct Task {
  std::string id;
  std::string title;
  std::vector<std::string> instructions;  // phrasings of one instruction
  std::vector<Relation> goal;             // R*
};

struct Scene {
  std::string file;
  std::string name;
  Table table;
  std::vector<Object> objects;
  CameraPath camera;
  SingleView single_view;
  Task task;
  std::vector<std::string> fixed;         // objects the random-configuration generator leaves in place
};

/// Everything wrong with a scene file, one "FILE:LINE:COL: message" per line.
class SceneError : public std::runtime_error {
 public:
  explicit SceneError(std::vector<std::string> problems);
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

Scene load_scene(const std::string& path);
/// The eye position of view `view` of the sweep (it looks at camera.look_at).
Eigen::Vector3d camera_eye(const CameraPath& camera, int view);
Scene parse_scene(const std::string& yaml, const std::string& file_name);

/// Problems of a world state (overlaps, objects off the table, unsupported objects), as sentences; the
/// loader reports them with file positions, the action executor uses them to reject impossible results.
std::vector<std::string> check_layout(const Table& table, const std::vector<Object>& objects);

/// The ground-truth relations among the objects (the table is the support, not a node):
///  on(A,B)      A rests on B's top: |bottom(A) - top(B)| <= 1.5 cm and A's centre lies over B's footprint
///  in(A,B)      B is a container and A's centre lies inside B's cavity (above its floor, below its rim)
///  under(A,B)   B is above A: bottom(B) >= top(A) - 1.5 cm, at most 30 cm higher, their footprints
///               overlap, and A is not inside a container that B is outside of
///  next_to(A,B) neither is on, in or under the other, their height ranges overlap and the horizontal
///               gap between their footprints is at most 10 cm (symmetric)
std::vector<Relation> relations(const std::vector<Object>& objects);

/// Seeded random configuration: every movable object that rests on the table and is not listed in
/// scene.fixed gets a new position and yaw on the table, collision-free with a 2 cm margin, with the
/// objects stacked on or inside it carried along. Throws std::runtime_error when no layout is found.
std::vector<Object> random_configuration(const Scene& scene, std::uint64_t seed);

/// The catalog object of a kind with its size and colour resolved (used by the loader and generators).
Object make_object(const std::string& kind, const std::string& color);

/// Helpers shared by relations and actions: the footprint corners (counter-clockwise) in base xy, the
/// horizontal gap between two footprints (0 when they overlap), and whether a base-frame point lies over
/// an object's footprint (shrunk by margin).
std::vector<Eigen::Vector2d> footprint(const Object& o);
double footprint_gap(const Object& a, const Object& b);
bool over_footprint(const Object& o, const Eigen::Vector2d& p, double margin = 0.0);
/// The container's cavity in the object's frame: lower and upper corners (floor to rim).
std::pair<Eigen::Vector3d, Eigen::Vector3d> cavity(const Object& o);
/// Whether a base-frame point lies inside an object's cavity.
bool inside_cavity(const Object& container, const Eigen::Vector3d& p);

}  // namespace sgflow::tabletop
