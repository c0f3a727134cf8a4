#include "interior.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sgflow::sgg2d {

InteriorCheck InteriorCheck::parse(const std::string& yaml, const std::string& file_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file_name + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
  auto where = [&](const YAML::Node& n) { return file_name + ":" + std::to_string(n.Mark().line + 1) + ": "; };
  if (!root.IsMap() || !root["classes"] || !root["classes"].IsSequence()) {
    throw std::runtime_error(file_name + ":1: a palette file is a mapping with a `classes:` list");
  }
  InteriorCheck check;
  for (const auto& c : root["classes"]) {
    if (!c.IsMap() || !c["interior"]) continue;
    const YAML::Node in = c["interior"];
    const std::string name = c["name"] && c["name"].IsScalar() ? c["name"].as<std::string>() : std::string();
    if (name.empty()) throw std::runtime_error(where(c) + "a class with an interior needs a name");
    if (!in.IsMap() || !in["floor"]) throw std::runtime_error(where(in) + "class '" + name + "': interior is {floor: METRES}");
    Interior i;
    try {
      i.floor = in["floor"].as<double>();
    } catch (const YAML::Exception&) {
      throw std::runtime_error(where(in["floor"]) + "class '" + name + "': interior floor must be a number of metres");
    }
    if (!std::isfinite(i.floor) || i.floor < 0 || i.floor > 1) {
      throw std::runtime_error(where(in["floor"]) + "class '" + name + "': interior floor must lie in 0..1 m");
    }
    if (!check.containers.emplace(name, i).second) throw std::runtime_error(where(c) + "class '" + name + "' is listed twice");
  }
  if (check.containers.empty()) throw std::runtime_error(file_name + ":1: no class has an `interior:` (sgflow sim palette writes them)");
  return check;
}

InteriorCheck InteriorCheck::load(const std::string& palette_file) {
  std::ifstream in(palette_file);
  if (!in) throw std::runtime_error(palette_file + ": cannot open the palette file");
  std::stringstream text;
  text << in.rdbuf();
  return parse(text.str(), palette_file);
}

bool InteriorCheck::inside(const msg::Track& a, const msg::Track& b) const {
  const auto it = containers.find(b.class_name);
  if (it == containers.end()) return false;
  return a.extent_min.z >= b.extent_min.z + it->second.floor - floor_tolerance && a.position_now.z <= b.extent_max.z + above_rim;
}

int InteriorCheck::relation(int verdict, const msg::Track& a, const msg::Track& b) const {
  return verdict == kIn && !inside(a, b) ? kNextTo : verdict;
}

}  // namespace sgflow::sgg2d
