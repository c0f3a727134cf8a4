// Triangle meshes and the primitive shapes the simulated worlds are built from. Units are metres; the
// z axis points up. Every primitive is generated in its own local frame and placed with a rigid transform.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace sgflow::world {

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;  // counter-clockwise seen from outside

  void append(const Mesh& other);
  [[nodiscard]] Mesh transformed(const Eigen::Isometry3d& pose) const;
  [[nodiscard]] bool empty() const { return triangles.empty(); }
};

/// A box centred on the origin with the given full extents.
Mesh make_box(const Eigen::Vector3d& size);
/// An axis-aligned box between two corners.
Mesh make_box_between(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
/// A closed cylinder along z from z = 0 to z = height.
Mesh make_cylinder(double radius, double height, int segments = 32);
/// An ellipsoid with its lowest point at z = 0 (radii along x, y, z).
Mesh make_ellipsoid(const Eigen::Vector3d& radii, int rings = 16, int segments = 32);
/// An open-topped round container from z = 0 to z = height: outer wall, inner wall, rim and a floor of
/// the given thickness. The outer wall flares from bottom_radius to radius (a bowl; equal radii: a cup).
Mesh make_open_cylinder(double radius, double bottom_radius, double height, double wall, int segments = 32);
/// An open-topped rectangular container from z = 0 to z = size.z() with walls and floor `wall` thick.
Mesh make_open_box(const Eigen::Vector3d& size, double wall);

/// How a surface looks: Lambertian albedo with an optional procedural pattern.
struct Material {
  enum class Pattern : std::uint8_t { kPlain, kSpeckle, kWood, kChecker, kStripes };
  Eigen::Vector3f albedo{0.7F, 0.7F, 0.7F};
  Eigen::Vector3f albedo2{0.5F, 0.5F, 0.5F};  // the pattern's second colour
  Pattern pattern = Pattern::kPlain;
  float scale = 0.02F;  // pattern period in metres
};

/// The material colour at a world point (procedural patterns are evaluated in world coordinates).
Eigen::Vector3f shade_albedo(const Material& m, const Eigen::Vector3f& p);

}  // namespace sgflow::world
