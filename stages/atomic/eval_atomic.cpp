// sgflow eval atomic: paper 003's Tables III and IV for the atomic-action planner, beside the paper's.
#include "atomic.hpp"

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
  std::uint64_t seed = 1;
};

namespace {

double pct(int a, int n) { return n ? 100.0 * a / n : 0.0; }


}  // namespace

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
  // SIGINT (run_main): the tasks finished so far; the ablations only after all eight.
  int tasks_done = 0;
  for (int task = 1; task <= 8 && !evaluation::interrupted(); ++task, ++tasks_done) {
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
  if (tasks_done == 8 && !evaluation::interrupted()) {
    std::printf("\nAblations (all %d samples of T#1-8; annotation and goal as above):\n", seen.n + unseen.n);
  }
  for (const char* ablation : {"no relations", "no attributes"}) {
    if (tasks_done < 8 || evaluation::interrupted()) break;
    int n = 0, exact = 0, goal = 0;
    for (int task = 1; task <= 8 && !evaluation::interrupted(); ++task) {
      for (bool interference : {false, true}) {
        for (const Sample& smp : generate_samples(task, o.samples, o.seed, interference)) {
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
      "The annotations here come from this project's protocol (stages/atomic/README.md), not from the paper's dataset.\n");
  return 0;
}

}  // namespace sgflow::atomic

using namespace sgflow::atomic;

int main(int argc, char** argv) {
  sgflow::atomic::AtomicEvalOptions ae;
  CLI::App app{"Paper 003's Tables III and IV: exact-sequence accuracy and inference time of the atomic-action planner on "
                                          "generated scenes of the six tasks and the two unseen ones, clean and after interference mid-sequence"};
  app.name("sgflow eval atomic");
  app.add_option("--samples", ae.samples, "Scenes per task and setting")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--seed", ae.seed, "Dataset seed")->capture_default_str();

  return sgflow::evaluation::run_main(app, argc, argv, [&] { return eval_atomic(ae); });
}
