// The tabletop world: the current state of a scene, rendered by the shared Embree renderer from the
// end-effector camera's sweep (or the fixed single camera), and changed by actions executed along OMPL
// paths, with seeded failure injection.
#pragma once

#include "scene.hpp"

#include "raytracer.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sgflow::tabletop {

struct FailureRates {
  double grasp_miss = 0;  // the object stays where it was
  double drop = 0;        // falls from the path and lands under it
  double misplace = 0;    // ends next_to the target instead of on/in it
  double blocked = 0;     // something gets in the way: nothing moves, the result names it
};

/// A sensing profile (stages/sim/README.md "Sensing profiles"): the depth camera's error model, the RGB
/// camera's noise and exposure, the arm's camera pose error and the pattern of the sweep. `clean` is the
/// exact sensor of the original world; `realistic` a structured-light / stereo RGB-D camera on an arm.
struct SensingProfile {
  std::string name = "clean";
  float rgb_noise = 0;         // 8-bit levels
  float depth_noise = 0;       // metres at 1 m (grows with range squared)
  float depth_step = 0;        // depth quantisation step at 1 m (grows with range squared)
  float stereo_baseline = 0;   // metres: occlusion of the projector / second imager at object edges
  float edge_dropout = 0;      // probability of no depth at a depth discontinuity
  float edge_jump = 0.02F;     // metres: a discontinuity
  float dark_albedo = 0;       // albedo luminance below which ...
  float dark_dropout = 0;      // ... a pixel gives no depth with this probability
  float grazing_deg = 0;       // no depth beyond this angle of incidence (0: off)
  double exposure_sd = 0;      // per view: the RGB gain is exp(N(0, exposure_sd))
  double pose_sd_m = 0;        // per view and axis: the rendered camera's position error, metres
  double pose_sd_deg = 0;      // per view: the rendered camera's rotation error (about a random axis), degrees
  int views = 0;               // views per sweep when neither the stage nor the caller says (0: the scene's)
  double scan = 0;             // metres: view v aims at look_at moved sideways by (-1)^v * scan
};
/// The profile of that name: clean or realistic. Throws std::invalid_argument for another name.
SensingProfile sensing_profile(const std::string& name);
const std::vector<std::string>& sensing_profile_names();
/// The renderer's options that carry a profile's sensor model (noise, quantisation, dropouts); shadows,
/// masks, the seed and the per-view exposure are the caller's.
world::RenderOptions sensor_options(const SensingProfile& profile);

struct WorldOptions {
  int width = 640;
  int height = 480;
  double hfov_deg = 60.0;
  int views = 0;              // 0: the scene's camera.views
  bool single_view = false;   // the harsh setting: the fixed camera, with the scene's occluders
  bool shadows = true;
  bool masks = true;
  float rgb_noise = 0.0F;     // 8-bit levels
  float depth_noise = 0.0F;   // metres at 1 m range (grows with range squared)
  std::string profile = "clean";  // sensing_profile(); a non-zero rgb_noise / depth_noise above replaces the profile's
  bool randomize = false;     // start from a seeded random configuration of the scene
  std::uint64_t seed = 1;
  FailureRates failures;
  double plan_time = 2.0;     // OMPL time limit per motion, seconds
};

struct View {
  world::Camera camera;                  // the commanded camera (its pose is what the frame carries)
  world::RgbdImage image;
  Eigen::Isometry3d true_pose = Eigen::Isometry3d::Identity();  // where the camera really was (evaluation only)
};

/// What an action did. `outcome` is one of success, grasp_miss, dropped, misplaced, blocked, refused.
struct ActionReport {
  bool executed = false;  // the robot attempted it (false: refused before moving)
  bool success = false;
  std::string outcome;
  std::string error;      // a sentence saying what went wrong
  std::string blocking;   // outcome blocked: the object in the way
  std::string injected;   // the failure the injector chose, if any
  std::vector<Eigen::Vector3d> path;  // end-effector waypoints, base frame
};

class TabletopWorld {
 public:
  TabletopWorld(Scene scene, WorldOptions options);
  ~TabletopWorld();
  TabletopWorld(const TabletopWorld&) = delete;
  TabletopWorld& operator=(const TabletopWorld&) = delete;

  [[nodiscard]] const Scene& scene() const { return scene_; }
  [[nodiscard]] const WorldOptions& options() const { return options_; }
  /// The objects as they are now (occluders included in single-view mode).
  [[nodiscard]] const std::vector<Object>& objects() const { return objects_; }
  [[nodiscard]] std::vector<Object>& mutable_objects();
  [[nodiscard]] int step() const { return step_; }
  [[nodiscard]] const SensingProfile& sensing() const { return sensing_; }
  /// The commanded cameras of the sweep (what perception is told).
  [[nodiscard]] std::vector<world::Camera> cameras() const;
  /// Renders every view of the current state.
  [[nodiscard]] std::vector<View> capture();
  /// Renders one view: `camera` is the commanded pose and is what the view carries; the image is
  /// rendered from it moved by the profile's pose error (the true pose, `View::true_pose`).
  [[nodiscard]] View render_view(const world::Camera& camera, int view_index);
  /// What a view of the current state is rendered from, kept apart from the world: the committed ray
  /// scene (shared, so it outlives the world's next change) and the step.
  struct RenderState {
    std::shared_ptr<const world::RayScene> rays;
    int step = 0;
    std::size_t objects = 0;
  };
  /// Builds the ray scene of the current state if it is not built yet.
  [[nodiscard]] RenderState render_state();
  /// render_view of a state captured earlier. Reads only the world's options (fixed at construction) and
  /// `state`, so several may run at once, on any threads, while the world moves on (Embree's queries are
  /// thread-safe once the scene is committed).
  [[nodiscard]] View render_view(const world::Camera& camera, int view_index, const RenderState& state) const;
  [[nodiscard]] std::vector<Relation> truth() const { return relations(objects_); }

  /// pick_and_place(A, B) with B an object or "table", open(A), close(A). Advances the step unless refused.
  ActionReport execute(const std::string& action, const std::vector<std::string>& arguments);

  /// The shared ray scene of the current state (rebuilt after a change).
  [[nodiscard]] const world::RayScene& ray_scene();

 private:
  ActionReport pick_and_place(const std::string& a, const std::string& b, std::uint64_t seed);
  ActionReport operate_door(const std::string& a, bool open, std::uint64_t seed);

  Scene scene_;
  WorldOptions options_;
  SensingProfile sensing_;
  std::vector<Object> objects_;
  int step_ = 0;
  Eigen::Vector3d home_;
  Eigen::Vector3d gripper_;
  std::shared_ptr<const world::RayScene> rays_;
};

/// The meshes and materials an object is rendered with, in the base frame.
std::vector<std::pair<world::Mesh, world::Material>> object_meshes(const Object& object);

}  // namespace sgflow::tabletop
