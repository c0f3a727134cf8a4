// The tabletop object catalog: every kind of object of paper 000's tabletop (its shape, size, colours
// and affordances: movable, support, container) and the named colours. A table of data shared by the
// tabletop world (which builds and renders the objects) and by paper 000's planner (which needs the
// affordances); it depends on nothing but Eigen, so the planner links no simulator.
#pragma once

#include <Eigen/Core>

#include <string>
#include <utility>
#include <vector>

namespace sgflow::tabletop {

enum class Shape { kBox, kCylinder, kSphere, kEllipsoid, kBowl, kOpenBox, kMicrowave };

/// One entry of the object catalog: a kind of object and how it is built.
struct Kind {
  std::string name;               // block, kiwi, bowl, microwave, ...
  Shape shape;
  Eigen::Vector3d size;           // full extents along local x, y, z (z up; local -x is the front)
  bool colored;                   // takes a `color:` and is named color_kind (red_block)
  Eigen::Vector3f color;          // default albedo
  Eigen::Vector3f color2;         // pattern colour
  int pattern;                    // world::Material::Pattern
  bool movable;                   // can be picked
  bool support;                   // its flat top holds objects (`on`)
  bool container;                 // objects can be `in` it
};
const std::vector<Kind>& catalog();

/// An articulated part of a kind (the microwave's door): full extents along its width, thickness and
/// height, and the state its kind is in when the part stands out of the body's footprint. The detector's
/// palette lists it under its kind, so perception keeps the part in its appliance's node (with that
/// state) instead of taking it for a second instance.
struct Part {
  std::string kind;
  std::string name;
  Eigen::Vector3d size;
  std::string state;
};
const std::vector<Part>& parts();
const Kind* find_kind(const std::string& name);
/// The named colours a colored kind may take.
const std::vector<std::pair<std::string, Eigen::Vector3f>>& palette();

}  // namespace sgflow::tabletop
