#include "world.hpp"

#include "motion.hpp"

#include <sgflow/text.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace sgflow::tabletop {

using world::Material;
using world::Mesh;

namespace {

constexpr double kGripperRadius = 0.02;
constexpr double kAbove = 0.06;  // approach height above a grasp or place point

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  std::uint64_t z = a ^ (b + 0x9E3779B97F4A7C15ULL + (a << 6) + (a >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

Eigen::Isometry3d pose_of(const Object& o) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translate(o.position);
  p.rotate(Eigen::AngleAxisd(o.yaw, Eigen::Vector3d::UnitZ()));
  return p;
}

Eigen::Vector3d to_base(const Object& o, const Eigen::Vector3d& local) { return pose_of(o) * local; }

Material material_of(const Object& o) {
  const Kind& k = o.info();
  Material m;
  m.albedo = k.color;
  if (k.colored) {
    for (const auto& [name, rgb] : palette()) {
      if (name == o.color) m.albedo = rgb;
    }
  }
  m.albedo2 = k.color2;
  m.pattern = static_cast<Material::Pattern>(k.pattern);
  m.scale = k.pattern == 4 ? 0.03F : 0.006F;
  return m;
}

// The microwave door in the microwave's frame, hinged at its front-left edge and swung out by `angle`.
Eigen::Isometry3d door_pose(const Object& mw, double angle) {
  const Eigen::Vector3d h = 0.5 * mw.size;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translate(Eigen::Vector3d(-h.x(), -h.y(), 0.0));
  p.rotate(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()));
  return pose_of(mw) * p;
}
constexpr double kDoorThickness = 0.02;
double door_width(const Object& mw) { return mw.size.y() - 0.10; }

// The door as an object-like box (for sweep checks): footprint and height in the base frame.
Object door_box(const Object& mw, double angle) {
  Object d = mw;
  const double w = door_width(mw);
  const Eigen::Vector3d c = door_pose(mw, angle) * Eigen::Vector3d(-0.5 * kDoorThickness, 0.5 * w, 0.0);
  d.position = c;
  d.size = {kDoorThickness, w, mw.size.z()};
  d.yaw = mw.yaw + angle;
  return d;
}

}  // namespace

std::vector<std::pair<Mesh, Material>> object_meshes(const Object& o) {
  const Kind& k = o.info();
  const Material mat = material_of(o);
  const Eigen::Isometry3d pose = pose_of(o);
  const Eigen::Vector3d s = o.size;
  std::vector<std::pair<Mesh, Material>> out;
  switch (k.shape) {
    case Shape::kBox: out.emplace_back(world::make_box_between({-s.x() / 2, -s.y() / 2, 0}, {s.x() / 2, s.y() / 2, s.z()}).transformed(pose), mat); break;
    case Shape::kCylinder: out.emplace_back(world::make_cylinder(s.x() / 2, s.z()).transformed(pose), mat); break;
    case Shape::kSphere:
    case Shape::kEllipsoid: out.emplace_back(world::make_ellipsoid(s / 2).transformed(pose), mat); break;
    case Shape::kBowl: out.emplace_back(world::make_open_cylinder(s.x() / 2, 0.42 * s.x(), s.z(), 0.008, 40).transformed(pose), mat); break;
    case Shape::kOpenBox: out.emplace_back(world::make_open_box(s, 0.008).transformed(pose), mat); break;
    case Shape::kMicrowave: {
      const Eigen::Vector3d h = 0.5 * s;
      const double w = 0.02;
      Mesh body = world::make_box_between({-h.x(), -h.y(), 0}, {h.x(), h.y(), w});                   // floor
      body.append(world::make_box_between({-h.x(), -h.y(), s.z() - w}, {h.x(), h.y(), s.z()}));      // top
      body.append(world::make_box_between({h.x() - w, -h.y(), 0}, {h.x(), h.y(), s.z()}));           // back
      body.append(world::make_box_between({-h.x(), -h.y(), 0}, {h.x(), -h.y() + w, s.z()}));         // left wall
      body.append(world::make_box_between({-h.x(), h.y() - 0.12, 0}, {h.x(), h.y(), s.z()}));        // control block
      out.emplace_back(body.transformed(pose), mat);
      Material panel = mat;
      panel.albedo = {0.25F, 0.25F, 0.28F};
      out.emplace_back(world::make_box_between({-h.x() - 0.004, h.y() - 0.09, 0.06}, {-h.x(), h.y() - 0.02, s.z() - 0.06}).transformed(pose), panel);
      Mesh door = world::make_box_between({-kDoorThickness, 0, 0.004}, {0, door_width(o), s.z() - 0.004});
      door.append(world::make_box_between({-kDoorThickness - 0.02, door_width(o) - 0.035, 0.07}, {-kDoorThickness, door_width(o) - 0.02, s.z() - 0.07}));
      Material glass = mat;
      glass.albedo = k.color2;
      out.emplace_back(door.transformed(door_pose(o, o.door)), glass);
      break;
    }
  }
  return out;
}

