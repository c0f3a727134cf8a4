// The farm world of paper 004, rendered with Embree: sections of planting lines of procedural plants of
// varied size on textured soil, four lighting conditions (sunny/cloudy x midday/afternoon), and a ground
// robot with a forward RGB-D camera and noisy wheel odometry.
#pragma once

#include <raytracer.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace sgflow::vtr {

/// A planar pose: x, y (metres), theta (radians).
struct Pose2 {
  double x = 0, y = 0, theta = 0;
};
double wrap_angle(double a);
Pose2 compose(const Pose2& a, const Pose2& b);  // a * b
Pose2 inverse(const Pose2& a);
Pose2 between(const Pose2& a, const Pose2& b);  // a^-1 * b
Eigen::Vector2d apply(const Pose2& a, const Eigen::Vector2d& p);

enum class Condition { kSunnyMidday, kSunnyAfternoon, kCloudyMidday, kCloudyAfternoon };
inline constexpr Condition kConditions[] = {Condition::kSunnyMidday, Condition::kSunnyAfternoon, Condition::kCloudyMidday,
                                            Condition::kCloudyAfternoon};
std::string condition_name(Condition c);  // sunny_midday, ...
std::string condition_code(Condition c);  // SMD, SA, CMD, CA (Table III)
/// Parses a name or a code; throws std::invalid_argument listing the valid ones.
Condition parse_condition(const std::string& text);

struct FarmOptions {
  std::uint64_t seed = 1;
  std::vector<int> lines_per_section{4, 3};
  double line_spacing = 1.5;     // between planting lines of a section: the row width
  double section_gap = 3.5;      // between the last line of a section and the first of the next
  double line_length = 12.0;     // plants from y = 0 to about this
  double plant_spacing = 0.5;
  double p_missing = 0.08;       // a planting position left empty
};

struct TruePlant {
  Eigen::Vector3d position;  // canopy centre at the ground
  double radius = 0.2;
  double height = 0.4;
  int line = 0;     // 0-based, by x
  int section = 0;  // 0-based
};

/// An RGB-D view of the forward camera.
struct View {
  world::RgbdImage image;
  world::Camera camera;  // pose: camera in the robot frame (x forward, y left, z up at the ground)
};

class Farm {
 public:
  explicit Farm(const FarmOptions& options = {});

  [[nodiscard]] const std::vector<TruePlant>& plants() const { return plants_; }
  [[nodiscard]] const std::vector<double>& line_x() const { return line_x_; }
  [[nodiscard]] const std::vector<int>& line_section() const { return line_section_; }
  [[nodiscard]] const FarmOptions& options() const { return options_; }
  /// True rows: the x of the corridor between lines i and i+1 of one section, by row number.
  [[nodiscard]] std::vector<double> row_x() const;

  /// The forward camera's view from a robot pose, in a condition; `noise_seed` seeds the sensor noise.
  [[nodiscard]] View render(const Pose2& robot, Condition condition, std::uint64_t noise_seed) const;
  /// The camera model (intrinsics and its pose in the robot frame).
  [[nodiscard]] world::Camera camera() const;

 private:
  FarmOptions options_;
  std::vector<TruePlant> plants_;
  std::vector<double> line_x_;
  std::vector<int> line_section_;
  world::RayScene scene_;
};

/// The robot's motion: unicycle commands executed with wheel slip, and the wheel odometry's noisy
/// account of them (scale error and heading noise, so that odometry drifts over tens of metres).
class Robot {
 public:
  Robot(const Pose2& start, std::uint64_t seed, double odometry_noise = 1.0);
  /// Drives for dt at (v, omega); returns the odometry increment (in the frame of the previous pose).
  Pose2 drive(double v, double omega, double dt);
  [[nodiscard]] const Pose2& truth() const { return truth_; }

 private:
  Pose2 truth_;
  std::mt19937_64 rng_;
  double noise_;
  double scale_bias_;
};

}  // namespace sgflow::vtr
