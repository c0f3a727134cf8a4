#include "symbolic.hpp"

#include "catalog.hpp"  // the tabletop catalog: which classes are movable, supports, containers

#include <algorithm>
#include <chrono>
#include <cctype>
#include <map>
#include <set>
#include <sstream>

namespace sgflow::planning {

const std::vector<std::string>& relation_vocabulary() {
  static const std::vector<std::string> v = {"on", "in", "under", "next_to"};
  return v;
}

KindFacts kind_facts(const std::string& label) {
  KindFacts f;
  const tabletop::Kind* k = tabletop::find_kind(label);
  if (!k) {
    const auto u = label.find('_');
    if (u != std::string::npos) k = tabletop::find_kind(label.substr(u + 1));
  }
  if (!k) return f;
  f.known = true;
  f.movable = k->movable;
  f.support = k->support;
  f.container = k->container;
  f.door = k->shape == tabletop::Shape::kMicrowave;
  return f;
}

std::vector<Relation> with_derived_under(std::vector<Relation> relations) {
  std::map<std::string, std::vector<std::string>> above;  // x -> what rests directly on x
  for (const auto& r : relations) {
    if (r.relation == "on" && r.object != "table") above[r.object].push_back(r.subject);
  }
  std::set<Relation> out(relations.begin(), relations.end());
  for (const auto& [base, _] : above) {
    std::vector<std::string> stack = above[base];
    std::set<std::string> seen;
    while (!stack.empty()) {
      const std::string top = stack.back();
      stack.pop_back();
      if (!seen.insert(top).second || top == base) continue;
      out.insert({base, "under", top});
      if (const auto it = above.find(top); it != above.end()) stack.insert(stack.end(), it->second.begin(), it->second.end());
    }
  }
  return {out.begin(), out.end()};
}

std::string subtask_text(const SubTask& s) {
  std::string out = "robot." + s.action + "(";
  for (std::size_t i = 0; i < s.arguments.size(); ++i) out += (i ? ", \"" : "\"") + s.arguments[i] + "\"";
  return out + ")";
}

std::string relation_text(const Relation& r) { return "object." + r.relation + "(\"" + r.subject + "\", \"" + r.object + "\")"; }

std::string relation_sentence(const Relation& r, bool negated) {
  const std::string rel = r.relation == "next_to" ? "next to" : r.relation;
  return r.subject + (negated ? " is not " : " is ") + rel + " " + r.object;
}

// ---------------------------------------------------------------------------------------------------
// The instruction grammar.

namespace {

std::vector<std::string> words_of(const std::string& text) {
  std::string t;
  for (char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '_' || c == '-') {
      t += static_cast<char>(std::tolower(u));
    } else if (c == ',' || c == ';') {
      t += " , ";
    } else {
      t += ' ';
    }
  }
  std::istringstream in(t);
  std::vector<std::string> w;
  std::string x;
  while (in >> x) w.push_back(x);
  return w;
}

struct ClassInfo {
  std::string kind;   // block
  std::string color;  // red, or ""
};

ClassInfo split_label(const std::string& label) {
  for (const auto& [name, _] : tabletop::palette()) {
    if (label.rfind(name + "_", 0) == 0) return {label.substr(name.size() + 1), name};
  }
  return {label, ""};
}

bool is_color(const std::string& w) {
  for (const auto& [name, _] : tabletop::palette()) {
    if (name == w) return true;
  }
  return false;
}

class Grammar {
 public:
  Grammar(const std::vector<Object>& objects, const std::vector<Relation>& observed) : objects_(objects), observed_(observed) {
    for (const auto& o : objects) {
      const ClassInfo c = split_label(o.label);
      kinds_.insert(c.kind);
    }
    for (const auto& k : tabletop::catalog()) kinds_.insert(k.name);
  }