// The realistic profile's figures and their sources are in stages/sim/README.md ("Sensing profiles").
SensingProfile sensing_profile(const std::string& name) {
  SensingProfile p;
  p.name = name;
  if (name == "clean") return p;
  if (name != "realistic") throw std::invalid_argument("unknown sensing profile '" + name + "' (clean or realistic)");
  p.rgb_noise = 3.0F;
  p.depth_noise = 0.003F;
  p.depth_step = 0.0028F;
  p.stereo_baseline = 0.05F;
  p.edge_dropout = 0.5F;
  p.edge_jump = 0.02F;
  p.dark_albedo = 0.12F;
  p.dark_dropout = 0.7F;
  p.grazing_deg = 78.0F;
  p.exposure_sd = 0.12;
  p.pose_sd_m = 0.004;
  p.pose_sd_deg = 1.0;
  p.views = 5;
  p.scan = 0.14;
  return p;
}

world::RenderOptions sensor_options(const SensingProfile& p) {
  world::RenderOptions ro;
  ro.rgb_noise = p.rgb_noise;
  ro.depth_noise = p.depth_noise;
  ro.depth_step = p.depth_step;
  ro.stereo_baseline = p.stereo_baseline;
  ro.edge_dropout = p.edge_dropout;
  ro.edge_jump = p.edge_jump;
  ro.dark_albedo = p.dark_albedo;
  ro.dark_dropout = p.dark_dropout;
  ro.grazing_deg = p.grazing_deg;
  return ro;
}

const std::vector<std::string>& sensing_profile_names() {
  static const std::vector<std::string> names{"clean", "realistic"};
  return names;
}

TabletopWorld::TabletopWorld(Scene scene, WorldOptions options)
    : scene_(std::move(scene)), options_(options), sensing_(sensing_profile(options_.profile)) {
  objects_ = options_.randomize ? random_configuration(scene_, options_.seed) : scene_.objects;
  if (options_.single_view) {
    for (const auto& o : scene_.single_view.occluders) objects_.push_back(o);
  }
  if (options_.views <= 0) options_.views = sensing_.views > 0 ? sensing_.views : scene_.camera.views;
  home_ = {scene_.table.center.x() - 0.25, 0.0, 0.45};
  gripper_ = home_;
}

TabletopWorld::~TabletopWorld() = default;

std::vector<Object>& TabletopWorld::mutable_objects() {
  rays_.reset();
  return objects_;
}

namespace {

void add_static_geometry(world::RayScene& rays, const Table& table) {
  Material wood;
  wood.albedo = {0.62F, 0.46F, 0.30F};
  wood.albedo2 = {0.45F, 0.30F, 0.18F};
  wood.pattern = Material::Pattern::kWood;
  wood.scale = 0.01F;
  const Eigen::Vector2d lo = table.center - 0.5 * table.size, hi = table.center + 0.5 * table.size;
  rays.add(world::make_box_between({lo.x(), lo.y(), -0.04}, {hi.x(), hi.y(), 0.0}), wood, 0);
  Material leg = wood;
  leg.pattern = Material::Pattern::kPlain;
  leg.albedo = {0.35F, 0.25F, 0.16F};
  for (const auto& [x, y] : {std::pair{lo.x() + 0.05, lo.y() + 0.05}, std::pair{lo.x() + 0.05, hi.y() - 0.05},
                             std::pair{hi.x() - 0.05, lo.y() + 0.05}, std::pair{hi.x() - 0.05, hi.y() - 0.05}}) {
    rays.add(world::make_box_between({x - 0.025, y - 0.025, -table.height}, {x + 0.025, y + 0.025, -0.04}), leg, 0);
  }
  Material floor;
  floor.albedo = {0.55F, 0.55F, 0.57F};
  floor.albedo2 = {0.47F, 0.47F, 0.5F};
  floor.pattern = Material::Pattern::kChecker;
  floor.scale = 0.5F;
  rays.add(world::make_box_between({-3.0, -3.0, -table.height - 0.02}, {4.0, 3.0, -table.height}), floor, 0);
  Material wall;
  wall.albedo = {0.86F, 0.84F, 0.8F};
  rays.add(world::make_box_between({hi.x() + 0.8, -3.0, -table.height}, {hi.x() + 0.82, 3.0, 1.5}), wall, 0);
}

}  // namespace

const world::RayScene& TabletopWorld::ray_scene() {
  if (!rays_) {
    auto rays = std::make_shared<world::RayScene>();
    add_static_geometry(*rays, scene_.table);
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      for (const auto& [mesh, mat] : object_meshes(objects_[i])) rays->add(mesh, mat, static_cast<std::uint16_t>(i + 1));
    }
    rays->commit();
    rays_ = std::move(rays);
  }
  return *rays_;
}

TabletopWorld::RenderState TabletopWorld::render_state() {
  (void)ray_scene();
  return RenderState{rays_, step_, objects_.size()};
}

