#include "catalog.hpp"

namespace sgflow::tabletop {

namespace {
// Pattern ids of world::Material::Pattern (kept numeric here so this file needs no renderer header).
constexpr int kPlain = 0, kSpeckle = 1, kStripes = 4;
}  // namespace

const std::vector<Kind>& catalog() {
  static const std::vector<Kind> kinds = {
      {"block", Shape::kBox, {0.05, 0.05, 0.05}, true, {0.8F, 0.1F, 0.1F}, {0, 0, 0}, kPlain, true, true, false},
      {"cylinder", Shape::kCylinder, {0.06, 0.06, 0.07}, true, {0.1F, 0.65F, 0.2F}, {0, 0, 0}, kPlain, true, true, false},
      {"ball", Shape::kSphere, {0.07, 0.07, 0.07}, true, {0.1F, 0.25F, 0.8F}, {0, 0, 0}, kPlain, true, false, false},
      {"kiwi", Shape::kEllipsoid, {0.075, 0.06, 0.06}, false, {0.45F, 0.33F, 0.17F}, {0.28F, 0.2F, 0.09F}, kSpeckle, true, false, false},
      {"apple", Shape::kEllipsoid, {0.08, 0.08, 0.075}, false, {0.78F, 0.1F, 0.08F}, {0.85F, 0.65F, 0.2F}, kSpeckle, true, false, false},
      {"orange", Shape::kEllipsoid, {0.075, 0.075, 0.072}, false, {0.96F, 0.52F, 0.05F}, {0.85F, 0.42F, 0.03F}, kSpeckle, true, false, false},
      {"lemon", Shape::kEllipsoid, {0.085, 0.06, 0.06}, false, {0.96F, 0.88F, 0.15F}, {0.85F, 0.78F, 0.1F}, kSpeckle, true, false, false},
      {"bowl", Shape::kBowl, {0.26, 0.26, 0.07}, false, {0.9F, 0.9F, 0.84F}, {0, 0, 0}, kPlain, true, false, true},
      {"box", Shape::kOpenBox, {0.2, 0.16, 0.08}, false, {0.62F, 0.46F, 0.28F}, {0, 0, 0}, kPlain, true, false, true},
      {"microwave", Shape::kMicrowave, {0.32, 0.4, 0.26}, false, {0.82F, 0.82F, 0.84F}, {0.15F, 0.15F, 0.17F}, kPlain, false, true, true},
      {"cereal_box", Shape::kBox, {0.06, 0.2, 0.3}, false, {0.92F, 0.78F, 0.18F}, {0.8F, 0.18F, 0.1F}, kStripes, false, false, false},
  };
  return kinds;
}

const std::vector<Part>& parts() {
  // The door of tabletop/world.cpp: as wide as the microwave's front less its control block (0.40 - 0.10),
  // 2 cm thick (its handle stands 2 cm further out) and 8 mm less high than the body.
  static const std::vector<Part> list = {{"microwave", "door", {0.30, 0.02, 0.252}, "open"}};
  return list;
}

const Kind* find_kind(const std::string& name) {
  for (const auto& k : catalog()) {
    if (k.name == name) return &k;
  }
  return nullptr;
}

const std::vector<std::pair<std::string, Eigen::Vector3f>>& palette() {
  static const std::vector<std::pair<std::string, Eigen::Vector3f>> colors = {
      {"red", {0.8F, 0.1F, 0.1F}},     {"green", {0.1F, 0.65F, 0.2F}}, {"blue", {0.1F, 0.25F, 0.8F}},
      {"yellow", {0.95F, 0.85F, 0.1F}}, {"purple", {0.5F, 0.2F, 0.65F}}, {"white", {0.93F, 0.93F, 0.93F}},
      {"black", {0.08F, 0.08F, 0.08F}}, {"pink", {0.95F, 0.5F, 0.7F}},  {"cyan", {0.1F, 0.75F, 0.8F}},
  };
  return colors;
}

}  // namespace sgflow::tabletop