  Goal parse(const std::string& text) {
    w_ = words_of(text);
    join_compounds();
    if (w_.empty()) return fail("the instruction is empty");
    if (std::find(w_.begin(), w_.end(), "tower") != w_.end()) return tower();
    std::vector<std::vector<int>> pending;  // subjects waiting for their relation
    std::size_t i = 0;
    while (i < w_.size()) {
      if (skip_word(w_[i])) {
        ++i;
        continue;
      }
      if (const std::string rel = relation_at(i); !rel.empty()) {
        if (pending.empty()) return fail("'" + w_[i] + "' with nothing before it to move");
        std::string det;
        std::vector<int> target;
        if (!noun_phrase(i, target, det, true)) return fail(error_.empty() ? "expected an object after '" + rel + "'" : error_);
        std::string r = rel;
        if (r == "to") r = kind_facts(objects_[static_cast<std::size_t>(target[0])].label).container ? "in" : "on";
        if (!relate(pending, target, det, r)) return fail(error_);
        pending.clear();
        continue;
      }
      std::vector<int> subjects;
      std::string det;
      const std::size_t start = i;
      if (noun_phrase(i, subjects, det, false)) {
        pending.push_back(subjects);
        continue;
      }
      if (!error_.empty()) return fail(error_);
      i = start + 1;
      unknown_.push_back(w_[start]);
    }
    if (!pending.empty()) {
      return fail("no target for " + names_of(pending.back()) + " (expected on/onto/in/into/inside/to and an object)");
    }
    if (goal_.relations.empty()) return fail("no goal recognised");
    goal_.relations = with_derived_under(goal_.relations);
    goal_.understood = true;
    return goal_;
  }

 private:
  Goal fail(const std::string& why) {
    goal_.understood = false;
    goal_.error = "not understood: " + why;
    if (!goal_.recognised.empty()) {
      goal_.error += " (recognised:";
      for (const auto& r : goal_.recognised) goal_.error += " " + r + ";";
      goal_.error.back() = ')';
    }
    if (!unknown_.empty()) {
      goal_.error += " (not in the vocabulary:";
      for (const auto& u : unknown_) goal_.error += " '" + u + "'";
      goal_.error += ")";
    }
    return goal_;
  }

  void join_compounds() {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < w_.size(); ++i) {
      if (i + 1 < w_.size() && (kinds_.count(w_[i] + "_" + w_[i + 1]) || kinds_.count(w_[i] + "_" + singular(w_[i + 1])))) {
        out.push_back(w_[i] + "_" + w_[i + 1]);
        ++i;
      } else {
        out.push_back(w_[i]);
      }
    }
    w_ = std::move(out);
  }

  static bool skip_word(const std::string& w) {
    static const std::set<std::string> skip = {"put", "place", "move", "stack", "set", "drop", "heat", "up", "and", ",", "then", "please", "goes",
                                               "go", "that", "is", "it", "them", "one", "ones", "both"};
    return skip.count(w) > 0;
  }

  // A relation starting at i (advances i past it), or "".
  std::string relation_at(std::size_t& i) {
    auto at = [&](std::size_t k, const char* s) { return k < w_.size() && w_[k] == s; };
    std::string r;
    std::size_t n = 0;
    if (at(i, "on") && at(i + 1, "top") && at(i + 2, "of")) r = "on", n = 3;
    else if (at(i, "onto") || at(i, "on")) r = "on", n = 1;
    else if (at(i, "into") || at(i, "inside") || at(i, "in")) r = "in", n = at(i, "inside") && at(i + 1, "of") ? 2 : 1;
    else if (at(i, "to")) r = "to", n = 1;
    else if (at(i, "next") && at(i + 1, "to")) r = "next_to", n = 2;
    else if (at(i, "beside")) r = "next_to", n = 1;
    if (n) {
      goal_.recognised.push_back(w_[i] + (n > 1 ? " " + w_[i + 1] : "") + ": relation " + r);
      i += n;
    }
    return r;
  }

  std::string singular(const std::string& w) const {
    if (kinds_.count(w)) return w;
    if (w.size() > 2 && w.ends_with("es") && kinds_.count(w.substr(0, w.size() - 2))) return w.substr(0, w.size() - 2);
    if (w.size() > 1 && w.ends_with("s") && kinds_.count(w.substr(0, w.size() - 1))) return w.substr(0, w.size() - 1);
    return "";
  }

  std::vector<int> matching(const std::string& kind, const std::string& color) const {
    std::vector<int> out;
    for (std::size_t k = 0; k < objects_.size(); ++k) {
      const ClassInfo c = split_label(objects_[k].label);
      if (c.kind == kind && (color.empty() || c.color == color)) out.push_back(static_cast<int>(k));
    }
    std::sort(out.begin(), out.end(), [&](int a, int b) { return objects_[static_cast<std::size_t>(a)].name < objects_[static_cast<std::size_t>(b)].name; });
    return out;
  }

