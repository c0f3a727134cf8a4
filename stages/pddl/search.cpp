#include "search.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <limits>
#include <optional>
#include <queue>
#include <unordered_map>

namespace sgflow::pddl {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kInf = std::numeric_limits<int>::max() / 4;

// A packed state's hash (the state registry's and the plan rewriting's).
std::size_t hash_words(const std::uint64_t* s, std::size_t words) {
  std::uint64_t h = 0x9E3779B97F4A7C15ULL;
  for (std::size_t w = 0; w < words; ++w) {
    h ^= s[w] + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2);
  }
  return static_cast<std::size_t>(h * 0xBF58476D1CE4E5B9ULL);
}

// Packed states in one pool, interned by a hash table of ids.
class StateRegistry {
 public:
  explicit StateRegistry(std::size_t facts) : words_((facts + 63) / 64) {}
  [[nodiscard]] std::size_t words() const { return words_; }
  [[nodiscard]] const std::uint64_t* get(std::size_t id) const { return pool_.data() + id * words_; }
  [[nodiscard]] std::size_t size() const { return pool_.size() / (words_ ? words_ : 1); }

  // The id of the state, and whether it is new.
  std::pair<std::size_t, bool> insert(const std::vector<std::uint64_t>& s) {
    if (slots_.empty()) slots_.assign(1024, kEmpty);
    if ((count_ + 1) * 2 > slots_.size()) rehash();
    const std::size_t h = hash(s.data());
    std::size_t i = h & (slots_.size() - 1);
    while (slots_[i] != kEmpty) {
      if (std::memcmp(get(slots_[i]), s.data(), words_ * 8) == 0) return {slots_[i], false};
      i = (i + 1) & (slots_.size() - 1);
    }
    const std::size_t id = count_++;
    pool_.insert(pool_.end(), s.begin(), s.end());
    slots_[i] = id;
    return {id, true};
  }

 private:
  static constexpr std::size_t kEmpty = std::numeric_limits<std::size_t>::max();
  [[nodiscard]] std::size_t hash(const std::uint64_t* s) const { return hash_words(s, words_); }
  void rehash() {
    std::vector<std::size_t> old(slots_.size() * 2, kEmpty);
    old.swap(slots_);
    for (std::size_t id = 0; id < count_; ++id) {
      std::size_t i = hash(get(id)) & (slots_.size() - 1);
      while (slots_[i] != kEmpty) i = (i + 1) & (slots_.size() - 1);
      slots_[i] = id;
    }
  }
  std::size_t words_;
  std::vector<std::uint64_t> pool_;
  std::vector<std::size_t> slots_;
  std::size_t count_ = 0;
};

inline bool test(const std::uint64_t* s, int f) { return (s[static_cast<unsigned>(f) >> 6] >> (static_cast<unsigned>(f) & 63U)) & 1U; }
inline void set(std::uint64_t* s, int f) { s[static_cast<unsigned>(f) >> 6] |= 1ULL << (static_cast<unsigned>(f) & 63U); }
inline void clear(std::uint64_t* s, int f) { s[static_cast<unsigned>(f) >> 6] &= ~(1ULL << (static_cast<unsigned>(f) & 63U)); }

