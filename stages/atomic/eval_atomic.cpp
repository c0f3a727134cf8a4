// sgflow eval atomic: paper 003's Tables III and IV for the atomic-action planner, beside the paper's.
#include "atomic.hpp"
#include "dt_alita.hpp"
#include "judge_glue.hpp"
#include "dt_alita_judge.hpp"
#include "eval_instructions.hpp"

#include <evaluation.hpp>

#include <evaluation_main.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace sgflow::atomic {

struct AtomicEvalOptions {
  int samples = 100;             // per task and setting (clean scenes, interference mid-sequence)
  std::uint64_t seed = 1;         // the first dataset seed
  int seeds = 5;                 // dataset seeds: figures are their mean and standard deviation
  std::string dataset;           // DT-Alita's Task_Re-Planning/Dataset (or one task folder of it)
  std::string goals = "stages/atomic/judge/data/dt_alita_goals.json";
  std::string generated_goals = "stages/atomic/judge/data/atomic_goals.json";
  int show_failures = 0;         // print this many failing samples (plan, annotation, why)
  std::vector<std::string> instructions = {"stages/atomic/tasks/instructions.yaml", "stages/atomic/tasks/independent.yaml"};
  bool instructions_only = false;  // --instructions given: only the instruction sets
  std::string scenes = "stages/atomic/tasks/scenes.yaml";
};

namespace {

double pct(int a, int n) { return n ? 100.0 * a / n : 0.0; }

// The generated samples' judge: the plan executed in the simulator, its final state described to the
// judge (judge/atomic_judge.cpp), which checks the task's goal predicates from its data file.
bool judged(const generated_judge::Goals& goals, const Sample& smp, const AtomicPlan& p) {
  return p.ok && judge_plan(goals, smp.task, smp.scene, p.actions).empty();
}


}  // namespace