std::vector<world::Camera> TabletopWorld::cameras() const {
  std::vector<world::Camera> cams;
  if (options_.single_view) {
    cams.push_back(world::Camera::look_at(scene_.single_view.eye, scene_.single_view.look_at, options_.width, options_.height, options_.hfov_deg));
    return cams;
  }
  CameraPath path = scene_.camera;
  path.views = options_.views;
  for (int v = 0; v < path.views; ++v) {
    const Eigen::Vector3d eye = camera_eye(path, v);
    Eigen::Vector3d target = path.look_at;
    if (sensing_.scan > 0) {
      // Alternate views aim to either side of look_at: objects near the table's sides leave the view
      // and come back.
      const Eigen::Vector3d ahead = Eigen::Vector3d(target.x() - eye.x(), target.y() - eye.y(), 0.0).normalized();
      target += (v % 2 == 0 ? 1.0 : -1.0) * sensing_.scan * Eigen::Vector3d(-ahead.y(), ahead.x(), 0.0);
    }
    cams.push_back(world::Camera::look_at(eye, target, options_.width, options_.height, options_.hfov_deg));
  }
  return cams;
}

View TabletopWorld::render_view(const world::Camera& camera, int view_index) { return render_view(camera, view_index, render_state()); }

View TabletopWorld::render_view(const world::Camera& camera, int view_index, const RenderState& state) const {
  world::RenderOptions ro = sensor_options(sensing_);
  ro.shadows = options_.shadows;
  ro.masks = options_.masks;
  if (options_.rgb_noise > 0) ro.rgb_noise = options_.rgb_noise;
  if (options_.depth_noise > 0) ro.depth_noise = options_.depth_noise;
  ro.noise_seed = mix(mix(options_.seed, static_cast<std::uint64_t>(state.step)), static_cast<std::uint64_t>(view_index));
  View v;
  v.camera = camera;
  world::Camera rendered = camera;
  if (sensing_.pose_sd_m > 0 || sensing_.pose_sd_deg > 0 || sensing_.exposure_sd > 0) {
    // The arm's kinematic error: the camera is not quite where it was commanded to be. Seeded per
    // episode, step and view, apart from the image noise.
    std::mt19937_64 rng(mix(ro.noise_seed, 0x706F7365ULL));
    std::normal_distribution<double> normal(0.0, 1.0);
    const Eigen::Vector3d dt(normal(rng), normal(rng), normal(rng));
    Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
    const double angle = sensing_.pose_sd_deg * std::numbers::pi / 180.0 * normal(rng);
    const double gain = std::exp(sensing_.exposure_sd * normal(rng));
    if (axis.norm() < 1e-12) axis = Eigen::Vector3d::UnitZ();
    Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
    error.translate(sensing_.pose_sd_m * dt);
    error.rotate(Eigen::AngleAxisd(angle, axis.normalized()));
    rendered.pose = camera.pose * error;  // in the camera frame: a shift of the optical centre and a turn about it
    ro.exposure = static_cast<float>(gain);
  }
  v.true_pose = rendered.pose;
  v.image = world::render(*state.rays, rendered, world::Lighting{}, ro, static_cast<std::uint16_t>(state.objects));
  return v;
}

std::vector<View> TabletopWorld::capture() {
  std::vector<View> views;
  const auto cams = cameras();
  for (std::size_t i = 0; i < cams.size(); ++i) views.push_back(render_view(cams[i], static_cast<int>(i)));
  return views;
}

// ---- actions ---------------------------------------------------------------------------------------

namespace {

ActionReport refused(std::string why) {
  ActionReport r;
  r.outcome = "refused";
  r.error = std::move(why);
  return r;
}

int index_of(const std::vector<Object>& objects, const std::string& name) {
  for (std::size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> names_of(const std::vector<Object>& objects) {
  std::vector<std::string> n;
  for (const auto& o : objects) n.push_back(o.name);
  return n;
}

bool holds(const std::vector<Relation>& rels, const std::string& s, const std::string& r, const std::string& o) {
  return std::find(rels.begin(), rels.end(), Relation{s, r, o}) != rels.end();
}

// Collision geometry for one motion: the table and every object but those skipped.
struct CollisionScene {
  world::RayScene rays;
  std::vector<std::string> names;  // instance id - 1 -> object name
  std::string name_of(std::uint16_t instance) const { return instance == 0 ? "the table" : names.at(instance - 1u); }
};

std::unique_ptr<CollisionScene> collision_scene(const Table& table, const std::vector<Object>& objects, const std::vector<int>& skip) {
  auto cs = std::make_unique<CollisionScene>();
  const Eigen::Vector2d lo = table.center - 0.5 * table.size, hi = table.center + 0.5 * table.size;
  cs->rays.add(world::make_box_between({lo.x(), lo.y(), -0.04}, {hi.x(), hi.y(), 0.0}), Material{}, 0);
  for (std::size_t i = 0; i < objects.size(); ++i) {
    cs->names.push_back(objects[i].name);
    if (std::find(skip.begin(), skip.end(), static_cast<int>(i)) != skip.end()) continue;
    for (const auto& [mesh, mat] : object_meshes(objects[i])) cs->rays.add(mesh, mat, static_cast<std::uint16_t>(i + 1));
  }
  cs->rays.commit();
  return cs;
}

// The end effector, optionally carrying an object that hangs below it: spheres that must stay clear.
struct Load {
  const Object* held = nullptr;
  bool tight = false;  // final approach: inscribed spheres (contact with the support is expected)
  std::vector<std::pair<Eigen::Vector3d, double>> spheres(const Eigen::Vector3d& ee) const {
    std::vector<std::pair<Eigen::Vector3d, double>> s{{ee + Eigen::Vector3d(0, 0, 0.02), kGripperRadius}};
    if (held != nullptr) {
      const Eigen::Vector3d c = ee - Eigen::Vector3d(0, 0, 0.5 * held->size.z());
      const double r = tight ? 0.5 * std::min({held->size.x(), held->size.y(), held->size.z()}) - 0.004
                             : 0.5 * held->size.norm() * 0.9;
      s.emplace_back(c, r);
    }
    return s;
  }
};

std::function<bool(const Eigen::Vector3d&)> validity(const CollisionScene& cs, const Load& load) {
  return [&cs, load](const Eigen::Vector3d& ee) {
    for (const auto& [c, r] : load.spheres(ee)) {
      if (cs.rays.nearest(c.cast<float>(), static_cast<float>(r))) return false;
    }
    return true;
  };
}

// The object nearest to a point where the end effector cannot be.
std::string blocker_at(const CollisionScene& cs, const Load& load, const Eigen::Vector3d& ee) {
  float best = 1e9F;
  std::string name = "the table";
  for (const auto& [c, r] : load.spheres(ee)) {
    if (auto n = cs.rays.nearest(c.cast<float>(), static_cast<float>(r) + 0.3F)) {
      if (n->distance < best) {
        best = n->distance;
        name = cs.name_of(n->instance);
      }
    }
  }
  return name;
}

// The first point of a straight motion that is in collision.
std::optional<Eigen::Vector3d> first_collision(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                               const std::function<bool(const Eigen::Vector3d&)>& valid) {
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.004)));
  for (int i = 0; i <= steps; ++i) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(i) / steps);
    if (!valid(p)) return p;
  }
  return std::nullopt;
}

}  // namespace