  std::string names_of(const std::vector<int>& idx) const {
    std::string s;
    for (int k : idx) s += (s.empty() ? "" : ", ") + objects_[static_cast<std::size_t>(k)].name;
    return s;
  }

  // [det] [color] kind[s] [(that is) (next to | beside | by) NP]. On success advances i.
  bool noun_phrase(std::size_t& i, std::vector<int>& out, std::string& det, bool target) {
    std::size_t k = i;
    static const std::set<std::string> dets = {"the", "a", "an", "each", "every", "all", "both", "any"};
    det.clear();
    while (k < w_.size() && dets.count(w_[k])) det = w_[k++];
    if (k < w_.size() && (w_[k] == "both")) det = "both", ++k;
    // An instance name (red_block_1).
    if (k < w_.size()) {
      for (std::size_t o = 0; o < objects_.size(); ++o) {
        if (objects_[o].name == w_[k]) {
          out = {static_cast<int>(o)};
          goal_.recognised.push_back(w_[k] + ": " + objects_[o].name);
          i = k + 1;
          return true;
        }
      }
    }
    std::string color;
    if (k < w_.size() && is_color(w_[k])) color = w_[k++];
    if (k >= w_.size()) return false;
    std::string kind = singular(w_[k]);
    const bool plural = !kind.empty() && kind != w_[k];
    if (kind.empty()) {
      if (!color.empty() && (w_[k] == "one" || w_[k] == "ones")) {
        kind = last_kind_;  // "the blue one"
        if (kind.empty()) return false;
      } else {
        return false;
      }
    }
    const std::string phrase = join(i, k + 1);
    ++k;
    last_kind_ = kind;
    std::vector<int> cands = matching(kind, color);
    if (cands.empty()) {
      error_ = "there is no " + (color.empty() ? "" : color + " ") + kind + " in the scene (objects: " + all_names() + ")";
      return false;
    }
    // A modifier: "(that is) next to / beside / by NP".
    std::size_t m = k;
    if (m + 1 < w_.size() && w_[m] == "that" && w_[m + 1] == "is") m += 2;
    const bool mod = (m + 1 < w_.size() && w_[m] == "next" && w_[m + 1] == "to") || (m < w_.size() && (w_[m] == "beside" || w_[m] == "by"));
    if (mod && (target || m != k)) {
      std::size_t n = m + (w_[m] == "next" ? 2 : 1);
      std::vector<int> ref;
      std::string rdet;
      if (noun_phrase(n, ref, rdet, true)) {
        std::vector<int> kept;
        for (int c : cands) {
          for (int r : ref) {
            const std::string& a = objects_[static_cast<std::size_t>(c)].name;
            const std::string& b = objects_[static_cast<std::size_t>(r)].name;
            if (std::find(observed_.begin(), observed_.end(), Relation{a, "next_to", b}) != observed_.end() ||
                std::find(observed_.begin(), observed_.end(), Relation{b, "next_to", a}) != observed_.end()) {
              kept.push_back(c);
              break;
            }
          }
        }
        if (kept.empty()) {
          error_ = "no " + kind + " is next to " + names_of(ref);
          return false;
        }
        cands = kept;
        modifiers_.push_back({kept, ref});
        k = n;
      } else if (!error_.empty()) {
        return false;
      }
    }
    const bool all = plural || det == "each" || det == "every" || det == "all" || det == "both";
    if (det == "both" && cands.size() != 2) {
      error_ = "'both " + kind + "s' but the scene has " + std::to_string(cands.size()) + " (" + names_of(cands) + ")";
      return false;
    }
    if (!all && cands.size() > 1 && det != "a" && det != "an" && det != "any") {
      error_ = "'" + phrase + "' is ambiguous: " + names_of(cands) + " (name one, e.g. " + objects_[static_cast<std::size_t>(cands[0])].name + ")";
      return false;
    }
    if (!all && (det == "a" || det == "an" || det == "any")) {
      det = "a";  // distributive target, resolved by relate()
    } else if (all) {
      det = "all";  // several objects; as a target, paired one to one
    } else {
      cands.resize(1);
    }
    goal_.recognised.push_back("'" + phrase + "': " + names_of(cands));
    out = cands;
    i = k;
    return true;
  }

