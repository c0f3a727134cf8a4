#include "tasks.hpp"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace sgflow::building::judging {

namespace {

// Reads the task file; no yaml-cpp exception leaves it, every failure names FILE:LINE:COL.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  TaskSet read(const std::string& yaml) const {
    YAML::Node root;
    try {
      root = YAML::Load(yaml);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(where(e.mark) + ": malformed YAML: " + e.msg);
    }
    try {
      return root_of(root);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(where(e.mark) + ": " + e.msg);
    }
  }

 private:
  std::string source_;

  std::string where(const YAML::Mark& m) const {
    return source_ + ":" + std::to_string(m.line < 0 ? 1 : m.line + 1) + ":" + std::to_string(m.column < 0 ? 1 : m.column + 1);
  }
  [[noreturn]] void fail(const YAML::Node& at, const std::string& message) const {
    throw std::runtime_error(where(at.IsDefined() ? at.Mark() : YAML::Mark::null_mark()) + ": " + message);
  }
  static std::string shape(const YAML::Node& n) {
    if (n.IsMap()) return "a mapping";
    if (n.IsSequence()) return "a list";
    if (n.IsNull()) return "empty";
    return "a text";
  }
  std::string scalar(const YAML::Node& n, const std::string& what) const {
    if (!n.IsScalar()) fail(n, what + " must be a text, not " + shape(n));
    return n.Scalar();
  }
  std::vector<std::string> list(const YAML::Node& n, const std::string& what) const {
    if (n.IsScalar()) return {n.Scalar()};
    if (!n.IsSequence() || n.size() == 0) fail(n, what + " must be a text or a non-empty list of texts, not " + shape(n));
    std::vector<std::string> out;
    for (std::size_t k = 0; k < n.size(); ++k) out.push_back(scalar(n[k], what));
    return out;
  }
  bool flag(const YAML::Node& n, const std::string& what) const {
    const std::string v = scalar(n, what);
    if (v == "true") return true;
    if (v == "false") return false;
    fail(n, what + " must be true or false, not '" + v + "'");
  }
  static void keys_of(const YAML::Node& n, std::set<std::string>& out) {
    for (auto it = n.begin(); it != n.end(); ++it) out.insert(it->first.IsScalar() ? it->first.Scalar() : "");
  }
  void only(const YAML::Node& n, const std::set<std::string>& allowed, const std::string& what) const {
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string key = it->first.IsScalar() ? it->first.Scalar() : "";
      if (!allowed.count(key)) {
        std::string names;
        for (const auto& a : allowed) names += (names.empty() ? "" : ", ") + a;
        fail(it->first, "unknown key '" + key + "' in " + what + " (allowed: " + names + ")");
      }
    }
  }

  TaskSet root_of(const YAML::Node& root) const {
    if (!root.IsMap()) fail(root, "expected a mapping with 'buildings' and 'tasks', got " + shape(root));
    only(root, {"buildings", "tasks"}, "the file");
    TaskSet set;
    const YAML::Node b = root["buildings"];
    if (!b || !b.IsMap()) fail(b ? b : root, "'buildings' must be a mapping name: graph file");
    for (auto it = b.begin(); it != b.end(); ++it) set.buildings[scalar(it->first, "a building name")] = scalar(it->second, "a building's file");
    const YAML::Node t = root["tasks"];
    if (!t || !t.IsSequence()) fail(t ? t : root, "'tasks' must be a list");
    for (std::size_t k = 0; k < t.size(); ++k) set.tasks.push_back(task_of(t[k], set));
    return set;
  }

  Predicate predicate_of(const YAML::Node& n) const {
    if (!n.IsMap()) fail(n, "a goal predicate must be a mapping ({at: [OBJECT, PLACE]}, {some: CLASS, at: PLACE}, {one_of: [OBJECTS], at: PLACE}, {state: [ASSET, VALUE]}), not " + shape(n));
    only(n, {"at", "some", "one_of", "state"}, "a goal predicate");
    std::set<std::string> keys;
    keys_of(n, keys);
    Predicate p;
    if (keys.count("state")) {
      if (keys.size() != 1) fail(n, "'state' stands alone in its predicate");
      const auto v = list(n["state"], "'state'");
      if (v.size() != 2) fail(n["state"], "'state' is [ASSET, VALUE]");
      if (v[1] != "on" && v[1] != "off" && v[1] != "open" && v[1] != "closed") fail(n["state"], "a state is on, off, open or closed, not '" + v[1] + "'");
      p.placement = false;
      p.asset = v[0];
      p.value = v[1];
      return p;
    }
    if (!keys.count("at")) fail(n, "a placement needs 'at'");
    if (keys.count("some")) p.object_class = scalar(n["some"], "'some'");
    if (keys.count("one_of")) p.objects = list(n["one_of"], "'one_of'");
    const auto at = list(n["at"], "'at'");
    if (keys.size() == 1) {  // {at: [OBJECT, PLACE]}
      if (at.size() != 2) fail(n["at"], "alone, 'at' is [OBJECT, PLACE]");
      p.objects = {at[0]};
      p.places = {at[1]};
    } else {
      p.places = at;
    }
    return p;
  }

  TaskSpec task_of(const YAML::Node& n, const TaskSet& set) const {
    if (!n.IsMap()) fail(n, "a task must be a mapping {text, building, goal | refuse | infeasible, kind}, not " + shape(n));
    only(n, {"text", "building", "goal", "refuse", "infeasible", "unread", "kind"}, "a task");
    TaskSpec t;
    t.line = n.Mark().line + 1;
    t.split = t.line % 2 ? "dev" : "test";
    if (!n["text"]) fail(n, "a task has no 'text'");
    t.text = scalar(n["text"], "'text'");
    if (!n["building"]) fail(n, "a task has no 'building'");
    t.building = scalar(n["building"], "'building'");
    if (!set.buildings.count(t.building)) fail(n["building"], "'" + t.building + "' is not one of the file's buildings");
    if (!n["kind"]) fail(n, "a task has no 'kind'");
    t.kind = scalar(n["kind"], "'kind'");
    static const std::set<std::string> kinds{"plain", "paraphrase", "negation", "opposite", "relational", "multi", "refuse", "infeasible"};
    if (!kinds.count(t.kind)) fail(n["kind"], "unknown kind '" + t.kind + "'");
    if (n["refuse"]) t.refuse = flag(n["refuse"], "'refuse'");
    if (n["infeasible"]) t.infeasible = flag(n["infeasible"], "'infeasible'");
    if (n["unread"]) t.unread = list(n["unread"], "'unread'");
    if (n["goal"]) {
      const YAML::Node g = n["goal"];
      if (!g.IsSequence() || g.size() == 0) fail(g, "'goal' must be a non-empty list of predicates");
      for (std::size_t k = 0; k < g.size(); ++k) t.goal.push_back(predicate_of(g[k]));
    }
    const int answers = static_cast<int>(!t.goal.empty()) + static_cast<int>(t.refuse) + static_cast<int>(t.infeasible);
    if (answers != 1) fail(n, "a task has exactly one of 'goal', 'refuse: true', 'infeasible: true'");
    if (!t.unread.empty() && !t.refuse) fail(n["unread"], "'unread' belongs to refusals");
    if ((t.kind == "refuse") != t.refuse) fail(n["kind"], "kind 'refuse' goes with refuse: true and only with it");
    if ((t.kind == "infeasible") != t.infeasible) fail(n["kind"], "kind 'infeasible' goes with infeasible: true and only with it");
    return t;
  }
};

}  // namespace

TaskSet parse_tasks(const std::string& yaml, const std::string& source) { return Reader(source).read(yaml); }

TaskSet load_tasks(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the task file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_tasks(ss.str(), path);
}

}  // namespace sgflow::building::judging
