#include "raytracer.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <stdexcept>

namespace sgflow::world {

namespace {

// One Embree device per process, single-threaded builds: the simulators render on the worker that fires
// their stage, and results must not depend on a thread pool.
RTCDevice device() {
  static RTCDevice dev = [] {
    RTCDevice d = rtcNewDevice("threads=1,set_affinity=0");
    if (d == nullptr) throw std::runtime_error("Embree: cannot create a device (rtcNewDevice failed)");
    rtcSetDeviceErrorFunction(
        d, [](void*, RTCError code, const char* str) { std::fprintf(stderr, "Embree error %d: %s\n", static_cast<int>(code), str ? str : ""); },
        nullptr);
    return d;
  }();
  return dev;
}

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3f closest_on_triangle(const Eigen::Vector3f& p, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                                    const Eigen::Vector3f& c) {
  const Eigen::Vector3f ab = b - a, ac = c - a, ap = p - a;
  const float d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3f bp = p - b;
  const float d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3f cp = p - c;
  const float d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const float denom = 1.0F / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace

struct RayScene::Impl {
  RTCScene scene = nullptr;
  bool committed = false;
  std::vector<Mesh> meshes;  // by geometry id
  std::vector<Material> materials;
  std::vector<std::uint16_t> instances;
  std::size_t triangles = 0;

  Impl() {
    scene = rtcNewScene(device());
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
  }
  ~Impl() { rtcReleaseScene(scene); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
};

struct PointQueryState {
  const RayScene::Impl* impl;
  std::optional<RayScene::Nearest> best;
};

RayScene::RayScene() : impl_(std::make_unique<Impl>()) {}
RayScene::~RayScene() = default;
RayScene::RayScene(RayScene&&) noexcept = default;
RayScene& RayScene::operator=(RayScene&&) noexcept = default;

unsigned RayScene::add(const Mesh& mesh, const Material& material, std::uint16_t instance) {
  if (impl_->committed) throw std::logic_error("RayScene::add after commit");
  RTCGeometry g = rtcNewGeometry(device(), RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    v[3 * i] = mesh.vertices[i].x();
    v[3 * i + 1] = mesh.vertices[i].y();
    v[3 * i + 2] = mesh.vertices[i].z();
  }
  auto* t = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
  }
  rtcCommitGeometry(g);
  const unsigned id = rtcAttachGeometry(impl_->scene, g);
  rtcReleaseGeometry(g);
  if (impl_->meshes.size() <= id) {
    impl_->meshes.resize(id + 1);
    impl_->materials.resize(id + 1);
    impl_->instances.resize(id + 1, 0);
  }
  impl_->meshes[id] = mesh;
  impl_->materials[id] = material;
  impl_->instances[id] = instance;
  impl_->triangles += mesh.triangles.size();
  return id;
}

void RayScene::commit() {
  rtcCommitScene(impl_->scene);
  impl_->committed = true;
}

std::optional<RayScene::Hit> RayScene::cast(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float max_distance) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  const Eigen::Vector3f d = direction.normalized();
  rh.ray.org_x = origin.x();
  rh.ray.org_y = origin.y();
  rh.ray.org_z = origin.z();
  rh.ray.dir_x = d.x();
  rh.ray.dir_y = d.y();
  rh.ray.dir_z = d.z();
  rh.ray.tnear = 0.0F;
  rh.ray.tfar = max_distance;
  rh.ray.mask = std::numeric_limits<unsigned>::max();
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;
  Hit h;
  h.distance = rh.ray.tfar;
  h.point = origin + d * rh.ray.tfar;
  h.normal = Eigen::Vector3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
  if (h.normal.dot(d) > 0) h.normal = -h.normal;
  h.geometry = rh.hit.geomID;
  h.instance = impl_->instances[rh.hit.geomID];
  return h;
}

bool RayScene::occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float max_distance) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay r{};
  const Eigen::Vector3f d = direction.normalized();
  r.org_x = origin.x();
  r.org_y = origin.y();
  r.org_z = origin.z();
  r.dir_x = d.x();
  r.dir_y = d.y();
  r.dir_z = d.z();
  r.tnear = 0.0F;
  r.tfar = max_distance;
  r.mask = std::numeric_limits<unsigned>::max();
  rtcOccluded1(impl_->scene, &ctx, &r);
  return r.tfar < 0.0F;  // Embree sets tfar to -inf on a hit
}