ActionReport TabletopWorld::execute(const std::string& action, const std::vector<std::string>& args) {
  const std::uint64_t seed = mix(options_.seed, 0x51ULL + static_cast<std::uint64_t>(step_));
  auto arity = [&](std::size_t n) -> std::optional<ActionReport> {
    if (args.size() == n) return std::nullopt;
    return refused(action + " takes " + std::to_string(n) + " argument" + (n == 1 ? "" : "s") + ", got " + std::to_string(args.size()));
  };
  ActionReport r;
  if (action == "pick_and_place") {
    if (auto bad = arity(2)) return *bad;
    r = pick_and_place(args[0], args[1], seed);
  } else if (action == "open" || action == "close") {
    if (auto bad = arity(1)) return *bad;
    r = operate_door(args[0], action == "open", seed);
  } else {
    return refused("unknown action '" + action + "'" + did_you_mean(action, {"pick_and_place", "open", "close"}) +
                   "; the tabletop robot can pick_and_place(A, B), open(A) and close(A)");
  }
  if (r.executed) {
    ++step_;
    rays_.reset();
  }
  gripper_ = home_;  // the arm retreats to its home pose after every action
  return r;
}

namespace {

// One pick_and_place(A, B), step by step: the refusals (what cannot be picked, placed or reached), the
// failure the simulator injects, where A goes, the grasp and place approaches, the reach, the carry
// (with the injected block, miss, drop or misplacement), and the new state. The random draws happen in
// one fixed order, so a seed gives the same outcome.
class PickAndPlace {
 public:
  PickAndPlace(const Scene& scene, const WorldOptions& options, std::vector<Object>& objects, Eigen::Vector3d& gripper, const std::string& a_name,
               const std::string& b_name, std::uint64_t seed)
      : scene_(scene), options_(options), objects_(objects), gripper_(gripper), a_name(a_name), b_name(b_name), seed(seed), rng(seed) {}

  ActionReport run() {
    if (auto r = refusal()) return *r;
    draw_failure();
    workspace_bounds();
    after = objects_;
    if (auto r = destination()) return *r;
    approaches();
    rep.executed = true;
    rep.injected = injected;
    without_a = collision_scene(scene_.table, objects_, {ai});
    if (auto r = reach_and_grasp()) return *r;
    if (auto r = injected_before_carry()) return *r;
    if (auto r = carry_to_place()) return *r;
    if (auto r = drop()) return *r;
    if (auto r = misplace()) return *r;
    return finish();
  }

