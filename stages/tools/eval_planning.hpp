// sgflow eval taskography | replan | failures: the planner on the shared Taskography problems, and the
// closed loop of paper 000 (Table I: planning and replanning success; Table III: failure detection and
// reasoning) run as whole graphs on the simulator.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sgflow::tools {

struct TaskographyOptions {
  std::string data;          // folder with taskographyv2tiny1.pddl, ... (default ../shared/data/taskography)
  std::vector<std::string> sets = {"tiny1", "tiny10"};
  double time_limit = 60;    // seconds per problem
  int limit = 0;             // problems per set (0: all)
  bool process = true;       // also time `sgflow plan` as its own process per problem (start-up, parse, ground, search, exit)
  double optimal_time = 0;   // > 0: also A* with h_max per problem, this many seconds, for the optimal length (0: not run)
};
int eval_taskography(const TaskographyOptions& o);

struct LoopOptions {
  std::vector<std::string> scenes;   // default: the five tasks, single- and multi-instance
  int trials = 20;
  std::uint64_t seed = 5000;
  int views = 8;
  int width = 480, height = 360;
  double p_failure = 0.35;           // replanning phase / failure scenarios: per-action failure probability
  int max_episodes = 0;              // failure scenarios: episodes per task at most (0: 4 x trials)
  bool single_view = true;           // Table III: also the harsh single-view setting
  bool ablation = true;              // Table III: also without E-RGCN (duplicate ids left unmerged)
  std::string log_dir;               // write each episode's log here when not empty
  std::string profile = "clean";     // the world's sensing profile (world.profile)
  std::string merge = "ergcn";       // what merges duplicate track ids in G* (unify.merge: ergcn, distance, none)
  std::vector<std::string> sets;     // more STAGE.PARAM=VALUE overrides of the graph, applied last
};
int eval_replan(const LoopOptions& o);
int eval_failures(const LoopOptions& o);
/// diff::validate on synthetic scene graphs of 100 to 100 000 nodes.
int eval_diff_bench();

}  // namespace sgflow::tools