// Paper 003 on its own dataset: the protocol's sequences against the annotations (exact sequence), and
// the judge's verdict on the protocol's plan and, as a check of the judge, on the annotation itself.
int eval_dt_alita(const AtomicEvalOptions& o) {
  using namespace sgflow::atomic::dt_alita;
  std::vector<SceneRecord> scenes;
  GoalSet goals;
  try {
    scenes = read_dataset(o.dataset);
    goals = load_goals(evaluation::project_file(o.goals));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow eval atomic: %s\n", e.what());
    return 1;
  }
  std::printf("DT-Alita (paper 003's dataset) in %s: %zu scenes. Split by scene number: even = dev (the protocol's rules were written on "
              "these), odd = test.\nSolver: the annotation protocol as rules (stages/atomic/dt_alita_protocol.cpp, reads the semantic network). "
              "Judge: stages/atomic/judge/dt_alita_judge.cpp, a simulator of the dataset's operations on the recorded scene, with the goal predicates "
              "of %s; it shares no code with the solver (both read the scenes through the importer, dt_alita.cpp).\nexact seq. = every <operation, object> equal to the annotation, start and stop "
              "included; goal = the plan executed by the judge's simulator meets every goal predicate.\n\n",
              o.dataset.c_str(), scenes.size(), o.goals.c_str());
  struct Row {
    int n = 0, exact = 0, goal = 0, ann_goal = 0, baseline_exact = 0, refused = 0;
    double steps = 0, ann_steps = 0, us = 0, max_us = 0;
  };
  std::map<std::string, Row> rows;  // split -> row
  struct Miss {
    std::string scene, split, planned, annotated, first;
  };
  std::vector<Miss> misses;
  std::vector<std::string> annotation_failures;
  std::map<std::string, int> difference_kinds;
  for (const SceneRecord& s : scenes) {
    if (evaluation::interrupted()) break;
    const std::string split = s.number >= 0 && s.number % 2 == 0 ? "dev (even)" : "test (odd)";
    const AtomicPlan p = plan_protocol(s.network, s.instruction);
    const Verdict v = p.ok ? judge(s, p.actions, goals) : Verdict{};
    const Verdict va = judge(s, s.annotation, goals);
    const std::vector<Action> nothing = {{"start", "start"}, {"stop", "stop"}};
    for (const std::string& k : {split, std::string("all")}) {
      Row& r = rows[k];
      ++r.n;
      r.exact += p.ok && p.actions == s.annotation;
      r.goal += v.goal;
      r.ann_goal += va.goal;
      r.baseline_exact += s.annotation == nothing;
      r.refused += !p.ok;
      r.steps += static_cast<double>(p.actions.size());
      r.ann_steps += static_cast<double>(s.annotation.size());
      r.us += p.us;
      r.max_us = std::max(r.max_us, p.us);
    }
    if (!va.goal) annotation_failures.push_back(s.task + "/" + s.id + ": " + (va.feasible ? (va.unmet.empty() ? "?" : va.unmet.front()) : va.why));
    if (!p.ok || p.actions != s.annotation) {
      Miss m{s.task + "/" + s.id, split, p.ok ? text(p.actions) : "refused: " + p.status, text(s.annotation), ""};
      std::size_t k = 0;
      while (p.ok && k < p.actions.size() && k < s.annotation.size() && p.actions[k] == s.annotation[k]) ++k;
      if (p.ok) {
        const std::string got = k < p.actions.size() ? text(p.actions[k]) : "(end)";
        const std::string want = k < s.annotation.size() ? text(s.annotation[k]) : "(end)";
        m.first = "step " + std::to_string(k + 1) + ": planned " + got + ", annotated " + want;
        ++difference_kinds["planned " + (k < p.actions.size() ? p.actions[k].operation : std::string("(end)")) + " where the annotation has " +
                           (k < s.annotation.size() ? s.annotation[k].operation : std::string("(end)"))];
      }
      misses.push_back(std::move(m));
    }
  }
  std::printf("%-11s %7s %11s %9s %17s %9s %11s %14s %10s\n", "split", "scenes", "exact seq.", "goal", "annotation goal", "steps", "annotated", "start-stop only", "mean time");
  for (const char* k : {"dev (even)", "test (odd)", "all"}) {
    const auto it = rows.find(k);
    if (it == rows.end()) continue;
    const Row& r = it->second;
    std::printf("%-11s %7d %10.1f%% %8.1f%% %16.1f%% %9.2f %11.2f %13.1f%% %7.1f us\n", k, r.n, pct(r.exact, r.n), pct(r.goal, r.n), pct(r.ann_goal, r.n),
                r.n ? r.steps / r.n : 0.0, r.n ? r.ann_steps / r.n : 0.0, pct(r.baseline_exact, r.n), r.n ? r.us / r.n : 0.0);
  }
  std::printf("\n\"start-stop only\" is the trivial baseline (a plan of <start, start>, <stop, stop>); \"annotation goal\" is the judge on the "
              "dataset's own sequences.\n");
  if (!misses.empty()) {
    std::printf("\nScenes where the plan differs from the annotation (%zu):\n", misses.size());
    for (const auto& m : misses) std::printf("  %s [%s] %s\n    planned:   %s\n    annotated: %s\n", m.scene.c_str(), m.split.c_str(), m.first.c_str(), m.planned.c_str(), m.annotated.c_str());
    std::printf("First differences by kind:\n");
    for (const auto& [kind, n] : difference_kinds) std::printf("  %3d  %s\n", n, kind.c_str());
  }
  if (!annotation_failures.empty()) {
    std::printf("\nAnnotations the judge does not accept (%zu):\n", annotation_failures.size());
    for (const auto& f : annotation_failures) std::printf("  %s\n", f.c_str());
  }
  std::printf("\nPaper 003 Table III, task #1 (GNs-LSTM on its full dataset): 90.5 %% exact sequence; overall 93.5 %%.\n");
  return 0;  // run_main marks an interrupted run
}