 private:
  // What cannot be done at all: unknown names, a fixed object, something on it, no top or cavity, no
  // fit, a closed door in the way.
  std::optional<ActionReport> refusal() {
    ai = index_of(objects_, a_name);
    if (ai < 0) return refused("there is no object named '" + a_name + "'" + did_you_mean(a_name, names_of(objects_)));
    to_table = b_name == "table";
    bi = to_table ? -1 : index_of(objects_, b_name);
    if (!to_table && bi < 0) return refused("there is no object named '" + b_name + "'" + did_you_mean(b_name, names_of(objects_)));
    if (ai == bi) return refused("cannot place " + a_name + " on or in itself");
    a = objects_[static_cast<std::size_t>(ai)];  // copies: objects_ changes below
    if (!a.info().movable) return refused("cannot pick " + a_name + ": a " + a.kind + " is fixed in place");
    rels = relations(objects_);
    for (const auto& rel : rels) {
      if (rel.object == a_name && (rel.relation == "on" || rel.relation == "in")) {
        return refused("cannot pick " + a_name + ": " + rel.subject + " is " + rel.relation + " it; move that first");
      }
    }
    b_copy = to_table ? std::nullopt : std::optional<Object>(objects_[static_cast<std::size_t>(bi)]);
    b = b_copy ? &*b_copy : nullptr;
    if (b != nullptr && !b->info().support && !b->info().container) {
      return refused("cannot place " + a_name + " on " + b_name + ": a " + b->kind + " has no flat top and is not a container");
    }
    if (b != nullptr && b->info().container) {
      const auto [lo, hi] = cavity(*b);
      if (a.size.x() > hi.x() - lo.x() || a.size.y() > hi.y() - lo.y() || a.size.z() > hi.z() - lo.z() + 0.03) {
        return refused(a_name + " does not fit in " + b_name);
      }
    }
    // Inside a container: reachable through its opening; a closed microwave must be opened first.
    for (const auto& rel : rels) {
      if (rel.subject == a_name && rel.relation == "in") a_in = objects_[static_cast<std::size_t>(index_of(objects_, rel.object))];
    }
    if (a_in && a_in->info().shape == Shape::kMicrowave && !a_in->door_open()) {
      return refused("cannot reach " + a_name + ": it is in " + a_in->name + ", whose door is closed; open it first");
    }

    return std::nullopt;
  }

  void draw_failure() {
    const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    const FailureRates& f = options_.failures;
    if (u < f.blocked) injected = "blocked";
    else if (u < f.blocked + f.grasp_miss) injected = "grasp_miss";
    else if (u < f.blocked + f.grasp_miss + f.drop) injected = "dropped";
    else if (u < f.blocked + f.grasp_miss + f.drop + f.misplace) injected = "misplaced";
  }

  void workspace_bounds() {
    const Eigen::Vector2d tlo = scene_.table.center - 0.5 * scene_.table.size, thi = scene_.table.center + 0.5 * scene_.table.size;
    lower = Eigen::Vector3d(tlo.x() - 0.05, tlo.y() - 0.05, 0.0);
    upper = Eigen::Vector3d(thi.x() + 0.05, thi.y() + 0.05, 0.65);
  }

  bool layout_ok(const std::vector<Object>& objs) const { return check_layout(scene_.table, objs).empty(); }

  // The nearest place on the table, spiralling out from `near`, where `o` stands alone (only next_to).
  bool free_spot_on_table(const Eigen::Vector2d& near, std::vector<Object>& objs, Object& o) const {
    for (double radius = 0.0; radius < 0.8; radius += 0.02) {
      const int n = radius == 0.0 ? 1 : static_cast<int>(std::ceil(2 * std::numbers::pi * radius / 0.02));
      for (int k = 0; k < n; ++k) {
        const double ang = 2 * std::numbers::pi * k / n;
        o.position = {near.x() + radius * std::cos(ang), near.y() + radius * std::sin(ang), 0.0};
        if (!layout_ok(objs)) continue;
        const auto rr = relations(objs);
        const bool alone = std::none_of(rr.begin(), rr.end(), [&](const Relation& x) {
          return (x.subject == o.name || x.object == o.name) && x.relation != "next_to";
        });
        if (alone) return true;
      }
    }
    return false;
  }

  // Where the object goes: its new bottom-centre position, in `after`.
  std::optional<ActionReport> destination() {
    Object& moved = after[static_cast<std::size_t>(ai)];
    if (to_table) {
      if (!free_spot_on_table({scene_.table.center.x() - 0.15, a.position.y()}, after, moved)) {
        return refused("no free place on the table for " + a_name);
      }
    } else if (b->info().container) {
      // A free spot in the cavity: farthest from what is in it already (an empty container: against its
      // wall, which leaves room for the next object).
      const auto [lo, hi] = cavity(*b);
      const Eigen::Vector3d mid = 0.5 * (lo + hi);
      std::vector<Eigen::Vector3d> contents;
      for (const auto& rel : rels) {
        if (rel.object == b_name && rel.relation == "in") contents.push_back(objects_[static_cast<std::size_t>(index_of(objects_, rel.subject))].position);
      }
      bool found = false;
      double best_score = -1.0;
      Eigen::Vector3d best_pos = moved.position;
      for (double ly = lo.y(); ly <= hi.y(); ly += 0.01) {
        for (double lx = lo.x(); lx <= hi.x(); lx += 0.01) {
          moved.position = to_base(*b, {lx, ly, lo.z()});
          moved.yaw = b->yaw;
          bool inside = true;
          for (const auto& c : footprint(moved)) {
            const Eigen::Vector2d out = c + 0.008 * (c - moved.position.head<2>()).normalized();  // keep clear of the wall
            inside = inside && inside_cavity(*b, {out.x(), out.y(), moved.position.z() + 0.01});
          }
          if (!inside) continue;
          double score = 1e9;
          for (const auto& c : contents) score = std::min(score, (c - moved.position).head<2>().norm());
          if (contents.empty()) score = std::hypot(lx - mid.x(), ly - mid.y());
          if (score > best_score + 1e-9 && layout_ok(after)) {
            best_score = score;
            best_pos = moved.position;
            found = true;
          }
        }
      }
      moved.position = best_pos;
      if (!found) {
        std::string occupant = b_name + "'s contents";
        for (const auto& rel : rels) {
          if (rel.object == b_name && rel.relation == "in") occupant = rel.subject;
        }
        ActionReport rep;
        rep.executed = true;
        rep.outcome = "blocked";
        rep.blocking = occupant;
        rep.error = "no room for " + a_name + " in " + b_name + ": " + occupant + " is in the way";
        return rep;
      }
      front_entry = b->info().shape == Shape::kMicrowave;
    } else {
      moved.position = {b->position.x(), b->position.y(), b->top()};
      moved.yaw = b->yaw;
    }

    return std::nullopt;
  }