class Engine {
 public:
  Engine(const GroundTask& t, const SearchOptions& o) : t_(t), o_(o), reg_(t.facts.size()) {
    const std::size_t nf = t.facts.size();
    // Successor generation: each action is listed under its rarest precondition fact.
    std::vector<int> uses(nf, 0);
    pre_of_.resize(nf);
    for (std::size_t a = 0; a < t.actions.size(); ++a) {
      for (int f : t.actions[a].pre) {
        ++uses[static_cast<std::size_t>(f)];
        pre_of_[static_cast<std::size_t>(f)].push_back(static_cast<int>(a));
      }
    }
    anchored_.resize(nf);
    for (std::size_t a = 0; a < t.actions.size(); ++a) {
      const auto& pre = t.actions[a].pre;
      if (pre.empty()) {
        free_.push_back(static_cast<int>(a));
        continue;
      }
      int best = pre[0];
      for (int f : pre) {
        if (uses[static_cast<std::size_t>(f)] < uses[static_cast<std::size_t>(best)]) best = f;
      }
      anchored_[static_cast<std::size_t>(best)].push_back(static_cast<int>(a));
    }
    cost_.resize(nf);
    supporter_.resize(nf);
    // Heuristic view 1 ignores the preconditions on complement facts ("not p"): the plain delete
    // relaxation, which guides differently on some tasks; the greedy search alternates both.
    for (int k = 0; k < 2; ++k) {
      pre_count_[k].assign(t.actions.size(), 0);
      pre_view_[k].assign(nf, {});
    }
    for (std::size_t a = 0; a < t.actions.size(); ++a) {
      for (int f : t.actions[a].pre) {
        pre_view_[0][static_cast<std::size_t>(f)].push_back(static_cast<int>(a));
        ++pre_count_[0][a];
        if (t.facts[static_cast<std::size_t>(f)].predicate >= 0) {
          pre_view_[1][static_cast<std::size_t>(f)].push_back(static_cast<int>(a));
          ++pre_count_[1][a];
        }
      }
    }
    for (int k = 0; k < 2; ++k) {
      free_view_[k].clear();
      for (std::size_t a = 0; a < t.actions.size(); ++a) {
        if (pre_count_[k][a] == 0) free_view_[k].push_back(static_cast<int>(a));
      }
    }
    has_complements_ = false;
    for (const auto& f : t.facts) has_complements_ = has_complements_ || f.predicate < 0;
    unsat_.resize(t.actions.size());
    marked_.assign(t.actions.size(), 0);
    goal_seen_.assign(nf, 0);
    goal_flag_.assign(nf, 0);
    for (int g : t.goal) goal_flag_[static_cast<std::size_t>(g)] = 1;
    start_ = Clock::now();
  }

  [[nodiscard]] bool out_of_time(double limit_s) const {
    return limit_s > 0 && std::chrono::duration<double>(Clock::now() - start_).count() > limit_s;
  }

  std::vector<std::uint64_t> initial() const {
    std::vector<std::uint64_t> s(reg_.words(), 0);
    for (int f : t_.init) set(s.data(), f);
    return s;
  }

  bool applicable(const std::uint64_t* s, const GroundAction& a) const {
    for (int f : a.pre) {
      if (!test(s, f)) return false;
    }
    for (int f : a.pre_not) {
      if (test(s, f)) return false;
    }
    return true;
  }

  // Calls fn(f) for every fact f true in s.
  template <class Fn>
  void for_each_fact(const std::uint64_t* s, Fn&& fn) const {
    for (std::size_t w = 0; w < reg_.words(); ++w) {
      for (std::uint64_t bits = s[w]; bits != 0; bits &= bits - 1) fn(static_cast<int>(w * 64 + static_cast<std::size_t>(__builtin_ctzll(bits))));
    }
  }

  void successors(const std::uint64_t* s, std::vector<int>& out) const {
    out.clear();
    for_each_fact(s, [&](int f) {
      for (int a : anchored_[static_cast<std::size_t>(f)]) {
        if (applicable(s, t_.actions[static_cast<std::size_t>(a)])) out.push_back(a);
      }
    });
    for (int a : free_) {
      if (applicable(s, t_.actions[static_cast<std::size_t>(a)])) out.push_back(a);
    }
  }

  std::vector<std::uint64_t> apply(const std::uint64_t* s, const GroundAction& a) const {
    std::vector<std::uint64_t> r(s, s + reg_.words());
    for (int f : a.del) clear(r.data(), f);
    for (int f : a.add) set(r.data(), f);
    return r;
  }

  bool is_goal(const std::uint64_t* s) const {
    for (int f : t_.goal) {
      if (!test(s, f)) return false;
    }
    for (int f : t_.goal_not) {
      if (test(s, f)) return false;
    }
    return true;
  }