  std::string join(std::size_t a, std::size_t b) const {
    std::string s;
    for (std::size_t k = a; k < b && k < w_.size(); ++k) s += (s.empty() ? "" : " ") + w_[k];
    return s;
  }

  std::string all_names() const {
    std::string s;
    for (const auto& o : objects_) s += (s.empty() ? "" : ", ") + o.name;
    return s;
  }

  bool relate(const std::vector<std::vector<int>>& subjects, const std::vector<int>& target, const std::string& det, const std::string& rel) {
    std::vector<int> subs;
    for (const auto& s : subjects) subs.insert(subs.end(), s.begin(), s.end());
    if ((det == "a" || det == "all") && target.size() > 1) {
      // "each red block on a blue block": distinct targets, in name order.
      std::vector<int> free = target;
      for (int s : subs) {
        free.erase(std::remove(free.begin(), free.end(), s), free.end());
        if (free.empty()) {
          error_ = "not enough objects to put " + names_of(subs) + " " + rel + " (targets: " + names_of(target) + ")";
          return false;
        }
        add(s, rel, free.front());
        if (rel == "on") free.erase(free.begin());  // one thing on top of each; containers take several
      }
    } else {
      if (target.size() != 1) {
        error_ = "the target must be one object, got " + names_of(target);
        return false;
      }
      for (int s : subs) add(s, rel, target[0]);
    }
    // A target chosen by "next to X" keeps that relation as part of R*.
    for (const auto& [kept, ref] : modifiers_) {
      for (int t : target) {
        if (std::find(kept.begin(), kept.end(), t) == kept.end()) continue;
        for (int r : ref) {
          const std::string& a = objects_[static_cast<std::size_t>(t)].name;
          const std::string& b = objects_[static_cast<std::size_t>(r)].name;
          const bool ab = std::find(observed_.begin(), observed_.end(), Relation{a, "next_to", b}) != observed_.end();
          const bool ba = std::find(observed_.begin(), observed_.end(), Relation{b, "next_to", a}) != observed_.end();
          if (ab || ba) goal_.relations.push_back({a, "next_to", b});
        }
      }
    }
    modifiers_.clear();
    return true;
  }

  void add(int s, const std::string& rel, int t) {
    const std::string& a = objects_[static_cast<std::size_t>(s)].name;
    const std::string& b = objects_[static_cast<std::size_t>(t)].name;
    if (a == b) return;
    Relation r{a, rel, b};
    if (std::find(goal_.relations.begin(), goal_.relations.end(), r) == goal_.relations.end()) goal_.relations.push_back(r);
  }

  // "build a tower with the red block at the bottom, then the green block, then the yellow block";
  // "make a tower of red, green and yellow blocks with red at the bottom and yellow on top".
  Goal tower() {
    goal_.recognised.push_back("tower: a stack, bottom to top");
    std::vector<std::pair<std::string, std::string>> order;  // color, kind
    std::string bottom, top;
    for (std::size_t i = 0; i < w_.size(); ++i) {
      if (!is_color(w_[i])) continue;
      std::string kind;
      for (std::size_t k = i + 1; k < w_.size() && kind.empty(); ++k) kind = singular(w_[k]);
      if (kind.empty()) kind = "block";
      // "red at the bottom", "the red block at the bottom", "yellow on top", "yellow at the top".
      auto word = [&](std::size_t k, const char* s) { return k < w_.size() && w_[k] == s; };
      const bool at_bottom = (word(i + 1, "at") && word(i + 3, "bottom")) || (word(i + 2, "at") && word(i + 4, "bottom"));
      const bool on_top = (word(i + 1, "on") && word(i + 2, "top")) || (word(i + 2, "on") && word(i + 3, "top")) ||
                          (word(i + 1, "at") && word(i + 3, "top"));
      if (at_bottom) bottom = w_[i];
      if (on_top) top = w_[i];
      if (std::find_if(order.begin(), order.end(), [&](const auto& p) { return p.first == w_[i]; }) == order.end()) order.emplace_back(w_[i], kind);
    }
    if (order.size() < 2) return fail("a tower needs at least two objects named by colour");
    auto move_to = [&](const std::string& color, bool front) {
      const auto it = std::find_if(order.begin(), order.end(), [&](const auto& p) { return p.first == color; });
      if (it == order.end()) return;
      const auto v = *it;
      order.erase(it);
      if (front) order.insert(order.begin(), v);
      else order.push_back(v);
    };
    if (!bottom.empty()) move_to(bottom, true);
    if (!top.empty()) move_to(top, false);
    std::vector<int> chain;
    for (const auto& [color, kind] : order) {
      const std::vector<int> c = matching(kind, color);
      if (c.empty()) return fail("there is no " + color + " " + kind + " in the scene (objects: " + all_names() + ")");
      if (c.size() > 1) return fail("'" + color + " " + kind + "' is ambiguous: " + names_of(c));
      chain.push_back(c[0]);
      goal_.recognised.push_back(color + " " + kind + ": " + objects_[static_cast<std::size_t>(c[0])].name);
    }
    for (std::size_t k = 1; k < chain.size(); ++k) add(chain[k], "on", chain[k - 1]);
    goal_.relations = with_derived_under(goal_.relations);
    goal_.understood = true;
    return goal_;
  }