  // The point in front of the microwave's opening level with `p`.
  static Eigen::Vector3d front_of(const Object& mw, const Eigen::Vector3d& p) {
    const Eigen::Vector3d l = pose_of(mw).inverse() * p;
    return to_base(mw, {-0.5 * mw.size.x() - 0.12, l.y(), l.z()});
  }

  // Grasp: from above, or through the microwave's opening; likewise the place.
  void approaches() {
    const Object& moved = after[static_cast<std::size_t>(ai)];
    grasp = a.position + Eigen::Vector3d(0, 0, a.size.z() + 0.005);
    pre_grasp = (a_in && a_in->info().shape == Shape::kMicrowave) ? front_of(*a_in, grasp)
                                                                                                     : grasp + Eigen::Vector3d(0, 0, kAbove);
    place = moved.position + Eigen::Vector3d(0, 0, a.size.z() + 0.005);
    pre_place = front_entry ? front_of(*b, place) : place + Eigen::Vector3d(0, 0, kAbove);
  }

  ActionReport blocked(const std::string& what, const std::string& blocker) {
    rep.outcome = "blocked";
    rep.blocking = blocker;
    rep.error = "no collision-free path to " + what + ": blocked by " + blocker;
    return rep;
  }

  std::optional<ActionReport> reach_and_grasp() {
    // 1. To the object, then straight to the grasp.
    world::MotionRequest to_pick{gripper_, pre_grasp, lower, upper, validity(*without_a, empty)};
    to_pick.time_limit = options_.plan_time;
    to_pick.seed = seed;
    const auto reach = world::plan_motion(to_pick);
    if (!reach.solved) return blocked("reach " + a_name, blocker_at(*without_a, empty, reach.failure == "start in collision" ? gripper_ : pre_grasp));
    if (auto hit = first_collision(pre_grasp, grasp, validity(*without_a, empty))) return blocked("grasp " + a_name, blocker_at(*without_a, empty, *hit));
    rep.path = reach.waypoints;
    rep.path.push_back(grasp);

    return std::nullopt;
  }

  // The injected failures that happen before the carry: something in the way, or a grasp on nothing.
  std::optional<ActionReport> injected_before_carry() {
    if (injected == "blocked") {
      // Something gets in the way of the carry: the nearest other object to the straight carry, or nothing
      // to blame (then the action goes on).
      double best = 1e9;
      std::string who;
      for (std::size_t i = 0; i < objects_.size(); ++i) {
        if (static_cast<int>(i) == ai || static_cast<int>(i) == bi) continue;
        const Eigen::Vector3d c = objects_[i].position;
        const Eigen::Vector3d ab = pre_place - pre_grasp;
        const double t = std::clamp((c - pre_grasp).dot(ab) / std::max(ab.squaredNorm(), 1e-9), 0.0, 1.0);
        const double d = (pre_grasp + t * ab - c).head<2>().norm();
        if (d < best) {
          best = d;
          who = objects_[i].name;
        }
      }
      if (!who.empty()) {
        gripper_ = pre_grasp;
        return blocked("carry " + a_name + " to " + b_name, who);
      }
      rep.injected.clear();
      injected.clear();
    }
    if (injected == "grasp_miss") {
      gripper_ = pre_grasp;
      rep.outcome = "grasp_miss";
      rep.error = "the gripper closed on nothing: " + a_name + " stayed where it was";
      return rep;
    }

    return std::nullopt;
  }