  // h_FF: a relaxed plan over the first achievers of h_max layers (deletes ignored; view 0 keeps the
  // complement preconditions "not p", view 1 drops them). Fills `preferred` with the relaxed plan's
  // actions applicable in s. With `hmax`, returns h_max of view `view` instead. kInf: a dead end.
  int ff(const std::uint64_t* s, std::vector<int>* preferred, int view = 0, bool hmax = false) {
    ++evaluated_;
    std::fill(cost_.begin(), cost_.end(), kInf);
    // h_max layers with unit costs (FF's relaxed planning graph), explored breadth first: an action
    // fires when the last of its preconditions is reached, one layer later; the first achiever of a
    // fact is its supporter.
    std::vector<int>& layer = layer_;
    std::vector<int>& next = next_;
    layer.clear();
    next.clear();
    for_each_fact(s, [&](int f) {
      cost_[static_cast<std::size_t>(f)] = 0;
      supporter_[static_cast<std::size_t>(f)] = -1;
      layer.push_back(f);
    });
    std::copy(pre_count_[view].begin(), pre_count_[view].end(), unsat_.begin());
    const auto& pre_of = pre_view_[view];
    auto fire = [&](int a, int c) {
      for (int f : t_.actions[static_cast<std::size_t>(a)].add) {
        if (cost_[static_cast<std::size_t>(f)] == kInf) {
          cost_[static_cast<std::size_t>(f)] = c;
          supporter_[static_cast<std::size_t>(f)] = a;
          next.push_back(f);
        }
      }
    };
    for (int a : free_view_[view]) fire(a, 1);
    std::size_t goals_left = t_.goal.size();
    int c = 0;
    while (!layer.empty() && goals_left > 0) {
      for (const int f : layer) {
        if (is_goal_fact(f) && !goal_seen_[static_cast<std::size_t>(f)]) {
          goal_seen_[static_cast<std::size_t>(f)] = 1;
          --goals_left;
        }
        for (int a : pre_of[static_cast<std::size_t>(f)]) {
          if (--unsat_[static_cast<std::size_t>(a)] == 0) fire(a, c + 1);
        }
      }
      layer.swap(next);
      next.clear();
      ++c;
    }
    for (int g : t_.goal) goal_seen_[static_cast<std::size_t>(g)] = 0;
    int most = 0;
    for (int g : t_.goal) {
      if (cost_[static_cast<std::size_t>(g)] >= kInf) return kInf;
      most = std::max(most, cost_[static_cast<std::size_t>(g)]);
    }
    if (hmax) return most;  // h_max: admissible (the delete relaxation's cost of the costliest goal)
    // Extract the relaxed plan.
    int h = 0;
    stack_.clear();
    for (int g : t_.goal) stack_.push_back(g);
    touched_.clear();
    while (!stack_.empty()) {
      const int f = stack_.back();
      stack_.pop_back();
      const int a = supporter_[static_cast<std::size_t>(f)];
      if (cost_[static_cast<std::size_t>(f)] == 0 || a < 0 || marked_[static_cast<std::size_t>(a)]) continue;
      marked_[static_cast<std::size_t>(a)] = 1;
      touched_.push_back(a);
      ++h;
      for (int p : t_.actions[static_cast<std::size_t>(a)].pre) {
        if (view == 0 || t_.facts[static_cast<std::size_t>(p)].predicate >= 0) stack_.push_back(p);
      }
    }
    if (preferred) preferred->clear();
    for (int a : touched_) {
      marked_[static_cast<std::size_t>(a)] = 0;
      if (preferred && applicable(s, t_.actions[static_cast<std::size_t>(a)])) preferred->push_back(a);
    }
    // Goals of the form (not p) make a state with h = 0 a non-goal: count them.
    for (int f : t_.goal_not) h += test(s, f) ? 1 : 0;
    return h;
  }

  bool is_goal_fact(int f) const { return goal_flag_[static_cast<std::size_t>(f)] != 0; }

  std::vector<int> path_to(std::size_t id) const {
    std::vector<int> plan;
    while (parent_[id].first != kNone) {
      plan.push_back(parent_[id].second);
      id = parent_[id].first;
    }
    std::reverse(plan.begin(), plan.end());
    return plan;
  }

