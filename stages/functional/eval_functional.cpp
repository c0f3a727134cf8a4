// sgflow eval functional: paper 002 in the simulated kitchen. Instructions from a data file
// (tasks/instructions.yaml: goal predicates, refusals, infeasible requests; dev = odd lines, test = even
// lines), each run in a fresh kitchen per world seed by the language front end and the search planner,
// and judged by judge.cpp on the world's final state against the data's predicates. Beside the planner:
// the same planner without tests (the first hypothesis taken as the edge), and the old keyword front end.
#include "functional.hpp"
#include "judge.hpp"
#include "planner.hpp"
#include "tasks.hpp"

#include <evaluation.hpp>

#include <evaluation_main.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace sgflow::functional {

struct FunctionalEvalOptions {
  std::string tasks = "stages/functional/tasks/instructions.yaml";
  int seeds = 5;                 // world seeds (wiring, layout, initial state)
  std::uint64_t first_seed = 1;
  std::string split = "both";    // dev, test or both
  bool failures = true;          // list every failed task of the planner
};

namespace {

struct Config {
  const char* name;
  PlannerOptions options;
  bool nothing = false;  // the do-nothing baseline: refuses everything, acts on nothing
};

// One seed's counts for one configuration and split.
struct Counts {
  int goal = 0, goal_ok = 0, hard = 0, hard_ok = 0, refuse = 0, refuse_ok = 0, infeasible = 0, infeasible_ok = 0;
  int wrong_refusals = 0;  // goal or infeasible tasks refused
  int held = 0;            // goal tasks whose goal already held at the start
  int acting = 0, acting_ok = 0;  // the others: something had to be done
  double plan_steps = 0, tests = 0;
  int planned = 0;
  [[nodiscard]] int all() const { return goal + refuse + infeasible; }
  [[nodiscard]] int all_ok() const { return goal_ok + refuse_ok + infeasible_ok; }
};

double pct(int a, int n) { return n ? 100.0 * a / n : 0.0; }

using evaluation::Spread;
using evaluation::spread;

KitchenOptions world(std::uint64_t seed) {
  KitchenOptions ko;
  ko.seed = seed;
  ko.burners = seed % 2 ? 4 : 6;
  ko.plugs = 3 + static_cast<int>(seed % 3);
  ko.remotes = 2;
  ko.p_on = 0.5;
  return ko;
}

}  // namespace

