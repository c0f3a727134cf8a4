#include "farm.hpp"

#include <cmath>
#include <stdexcept>

namespace sgflow::vtr {

double wrap_angle(double a) {
  a = std::fmod(a + M_PI, 2 * M_PI);
  if (a < 0) a += 2 * M_PI;
  return a - M_PI;
}

Pose2 compose(const Pose2& a, const Pose2& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return Pose2{a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap_angle(a.theta + b.theta)};
}

Pose2 inverse(const Pose2& a) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return Pose2{-c * a.x - s * a.y, s * a.x - c * a.y, wrap_angle(-a.theta)};
}

Pose2 between(const Pose2& a, const Pose2& b) { return compose(inverse(a), b); }

Eigen::Vector2d apply(const Pose2& a, const Eigen::Vector2d& p) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return {a.x + c * p.x() - s * p.y(), a.y + s * p.x() + c * p.y()};
}

namespace {
struct ConditionNames {
  Condition condition;
  const char* name;
  const char* code;  // Table III's abbreviation
};
constexpr ConditionNames kNames[] = {{Condition::kSunnyMidday, "sunny_midday", "SMD"},
                                     {Condition::kSunnyAfternoon, "sunny_afternoon", "SA"},
                                     {Condition::kCloudyMidday, "cloudy_midday", "CMD"},
                                     {Condition::kCloudyAfternoon, "cloudy_afternoon", "CA"}};
const ConditionNames& names_of(Condition c) {
  for (const auto& n : kNames) {
    if (n.condition == c) return n;
  }
  return kNames[0];  // unreachable: every enumerator is listed
}
}  // namespace

std::string condition_name(Condition c) { return names_of(c).name; }
std::string condition_code(Condition c) { return names_of(c).code; }

Condition parse_condition(const std::string& text) {
  for (Condition c : kConditions) {
    if (text == condition_name(c) || text == condition_code(c)) return c;
  }
  throw std::invalid_argument("unknown condition '" + text +
                              "' (sunny_midday, sunny_afternoon, cloudy_midday, cloudy_afternoon, or SMD, SA, CMD, CA)");
}

namespace {

world::Lighting lighting(Condition c) {
  world::Lighting l;
  auto sun = [](double elevation_deg, double azimuth_deg) {
    const double e = elevation_deg * M_PI / 180, a = azimuth_deg * M_PI / 180;
    return Eigen::Vector3f(static_cast<float>(std::cos(e) * std::cos(a)), static_cast<float>(std::cos(e) * std::sin(a)),
                           static_cast<float>(std::sin(e)));
  };
  switch (c) {
    case Condition::kSunnyMidday:
      l.to_light = sun(68, 200);
      l.light_color = {1.0F, 0.98F, 0.94F};
      l.ambient = 0.25F;
      l.background = {0.55F, 0.72F, 0.95F};
      break;
    case Condition::kSunnyAfternoon:  // low sun from the west: long shadows across the rows
      l.to_light = sun(18, 165);
      l.light_color = {1.0F, 0.82F, 0.62F};
      l.ambient = 0.22F;
      l.background = {0.75F, 0.72F, 0.80F};
      break;
    case Condition::kCloudyMidday:  // overcast: weak key light, strong sky light
      l.to_light = sun(70, 200);
      l.light_color = {0.32F, 0.32F, 0.34F};
      l.ambient = 0.62F;
      l.background = {0.70F, 0.72F, 0.74F};
      break;
    case Condition::kCloudyAfternoon:
      l.to_light = sun(30, 165);
      l.light_color = {0.22F, 0.21F, 0.22F};
      l.ambient = 0.50F;
      l.background = {0.55F, 0.56F, 0.60F};
      break;
  }
  return l;
}

}  // namespace