  // Lazy greedy best-first search with a preferred-operator queue (boosted on progress).
  SearchResult greedy(double limit_s) {
    SearchResult r;
    struct Entry {
      int h;
      std::uint64_t order;
      std::size_t parent;
      int op;
      int g;
      bool operator>(const Entry& o) const { return h != o.h ? h > o.h : order > o.order; }
    };
    // Queues: 2k all successors and 2k+1 preferred ones, keyed by heuristic view k (LAMA's alternation
    // with boosted preferred queues).
    const int views = has_complements_ ? 2 : 1;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open[4];
    std::uint64_t order = 0;
    int priority[4] = {0, 0, 0, 0};
    int best_h[2] = {kInf, kInf};
    std::vector<int> succ, pref[2];
    std::vector<int> g_of;

    auto [root, fresh] = reg_.insert(initial());
    (void)fresh;
    parent_.assign(1, {kNone, -1});
    g_of.assign(1, 0);
    bool first = true;
    while (true) {
      Entry e{0, 0, kNone, -1, 0};
      if (!first) {
        int which = -1;
        for (int q = 0; q < 2 * views; ++q) {
          if (!open[q].empty() && (which < 0 || priority[q] > priority[which])) which = q;
        }
        if (which < 0) {
          r.status = SearchStatus::kUnsolvable;
          r.reason = "every reachable state was explored and none satisfies the goal";
          return r;
        }
        e = open[which].top();
        open[which].pop();
        --priority[which];
      }
      first = false;
      if (out_of_time(limit_s)) {
        r.status = SearchStatus::kLimit;
        r.reason = "time limit reached";
        return r;
      }
      if (o_.max_expansions > 0 && expanded_ >= o_.max_expansions) {
        r.status = SearchStatus::kLimit;
        r.reason = "expansion limit (" + std::to_string(o_.max_expansions) + ") reached";
        return r;
      }
      std::size_t id = root;
      if (e.parent != kNone) {
        ++generated_;
        auto [sid, is_new] = reg_.insert(apply(reg_.get(e.parent), t_.actions[static_cast<std::size_t>(e.op)]));
        if (!is_new) continue;
        id = sid;
        parent_.emplace_back(e.parent, e.op);
        g_of.push_back(e.g);
      }
      const std::uint64_t* s = reg_.get(id);
      if (is_goal(s)) {
        r.status = SearchStatus::kSolved;
        r.plan = path_to(id);
        return r;
      }
      int h[2] = {kInf, kInf};
      bool dead = false, progress = false;
      for (int k = 0; k < views; ++k) {
        h[k] = ff(s, &pref[k], k);
        if (h[k] >= kInf) dead = true;
        if (h[k] < best_h[k]) {
          best_h[k] = h[k];
          progress = true;
        }
        std::sort(pref[k].begin(), pref[k].end());
      }
      if (id == root) r.stats.initial_h = h[0];
      if (dead) continue;
      ++expanded_;
      if (progress) {
        for (int k = 0; k < views; ++k) priority[2 * k + 1] += 1000;
      }
      successors(s, succ);
      for (int a : succ) {
        const std::uint64_t o = order++;
        for (int k = 0; k < views; ++k) {
          open[2 * k].push({h[k], o, id, a, g_of[id] + 1});
          if (std::binary_search(pref[k].begin(), pref[k].end(), a)) open[2 * k + 1].push({h[k], o, id, a, g_of[id] + 1});
        }
      }
    }
  }