int eval_atomic(const AtomicEvalOptions& o) {
  using namespace sgflow::atomic;
  if (!o.dataset.empty()) return eval_dt_alita(o);
  if (o.instructions_only) return eval_instruction_sets(o.instructions, o.scenes, o.show_failures);
  generated_judge::Goals judge_goals;
  try {
    judge_goals = generated_judge::load(evaluation::project_file(o.generated_goals));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow eval atomic: %s\n", e.what());
    return 1;
  }
  int judge_disagrees = 0;  // the judge against the simulator's own goal check (planner.cpp goal_unmet)
  std::printf("Atomic-action replanning (paper 003): %d generated scenes per task, setting and seed, %d dataset seeds from %llu (per cell: mean "
              "and standard deviation over the seeds); exact-sequence accuracy = every step's operation "
              "and object equal to the annotation (annotator.cpp); goal = the planned sequence executed in the simulator, its final state judged "
              "by judge/atomic_judge.cpp against the task's predicates in %s. No split: the samples are generated, none used in development.\n\n",
              o.samples, o.seeds, static_cast<unsigned long long>(o.seed), o.generated_goals.c_str());
  std::printf("%-34s %10s %16s %16s %8s %12s %10s\n", "task", "samples", "exact seq.", "goal", "steps", "mean time", "max time");
  struct Total {
    int n = 0, exact = 0, goal = 0;
    double us = 0, max_us = 0;
    std::vector<double> exact_pct, goal_pct;  // per seed
    std::vector<int> seed_n, seed_exact, seed_goal;
  };
  auto mean_sd = [](const std::vector<double>& v) {
    double m = 0, s = 0;
    for (double x : v) m += x;
    m /= static_cast<double>(std::max<std::size_t>(1, v.size()));
    for (double x : v) s += (x - m) * (x - m);
    s = v.size() > 1 ? std::sqrt(s / static_cast<double>(v.size() - 1)) : 0.0;
    char b[40];
    std::snprintf(b, sizeof b, "%5.1f%% +- %3.1f", m, s);
    return std::string(b);
  };
  std::vector<std::uint64_t> seed_list;
  for (int k = 0; k < o.seeds; ++k) seed_list.push_back(o.seed + static_cast<std::uint64_t>(k));
  Total seen, unseen;
  std::map<std::string, Total> by_interference;
  // SIGINT (run_main): the tasks finished so far; the ablations only after all eight.
  int tasks_done = 0;
  int shown = 0;
  for (int task = 1; task <= 8 && !evaluation::interrupted(); ++task, ++tasks_done) {
    Total t;
    long steps = 0;
    for (const std::uint64_t seed : seed_list) {
    const int n0 = t.n, exact0 = t.exact, goal0 = t.goal;
    for (bool interference : {false, true}) {
      for (const Sample& smp : generate_samples(task, o.samples, seed, interference)) {
        const AtomicPlan p = plan(network_of(smp.scene), smp.instruction);
        const bool goal = judged(judge_goals, smp, p);
        judge_disagrees += goal != (p.ok && reaches_goal(smp.scene, smp.instruction, p.actions));
        const bool exact = p.ok && p.actions == smp.expected;
        if ((!exact || !goal) && shown < o.show_failures) {
          ++shown;
          // Why, in the judge's words (the same judge_plan as the goal column).
          std::string unmet;
          if (p.ok && !goal) {
            for (const auto& why : judge_plan(judge_goals, smp.task, smp.scene, p.actions)) unmet += (unmet.empty() ? "" : "; ") + why;
          }
          std::printf("  failure: T#%d '%s'%s%s\n    network:   %s\n    planned:   %s\n    annotated: %s%s%s\n", smp.task, smp.instruction.c_str(),
                      smp.interference.empty() ? "" : " after ", smp.interference.c_str(), to_json(network_of(smp.scene)).c_str(),
                      p.ok ? text(p.actions).c_str() : ("no plan: " + p.status).c_str(), text(smp.expected).c_str(), unmet.empty() ? "" : "\n    goal:      ", unmet.c_str());
        }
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
    t.exact_pct.push_back(pct(t.exact - exact0, t.n - n0));
    t.goal_pct.push_back(pct(t.goal - goal0, t.n - n0));
    t.seed_n.push_back(t.n - n0);
    t.seed_exact.push_back(t.exact - exact0);
    t.seed_goal.push_back(t.goal - goal0);
    }
    Total& sum = task <= 6 ? seen : unseen;
    // The overall rows: per seed, over the samples of the row's tasks.
    sum.seed_n.resize(seed_list.size());
    sum.seed_exact.resize(seed_list.size());
    sum.seed_goal.resize(seed_list.size());
    sum.exact_pct.resize(seed_list.size());
    sum.goal_pct.resize(seed_list.size());
    for (std::size_t k = 0; k < seed_list.size(); ++k) {
      sum.seed_n[k] += t.seed_n[k];
      sum.seed_exact[k] += t.seed_exact[k];
      sum.seed_goal[k] += t.seed_goal[k];
      sum.exact_pct[k] = pct(sum.seed_exact[k], sum.seed_n[k]);
      sum.goal_pct[k] = pct(sum.seed_goal[k], sum.seed_n[k]);
    }
    sum.n += t.n;
    sum.exact += t.exact;
    sum.goal += t.goal;
    sum.us += t.us;
    sum.max_us = std::max(sum.max_us, t.max_us);
    const std::string name = "T#" + std::to_string(task) + " " + task_instructions().at(task);
    std::printf("%-34s %10d %16s %16s %8.1f %9.1f us %7.1f us\n", name.c_str(), t.n, mean_sd(t.exact_pct).c_str(), mean_sd(t.goal_pct).c_str(),
                t.n ? static_cast<double>(steps) / t.n : 0.0, t.n ? t.us / t.n : 0.0, t.max_us);
  }
  std::printf("%-34s %10d %16s %16s %8s %9.1f us %7.1f us\n", "Overall T#1-6 (Table III)", seen.n, mean_sd(seen.exact_pct).c_str(), mean_sd(seen.goal_pct).c_str(), "",
              seen.n ? seen.us / seen.n : 0.0, seen.max_us);
  std::printf("%-34s %10d %16s %16s %8s %9.1f us %7.1f us\n", "Unseen T#7-8 (Table IV)", unseen.n, mean_sd(unseen.exact_pct).c_str(), mean_sd(unseen.goal_pct).c_str(), "",
              unseen.n ? unseen.us / unseen.n : 0.0, unseen.max_us);
  // Ablations in the manner of Table III's "no rel." and "no attr." rows: the same samples planned from a
  // network without the relations between objects (the gripper's own state kept), or without the
  // attributes other than class and category.
  if (tasks_done == 8 && !evaluation::interrupted()) {
    std::printf("\nAblations (all %d samples of T#1-8, every seed pooled; annotation and goal as above):\n", seen.n + unseen.n);
  }
  for (const char* ablation : {"no relations", "no attributes"}) {
    if (tasks_done < 8 || evaluation::interrupted()) break;
    int n = 0, exact = 0, goal = 0;
    for (int task = 1; task <= 8 && !evaluation::interrupted(); ++task) {
      for (const std::uint64_t seed : seed_list)
      for (bool interference : {false, true}) {
        for (const Sample& smp : generate_samples(task, o.samples, seed, interference)) {
          if (evaluation::interrupted()) break;
          SemanticNetwork net = network_of(smp.scene);
          if (std::string(ablation) == "no relations") {
            std::erase_if(net.relations, [](const Triplet& t) { return t.subject != "gripper"; });
          } else {
            std::erase_if(net.attributes, [](const Triplet& t) { return t.predicate != "class" && t.predicate != "category"; });
          }
          const AtomicPlan p = plan(net, smp.instruction);
          ++n;
          exact += p.ok && p.actions == smp.expected;
          goal += judged(judge_goals, smp, p);
        }
      }
    }
    std::printf("  %-16s exact %5.1f%%  goal %5.1f%%\n", ablation, pct(exact, n), pct(goal, n));
  }
  std::printf("\nInterference cases (mid-sequence, Fig. 11; every seed pooled):\n");
  for (const auto& [kind, t] : by_interference) std::printf("  %-34s %6d samples  exact %5.1f%%  goal %5.1f%%\n", kind.c_str(), t.n, pct(t.exact, t.n), pct(t.goal, t.n));
  std::printf(
      "\nPaper 003 Table III (GNs-LSTM, its dataset of 1,062 sequences): T#1 90.5, T#2 93.8, T#3 95.1, T#4 91.8, T#5 93.5, T#6 95.7, overall 93.5 %%, "
      "inference 70 ms;\nablations overall: no class 82.9, no rel. 83.2, no attr. 86.7 %%; Table IV (unseen tasks): T#7 85.5, T#8 88.3 %%.\n"
      "The annotations here come from this project's protocol (stages/atomic/annotator.cpp), not from the paper's dataset; "
      "sgflow eval atomic --dataset DIR scores against it.\n");
  std::printf("The judge and the simulator's own goal check (planner.cpp goal_unmet) disagree on %d of the samples planned above.\n", judge_disagrees);
  if (evaluation::interrupted()) return 0;
  return eval_instruction_sets(o.instructions, o.scenes, o.show_failures);
}

}  // namespace sgflow::atomic

using namespace sgflow::atomic;

int main(int argc, char** argv) {
  sgflow::atomic::AtomicEvalOptions ae;
  CLI::App app{"Paper 003's Tables III and IV: exact-sequence accuracy and inference time of the atomic-action planner on "
                                          "generated scenes of the six tasks and the two unseen ones, clean and after interference mid-sequence"};
  app.name("sgflow eval atomic");
  app.add_option("--samples", ae.samples, "Scenes per task and setting")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--seed", ae.seed, "First dataset seed")->capture_default_str();
  app.add_option("--seeds", ae.seeds, "Dataset seeds (the figures are their mean and standard deviation)")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--dataset", ae.dataset,
                 "DT-Alita's Task_Re-Planning/Dataset folder (or one task folder with raw_data/ and task_action/): score the annotation "
                 "protocol against its annotations instead of the generated scenes");
  app.add_option("--show-failures", ae.show_failures, "Print this many failing samples of the generated set (network, plan, annotation, why)")
      ->capture_default_str();
  app.add_option("--instructions", ae.instructions,
                 "Instruction sets (YAML: text, goal predicates or refuse, kind, scenes) to plan, execute and judge; given, only these run "
                 "(by default both shipped sets run after the generated tables)")
      ->each([&](const std::string&) { ae.instructions_only = true; });
  app.add_option("--scenes", ae.scenes, "The scenes the instruction sets are planned from")->capture_default_str();
  app.add_option("--goals", ae.goals, "Goal predicates the judge checks on DT-Alita's scenes")->capture_default_str();
  app.add_option("--generated-goals", ae.generated_goals, "Goal predicates the judge checks on the generated samples")->capture_default_str();

  return sgflow::evaluation::run_main(app, argc, argv, [&] { return eval_atomic(ae); });
}
