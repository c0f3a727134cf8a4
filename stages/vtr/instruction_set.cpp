#include "instruction_set.hpp"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sgflow::vtr {

namespace {

class SetReader {
 public:
  explicit SetReader(std::string file) : file_(std::move(file)) {}

  std::vector<GroundCategory> read(const std::string& yaml) {
    try {
      return read_unguarded(YAML::Load(yaml));
    } catch (const YAML::Exception& e) {
      // Syntax errors, and the net under the kind checks below.
      if (e.mark.is_null()) throw std::invalid_argument(file_ + ":" + std::to_string(context_line_) + ":1: unexpected YAML structure (" + e.msg + ")");
      throw std::invalid_argument(file_ + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
    }
  }

 private:
  [[noreturn]] void fail(const YAML::Node& n, const std::string& message) const {
    const YAML::Mark m = n.IsDefined() ? n.Mark() : YAML::Mark::null_mark();
    const int line = m.is_null() ? context_line_ : m.line + 1, column = m.is_null() ? 1 : m.column + 1;
    throw std::invalid_argument(file_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + message);
  }

  int integer(const YAML::Node& n, const std::string& what) const {
    int v = 0;
    const std::string s = n.IsScalar() ? n.Scalar() : "";
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size()) fail(n, what + " must be a whole number");
    return v;
  }

  std::string plant_name(const YAML::Node& n) const {
    if (!n.IsScalar()) fail(n, "a plant is a number, or first, middle or last");
    const std::string s = n.Scalar();
    if (s != "first" && s != "middle" && s != "last" && integer(n, "a plant") < 0) fail(n, "a plant index is not negative");
    return s;
  }

  GroundTarget target(const YAML::Node& t) const {
    if (!t.IsMap() || t.size() < 1 || t.size() > 2 || (t.size() == 2 && (!t["plants"] || !t["except"])))
      fail(t, "a target is {plant: [line, n]}, {plants: [line, from, to(, step)](, except: [n, ...])}, {line: l} or {row: r}");
    GroundTarget g;
    if (const auto p = t["plant"]) {
      if (!p.IsSequence() || p.size() != 2) fail(p, "plant: takes [line, n] (n a number, or first, middle or last)");
      g.kind = GroundTarget::Kind::kPlant;
      g.number = integer(p[0], "a plant's line");
      if (!p[1].IsScalar()) fail(p[1], "a plant is a number, or first, middle or last");
      g.plant = p[1].Scalar();
      if (g.plant != "first" && g.plant != "middle" && g.plant != "last" && integer(p[1], "a plant") < 0) fail(p[1], "a plant index is not negative");
    } else if (const auto ps = t["plants"]) {
      if (!ps.IsSequence() || (ps.size() != 3 && ps.size() != 4)) fail(ps, "plants: takes [line, from, to] or [line, from, to, step]");
      g.kind = GroundTarget::Kind::kPlants;
      g.number = integer(ps[0], "a plant's line");
      g.plant = plant_name(ps[1]);
      g.to = plant_name(ps[2]);
      if (ps.size() == 4) g.step = integer(ps[3], "a step");
      if (g.step < 1) fail(ps[3], "a step is at least 1");
      if (const auto ex = t["except"]) {
        if (!ex.IsSequence() || ex.size() == 0) fail(ex, "except: takes a list of plants");
        for (const auto& e : ex) g.except.push_back(plant_name(e));
      }
    } else if (const auto l = t["line"]) {
      g.kind = GroundTarget::Kind::kLine;
      g.number = integer(l, "line");
    } else if (const auto r = t["row"]) {
      g.kind = GroundTarget::Kind::kRow;
      g.number = integer(r, "row");
    } else {
      fail(t, "a target is {plant: [line, n]}, {plants: [line, from, to(, step)](, except: [n, ...])}, {line: l} or {row: r}");
    }
    return g;
  }

  std::vector<GroundCategory> read_unguarded(const YAML::Node& doc) {
    if (!doc.IsMap()) fail(doc, "an instruction set is a mapping with a 'categories' mapping");
    const auto categories = doc["categories"];
    if (!categories) fail(doc, "expected a 'categories' mapping of category name to instruction list");
    if (!categories.IsMap()) fail(categories, "expected a 'categories' mapping of category name to instruction list");
    std::vector<GroundCategory> out;
    for (auto it = categories.begin(); it != categories.end(); ++it) {
      GroundCategory c;
      if (!it->first.IsScalar()) fail(it->first, "a category name is a single word");
      c.name = it->first.Scalar();
      context_line_ = it->first.Mark().line + 1;
      const YAML::Node items = it->second;
      if (!items.IsSequence()) fail(items.IsNull() ? it->first : items, "category '" + c.name + "' must be a list of {text, expect}");
      for (const auto& item : items) {
        if (!item.IsMap() || !item["text"] || !item["expect"]) fail(item, "an instruction is {text: \"...\", expect: [targets] or fail}");
        GroundItem g;
        if (!item["text"].IsScalar()) fail(item["text"], "text must be a sentence");
        g.text = item["text"].Scalar();
        g.where = file_ + ":" + std::to_string(item.Mark().line + 1);
        g.split = split_of(c.items.size());
        const auto expect = item["expect"];
        if (expect.IsScalar() && expect.Scalar() == "fail") {
          g.expect_refusal = true;
        } else if (expect.IsSequence() && expect.size() > 0) {
          for (const auto& t : expect) g.targets.push_back(target(t));
        } else {
          fail(expect, "expect must be a non-empty list of targets, or fail");
        }
        c.items.push_back(std::move(g));
      }
      out.push_back(std::move(c));
    }
    if (out.empty()) fail(categories, "the set has no categories");
    return out;
  }

  std::string file_;
  int context_line_ = 1;
};

}  // namespace

std::vector<GroundCategory> parse_instruction_set(const std::string& yaml, const std::string& file) { return SetReader(file).read(yaml); }

std::vector<GroundCategory> load_instruction_set(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot read the instruction set");
  std::stringstream text;
  text << in.rdbuf();
  return parse_instruction_set(text.str(), path);
}

}  // namespace sgflow::vtr
