#include "eval_breadth.hpp"

#include "atomic.hpp"
#include "building.hpp"
#include "functional.hpp"
#include "common.hpp"
#include "progress.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <cmath>
#include <map>

namespace sgflow::tools {

namespace {

struct Row {
  int n = 0, valid = 0, executable = 0, parseable = 0, timeout = 0;
  double ms = 0;
  long steps = 0;
  int plans = 0;
  std::vector<double> times;
  std::size_t nodes = 0, planned = 0;
};

double pct(int a, int n) { return n ? 100.0 * a / n : 0.0; }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int eval_building(const BuildingEvalOptions& o) {
  using namespace sgflow::building;
  struct Case {
    const Building* b;
    std::string instruction;
  };
  std::vector<Building> worlds;
  worlds.reserve(static_cast<std::size_t>(o.buildings) + 64);
  std::vector<std::pair<std::size_t, std::string>> cases;
  for (int k = 0; k < o.buildings; ++k) {
    GenerateOptions g;
    g.seed = o.seed + static_cast<std::uint64_t>(k);
    worlds.push_back(generate(g));
    TaskOptions t;
    t.seed = g.seed;
    t.count = o.tasks;
    for (const auto& task : generate_tasks(worlds.back(), t)) cases.emplace_back(worlds.size() - 1, task.instruction);
  }
  const std::size_t generated = cases.size();
  std::string tg = o.taskography.empty() ? project_file("../shared/data/taskography") : o.taskography;
  std::size_t imported = 0, own_goals = 0;
  if (tg != "none") {
    const auto dir = std::filesystem::path(tg) / "taskographyv2tiny1";
    const auto domain = std::filesystem::path(tg) / "taskographyv2tiny1.pddl";
    if (!std::filesystem::exists(domain)) {
      std::printf("Taskography: %s is absent; only generated buildings are evaluated\n", domain.string().c_str());
    } else {
      std::vector<std::string> problems;
      for (const auto& e : std::filesystem::directory_iterator(dir))
        if (e.path().extension() == ".pddl") problems.push_back(e.path().string());
      std::sort(problems.begin(), problems.end());
      if (o.taskography_limit > 0 && static_cast<int>(problems.size()) > o.taskography_limit) problems.resize(static_cast<std::size_t>(o.taskography_limit));
      for (const auto& p : problems) {
        Imported im = import_taskography(domain.string(), p);
        worlds.push_back(std::move(im.building));
        ++imported;
        if (!im.instruction.empty()) {
          cases.emplace_back(worlds.size() - 1, im.instruction);
          ++own_goals;
        }
        TaskOptions t;
        t.seed = o.seed + imported;
        t.count = o.tasks;
        for (const auto& task : generate_tasks(worlds.back(), t)) cases.emplace_back(worlds.size() - 1, task.instruction);
      }
    }
  }
  std::printf("Building planning (paper 001 Sec. 5.2 metrics): %zu tasks = %zu on %d generated buildings + %zu on %zu Taskography tiny1 buildings "
              "(%zu of them the problem's own goal)\n",
              cases.size(), generated, o.buildings, cases.size() - generated, imported, own_goals);
  // Graph sizes, full and pruned.
  double nodes = 0, nodes_pruned = 0, chars = 0, chars_pruned = 0;
  for (const auto& [w, instruction] : cases) {
    const Pruned p = prune(worlds[w], instruction);
    nodes += static_cast<double>(p.nodes_before);
    nodes_pruned += static_cast<double>(p.nodes_after);
    chars += static_cast<double>(p.chars_before);
    chars_pruned += static_cast<double>(p.chars_after);
  }
  const double n = static_cast<double>(std::max<std::size_t>(1, cases.size()));
  std::printf("Semantic pruning: mean %.0f -> %.0f nodes (-%.0f %%), JSON %.0f -> %.0f characters (-%.0f %%, ~%.0f -> %.0f tokens at 4 characters each)\n\n",
              nodes / n, nodes_pruned / n, 100 * (1 - nodes_pruned / std::max(1.0, nodes)), chars / n, chars_pruned / n, 100 * (1 - chars_pruned / std::max(1.0, chars)),
              chars / n / 4, chars_pruned / n / 4);
  // Shortest plan lengths, computed apart from the planners (building::optimal_plan_length).
  std::vector<int> optimal;
  double optimal_sum = 0;
  int optimal_n = 0;
  for (const auto& [w, instruction] : cases) {
    std::string error;
    const auto goals = parse_instruction(worlds[w], instruction, error);
    optimal.push_back(error.empty() ? optimal_plan_length(worlds[w], goals) : -1);
    if (optimal.back() >= 0) {
      optimal_sum += optimal.back();
      ++optimal_n;
    }
  }
  std::printf("Shortest plans (computed apart from the planners, %d of %zu tasks): mean length %.2f\n\n", optimal_n, cases.size(), optimal_n ? optimal_sum / optimal_n : 0.0);
  std::printf("%-9s %-22s %8s %11s %10s %8s %10s %10s %12s %10s\n", "backend", "configuration", "valid", "executable", "parseable", "timeout", "mean time", "median", "mean length",
              "shortest");
  Progress progress;
  for (const std::string& backend : o.backends) {
    if (backend == "llm" && o.url.empty()) {
      std::printf("%-9s %-22s not run: no --url (an OpenAI-compatible endpoint) was given\n", "llm", "(all four)");
      continue;
    }
    for (bool iterative : {false, true}) {
      for (bool pruned : {false, true}) {
        PlanOptions po;
        po.backend = backend == "llm" ? Backend::kLlm : Backend::kSymbolic;
        po.iterative = iterative;
        po.pruned = pruned;
        po.max_rounds = o.max_rounds;
        po.time_limit_s = o.time_limit;
        po.improve_s = o.improve;
        po.llm.url = o.url;
        po.llm.model = o.model;
        po.llm.cache_dir = o.cache_dir;
        if (o.no_cache) po.llm.cache = llm::Options::Cache::kOff;
        Row row;
        int at_optimum = 0, compared = 0;
        for (std::size_t c = 0; c < cases.size(); ++c) {
          progress.update(backend + (iterative ? ", iterative" : ", single-shot") + (pruned ? ", pruned" : ", full") + ": tasks", c, cases.size());
          const auto& [w, instruction] = cases[c];
          const Building& b = worlds[w];
          const PlanResult r = plan(b, instruction, po);
          std::string error;
          const auto goals = parse_instruction(b, instruction, error);
          ++row.n;
          row.parseable += r.parseable && r.found;
          row.timeout += r.timeout;
          row.ms += r.ms;
          row.times.push_back(r.ms);
          if (r.found) {
            const Execution ex = execute(b, r.steps);
            row.executable += ex.executable;
            if (ex.executable && error.empty() && check_goals(ex.final, goals).empty()) {
              ++row.valid;
              if (optimal[c] >= 0) {
                ++compared;
                at_optimum += static_cast<int>(r.steps.size()) == optimal[c];
              }
            }
            row.steps += static_cast<long>(r.steps.size());
            ++row.plans;
          }
        }
        const std::string config = std::string(iterative ? "iterative" : "single-shot") + ", " + (pruned ? "pruned" : "full");
        progress.clear();
        std::printf("%-9s %-22s %7.1f%% %10.1f%% %9.1f%% %7.1f%% %7.1f ms %7.1f ms %12.2f %9.1f%%\n", backend.c_str(), config.c_str(), pct(row.valid, row.n),
                    pct(row.executable, row.n), pct(row.parseable, row.n), pct(row.timeout, row.n), row.ms / std::max(1, row.n), median(row.times),
                    row.plans ? static_cast<double>(row.steps) / row.plans : 0.0, pct(at_optimum, compared));
        std::fflush(stdout);
      }
    }
  }
  std::printf(
      "\nPaper 001 Table 1 (Gemini 1.5, Gibson scenes; its columns as printed):\n"
      "          Single, Full           50.88%%       4.11%%     41.47%%    2.14%%     1.06 s               14.95\n"
      "          Single, Pruned         38.53%%       0.88%%     53.82%%    8.23%%     0.95 s               13.67\n"
      "          Iterative, Full        62.94%%       4.41%%     32.06%%    2.05%%     3.87 s               15.76\n"
      "          Iterative, Pruned      55.29%%       1.18%%     40.29%%    4.71%%    10.45 s               15.07\n"
      "Valid: executable and the goals hold (this table); executable: every step feasible; parseable: a plan came back in the "
      "expected form; timeout: a round over --time-limit; shortest: valid plans as short as the shortest plan.\n");
  return 0;
}

int eval_atomic(const AtomicEvalOptions& o) {
  using namespace sgflow::atomic;
  std::printf("Atomic-action replanning (paper 003): %d generated scenes per task and setting; exact-sequence accuracy = every step's operation "
              "and object equal to the annotation; goal = the planned sequence executed in the simulator reaches the task's goal\n\n",
              o.samples);
  std::printf("%-34s %10s %14s %10s %8s %12s %10s\n", "task", "samples", "exact seq.", "goal", "steps", "mean time", "max time");
  struct Total {
    int n = 0, exact = 0, goal = 0;
    double us = 0, max_us = 0;
  };
  Total seen, unseen;
  std::map<std::string, Total> by_interference;
  for (int task = 1; task <= 8; ++task) {
    Total t;
    long steps = 0;
    for (bool interference : {false, true}) {
      for (const Sample& smp : generate_samples(task, o.samples, o.seed, interference)) {
        const AtomicPlan p = plan(network_of(smp.scene), smp.instruction);
        const bool goal = p.ok && reaches_goal(smp.scene, smp.instruction, p.actions);
        const bool exact = p.ok && p.actions == smp.expected;
        ++t.n;
        t.exact += exact;
        t.goal += goal;
        t.us += p.us;
        t.max_us = std::max(t.max_us, p.us);
        steps += static_cast<long>(p.actions.size());
        if (interference) {
          const std::string kind = smp.interference.rfind("task switched", 0) == 0 ? "task switch" : smp.interference.find("dropped into") != std::string::npos ? "object dropped into a container"
                                   : smp.interference.find("lid") != std::string::npos ? "lid put on the kettle" : smp.interference.find("in front of") != std::string::npos ? "obstacle in front"
                                   : "new object appeared";
          auto& b = by_interference[kind];
          ++b.n;
          b.exact += exact;
          b.goal += goal;
        }
      }
    }
    Total& sum = task <= 6 ? seen : unseen;
    sum.n += t.n;
    sum.exact += t.exact;
    sum.goal += t.goal;
    sum.us += t.us;
    sum.max_us = std::max(sum.max_us, t.max_us);
    const std::string name = "T#" + std::to_string(task) + " " + task_instructions().at(task);
    std::printf("%-34s %10d %13.1f%% %9.1f%% %8.1f %9.1f us %7.1f us\n", name.c_str(), t.n, pct(t.exact, t.n), pct(t.goal, t.n), t.n ? static_cast<double>(steps) / t.n : 0.0,
                t.n ? t.us / t.n : 0.0, t.max_us);
  }
  std::printf("%-34s %10d %13.1f%% %9.1f%% %8s %9.1f us %7.1f us\n", "Overall T#1-6 (Table III)", seen.n, pct(seen.exact, seen.n), pct(seen.goal, seen.n), "",
              seen.n ? seen.us / seen.n : 0.0, seen.max_us);
  std::printf("%-34s %10d %13.1f%% %9.1f%% %8s %9.1f us %7.1f us\n", "Unseen T#7-8 (Table IV)", unseen.n, pct(unseen.exact, unseen.n), pct(unseen.goal, unseen.n), "",
              unseen.n ? unseen.us / unseen.n : 0.0, unseen.max_us);
  // Ablations in the manner of Table III's "no rel." and "no attr." rows: the same samples planned from a
  // network without the relations between objects (the gripper's own state kept), or without the
  // attributes other than class and category.
  std::printf("\nAblations (all %d samples of T#1-8; annotation and goal as above):\n", seen.n + unseen.n);
  for (const char* ablation : {"no relations", "no attributes"}) {
    int n = 0, exact = 0, goal = 0;
    for (int task = 1; task <= 8; ++task) {
      for (bool interference : {false, true}) {
        for (const Sample& smp : generate_samples(task, o.samples, o.seed, interference)) {
          SemanticNetwork net = network_of(smp.scene);
          if (std::string(ablation) == "no relations") {
            std::erase_if(net.relations, [](const Triplet& t) { return t.subject != "gripper"; });
          } else {
            std::erase_if(net.attributes, [](const Triplet& t) { return t.predicate != "class" && t.predicate != "category"; });
          }
          const AtomicPlan p = plan(net, smp.instruction);
          ++n;
          exact += p.ok && p.actions == smp.expected;
          goal += p.ok && reaches_goal(smp.scene, smp.instruction, p.actions);
        }
      }
    }
    std::printf("  %-16s exact %5.1f%%  goal %5.1f%%\n", ablation, pct(exact, n), pct(goal, n));
  }
  std::printf("\nInterference cases (mid-sequence, Fig. 11):\n");
  for (const auto& [kind, t] : by_interference) std::printf("  %-34s %6d samples  exact %5.1f%%  goal %5.1f%%\n", kind.c_str(), t.n, pct(t.exact, t.n), pct(t.goal, t.n));
  std::printf(
      "\nPaper 003 Table III (GNs-LSTM, its dataset of 1,062 sequences): T#1 90.5, T#2 93.8, T#3 95.1, T#4 91.8, T#5 93.5, T#6 95.7, overall 93.5 %%, "
      "inference 70 ms;\nablations overall: no class 82.9, no rel. 83.2, no attr. 86.7 %%; Table IV (unseen tasks): T#7 85.5, T#8 88.3 %%.\n"
      "The annotations here come from this project's protocol (stages/planner/README.md), not from the paper's dataset.\n");
  return 0;
}

int eval_functional(const FunctionalEvalOptions& o) {
  using namespace sgflow::functional;
  struct Config {
    const char* name;
    Knowledge knowledge;
    Probe probe;
  };
  const std::vector<Config> configs = {{"unified, halving tests", Knowledge::kUnified, Probe::kHalving},
                                       {"unified, one at a time", Knowledge::kUnified, Probe::kOneAtATime},
                                       {"spatial only", Knowledge::kSpatialOnly, Probe::kHalving},
                                       {"functional only", Knowledge::kFunctionalOnly, Probe::kHalving}};
  const std::vector<std::pair<std::string, std::vector<std::string>>> tasks = {
      {"burner by spatial reference", {"turn on the front left burner", "turn on the front right burner", "turn on the back left burner", "turn on the back right burner"}},
      {"lamp (which plug; plug in first)", {"turn on the lamp"}},
      {"tv (which remote; power first)", {"turn on the tv"}},
      {"fridge (handle)", {"open the fridge"}},
      {"microwave (power, door, button)", {"start the microwave"}}};
  std::printf("Functional scene graphs (paper 002): %d random kitchens (hidden knob-burner wiring over 2-6 burners, the lamp's plug among 2-4, "
              "the TV's remote among 2-4; the TV and microwave unplugged half the time, the microwave door open half the time)\n\n",
              o.kitchens);
  std::printf("%-34s", "success");
  for (const auto& c : configs) std::printf(" %24s", c.name);
  std::printf("\n");
  struct Stat {
    int n = 0, ok = 0;
  };
  std::map<std::string, std::vector<Stat>> success;
  std::vector<Stat> overall(configs.size()), prerequisite(configs.size());
  struct Probing {
    int ambiguities = 0, within = 0;
    double tests = 0, log2h = 0;
    int max_excess = -100;
  };
  std::vector<Probing> probing(2);
  double before_nodes = 0, before_edges = 0, before_action = 0, after_nodes = 0, after_edges = 0, after_action = 0;
  int aligned = 0;
  for (int i = 0; i < o.kitchens; ++i) {
    KitchenOptions ko;
    ko.seed = o.seed + static_cast<std::uint64_t>(i);
    ko.burners = 2 + 2 * (i % 3);
    ko.plugs = 2 + i % 3;
    ko.remotes = 2 + (i / 3) % 3;
    for (const auto& [task, instructions] : tasks) {
      for (const auto& instruction : instructions) {
        if (ko.burners == 2 && instruction.find("back") != std::string::npos) continue;  // one row
        auto& row = success[task];
        row.resize(configs.size());
        std::vector<bool> succeeded(configs.size());
        bool needed_prerequisite = false;
        for (std::size_t c = 0; c < configs.size(); ++c) {
          Kitchen k(ko);
          const Episode ep = run(k, instruction, configs[c].knowledge, configs[c].probe);
          succeeded[c] = ep.success;
          if (c == 0) needed_prerequisite = ep.needed_prerequisite;
          ++row[c].n;
          row[c].ok += ep.success;
          ++overall[c].n;
          overall[c].ok += ep.success;
          if (configs[c].knowledge == Knowledge::kUnified) {
            for (const auto& a : ep.ambiguities) {
              auto& p = probing[c];
              ++p.ambiguities;
              p.tests += a.interactions;
              p.log2h += std::log2(static_cast<double>(a.hypotheses));
              const int bound = static_cast<int>(std::ceil(std::log2(static_cast<double>(a.hypotheses)) - 1e-9));
              p.within += a.interactions <= bound;
              p.max_excess = std::max(p.max_excess, a.interactions - bound);
            }
          }
          if (c == 0) {
            ++aligned;
            before_nodes += ep.before.nodes;
            before_edges += ep.before.edges;
            before_action += ep.before.action;
            after_nodes += ep.after.nodes;
            after_edges += ep.after.edges;
            after_action += ep.after.action;
          }
        }
        // Success on the tasks whose plan (unified, halving) needed a prerequisite, under each configuration.
        if (needed_prerequisite) {
          for (std::size_t c = 0; c < configs.size(); ++c) {
            ++prerequisite[c].n;
            prerequisite[c].ok += succeeded[c];
          }
        }
      }
    }
  }
  for (const auto& [task, _] : tasks) {
    std::printf("%-34s", task.c_str());
    for (const auto& s : success[task]) std::printf(" %17.1f%% (%3d)", pct(s.ok, s.n), s.n);
    std::printf("\n");
  }
  std::printf("%-34s", "tasks with functional prerequisites");
  for (const auto& s : prerequisite) std::printf(" %17.1f%% (%3d)", pct(s.ok, s.n), s.n);
  std::printf("\n%-34s", "overall");
  for (const auto& s : overall) std::printf(" %17.1f%% (%3d)", pct(s.ok, s.n), s.n);
  std::printf("\n\nInteractions to resolve each ambiguity (H hypotheses; the minimum with yes/no observations is log2 H, ceil(log2 H) in the worst case):\n");
  for (std::size_t c = 0; c < 2; ++c) {
    const auto& p = probing[c];
    std::printf("  %-24s %4d ambiguities: mean %.2f tests vs mean log2 H %.2f; within ceil(log2 H): %.1f %%; worst excess over it: %+d\n", configs[c].name, p.ambiguities,
                p.ambiguities ? p.tests / p.ambiguities : 0.0, p.ambiguities ? p.log2h / p.ambiguities : 0.0, pct(p.within, p.ambiguities), p.max_excess);
  }
  const double n = std::max(1, aligned);
  std::printf("\nAlignment of the task graph with the truth (paper 002's reward terms), unified with halving tests, %d episodes:\n", aligned);
  std::printf("  before the updates: node IoU %.3f, edge similarity %.3f, action accuracy %.3f\n", before_nodes / n, before_edges / n, before_action / n);
  std::printf("  after the updates:  node IoU %.3f, edge similarity %.3f, action accuracy %.3f\n", after_nodes / n, after_edges / n, after_action / n);
  std::printf("\nPaper 002 (MomaGraph-Bench, multiple-choice planning): MomaGraph-R1 71.6 %% overall; ablation spatial-only 59.9, functional-only 64.9, "
              "unified 71.6 %%.\n");
  return 0;
}

}  // namespace sgflow::tools
