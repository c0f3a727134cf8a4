#include "tasks.hpp"

#include <yaml-cpp/yaml.h>

#include <stdexcept>

namespace sgflow::functional {

std::vector<Task> load_tasks(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  const YAML::Node items = root["tasks"];
  if (!items || !items.IsSequence()) throw std::runtime_error(path + ": no 'tasks' list");
  std::vector<Task> out;
  for (const YAML::Node& item : items) {
    Task t;
    t.line = item.Mark().line + 1;
    const std::string where = path + ":" + std::to_string(t.line) + ": ";
    try {
      t.text = item["text"].as<std::string>();
      t.refuse = item["refuse"] && item["refuse"].as<bool>();
      t.infeasible = item["infeasible"] && item["infeasible"].as<bool>();
      t.kind = item["kind"] ? item["kind"].as<std::string>() : std::string(t.refuse ? "refuse" : t.infeasible ? "infeasible" : "plain");
      if (const YAML::Node goal = item["goal"]) {
        for (const auto& kv : goal) {
          const YAML::Node key = kv.first, value = kv.second;
          t.goal.push_back({key.as<std::string>(), value.as<std::string>()});
        }
      }
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(where + e.what());
    }
    if (t.text.empty()) throw std::runtime_error(where + "empty text");
    if (t.refuse && t.infeasible) throw std::runtime_error(where + "a task is either refuse or infeasible");
    if (!t.refuse && t.goal.empty()) throw std::runtime_error(where + "'" + t.text + "' has no goal predicates");
    for (const auto& p : t.goal)
      if (p.key.find('.') == std::string::npos) throw std::runtime_error(where + "goal key '" + p.key + "' is not node.attribute");
    t.split = t.line % 2 == 1 ? "dev" : "test";
    out.push_back(t);
  }
  return out;
}

}  // namespace sgflow::functional