  // Eager weighted A* with reopening, pruned by an upper bound on plan length.
  SearchResult wastar(double w, int bound, double limit_s, bool hmax = false) {
    SearchResult r;
    struct Entry {
      double f;
      int h;
      std::uint64_t order;
      std::size_t id;
      bool operator>(const Entry& o) const {
        if (f != o.f) return f > o.f;
        if (h != o.h) return h > o.h;
        return order > o.order;
      }
    };
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> open;
    std::uint64_t order = 0;
    std::vector<int> g, hval;
    std::vector<int> succ;
    auto [root, fresh] = reg_.insert(initial());
    (void)fresh;
    parent_.assign(reg_.size(), {kNone, -1});
    g.assign(reg_.size(), kInf);
    hval.assign(reg_.size(), -1);
    g[root] = 0;
    hval[root] = ff(reg_.get(root), nullptr, 0, hmax);
    r.stats.initial_h = hval[root];
    if (hval[root] >= kInf) {
      r.status = SearchStatus::kUnsolvable;
      r.reason = "the goal is unreachable even in the relaxed task";
      return r;
    }
    open.push({w * hval[root], hval[root], order++, root});
    while (!open.empty()) {
      if (out_of_time(limit_s)) {
        r.status = SearchStatus::kLimit;
        r.reason = "time limit reached";
        return r;
      }
      const Entry e = open.top();
      open.pop();
      const std::size_t id = e.id;
      if (e.f > g[id] + w * hval[id] + 1e-9) continue;  // stale
      const std::uint64_t* s = reg_.get(id);
      if (is_goal(s)) {
        r.status = SearchStatus::kSolved;
        r.plan = path_to(id);
        return r;
      }
      if (g[id] + 1 >= bound) continue;
      if (o_.max_expansions > 0 && expanded_ >= o_.max_expansions) {
        r.status = SearchStatus::kLimit;
        r.reason = "expansion limit (" + std::to_string(o_.max_expansions) + ") reached";
        return r;
      }
      ++expanded_;
      successors(s, succ);
      for (int a : succ) {
        ++generated_;
        auto [sid, is_new] = reg_.insert(apply(reg_.get(id), t_.actions[static_cast<std::size_t>(a)]));
        if (is_new) {
          parent_.emplace_back(kNone, -1);
          g.push_back(kInf);
          hval.push_back(-1);
        }
        const int ng = g[id] + 1;
        if (ng >= g[sid]) continue;
        g[sid] = ng;
        parent_[sid] = {id, a};
        if (hval[sid] < 0) hval[sid] = ff(reg_.get(sid), nullptr, 0, hmax);
        if (hval[sid] >= kInf) continue;
        open.push({ng + w * hval[sid], hval[sid], order++, sid});
      }
    }
    r.status = SearchStatus::kUnsolvable;
    r.reason = "no plan shorter than the bound";
    return r;
  }

  void reset() {
    reg_ = StateRegistry(t_.facts.size());
    parent_.clear();
  }

  std::int64_t expanded_ = 0, evaluated_ = 0, generated_ = 0;

 private:
  static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  const GroundTask& t_;
  SearchOptions o_;
  StateRegistry reg_;
  std::vector<std::vector<int>> pre_of_, anchored_;
  std::vector<int> free_;
  std::vector<int> cost_, supporter_, unsat_;
  std::vector<int> pre_count_[2];
  std::vector<int> free_view_[2];  // actions without preconditions in each view
  std::vector<std::vector<int>> pre_view_[2];
  bool has_complements_ = false;
  std::vector<int> layer_, next_;
  std::vector<char> marked_, goal_seen_, goal_flag_;
  std::vector<int> stack_, touched_;
  std::vector<std::pair<std::size_t, int>> parent_;
  Clock::time_point start_;
};

}  // namespace

namespace {

// Bit-packed states along a plan: simulation, the goal test and cycle cutting.
class PlanStates {
 public:
  explicit PlanStates(const GroundTask& t) : t_(t), words_((t.facts.size() + 63) / 64) {}

  [[nodiscard]] std::vector<std::uint64_t> initial() const {
    std::vector<std::uint64_t> s(words_, 0);
    for (int f : t_.init) set(s.data(), f);
    return s;
  }
  // Applies a to s; false (s unchanged) if a is not applicable.
  bool step(std::vector<std::uint64_t>& s, int a) const {
    const auto& act = t_.actions[static_cast<std::size_t>(a)];
    for (int f : act.pre) {
      if (!test(s.data(), f)) return false;
    }
    for (int f : act.pre_not) {
      if (test(s.data(), f)) return false;
    }
    for (int f : act.del) clear(s.data(), f);
    for (int f : act.add) set(s.data(), f);
    return true;
  }
  // The state after `plan` from the initial state in *s; false if an action is not applicable.
  bool run(const std::vector<int>& plan, std::vector<std::uint64_t>* s) const {
    *s = initial();
    for (int a : plan) {
      if (!step(*s, a)) return false;
    }
    return true;
  }
  [[nodiscard]] bool goal(const std::vector<std::uint64_t>& s) const {
    for (int f : t_.goal) {
      if (!test(s.data(), f)) return false;
    }
    for (int f : t_.goal_not) {
      if (test(s.data(), f)) return false;
    }
    return true;
  }

