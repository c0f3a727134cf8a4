#include "mesh.hpp"

#include <cmath>
#include <numbers>

namespace sgflow::world {

void Mesh::append(const Mesh& other) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.emplace_back(t.array() + base);
}

Mesh Mesh::transformed(const Eigen::Isometry3d& pose) const {
  Mesh out;
  out.triangles = triangles;
  out.vertices.reserve(vertices.size());
  const Eigen::Isometry3f p = pose.cast<float>();
  for (const auto& v : vertices) out.vertices.emplace_back(p * v);
  return out;
}

Mesh make_box_between(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back(static_cast<float>((i & 1) ? hi.x() : lo.x()), static_cast<float>((i & 2) ? hi.y() : lo.y()),
                            static_cast<float>((i & 4) ? hi.z() : lo.z()));
  }
  // Two triangles per face, wound counter-clockwise seen from outside.
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    m.triangles.emplace_back(f[0], f[1], f[2]);
    m.triangles.emplace_back(f[0], f[2], f[3]);
  }
  return m;
}

Mesh make_box(const Eigen::Vector3d& size) { return make_box_between(-0.5 * size, 0.5 * size); }

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// A ring of `segments` vertices at height z; returns the index of its first vertex.
int ring(Mesh& m, double radius, double z, int segments) {
  const int first = static_cast<int>(m.vertices.size());
  for (int i = 0; i < segments; ++i) {
    const double a = kTwoPi * i / segments;
    m.vertices.emplace_back(static_cast<float>(radius * std::cos(a)), static_cast<float>(radius * std::sin(a)), static_cast<float>(z));
  }
  return first;
}

// Quads between two rings; `outward` chooses the winding.
void band(Mesh& m, int lower, int upper, int segments, bool outward) {
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    if (outward) {
      m.triangles.emplace_back(lower + i, lower + j, upper + j);
      m.triangles.emplace_back(lower + i, upper + j, upper + i);
    } else {
      m.triangles.emplace_back(lower + i, upper + j, lower + j);
      m.triangles.emplace_back(lower + i, upper + i, upper + j);
    }
  }
}

// A disc closing a ring, facing up or down.
void cap(Mesh& m, int ring_first, int segments, double z, bool up) {
  const int c = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0.0F, 0.0F, static_cast<float>(z));
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    if (up) m.triangles.emplace_back(c, ring_first + i, ring_first + j);
    else m.triangles.emplace_back(c, ring_first + j, ring_first + i);
  }
}
}  // namespace

Mesh make_cylinder(double radius, double height, int segments) {
  Mesh m;
  const int bottom = ring(m, radius, 0.0, segments);
  const int top = ring(m, radius, height, segments);
  band(m, bottom, top, segments, true);
  cap(m, bottom, segments, 0.0, false);
  cap(m, top, segments, height, true);
  return m;
}

Mesh make_ellipsoid(const Eigen::Vector3d& radii, int rings, int segments) {
  Mesh m;
  m.vertices.emplace_back(0.0F, 0.0F, 0.0F);  // bottom pole
  std::vector<int> starts;
  for (int r = 1; r < rings; ++r) {
    const double theta = std::numbers::pi * r / rings;  // from the bottom pole
    const double z = radii.z() * (1.0 - std::cos(theta));
    const int first = static_cast<int>(m.vertices.size());
    for (int i = 0; i < segments; ++i) {
      const double a = kTwoPi * i / segments;
      m.vertices.emplace_back(static_cast<float>(radii.x() * std::sin(theta) * std::cos(a)),
                              static_cast<float>(radii.y() * std::sin(theta) * std::sin(a)), static_cast<float>(z));
    }
    starts.push_back(first);
  }
  const int top = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0.0F, 0.0F, static_cast<float>(2.0 * radii.z()));
  for (int i = 0; i < segments; ++i) m.triangles.emplace_back(0, starts.front() + (i + 1) % segments, starts.front() + i);
  for (std::size_t r = 0; r + 1 < starts.size(); ++r) band(m, starts[r], starts[r + 1], segments, true);
  for (int i = 0; i < segments; ++i) m.triangles.emplace_back(top, starts.back() + i, starts.back() + (i + 1) % segments);
  return m;
}

Mesh make_open_cylinder(double radius, double bottom_radius, double height, double wall, int segments) {
  Mesh m;
  const double inner_top = radius - wall;
  const double inner_bottom = std::max(bottom_radius - wall, 0.5 * wall);
  const int ob = ring(m, bottom_radius, 0.0, segments);
  const int ot = ring(m, radius, height, segments);
  const int it = ring(m, inner_top, height, segments);
  const int ib = ring(m, inner_bottom, wall, segments);
  band(m, ob, ot, segments, true);   // outer wall
  band(m, it, ot, segments, true);   // rim, facing up
  band(m, ib, it, segments, false);  // inner wall, facing the axis
  cap(m, ib, segments, wall, true);  // floor inside
  cap(m, ob, segments, 0.0, false);  // underside
  return m;
}

Mesh make_open_box(const Eigen::Vector3d& size, double wall) {
  const Eigen::Vector3d h = 0.5 * size;
  Mesh m = make_box_between({-h.x(), -h.y(), 0.0}, {h.x(), h.y(), wall});
  m.append(make_box_between({-h.x(), -h.y(), 0.0}, {-h.x() + wall, h.y(), size.z()}));
  m.append(make_box_between({h.x() - wall, -h.y(), 0.0}, {h.x(), h.y(), size.z()}));
  m.append(make_box_between({-h.x() + wall, -h.y(), 0.0}, {h.x() - wall, -h.y() + wall, size.z()}));
  m.append(make_box_between({-h.x() + wall, h.y() - wall, 0.0}, {h.x() - wall, h.y(), size.z()}));
  return m;
}

Eigen::Vector3f shade_albedo(const Material& m, const Eigen::Vector3f& p) {
  switch (m.pattern) {
    case Material::Pattern::kPlain: return m.albedo;
    case Material::Pattern::kSpeckle: {
      // Hash of the integer cell: a fine irregular dot pattern (fruit skin).
      const auto cell = (p / m.scale).array().floor().cast<int>();
      std::uint32_t h = static_cast<std::uint32_t>(cell.x()) * 73856093U ^ static_cast<std::uint32_t>(cell.y()) * 19349663U ^
                        static_cast<std::uint32_t>(cell.z()) * 83492791U;
      h ^= h >> 13;
      h *= 0x5bd1e995U;
      h ^= h >> 15;
      return (h & 7U) == 0 ? m.albedo2 : m.albedo;
    }
    case Material::Pattern::kWood: {
      const float s = 0.5F + 0.5F * std::sin(p.y() / m.scale + 2.0F * std::sin(p.x() * 7.0F));
      return m.albedo * (1.0F - 0.25F * s) + m.albedo2 * (0.25F * s);
    }
    case Material::Pattern::kChecker: {
      const auto c = (p / m.scale).array().floor().cast<int>();
      return ((c.x() + c.y()) & 1) != 0 ? m.albedo2 : m.albedo;
    }
    case Material::Pattern::kStripes: {
      const int c = static_cast<int>(std::floor(p.z() / m.scale));
      return (c & 1) != 0 ? m.albedo2 : m.albedo;
    }
  }
  return m.albedo;
}

}  // namespace sgflow::world
