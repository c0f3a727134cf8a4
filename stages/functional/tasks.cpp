#include "tasks.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sgflow::functional {

namespace {

// Every failure names FILE:LINE:COL of the node at fault; no yaml-cpp exception leaves this reader.
class TaskReader {
 public:
  explicit TaskReader(std::string path) : path_(std::move(path)) {}

  std::vector<Task> read(const std::string& yaml) {
    YAML::Node root;
    try {
      root = YAML::Load(yaml);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(path_ + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": malformed YAML: " + e.msg);
    }
    try {
      return read_root(root);
    } catch (const YAML::Exception& e) {  // a net: the checks below are meant to leave nothing for it
      throw std::runtime_error(path_ + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
    }
  }

 private:
  [[noreturn]] void fail(const YAML::Node& at, const std::string& message) const {
    const YAML::Mark m = at.IsDefined() ? at.Mark() : YAML::Mark::null_mark();
    const int line = m.line < 0 ? 1 : m.line + 1, column = m.column < 0 ? 1 : m.column + 1;
    throw std::runtime_error(path_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + message);
  }

  std::string text(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, what + " must be a text, not " + kind(n));
    return n.Scalar();
  }

  bool flag(const YAML::Node& n, const std::string& what) const {
    const std::string v = text(n, what);
    if (v == "true" || v == "yes") return true;
    if (v == "false" || v == "no") return false;
    fail(n, what + " must be true or false, not '" + v + "'");
  }

  static std::string kind(const YAML::Node& n) {
    if (n.IsMap()) return "a mapping";
    if (n.IsSequence()) return "a list";
    if (n.IsNull()) return "empty";
    return "a text";
  }

  std::vector<Task> read_root(const YAML::Node& root) const {
    if (!root.IsMap()) fail(root, "expected a mapping with a 'tasks' list, got " + kind(root));
    const YAML::Node items = root["tasks"];
    if (!items) fail(root, "no 'tasks' list");
    if (!items.IsSequence()) fail(items, "'tasks' must be a list, not " + kind(items));
    std::vector<Task> out;
    for (std::size_t i = 0; i < items.size(); ++i) out.push_back(read_task(items[i]));
    return out;
  }

  Task read_task(const YAML::Node& item) const {
    if (!item.IsMap()) fail(item, "a task must be a mapping {text, goal | refuse | infeasible, kind}, not " + kind(item));
    for (auto it = item.begin(); it != item.end(); ++it) {
      const std::string key = it->first.IsScalar() ? it->first.Scalar() : "";
      if (key != "text" && key != "goal" && key != "refuse" && key != "infeasible" && key != "kind")
        fail(it->first, "unknown key '" + key + "' (allowed: text, goal, refuse, infeasible, kind)");
    }
    Task t;
    t.line = item.Mark().line + 1;
    const YAML::Node text_node = item["text"];
    if (!text_node) fail(item, "a task has no 'text'");
    t.text = text(text_node, "'text'");
    if (t.text.empty()) fail(text_node, "empty text");
    if (const YAML::Node n = item["refuse"]) t.refuse = flag(n, "'refuse'");
    if (const YAML::Node n = item["infeasible"]) t.infeasible = flag(n, "'infeasible'");
    if (const YAML::Node n = item["kind"]) t.kind = text(n, "'kind'");
    else t.kind = t.refuse ? "refuse" : t.infeasible ? "infeasible" : "plain";
    if (const YAML::Node goal = item["goal"]) {
      if (!goal.IsMap()) fail(goal, "'goal' must map node.attribute to a value, not " + kind(goal));
      for (auto it = goal.begin(); it != goal.end(); ++it) {
        const std::string key = text(it->first, "a goal key");
        if (key.find('.') == std::string::npos) fail(it->first, "goal key '" + key + "' is not node.attribute");
        t.goal.push_back({key, text(it->second, "goal '" + key + "'")});
      }
    }
    if (t.refuse && t.infeasible) fail(item, "a task is either refuse or infeasible");
    if (!t.refuse && t.goal.empty()) fail(item, "'" + t.text + "' has no goal predicates");
    t.split = t.line % 2 == 1 ? "dev" : "test";
    return t;
  }

  std::string path_;
};

}  // namespace

std::vector<Task> parse_tasks(const std::string& yaml, const std::string& name) { return TaskReader(name).read(yaml); }

std::vector<Task> load_tasks(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  if (in) text << in.rdbuf();
  if (!in || std::filesystem::is_directory(path)) throw std::runtime_error(path + ": cannot read the task file");
  return parse_tasks(text.str(), path);
}

}  // namespace sgflow::functional