  std::optional<ActionReport> carry_to_place() {
    const Object& moved = after[static_cast<std::size_t>(ai)];
    // 2. Carry: from above the grasp to the place approach, with the object in the gripper. An object
    // standing against another (put down beside it) is first lifted straight up, checked with its tight
    // shape, until its carrying envelope is clear.
    Eigen::Vector3d carry_from = pre_grasp;
    {
      const auto loose = validity(*without_a, carrying);
      const auto tight = validity(*without_a, placing);
      if (!loose(carry_from)) {
        for (double dz = 0.02; dz <= 0.30 + 1e-9; dz += 0.02) {
          const Eigen::Vector3d p = pre_grasp + Eigen::Vector3d(0, 0, dz);
          if (p.z() > upper.z() || !tight(p)) break;
          if (loose(p)) {
            rep.path.push_back(p);
            carry_from = p;
            break;
          }
        }
      }
    }
    world::MotionRequest carry{carry_from, pre_place, lower, upper, validity(*without_a, carrying)};
    carry.time_limit = options_.plan_time;
    carry.seed = mix(seed, 2);
    transfer = world::plan_motion(carry);
    if (!transfer.solved) {
      const Eigen::Vector3d at = transfer.failure == "start in collision" ? carry_from : pre_place;
      return blocked("carry " + a_name + " to " + (to_table ? "the table" : b_name), blocker_at(*without_a, carrying, at));
    }
    if (auto hit = first_collision(pre_place, place, validity(*without_a, placing))) {
      std::string who = blocker_at(*without_a, placing, *hit);
      if (front_entry && who == b_name && !b->door_open()) who += " (its door is closed)";
      return blocked("place " + a_name + (b != nullptr && b->info().container ? " in " : " on ") + (to_table ? "the table" : b_name), who);
    }
    if (!layout_ok(after)) {
      // The object would overlap something at its destination (on an occupied top).
      std::string who = to_table ? "the table" : b_name;
      for (std::size_t i = 0; i < after.size(); ++i) {
        if (static_cast<int>(i) == ai) continue;
        if (footprint_gap(after[i], moved) == 0.0 && std::abs(after[i].bottom() - moved.bottom()) < 0.02) who = after[i].name;
      }
      return blocked("place " + a_name + " on " + (to_table ? "the table" : b_name), who);
    }
    for (const auto& w : transfer.waypoints) rep.path.push_back(w);
    rep.path.push_back(place);

    return std::nullopt;
  }

  std::optional<ActionReport> drop() {
    if (injected == "dropped") {
      // Falls from a point of the carry and lands below it: in a container, on a flat top, else the table.
      const double frac = std::uniform_real_distribution<double>(0.25, 0.75)(rng);
      const Eigen::Vector3d from = transfer.at(frac);
      std::vector<Object> dropped = objects_;
      Object& d = dropped[static_cast<std::size_t>(ai)];
      bool landed = false;
      for (std::size_t i = 0; i < dropped.size() && !landed; ++i) {
        if (static_cast<int>(i) == ai) continue;
        const Object& under = dropped[i];
        if (under.info().container && under.info().shape != Shape::kMicrowave && inside_cavity(under, {from.x(), from.y(), under.position.z() + 0.02})) {
          d.position = {from.x(), from.y(), under.position.z() + cavity(under).first.z()};
          landed = layout_ok(dropped);
        } else if (under.info().support && over_footprint(under, from.head<2>()) && under.top() < from.z()) {
          d.position = {from.x(), from.y(), under.top()};
          landed = layout_ok(dropped);
        }
      }
      if (!landed) {
        d.position.z() = 0.0;
        landed = free_spot_on_table(from.head<2>(), dropped, d);
      }
      if (landed) {
        objects_ = dropped;
        gripper_ = from;
        rep.outcome = "dropped";
        rep.error = a_name + " slipped from the gripper on the way and fell";
        return rep;
      }
    }
    return std::nullopt;
  }

  std::optional<ActionReport> misplace() {
    if (injected == "misplaced" && !to_table) {
      // Ends beside the target (on the table, next_to it) instead of on or in it.
      std::vector<Object> beside = objects_;
      Object& m = beside[static_cast<std::size_t>(ai)];
      const Object& target = beside[static_cast<std::size_t>(bi)];
      const double reach_out = 0.5 * std::max(target.size.x(), target.size.y()) + 0.5 * std::max(a.size.x(), a.size.y()) + 0.04;
      const double start = std::uniform_real_distribution<double>(0.0, 2 * std::numbers::pi)(rng);
      bool ok = false;
      for (int k = 0; k < 24 && !ok; ++k) {
        for (double extra = 0.0; extra <= 0.04 && !ok; extra += 0.01) {
          const double ang = start + 2 * std::numbers::pi * k / 24;
          m.position = {target.position.x() + (reach_out + extra) * std::cos(ang), target.position.y() + (reach_out + extra) * std::sin(ang), 0.0};
          ok = layout_ok(beside) && holds(relations(beside), a_name, "next_to", b_name);
        }
      }
      if (ok) {
        objects_ = beside;
        gripper_ = m.position + Eigen::Vector3d(0, 0, a.size.z() + kAbove);
        rep.outcome = "misplaced";
        rep.error = a_name + " was put down beside " + b_name + " instead of " + (target.info().container ? "in" : "on") + " it";
        return rep;
      }
    }
    return std::nullopt;
  }

  ActionReport finish() {
    if (injected == "dropped" || injected == "misplaced") rep.injected.clear();  // found no place to apply it
    objects_ = after;
    gripper_ = pre_place;
    const std::string expect = to_table ? "" : (b->info().container ? "in" : "on");
    const auto now = relations(objects_);
    if (!to_table && !holds(now, a_name, expect, b_name)) {
      throw std::logic_error("tabletop: placing " + a_name + " " + expect + " " + b_name + " did not give that relation");
    }
    rep.outcome = "success";
    rep.success = true;
    return rep;  }

