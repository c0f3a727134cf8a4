// Teach: an expert drives a route through the farm; keyframes (image features, odometry, the plants
// segmented in them) become the robot layer, loop closures found by ORB matching join revisited places,
// and the pose graph is optimized. The plants, planting lines, rows and sections are then built on the
// optimized map with the addressing of Sec. III-B and serialized as the paper's prompt. Further teach
// runs in other conditions are kept as experiences, each keyframe localized against the privileged one.
#pragma once

#include "features.hpp"
#include "posegraph.hpp"

#include <optional>
#include <string>
#include <vector>

namespace sgflow::vtr {

struct RouteSpec {
  std::vector<int> rows{0, 1};  // true rows, driven in this order (alternating direction)
  bool close_loop = true;       // come back into the first row, so that loop closures join the ends
  double margin = 1.0;          // metres driven beyond the plants at each end of a row
};

/// The dense path an expert drives for a route (0.05 m spacing), with headings.
std::vector<Pose2> route_path(const Farm& farm, const RouteSpec& route);

struct KeyframeData {
  int id = 0;
  int experience = 0;
  int vertex = 0;        // privileged vertex (its own id in experience 0)
  Pose2 in_vertex;       // pose in that vertex's frame
  Pose2 odometry, pose;  // odometry estimate, optimized map pose
  Pose2 truth;           // evaluation only
  Condition condition = Condition::kSunnyMidday;
  Features features;
  std::vector<Eigen::Vector3f> canopy;    // canopy points seen, robot frame
  std::vector<Eigen::Vector3f> geometry;  // sub-sampled surface points seen, robot frame
  std::vector<std::uint8_t> image;        // the view as JPEG (empty when not kept)
};

/// A spatial vertex: the points of one voxel, merged over the keyframes that saw them.
struct SpatialVertex {
  Eigen::Vector3d position;
  int keyframe = 0;  // the first keyframe that observed it
  int points = 0;
};

struct Plant {
  int number = 0, line = 0, keyframe = -1, observations = 0;
  Eigen::Vector3d position;
};
struct Line {
  int number = 0, section = 0;
  double x = 0, heading = 0;
  std::vector<int> plants;  // indices into Map::plants, in number order
};
struct Row {
  int number = 0, left_line = 0, right_line = 0, section = 0;  // line numbers
  std::vector<int> keyframes;
};

struct Map {
  std::vector<KeyframeData> keyframes;  // privileged teach first (ids 0..privileged-1), then experiences
  int privileged = 0;
  int experiences = 1;
  std::vector<Constraint> constraints;
  std::vector<SpatialVertex> spatial;
  int loop_closures = 0;
  OptimizeReport optimization;
  double drift_before_m = 0, drift_after_m = 0;  // RMS map error of the keyframes, against the truth
  std::vector<Plant> plants;
  std::vector<Line> lines;  // by number (Line 1 first)
  std::vector<Row> rows;    // by number
  int sections = 0;
  std::string text;
  std::vector<Pose2> truth_path;  // evaluation only: the expert's true pose at every 0.1 s step

  [[nodiscard]] const Line* line(int number) const;
  [[nodiscard]] const Row* row(int number) const;
};

struct TeachOptions {
  Condition condition = Condition::kSunnyMidday;
  RouteSpec route;
  double speed = 0.5;
  double keyframe_spacing = 0.5;
  std::uint64_t seed = 1;
  double odometry_noise = 1.0;
  bool keep_images = true;      // keep each keyframe's view (JPEG) in the robot layer
  double voxel_m = 0.25;        // spatial vertices: voxel size of the merging
};

/// The privileged teach run, its pose graph optimized and its scene graph built.
Map teach(const Farm& farm, const TeachOptions& options);

/// Builds (or rebuilds) plants, lines, rows, sections and the text from the keyframes' optimized poses.
void build_scene_graph(Map& map);
/// Merges the keyframes' surface points per voxel (in the map frame, keyframes in teach order) into
/// spatial vertices, each joined to the first keyframe that observed it.
void build_spatial_vertices(Map& map, double voxel_m);

/// The nodes serialization of the paper's prompt: "Section 0": "Row 0, Row 1", "Row 0": "Line 1, Line 2",
/// ..., "Line 1": "Plant 0 Keyframe 3, ...".
std::string serialize(const Map& map);

}  // namespace sgflow::vtr

namespace sgflow::vtr {
/// Pure pursuit: the curvature that steers `robot` onto `path` through the point `lookahead` ahead.
/// `index` is the path point last reached; it only moves forward.
double pure_pursuit(const Pose2& robot, const std::vector<Pose2>& path, std::size_t& index, double lookahead);
}  // namespace sgflow::vtr