std::optional<RayScene::Nearest> RayScene::nearest(const Eigen::Vector3f& p, float radius) const {
  RTCPointQuery q{};
  q.x = p.x();
  q.y = p.y();
  q.z = p.z();
  q.radius = radius;
  q.time = 0.0F;
  RTCPointQueryContext ctx;
  rtcInitPointQueryContext(&ctx);
  PointQueryState state{impl_.get(), std::nullopt};
  rtcPointQuery(
      impl_->scene, &q, &ctx,
      [](RTCPointQueryFunctionArguments* args) -> bool {
        auto* s = static_cast<PointQueryState*>(args->userPtr);
        const Mesh& m = s->impl->meshes[args->geomID];
        const auto& tri = m.triangles[args->primID];
        const Eigen::Vector3f at(args->query->x, args->query->y, args->query->z);
        const Eigen::Vector3f c = closest_on_triangle(at, m.vertices[tri[0]], m.vertices[tri[1]], m.vertices[tri[2]]);
        const float d = (c - at).norm();
        if (d < args->query->radius) {
          args->query->radius = d;
          s->best = RayScene::Nearest{d, s->impl->instances[args->geomID]};
          return true;
        }
        return false;
      },
      &state);
  return state.best;
}

const Material& RayScene::material(unsigned geometry) const { return impl_->materials.at(geometry); }
std::uint16_t RayScene::instance(unsigned geometry) const { return impl_->instances.at(geometry); }
std::size_t RayScene::triangle_count() const { return impl_->triangles; }

Camera Camera::look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, int width, int height, double hfov_deg,
                       const Eigen::Vector3d& up) {
  Camera c;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 0.5 * width / std::tan(0.5 * hfov_deg * 3.14159265358979323846 / 180.0);
  c.cx = 0.5 * width - 0.5;
  c.cy = 0.5 * height - 0.5;
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up);
  if (x.norm() < 1e-9) x = z.cross(Eigen::Vector3d::UnitY());
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);  // image down
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  c.pose = Eigen::Isometry3d::Identity();
  c.pose.linear() = r;
  c.pose.translation() = eye;
  return c;
}

std::optional<Eigen::Vector2d> Camera::project(const Eigen::Vector3d& p_base) const {
  const Eigen::Vector3d p = pose.inverse() * p_base;
  if (p.z() <= 1e-6) return std::nullopt;
  return Eigen::Vector2d(fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy);
}

namespace {

// A small, fast generator for sensor noise (xoshiro128+ seeded by splitmix64); approximately Gaussian
// samples from the sum of four uniforms (Irwin-Hall), scaled to unit variance.
class NoiseSource {
 public:
  explicit NoiseSource(std::uint64_t seed) {
    for (auto& s : s_) {
      seed += 0x9E3779B97F4A7C15ULL;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      s = static_cast<std::uint32_t>(z ^ (z >> 31));
    }
  }
  float gaussian() {
    float sum = 0;
    for (int i = 0; i < 4; ++i) sum += static_cast<float>(next() >> 8) * (1.0F / 16777216.0F);
    return (sum - 2.0F) * 1.7320508F;  // variance of the sum is 4/12
  }
  float uniform() { return static_cast<float>(next() >> 8) * (1.0F / 16777216.0F); }  // in [0, 1)