  const std::vector<Object>& objects_;
  const std::vector<Relation>& observed_;
  std::set<std::string> kinds_;
  std::vector<std::string> w_;
  std::vector<std::string> unknown_;
  std::vector<std::pair<std::vector<int>, std::vector<int>>> modifiers_;
  std::string last_kind_;
  std::string error_;
  Goal goal_;
};

}  // namespace

Goal parse_instruction(const std::string& text, const std::vector<Object>& objects, const std::vector<Relation>& observed) {
  return Grammar(objects, observed).parse(text);
}

// ---------------------------------------------------------------------------------------------------
// Planning.

namespace {
bool pddl_name_ok(const std::string& n) {
  if (n.empty() || !std::isalpha(static_cast<unsigned char>(n[0]))) return false;
  return std::all_of(n.begin(), n.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; });
}
}  // namespace

std::string tabletop_problem(const std::vector<Object>& objects, const std::vector<Relation>& observed, const std::vector<Relation>& goal) {
  std::ostringstream p;
  p << "(define (problem tabletop_scene) (:domain tabletop)\n  (:objects";
  for (const auto& o : objects) p << " " << o.name;
  p << " - thing)\n  (:init";
  std::set<std::string> placed;
  std::set<std::string> occupied, filled;
  for (const auto& r : observed) {
    if (r.relation == "on" || r.relation == "in") {
      if (placed.count(r.subject)) continue;  // one support per object: the first observed
      placed.insert(r.subject);
      p << "\n    (" << r.relation << " " << r.subject << " " << r.object << ")";
      (r.relation == "on" ? occupied : filled).insert(r.object);
    } else if (r.relation == "next_to") {
      p << "\n    (next_to " << r.subject << " " << r.object << ")";
    }
  }
  for (const auto& o : objects) {
    const KindFacts k = kind_facts(o.label);
    if (k.movable) p << "\n    (movable " << o.name << ")";
    if (k.support) p << " (support " << o.name << ")";
    if (k.container) p << " (container " << o.name << ")";
    if (k.door) p << " (has-door " << o.name << ")";
    if (std::find(o.attributes.begin(), o.attributes.end(), "open") != o.attributes.end()) p << " (opened " << o.name << ")";
    if (!placed.count(o.name) && k.movable) p << " (on " << o.name << " table)";
    if (occupied.count(o.name)) p << " (occupied " << o.name << ")";
    if (filled.count(o.name)) p << " (filled " << o.name << ")";
  }
  p << ")\n  (:goal (and";
  for (const auto& g : goal) {
    if (g.relation == "under") continue;  // implied by the chain of `on`
    p << "\n    (" << g.relation << " " << g.subject << " " << g.object << ")";
  }
  p << ")))\n";
  return p.str();
}