  // The plan with every cycle cut out (a state visited twice: the actions between the visits go), if
  // it is valid and reaches the goal; else nothing.
  [[nodiscard]] std::optional<std::vector<int>> without_loops(const std::vector<int>& plan) const {
    std::vector<std::uint64_t> s = initial();
    std::vector<std::vector<std::uint64_t>> states{s};  // states[k]: after the first k kept actions
    std::vector<std::size_t> hashes{hash(s)};
    std::vector<int> kept;
    std::unordered_multimap<std::size_t, std::size_t> index{{hashes[0], 0}};
    for (int a : plan) {
      if (!step(s, a)) return std::nullopt;
      const std::size_t h = hash(s);
      std::size_t earlier = kept.size() + 1;
      for (auto [it, end] = index.equal_range(h); it != end; ++it) {
        if (states[it->second] == s) earlier = it->second;
      }
      if (earlier <= kept.size()) {
        // Back at the state after `earlier` actions: drop the loop and the states it visited.
        for (std::size_t k = earlier + 1; k < states.size(); ++k) {
          for (auto [it, end] = index.equal_range(hashes[k]); it != end; ++it) {
            if (it->second == k) {
              index.erase(it);
              break;
            }
          }
        }
        states.resize(earlier + 1);
        hashes.resize(earlier + 1);
        kept.resize(earlier);
        continue;
      }
      kept.push_back(a);
      states.push_back(s);
      hashes.push_back(h);
      index.emplace(h, states.size() - 1);
    }
    if (!goal(s)) return std::nullopt;
    return kept;
  }

 private:
  [[nodiscard]] std::size_t hash(const std::vector<std::uint64_t>& s) const { return hash_words(s.data(), words_); }
  const GroundTask& t_;
  std::size_t words_;
};

bool reaches_goal(const GroundTask& task, const std::vector<int>& plan) {
  const PlanStates states(task);
  std::vector<std::uint64_t> s;
  return states.run(plan, &s) && states.goal(s);
}

}  // namespace

bool simulate(const GroundTask& task, const std::vector<int>& plan, std::vector<char>* final_state) {
  std::vector<std::uint64_t> s;
  if (!PlanStates(task).run(plan, &s)) return false;
  if (final_state) {
    final_state->assign(task.facts.size(), 0);
    for (std::size_t f = 0; f < task.facts.size(); ++f) (*final_state)[f] = test(s.data(), static_cast<int>(f)) ? 1 : 0;
  }
  return true;
}

std::vector<int> eliminate_redundant(const GroundTask& task, std::vector<int> plan) {
  bool changed = true;
  while (changed) {
    changed = false;
    for (std::size_t i = 0; i < plan.size(); ++i) {
      // Try removing action i, then i together with the actions that only it enabled (greedy).
      std::vector<int> trial;
      trial.reserve(plan.size());
      for (std::size_t k = 0; k < plan.size(); ++k) {
        if (k != i) trial.push_back(plan[k]);
      }
      if (reaches_goal(task, trial)) {
        plan = std::move(trial);
        changed = true;
        break;
      }
    }
  }
  return plan;
}