 private:
  std::uint32_t next() {
    const std::uint32_t r = s_[0] + s_[3];
    const std::uint32_t t = s_[1] << 9;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = (s_[3] << 11) | (s_[3] >> 21);
    return r;
  }
  std::uint32_t s_[4]{};
};

std::uint8_t to_byte(float v) { return static_cast<std::uint8_t>(std::clamp(v + 0.5F, 0.0F, 255.0F)); }

}  // namespace

RgbdImage render(const RayScene& scene, const Camera& camera, const Lighting& light, const RenderOptions& options,
                 std::uint16_t instances) {
  const RayScene::Impl& impl = scene.impl();
  RgbdImage img;
  img.width = camera.width;
  img.height = camera.height;
  const std::size_t n = static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height);
  img.rgb.assign(3 * n, 0);
  img.depth.assign(n, 0.0F);
  if (options.masks) {
    img.mask.assign(n, 0);
    img.boxes.assign(instances, InstanceBox{});
  }

  const Eigen::Matrix3f rot = camera.pose.linear().cast<float>();
  const Eigen::Vector3f eye = camera.pose.translation().cast<float>();
  const Eigen::Vector3f forward = rot.col(2);
  const float ifx = static_cast<float>(1.0 / camera.fx), ify = static_cast<float>(1.0 / camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  const Eigen::Vector3f to_light = light.to_light.normalized();

  RTCIntersectContext primary_ctx;
  rtcInitIntersectContext(&primary_ctx);
  primary_ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  RTCIntersectContext shadow_ctx;
  rtcInitIntersectContext(&shadow_ctx);

  alignas(64) RTCRayHit16 rh;
  alignas(64) RTCRay16 shadow;
  alignas(64) int valid[16];
  alignas(64) int shadow_valid[16];
  float dir_dot[16];
  int px[16], py[16];
  // The realistic model's per-pixel surface facts (reflectance, angle of incidence), kept only when used.
  const bool surface_dropout = options.dark_dropout > 0 || options.grazing_deg > 0;
  std::vector<float> luminance, incidence;
  if (surface_dropout) {
    luminance.assign(n, 1.0F);
    incidence.assign(n, 1.0F);
  }
  Eigen::Vector3f normal[16], point[16], albedo[16];

  for (int ty = 0; ty < camera.height; ty += 4) {
    for (int tx = 0; tx < camera.width; tx += 4) {
      for (int k = 0; k < 16; ++k) {
        const int x = tx + (k & 3), y = ty + (k >> 2);
        px[k] = x;
        py[k] = y;
        valid[k] = (x < camera.width && y < camera.height) ? -1 : 0;
        const Eigen::Vector3f d_cam((static_cast<float>(x) - cx) * ifx, (static_cast<float>(y) - cy) * ify, 1.0F);
        const Eigen::Vector3f d = (rot * d_cam).normalized();
        dir_dot[k] = d.dot(forward);
        rh.ray.org_x[k] = eye.x();
        rh.ray.org_y[k] = eye.y();
        rh.ray.org_z[k] = eye.z();
        rh.ray.dir_x[k] = d.x();
        rh.ray.dir_y[k] = d.y();
        rh.ray.dir_z[k] = d.z();
        rh.ray.tnear[k] = 0.01F;
        rh.ray.tfar[k] = options.max_range / std::max(dir_dot[k], 1e-3F);
        rh.ray.mask[k] = std::numeric_limits<unsigned>::max();
        rh.ray.time[k] = 0.0F;
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, impl.scene, &primary_ctx, &rh);

      for (int k = 0; k < 16; ++k) {
        shadow_valid[k] = 0;
        // Every lane holds a well-formed ray, the ones masked off too: Embree's AVX2 path (a CPU without
        // AVX-512 splits the 16-wide packet) checked the rays of masked-off lanes and aborted on the
        // garbage left there (an assertion of Debian's build), on an AMD EPYC.
        shadow.org_x[k] = shadow.org_y[k] = shadow.org_z[k] = 0.0F;
        shadow.dir_x[k] = shadow.dir_y[k] = 0.0F;
        shadow.dir_z[k] = 1.0F;
        shadow.tnear[k] = 0.0F;
        shadow.tfar[k] = 0.0F;
        shadow.mask[k] = 0;
        shadow.time[k] = 0.0F;
        shadow.flags[k] = 0;
        if (valid[k] == 0 || rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) continue;
        const unsigned g = rh.hit.geomID[k];
        const Eigen::Vector3f d(rh.ray.dir_x[k], rh.ray.dir_y[k], rh.ray.dir_z[k]);
        point[k] = eye + d * rh.ray.tfar[k];
        Eigen::Vector3f nrm(rh.hit.Ng_x[k], rh.hit.Ng_y[k], rh.hit.Ng_z[k]);
        nrm.normalize();
        if (nrm.dot(d) > 0) nrm = -nrm;
        normal[k] = nrm;
        albedo[k] = shade_albedo(impl.materials[g], point[k]);
        if (options.shadows && nrm.dot(to_light) > 0) {
          const Eigen::Vector3f o = point[k] + nrm * 1e-3F;
          shadow.org_x[k] = o.x();
          shadow.org_y[k] = o.y();
          shadow.org_z[k] = o.z();
          shadow.dir_x[k] = to_light.x();
          shadow.dir_y[k] = to_light.y();
          shadow.dir_z[k] = to_light.z();
          shadow.tnear[k] = 0.0F;
          shadow.tfar[k] = 100.0F;
          shadow.mask[k] = std::numeric_limits<unsigned>::max();
          shadow.time[k] = 0.0F;
          shadow.flags[k] = 0;
          shadow_valid[k] = -1;
        }
      }
      const bool any_shadow = std::any_of(std::begin(shadow_valid), std::end(shadow_valid), [](int v) { return v != 0; });
      if (options.shadows && any_shadow) rtcOccluded16(shadow_valid, impl.scene, &shadow_ctx, &shadow);

      for (int k = 0; k < 16; ++k) {
        if (valid[k] == 0) continue;
        const std::size_t idx = static_cast<std::size_t>(py[k]) * static_cast<std::size_t>(camera.width) + static_cast<std::size_t>(px[k]);
        Eigen::Vector3f c;
        if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
          c = light.background;
        } else {
          const float lambert = std::max(0.0F, normal[k].dot(to_light));
          const bool lit = lambert > 0 && (!options.shadows || (shadow_valid[k] != 0 && shadow.tfar[k] >= 0.0F));
          const float sky = light.ambient * (0.75F + 0.25F * normal[k].z());
          c = albedo[k].cwiseProduct(light.light_color * (lit ? lambert * (1.0F - light.ambient) : 0.0F) +
                                     Eigen::Vector3f::Constant(sky));
          img.depth[idx] = rh.ray.tfar[k] * dir_dot[k];
          if (surface_dropout) {
            luminance[idx] = 0.2126F * albedo[k].x() + 0.7152F * albedo[k].y() + 0.0722F * albedo[k].z();
            incidence[idx] = -normal[k].dot(Eigen::Vector3f(rh.ray.dir_x[k], rh.ray.dir_y[k], rh.ray.dir_z[k]));
          }
          if (options.masks) {
            const std::uint16_t inst = impl.instances[rh.hit.geomID[k]];
            img.mask[idx] = inst;
            if (inst > 0 && inst <= instances) {
              InstanceBox& b = img.boxes[inst - 1];
              if (b.pixels == 0) {
                b.x0 = b.x1 = px[k];
                b.y0 = b.y1 = py[k];
              } else {
                b.x0 = std::min(b.x0, px[k]);
                b.x1 = std::max(b.x1, px[k]);
                b.y0 = std::min(b.y0, py[k]);
                b.y1 = std::max(b.y1, py[k]);
              }
              ++b.pixels;
            }
          }
        }
        img.rgb[3 * idx] = to_byte(255.0F * c.x());
        img.rgb[3 * idx + 1] = to_byte(255.0F * c.y());
        img.rgb[3 * idx + 2] = to_byte(255.0F * c.z());
      }
    }
  }

  if (options.exposure != 1.0F) {
    for (auto& c : img.rgb) c = to_byte(options.exposure * static_cast<float>(c));
  }
  const bool realistic_depth = options.depth_step > 0 || options.stereo_baseline > 0 || options.edge_dropout > 0 || surface_dropout;
  if (realistic_depth) {
    // Dropouts are decided on the exact depth, before noise and quantisation, with their own generator
    // (the noise below draws the same numbers as without them).
    NoiseSource drop(options.noise_seed ^ 0x5DEECE66DULL);
    auto uniform = [&drop] { return drop.uniform(); };
    const std::vector<float> exact = img.depth;
    const int w = camera.width, h = camera.height;
    const float fb = static_cast<float>(camera.fx) * options.stereo_baseline;  // disparity (px) = fb / z
    const float cos_grazing = options.grazing_deg > 0 ? std::cos(options.grazing_deg * 3.14159265F / 180.0F) : -1.0F;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
        const float z = exact[i];
        if (z <= 0) continue;
        bool lost = false;
        // Occlusion of the second viewpoint (displaced by the baseline along +x): a surface point is
        // hidden when a nearer surface within the disparity difference to its right covers it.
        if (fb > 0) {
          const int reach = std::min(w - 1 - x, static_cast<int>(fb / z) + 1);
          for (int d = 1; d <= reach && !lost; ++d) {
            const float zq = exact[i + static_cast<std::size_t>(d)];
            lost = zq > 0 && zq < z && fb * (1.0F / zq - 1.0F / z) >= static_cast<float>(d);
          }
        }
        if (!lost && options.edge_dropout > 0) {
          bool edge = false;
          if (x > 0) edge |= std::abs(exact[i - 1] - z) > options.edge_jump;
          if (x + 1 < w) edge |= std::abs(exact[i + 1] - z) > options.edge_jump;
          if (y > 0) edge |= std::abs(exact[i - static_cast<std::size_t>(w)] - z) > options.edge_jump;
          if (y + 1 < h) edge |= std::abs(exact[i + static_cast<std::size_t>(w)] - z) > options.edge_jump;
          if (edge) lost = uniform() < options.edge_dropout;
        }
        if (!lost && surface_dropout) {
          if (options.dark_dropout > 0 && luminance[i] < options.dark_albedo) lost = uniform() < options.dark_dropout;
          if (incidence[i] < cos_grazing) lost = true;
        }
        if (lost) img.depth[i] = 0.0F;
      }
    }
  }
  if (options.rgb_noise > 0 || options.depth_noise > 0) {
    NoiseSource noise(options.noise_seed);
    for (std::size_t i = 0; i < n; ++i) {
      if (options.rgb_noise > 0) {
        for (int ch = 0; ch < 3; ++ch) {
          img.rgb[3 * i + ch] = to_byte(static_cast<float>(img.rgb[3 * i + ch]) + options.rgb_noise * noise.gaussian());
        }
      }
      if (options.depth_noise > 0 && img.depth[i] > 0) {
        const float z = img.depth[i];
        img.depth[i] = std::max(0.0F, z + options.depth_noise * z * z * noise.gaussian());
      }
    }
  }
  if (options.depth_step > 0) {
    // Disparity is measured in steps: depth takes the values 1 / (k * step) for whole k, about
    // depth_step * z^2 apart at range z.
    for (auto& z : img.depth) {
      if (z > 0) z = 1.0F / (options.depth_step * std::max(1.0F, std::round(1.0F / (options.depth_step * z))));
    }
  }
  return img;
}

}  // namespace sgflow::world