Plan plan_tabletop(const pddl::Domain& domain, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                   const std::vector<Relation>& goal, const pddl::SearchOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  Plan out;
  out.goal = with_derived_under(goal);
  auto done = [&](Plan& p) -> Plan& {
    p.planning_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return p;
  };
  std::set<std::string> names;
  for (const auto& o : objects) {
    if (!pddl_name_ok(o.name) || o.name == "table") {
      out.reason = "object name '" + o.name + "' cannot be planned over (letters, digits, '_' and '-', not 'table')";
      return done(out);
    }
    names.insert(o.name);
  }
  for (const auto& g : goal) {
    for (const auto* n : {&g.subject, &g.object}) {
      if (!names.count(*n) && *n != "table") {
        out.reason = "the goal names '" + *n + "', which is not in the scene";
        return done(out);
      }
    }
    if (g.relation != "on" && g.relation != "in" && g.relation != "under" && g.relation != "next_to") {
      out.reason = "the goal relation '" + g.relation + "' is not in the vocabulary (on, in, under, next_to)";
      return done(out);
    }
  }
  // under goals must be implied by the on goals.
  const auto implied = with_derived_under([&] {
    std::vector<Relation> on;
    for (const auto& g : goal) {
      if (g.relation == "on") on.push_back(g);
    }
    return on;
  }());
  for (const auto& g : goal) {
    if (g.relation == "under" && std::find(implied.begin(), implied.end(), g) == implied.end()) {
      out.status = PlanStatus::kUnsolvable;
      out.reason = "goal " + relation_sentence(g) + " is not implied by the goal's `on` relations; state the stack with on";
      return done(out);
    }
  }
  std::vector<Relation> relevant;
  for (const auto& r : observed) {
    if (names.count(r.subject) && (names.count(r.object) || r.object == "table")) relevant.push_back(r);
  }
  const std::string text = tabletop_problem(objects, relevant, goal);
  pddl::Problem problem;
  try {
    problem = pddl::parse_problem(domain, text, "<tabletop scene>");
  } catch (const std::exception& e) {
    out.reason = std::string("the scene does not fit the domain: ") + e.what();
    return done(out);
  }
  const pddl::GroundTask task = pddl::ground(domain, problem);
  if (task.goal_unreachable) {
    out.status = PlanStatus::kUnsolvable;
    out.reason = "goal " + task.unreachable_goal + " can never hold: no action makes it true (next_to is observed, not planned for)";
    return done(out);
  }
  const pddl::SearchResult r = pddl::search(task, options);
  if (r.status != pddl::SearchStatus::kSolved) {
    out.status = r.status == pddl::SearchStatus::kLimit ? PlanStatus::kLimit : PlanStatus::kUnsolvable;
    out.reason = r.reason;
    return done(out);
  }
  out.status = r.plan.empty() ? PlanStatus::kAlreadySatisfied : PlanStatus::kOk;
  // Progress the state through each action; R_m: the on/in relations (and the under they imply)
  // touching the objects the action handled.
  std::vector<char> state(task.facts.size(), 0);
  for (int f : task.init) state[static_cast<std::size_t>(f)] = 1;
  const int on = domain.predicate_index("on"), in = domain.predicate_index("in");
  for (int a : r.plan) {
    const auto& act = task.actions[static_cast<std::size_t>(a)];
    for (int f : act.del) state[static_cast<std::size_t>(f)] = 0;
    for (int f : act.add) state[static_cast<std::size_t>(f)] = 1;
    const pddl::Step step = task.step(domain, problem, act);
    SubTask st;
    st.pddl = pddl::step_text(step);
    std::vector<std::string> involved;
    if (step.action.rfind("pick_and_place", 0) == 0) {
      st.action = "pick_and_place";
      const std::string& a_name = step.arguments[0];
      const std::string target = step.action.find("_table_") != std::string::npos ? "table" : step.arguments.back();
      st.arguments = {a_name, target};
      involved = {a_name, target};
    } else {
      st.action = step.action;
      st.arguments = step.arguments;
    }
    std::vector<Relation> rels;
    for (std::size_t f = 0; f < task.facts.size(); ++f) {
      if (!state[f]) continue;
      const auto& atom = task.facts[f];
      if (atom.predicate != on && atom.predicate != in) continue;
      const std::string& s = problem.objects[static_cast<std::size_t>(atom.args[0])];
      const std::string& o = problem.objects[static_cast<std::size_t>(atom.args[1])];
      if (o == "table") continue;
      rels.push_back({s, atom.predicate == on ? "on" : "in", o});
    }
    for (const auto& rel : with_derived_under(rels)) {
      if (std::find(involved.begin(), involved.end(), rel.subject) != involved.end() ||
          std::find(involved.begin(), involved.end(), rel.object) != involved.end()) {
        st.expected.push_back(rel);
      }
    }
    out.subtasks.push_back(std::move(st));
  }
  return done(out);
}

}  // namespace sgflow::planning