int eval_functional(const FunctionalEvalOptions& o) {
  const std::vector<Task> tasks = load_tasks(o.tasks);
  const std::vector<Config> configs = {{"planner: language + search + tests", {Probe::kHalving, Front::kLanguage}},
                                       {"planner without tests (1st hypothesis)", {Probe::kGuess, Front::kLanguage}},
                                       {"keyword baseline + search + tests", {Probe::kHalving, Front::kKeywords}},
                                       {"do nothing (refuse everything)", {}, true}};
  std::vector<std::string> splits;
  if (o.split == "dev" || o.split == "both") splits.push_back("dev");
  if (o.split == "test" || o.split == "both") splits.push_back("test");
  std::map<std::string, int> per_split, hard_per_split, refuse_per_split, infeasible_per_split;
  for (const auto& t : tasks) {
    ++per_split[t.split];
    hard_per_split[t.split] += t.kind == "negation" || t.kind == "opposite" || t.kind == "paraphrase";
    refuse_per_split[t.split] += t.refuse;
    infeasible_per_split[t.split] += t.infeasible;
  }
  std::printf("Functional scene graphs (paper 002) in the simulated kitchen: %zu instructions from %s (dev = odd lines: %d, of them %d "
              "negations/opposites/paraphrases, %d refusals, %d not possible; test = even lines: %d, %d, %d, %d), each in a fresh kitchen for "
              "each of %d world seeds (%llu..%llu: 4 or 6 burners with hidden knob wiring, 3 lamps of which the wall lamp has no power "
              "source, 3-5 loose plugs, 2 remotes, a cup, a chair and a plant with no functional edge; every switch, plug and door on / in / "
              "open with probability 0.5).\n",
              tasks.size(), o.tasks.c_str(), per_split["dev"], hard_per_split["dev"], refuse_per_split["dev"], infeasible_per_split["dev"],
              per_split["test"], hard_per_split["test"], refuse_per_split["test"], infeasible_per_split["test"], o.seeds,
              static_cast<unsigned long long>(o.first_seed), static_cast<unsigned long long>(o.first_seed + static_cast<std::uint64_t>(o.seeds) - 1));
  std::printf("Judge: %s (goal tasks: every predicate holds and no other object's power/door/running changed; refusal and not-possible "
              "tasks: the world left unchanged). Figures: mean ± standard deviation over the seeds; in brackets, tasks per seed (mean). 'Where acting was needed': the goal tasks whose goal did not hold at the start.\n\n",
              judging::judge_name());
  struct Failure {
    std::string split, text, reason;
    int line;
    std::uint64_t seed;
  };
  std::vector<Failure> failures;
  double tests_sum = 0, log2h_sum = 0;
  double align_sum[4] = {0, 0, 0, 0};
  int aligned = 0;
  int ambiguities = 0, within = 0;
  std::printf("%-5s %-40s %-22s %-22s %-22s %-22s %-22s %-13s %-22s %s\n", "split", "configuration", "goal tasks success", "where acting was needed", "neg/opp/paraphrase",
              "refusals right", "not possible found", "plan steps", "overall right", "judge");
  std::vector<double> held_share;
  for (const auto& split : splits) {
    for (std::size_t c = 0; c < configs.size(); ++c) {
      std::vector<Counts> per_seed;
      for (int s = 0; s < o.seeds && !evaluation::interrupted(); ++s) {  // SIGINT: the seeds so far (run_main)
        const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(s);
        Counts n;
        for (const auto& t : tasks) {
          if (t.split != split) continue;
          Kitchen k(world(seed));
          const auto initial = k.state();
          Graph learned;
          const Episode ep = configs[c].nothing ? Episode{} : run(k, t.text, configs[c].options, &learned);
          const auto final = k.state();
          bool ok = false;
          std::string reason;
          if (t.refuse) {
            ++n.refuse;
            const auto v = judging::judge_untouched(initial, final, {});
            ok = !ep.understood && v.pass;
            reason = ep.understood ? "read as a goal, not refused (" + ep.status + ")" : v.reason;
            n.refuse_ok += ok;
          } else if (t.infeasible) {
            ++n.infeasible;
            const auto v = judging::judge_untouched(initial, final, t.goal);
            ok = ep.understood && ep.infeasible && v.pass;
            reason = !ep.understood ? "refused: " + ep.status : !ep.infeasible ? "not reported as not possible (" + ep.status + ")" : v.reason;
            n.infeasible_ok += ok;
            n.wrong_refusals += !ep.understood;
          } else {
            ++n.goal;
            const bool hard = t.kind == "negation" || t.kind == "opposite" || t.kind == "paraphrase";
            n.hard += hard;
            const auto v = judging::judge_goal(initial, final, t.goal);
            ok = ep.understood && v.pass;  // a refused goal task fails, even where its goal already held
            reason = !ep.understood ? "refused: " + ep.status : v.reason + (ep.reached || v.pass ? "" : " (planner: " + ep.status + ")");
            n.goal_ok += ok;
            const bool held_already = judging::judge_goal(initial, initial, t.goal).pass;
            n.held += held_already;
            n.acting += !held_already;
            n.acting_ok += ok && !held_already;
            n.hard_ok += ok && hard;
            n.wrong_refusals += !ep.understood;
            if (ok && !held_already) {
              n.plan_steps += static_cast<double>(ep.plan.size());
              ++n.planned;
            }
          }
          if (c == 0) {
            for (const auto& a : ep.ambiguities) {
              ++ambiguities;
              tests_sum += a.interactions;
              log2h_sum += std::log2(static_cast<double>(a.hypotheses));
              within += a.interactions <= static_cast<int>(std::ceil(std::log2(static_cast<double>(a.hypotheses)) - 1e-9));
            }
            if (!ok) failures.push_back({split, t.text, reason, t.line, seed});
            // Alignment of G_T with the true task graph, before and after the updates (paper 002's reward terms).
            if (!t.refuse && !t.infeasible && ep.understood && !ep.goal.empty()) {
              std::set<std::string> goal_nodes;
              for (const auto& p : ep.goal) goal_nodes.insert(p.node);
              Graph truth;
              for (const auto& node : goal_nodes) {
                const Graph one = k.truth(node);
                truth.nodes.insert(truth.nodes.end(), one.nodes.begin(), one.nodes.end());
                truth.functional.insert(truth.functional.end(), one.functional.begin(), one.functional.end());
              }
              const Alignment before = align(task_graph(k.perceived(), goal_nodes), truth, "", "");
              const Alignment after = align(task_graph(learned, goal_nodes), truth, "", "");
              ++aligned;
              align_sum[0] += before.nodes;
              align_sum[1] += before.edges;
              align_sum[2] += after.nodes;
              align_sum[3] += after.edges;
            }
          }
        }
        per_seed.push_back(n);
      }
      auto column = [&](auto get_ok, auto get_n) {
        std::vector<double> v;
        for (const auto& n : per_seed) v.push_back(pct(get_ok(n), get_n(n)));
        const Spread sp = spread(v);
        char buf[64];
        double tasks_per_seed = 0;
        for (const auto& n : per_seed) tasks_per_seed += get_n(n);
        tasks_per_seed /= std::max<std::size_t>(1, per_seed.size());
        std::snprintf(buf, sizeof buf, "%5.1f ± %4.1f %% (%.0f)", sp.mean, sp.sd, tasks_per_seed);
        return std::string(buf);
      };
      std::vector<double> steps;
      for (const auto& n : per_seed) steps.push_back(n.planned ? n.plan_steps / n.planned : 0.0);
      if (c == 0)
        for (const auto& n : per_seed) held_share.push_back(pct(n.held, n.goal));
      const Spread st = spread(steps);
      char steps_text[32];
      std::snprintf(steps_text, sizeof steps_text, "%.2f ± %.2f", st.mean, st.sd);
      std::printf("%-5s %-40s %-22s %-22s %-22s %-22s %-22s %-13s %-22s %s\n", split.c_str(), configs[c].name,
                  column([](const Counts& n) { return n.goal_ok; }, [](const Counts& n) { return n.goal; }).c_str(),
                  column([](const Counts& n) { return n.acting_ok; }, [](const Counts& n) { return n.acting; }).c_str(),
                  column([](const Counts& n) { return n.hard_ok; }, [](const Counts& n) { return n.hard; }).c_str(),
                  column([](const Counts& n) { return n.refuse_ok; }, [](const Counts& n) { return n.refuse; }).c_str(),
                  column([](const Counts& n) { return n.infeasible_ok; }, [](const Counts& n) { return n.infeasible; }).c_str(), steps_text,
                  column([](const Counts& n) { return n.all_ok(); }, [](const Counts& n) { return n.all(); }).c_str(), "judge.cpp");
    }
  }
  const Spread held = spread(held_share);
  std::printf("\nGoal tasks whose goal already held at the start (a front end that claimed every instruction and did nothing would score this; refused goal tasks count as failures): %.1f ± %.1f %%; plan steps count every step of "
              "the successful goal tasks where acting was needed, tests and their undoing excluded.\n",
              held.mean, held.sd);
  std::printf("\nTests to resolve each ambiguity (planner, halving; H hypotheses; the minimum with yes/no observations is log2 H, ceil(log2 H) "
              "in the worst case): %d ambiguities, mean %.2f tests vs mean log2 H %.2f, within ceil(log2 H): %.1f %%.\n",
              ambiguities, ambiguities ? tests_sum / ambiguities : 0.0, ambiguities ? log2h_sum / ambiguities : 0.0, pct(within, ambiguities));
  const double na = std::max(1, aligned);
  std::printf("\nAlignment of the task graph G_T with the true one (paper 002's reward terms; planner, goal tasks it read, both splits, "
              "%d episodes): before the updates node IoU %.3f, edge similarity %.3f; after them node IoU %.3f, edge similarity %.3f.\n",
              aligned, align_sum[0] / na, align_sum[1] / na, align_sum[2] / na, align_sum[3] / na);
  if (o.failures) {
    std::printf("\nEvery failure of the planner (split, seed, line, instruction: the judge's or the planner's reason): %zu\n", failures.size());
    for (const auto& f : failures)
      std::printf("  %-4s seed %llu line %3d '%s': %s\n", f.split.c_str(), static_cast<unsigned long long>(f.seed), f.line, f.text.c_str(), f.reason.c_str());
  }
  std::printf("\nNot shown: perception (the graph is given, with the wiring as hypotheses), motion, and the paper's benchmark; the paper's "
              "71.6 %% (MomaGraph-Bench, multiple-choice planning) is not comparable with these figures.\n");
  return 0;
}

}  // namespace sgflow::functional

int main(int argc, char** argv) {
  sgflow::functional::FunctionalEvalOptions fe;
  CLI::App app{"Paper 002 in the simulated kitchen: instructions from a data file (goal predicates, refusals, infeasible requests) read by the "
               "language front end, planned by search over actions derived from the functional scene graph (tests and the state-aware "
               "update for ambiguous edges), executed, and judged by judge.cpp on the world's final state against the data's predicates; "
               "dev (odd lines) and test (even lines) splits, mean ± sd over world seeds, beside a no-test ablation and the keyword baseline"};
  app.name("sgflow eval functional");
  app.add_option("--tasks", fe.tasks, "Task file (YAML: tasks: [{text, goal | refuse | infeasible, kind}], one per line)")->capture_default_str();
  app.add_option("--seeds", fe.seeds, "World seeds")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--first-seed", fe.first_seed, "First world seed")->capture_default_str();
  app.add_option("--split", fe.split, "dev, test or both")->capture_default_str()->check(CLI::IsMember({"dev", "test", "both"}));
  app.add_flag("!--no-failures", fe.failures, "Do not list the planner's failed tasks");
  return sgflow::evaluation::run_main(app, argc, argv, [&] { return sgflow::functional::eval_functional(fe); });
}
