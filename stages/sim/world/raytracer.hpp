// The Embree ray tracer every simulated world shares: a scene of triangle meshes tagged with instance ids
// and materials, single-ray and packet queries, nearest-surface point queries (collision checking for
// OMPL), and the RGB-D renderer with lighting, shadows, sensor noise, instance masks and ground-truth boxes.
// Embree's own headers stay in raytracer.cpp.
#pragma once

#include "mesh.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sgflow::world {

/// A scene for ray queries. Add meshes, commit, then query (queries are const and thread-safe).
/// Built with Embree's robust flag: rays do not leak through edges shared by two triangles.
class RayScene {
 public:
  RayScene();
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;
  RayScene(RayScene&&) noexcept;
  RayScene& operator=(RayScene&&) noexcept;

  /// Adds a mesh; `instance` tags its pixels in masks and its hits in queries (0: background).
  /// Returns the geometry id.
  unsigned add(const Mesh& mesh, const Material& material, std::uint16_t instance);
  void commit();

  struct Hit {
    float distance = 0;       // along the (unit) ray direction
    Eigen::Vector3f point;
    Eigen::Vector3f normal;   // unit, facing the ray's origin
    unsigned geometry = 0;
    std::uint16_t instance = 0;
  };
  /// First surface along a ray within max_distance.
  [[nodiscard]] std::optional<Hit> cast(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                                        float max_distance = 1e30F) const;
  /// Whether anything lies along the ray within max_distance.
  [[nodiscard]] bool occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float max_distance) const;

  struct Nearest {
    float distance;
    std::uint16_t instance;
  };
  /// The closest surface point within `radius` of p (Embree point query), or nothing.
  [[nodiscard]] std::optional<Nearest> nearest(const Eigen::Vector3f& p, float radius) const;

  [[nodiscard]] const Material& material(unsigned geometry) const;
  [[nodiscard]] std::uint16_t instance(unsigned geometry) const;
  [[nodiscard]] std::size_t triangle_count() const;

  struct Impl;  // the Embree handles and the meshes, defined in raytracer.cpp
  [[nodiscard]] const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// A pinhole camera: pixel u = fx * X / Z + cx, v = fy * Y / Z + cy in the camera frame (x right, y down,
/// z forward: the optical frame), and its pose in the world (base) frame.
struct Camera {
  int width = 640;
  int height = 480;
  double fx = 554.3, fy = 554.3, cx = 319.5, cy = 239.5;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // camera (optical frame) in base

  /// A camera at `eye` looking at `target`, with `up` the world direction that appears up in the image,
  /// and the given horizontal field of view.
  static Camera look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, int width, int height, double hfov_deg,
                        const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());
  /// Projects a base-frame point; nothing when it is behind the camera.
  [[nodiscard]] std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& p_base) const;
};

struct Lighting {
  Eigen::Vector3f to_light = Eigen::Vector3f(-0.35F, 0.25F, 0.9F).normalized();  // direction towards the key light
  Eigen::Vector3f light_color{1.0F, 0.97F, 0.92F};
  float ambient = 0.28F;                                                      // sky/fill share
  Eigen::Vector3f background{0.78F, 0.82F, 0.88F};                            // no return
};

struct RenderOptions {
  bool shadows = true;
  bool masks = true;          // evaluation only: instance ids per pixel and ground-truth boxes
  float rgb_noise = 0.0F;     // standard deviation in 8-bit levels
  float depth_noise = 0.0F;   // standard deviation at 1 m, growing with the square of the range (structured light)
  std::uint64_t noise_seed = 0;
  float max_range = 10.0F;    // metres; farther surfaces give depth 0 (no return)
  // The realistic sensor model (stages/sim/README.md "Sensing profiles"); every one off by default, and
  // with all of them off the image is bit-identical to the renderer without them.
  float depth_step = 0.0F;        // depth quantisation: the step at 1 m in metres, growing with range squared (disparity steps)
  float stereo_baseline = 0.0F;   // metres between the depth camera and its projector / second imager (along the image x axis):
                                  // surfaces the second one cannot see (left of a nearer edge) give no depth
  float edge_dropout = 0.0F;      // probability that a pixel at a depth discontinuity (a 4-neighbour more than edge_jump away) gives no depth
  float edge_jump = 0.02F;        // metres: what counts as a discontinuity
  float dark_albedo = 0.0F;       // surfaces with an albedo luminance below it return too little light ...
  float dark_dropout = 0.0F;      // ... and give no depth with this probability
  float grazing_deg = 0.0F;       // surfaces seen more obliquely than this angle of incidence give no depth (0: off)
  float exposure = 1.0F;          // gain on the 8-bit RGB values (auto-exposure of this view)
};

struct InstanceBox {
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive pixel bounds of the visible pixels
  std::uint32_t pixels = 0;
};

struct RgbdImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;    // width * height * 3
  std::vector<float> depth;         // metres along the optical axis; 0 = no return
  std::vector<std::uint16_t> mask;  // instance id per pixel (0 = background); empty unless masks
  std::vector<InstanceBox> boxes;   // boxes[id - 1] for instance id; empty unless masks
};

/// Renders one view: primary rays in 4x4 packets (rtcIntersect16), shadow rays in packets (rtcOccluded16),
/// Lambertian shading of a key light with hard shadows plus ambient light, then optional sensor noise.
/// `instances` is the largest instance id used (sizes the boxes).
RgbdImage render(const RayScene& scene, const Camera& camera, const Lighting& light, const RenderOptions& options,
                 std::uint16_t instances);

}  // namespace sgflow::world
