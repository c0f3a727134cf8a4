#include "interior.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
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
    for (auto [key, value] : {std::pair<const char*, double*>{"floor", &i.floor}}) {
      try {
        *value = in[key].as<double>();
      } catch (const YAML::Exception&) {
        throw std::runtime_error(where(in[key]) + "class '" + name + "': interior " + key + " must be a number of metres");
      }
      if (!std::isfinite(*value) || *value < 0 || *value > 1) {
        throw std::runtime_error(where(in[key]) + "class '" + name + "': interior " + key + " must lie in 0..1 m");
      }
    }
    if (!check.containers.emplace(name, i).second) throw std::runtime_error(where(c) + "class '" + name + "' is listed twice");
  }
  if (check.containers.empty()) throw std::runtime_error(file_name + ":1: no class has an `interior:` (sgflow sim palette writes them)");
  return check;
}

InteriorCheck InteriorCheck::load(const std::string& palette_file) {
  std::string text;
  {
    FILE* f = std::fopen(palette_file.c_str(), "rb");
    if (f == nullptr) throw std::runtime_error(palette_file + ": cannot open the palette file");
    char buffer[1 << 14];
    std::size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
    std::fclose(f);
  }
  return parse(text, palette_file);
}

bool InteriorCheck::inside(const msg::Track& a, const msg::Track& b) const {
  const auto it = containers.find(b.class_name);
  if (it == containers.end()) return false;
  return a.extent_min.z >= b.extent_min.z + it->second.floor - floor_tolerance && a.position_now.z <= b.extent_max.z + above_rim;
}

}  // namespace sgflow::sgg2d