  const Scene& scene_;
  const WorldOptions& options_;
  std::vector<Object>& objects_;
  Eigen::Vector3d& gripper_;
  const std::string& a_name;
  const std::string& b_name;
  const std::uint64_t seed;
  std::mt19937_64 rng;
  int ai = -1, bi = -1;
  bool to_table = false;
  Object a;
  std::optional<Object> b_copy;
  const Object* b = nullptr;
  std::vector<Relation> rels;
  std::optional<Object> a_in;  // the container A is in, if any
  std::string injected;
  Eigen::Vector3d lower, upper;  // the arm's workspace
  std::vector<Object> after;     // the state once A is where it goes
  bool front_entry = false;      // into the microwave: horizontally through its door
  Eigen::Vector3d grasp, pre_grasp, place, pre_place;
  ActionReport rep;
  std::unique_ptr<CollisionScene> without_a;
  const Load empty{};
  const Load carrying{&a, false};
  const Load placing{&a, true};
  world::MotionPlan transfer;
};

}  // namespace

ActionReport TabletopWorld::pick_and_place(const std::string& a_name, const std::string& b_name, std::uint64_t seed) {
  return PickAndPlace(scene_, options_, objects_, gripper_, a_name, b_name, seed).run();
}

ActionReport TabletopWorld::operate_door(const std::string& a_name, bool open, std::uint64_t seed) {
  const int ai = index_of(objects_, a_name);
  if (ai < 0) return refused("there is no object named '" + a_name + "'" + did_you_mean(a_name, names_of(objects_)));
  const Object& a = objects_[static_cast<std::size_t>(ai)];
  if (a.info().shape != Shape::kMicrowave) return refused("cannot " + std::string(open ? "open " : "close ") + a_name + ": a " + a.kind + " has no door");
  if (open == a.door_open()) return refused(a_name + "'s door is already " + (open ? "open" : "closed"));

  const double from = a.door, to = open ? std::numbers::pi / 2 : 0.0;
  // The door must be able to swing: nothing may stand in its sweep.
  for (int k = 0; k <= 18; ++k) {
    const Object d = door_box(a, from + (to - from) * k / 18.0);
    for (std::size_t i = 0; i < objects_.size(); ++i) {
      if (static_cast<int>(i) == ai) continue;
      const Object& o = objects_[i];
      const double zo = std::min(o.top(), d.top()) - std::max(o.bottom(), d.bottom());
      if (inside_cavity(a, o.position + Eigen::Vector3d(0, 0, 0.01))) continue;
      if (zo > 0.003 && footprint_gap(o, d) == 0.0) {
        ActionReport rep;
        rep.executed = true;
        rep.outcome = "blocked";
        rep.blocking = o.name;
        rep.error = std::string("cannot ") + (open ? "open " : "close ") + a_name + ": its door would hit " + o.name;
        return rep;
      }
    }
  }
  // Reach the handle (free edge of the door, mid-height).
  const Eigen::Vector3d handle = door_pose(a, a.door) * Eigen::Vector3d(-kDoorThickness - 0.05, door_width(a) - 0.03, 0.5 * a.size.z());
  const Eigen::Vector3d approach = door_pose(a, a.door) * Eigen::Vector3d(-kDoorThickness - 0.12, door_width(a) - 0.03, 0.5 * a.size.z());
  const Eigen::Vector2d tlo = scene_.table.center - 0.5 * scene_.table.size, thi = scene_.table.center + 0.5 * scene_.table.size;
  auto cs = collision_scene(scene_.table, objects_, {});
  world::MotionRequest req{gripper_, approach, {tlo.x() - 0.3, tlo.y() - 0.3, 0.0}, {thi.x() + 0.05, thi.y() + 0.3, 0.65}, validity(*cs, Load{})};
  req.time_limit = options_.plan_time;
  req.seed = seed;
  const auto reach = world::plan_motion(req);
  ActionReport rep;
  rep.executed = true;
  if (!reach.solved) {
    rep.outcome = "blocked";
    rep.blocking = blocker_at(*cs, Load{}, approach);
    rep.error = "no collision-free path to " + a_name + "'s handle: blocked by " + rep.blocking;
    return rep;
  }
  rep.path = reach.waypoints;
  rep.path.push_back(handle);
  std::mt19937_64 rng(seed);
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  if (u < options_.failures.grasp_miss) {
    rep.outcome = "grasp_miss";
    rep.injected = "grasp_miss";
    rep.error = "the gripper slipped off " + a_name + "'s handle: the door stayed " + (open ? "closed" : "open");
    gripper_ = approach;
    return rep;
  }
  objects_[static_cast<std::size_t>(ai)].door = to;
  gripper_ = door_pose(objects_[static_cast<std::size_t>(ai)], to) * Eigen::Vector3d(-kDoorThickness - 0.12, door_width(a) - 0.03, 0.5 * a.size.z());
  rep.outcome = "success";
  rep.success = true;
  return rep;
}

}  // namespace sgflow::tabletop