Farm::Farm(const FarmOptions& options) : options_(options) {
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> u(0, 1);
  double x = 0;
  for (std::size_t s = 0; s < options.lines_per_section.size(); ++s) {
    if (s > 0) x += options.section_gap - options.line_spacing;
    for (int i = 0; i < options.lines_per_section[s]; ++i) {
      line_x_.push_back(x);
      line_section_.push_back(static_cast<int>(s));
      x += options.line_spacing;
    }
  }
  // Soil: a large speckled plane (two browns) with finer darker clods, so that ORB finds corners.
  world::Material soil;
  soil.albedo = {0.45F, 0.33F, 0.22F};
  soil.albedo2 = {0.30F, 0.21F, 0.14F};
  soil.pattern = world::Material::Pattern::kSpeckle;
  soil.scale = 0.06F;
  scene_.add(world::make_box_between({-8, -8, -0.05}, {x + 8, options.line_length + 8, 0.0}), soil, 0);
  // Stones and clods scattered over the field: texture at the scale a camera 1-4 m away resolves under
  // any light (the soil's speckle alone is a few pixels across and drowns in sensor noise when overcast).
  {
    world::Material stone;
    stone.albedo = {0.80F, 0.76F, 0.68F};
    stone.pattern = world::Material::Pattern::kPlain;
    world::Mesh stones;
    const double area = (x + 6) * (options.line_length + 6);
    const int count = static_cast<int>(area * 3);
    for (int i = 0; i < count; ++i) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = Eigen::Vector3d(-3 + (x + 6) * u(rng), -3 + (options.line_length + 6) * u(rng), -0.005);
      pose.rotate(Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()));
      // Flat (3 mm): they cast no shadow to speak of, so their outline is the same under any sun.
      const double r = 0.04 + 0.05 * u(rng);
      stones.append(world::make_ellipsoid(Eigen::Vector3d(r, r * (0.4 + 0.6 * u(rng)), 0.008), 4, 8).transformed(pose));
    }
    scene_.add(stones, stone, 0);
  }
  std::uint16_t instance = 1;
  for (std::size_t line = 0; line < line_x_.size(); ++line) {
    const int section = line_section_[line];
    world::Material leaf;
    if (section % 2 == 0) {  // lettuce-like: bright green, fine leaf speckle
      leaf.albedo = {0.25F, 0.62F, 0.18F};
      leaf.albedo2 = {0.14F, 0.42F, 0.10F};
    } else {  // berry bushes: dark green with red fruit
      leaf.albedo = {0.12F, 0.40F, 0.12F};
      leaf.albedo2 = {0.62F, 0.10F, 0.12F};
    }
    leaf.pattern = world::Material::Pattern::kSpeckle;
    leaf.scale = 0.025F;
    for (double y = 0; y <= options.line_length + 1e-9; y += options.plant_spacing) {
      if (u(rng) < options.p_missing) continue;
      TruePlant p;
      p.radius = 0.13 + 0.10 * u(rng);
      p.height = 0.25 + 0.35 * u(rng);
      p.position = Eigen::Vector3d(line_x_[line] + 0.05 * (u(rng) - 0.5), y + 0.06 * (u(rng) - 0.5), 0);
      p.line = static_cast<int>(line);
      p.section = section;
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.translation() = p.position;
      pose.rotate(Eigen::AngleAxisd(2 * M_PI * u(rng), Eigen::Vector3d::UnitZ()));
      world::Mesh canopy = world::make_ellipsoid(Eigen::Vector3d(p.radius, p.radius * (0.8 + 0.3 * u(rng)), p.height * 0.5), 10, 16);
      scene_.add(canopy.transformed(pose), leaf, instance++);
      plants_.push_back(p);
    }
  }
  scene_.commit();
}

std::vector<double> Farm::row_x() const {
  std::vector<double> rows;
  for (std::size_t i = 0; i + 1 < line_x_.size(); ++i) {
    if (line_section_[i] == line_section_[i + 1]) rows.push_back(0.5 * (line_x_[i] + line_x_[i + 1]));
  }
  return rows;
}

world::Camera Farm::camera() const {
  // 1.0 m above the ground, 0.3 m ahead of the axle, pitched 28 degrees down, 100 degree field of view.
  const Eigen::Vector3d eye(0.3, 0, 1.0);
  const double pitch = 28 * M_PI / 180;
  const Eigen::Vector3d target = eye + Eigen::Vector3d(std::cos(pitch), 0, -std::sin(pitch));
  return world::Camera::look_at(eye, target, 320, 240, 100);
}

View Farm::render(const Pose2& robot, Condition condition, std::uint64_t noise_seed) const {
  View v;
  v.camera = camera();
  world::Camera in_world = v.camera;
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translation() = Eigen::Vector3d(robot.x, robot.y, 0);
  base.rotate(Eigen::AngleAxisd(robot.theta, Eigen::Vector3d::UnitZ()));
  in_world.pose = base * v.camera.pose;
  world::RenderOptions o;
  o.shadows = true;
  o.masks = false;
  o.rgb_noise = 2.0F;
  o.depth_noise = 0.002F;
  o.noise_seed = noise_seed;
  o.max_range = 8.0F;
  v.image = world::render(scene_, in_world, lighting(condition), o, 0);
  return v;
}

Robot::Robot(const Pose2& start, std::uint64_t seed, double odometry_noise) : truth_(start), rng_(seed), noise_(odometry_noise) {
  std::normal_distribution<double> n(0, 0.01 * noise_);
  scale_bias_ = 1.0 + n(rng_);
}

Pose2 Robot::drive(double v, double omega, double dt) {
  std::normal_distribution<double> n(0, 1);
  // What the wheels did: the command with slip.
  const double v_true = v * (1 + 0.01 * noise_ * n(rng_));
  const double w_true = omega + 0.005 * noise_ * n(rng_);
  const Pose2 step_true{v_true * dt * std::cos(0.5 * w_true * dt), v_true * dt * std::sin(0.5 * w_true * dt), w_true * dt};
  truth_ = compose(truth_, step_true);
  // What odometry says: encoder scale error and gyro-like heading noise.
  const double v_odo = v_true * scale_bias_;
  const double w_odo = w_true + 0.01 * noise_ * n(rng_) + 0.002 * noise_;
  return Pose2{v_odo * dt * std::cos(0.5 * w_odo * dt), v_odo * dt * std::sin(0.5 * w_odo * dt), w_odo * dt};
}

}  // namespace sgflow::vtr