std::vector<int> shorten(const GroundTask& task, std::vector<int> plan, double budget_s) {
  const auto t0 = Clock::now();
  const PlanStates states(task);
  if (auto q = states.without_loops(plan)) plan = std::move(*q);
  plan = eliminate_redundant(task, std::move(plan));
  // Move one action to another place in the plan; keep the result when cutting the cycles it leaves
  // makes it shorter, then remove redundant actions again. Repeat until no move helps (or the budget is
  // spent). A move that helps only through action elimination is not found (checking that for every
  // move costs a quadratic elimination per move).
  for (bool improved = true; improved;) {
    improved = false;
    for (std::size_t i = 0; i < plan.size() && !improved; ++i) {
      for (std::size_t j = 0; j < plan.size() && !improved; ++j) {
        if (j == i) continue;
        if (budget_s > 0 && std::chrono::duration<double>(Clock::now() - t0).count() > budget_s) return plan;
        std::vector<int> trial = plan;
        const int a = trial[i];
        trial.erase(trial.begin() + static_cast<long>(i));
        trial.insert(trial.begin() + static_cast<long>(j), a);
        auto q = states.without_loops(trial);
        if (!q || q->size() >= plan.size()) continue;
        plan = eliminate_redundant(task, std::move(*q));
        improved = true;
      }
    }
  }
  return plan;
}

SearchResult search(const GroundTask& task, const SearchOptions& options) {
  const auto t0 = Clock::now();
  SearchResult r;
  if (task.goal_unreachable) {
    r.status = SearchStatus::kUnsolvable;
    r.reason = "goal " + task.unreachable_goal + " can never hold: no action makes it true from the initial state";
    return r;
  }
  Engine e(task, options);
  const bool optimal = options.algorithm == SearchOptions::Algorithm::kOptimal;
  if (optimal) {
    r = e.wastar(1.0, kInf, options.time_limit_s, true);
  } else if (options.algorithm == SearchOptions::Algorithm::kWeightedAStar) {
    r = e.wastar(options.weight, kInf, options.time_limit_s);
  } else {
    r = e.greedy(options.time_limit_s);
  }
  if (r.status == SearchStatus::kSolved) r.stats.first_plan_length = static_cast<int>(r.plan.size());
  if (r.status == SearchStatus::kSolved && !optimal) {  // an optimal plan has nothing to shorten
    // Shortening stays within the search's time limit as well as its own budget.
    double shorten_budget = options.shorten_time_s;
    if (options.time_limit_s > 0) shorten_budget = std::min(shorten_budget, options.time_limit_s - std::chrono::duration<double>(Clock::now() - t0).count());
    r.plan = shorten_budget > 0 ? shorten(task, r.plan, shorten_budget) : eliminate_redundant(task, r.plan);
    if (options.improve) {
      const double budget = options.improve_time_s > 0 ? options.improve_time_s : 0.1 * options.time_limit_s;
      const double spent = std::chrono::duration<double>(Clock::now() - t0).count();
      const double until = spent + budget;
      for (double w : {5.0, 3.0, 2.0, 1.5, 1.0}) {
        if (e.out_of_time(until)) break;
        e.reset();
        SearchResult better = e.wastar(w, static_cast<int>(r.plan.size()), until);
        if (better.status != SearchStatus::kSolved) {
          if (better.status == SearchStatus::kLimit) break;
          continue;
        }
        ++r.stats.improvement_rounds;
        better.plan = eliminate_redundant(task, better.plan);
        if (better.plan.size() < r.plan.size()) r.plan = std::move(better.plan);
      }
    }
  }
  r.stats.expanded = e.expanded_;
  r.stats.evaluated = e.evaluated_;
  r.stats.generated = e.generated_;
  r.stats.search_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return r;
}

PlanOutcome plan(const Domain& d, const Problem& p, const SearchOptions& options) {
  PlanOutcome out;
  const auto t0 = Clock::now();
  const GroundTask task = ground(d, p);
  out.ground_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  out.facts = task.facts.size();
  out.actions = task.actions.size();
  SearchOptions o = options;
  if (o.time_limit_s > 0) o.time_limit_s = std::max(0.001, o.time_limit_s - out.ground_ms / 1000.0);
  SearchResult r = search(task, o);
  out.status = r.status;
  out.reason = r.reason;
  out.stats = r.stats;
  for (int a : r.plan) out.plan.push_back(task.step(d, p, task.actions[static_cast<std::size_t>(a)]));
  return out;
}

}  // namespace sgflow::pddl
