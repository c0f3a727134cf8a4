// sgflow eval building | functional | atomic: the planner backends of papers 001-003 on their worlds,
// with the papers' metrics printed beside their tables.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sgflow::tools {

struct BuildingEvalOptions {
  int buildings = 10;            // generated buildings
  int tasks = 10;                // generated tasks per building (and per Taskography problem)
  std::uint64_t seed = 1;
  std::string taskography;       // folder of taskographyv2tiny1 (default ../shared/data/taskography); "none": skip
  int taskography_limit = 0;     // problems (0: all)
  std::vector<std::string> backends = {"symbolic"};
  std::string url;               // llm backend
  std::string model = "default";
  std::string cache_dir;         // llm: reply cache (a rerun sends no request)
  bool no_cache = false;         // llm: bypass the cache
  double time_limit = 20;        // per round, s
  double improve = 0.05;         // symbolic: plan-shortening time, s
  int max_rounds = 3;
};
int eval_building(const BuildingEvalOptions& o);

struct AtomicEvalOptions {
  int samples = 100;             // per task and setting (clean scenes, interference mid-sequence)
  std::uint64_t seed = 1;
};
int eval_atomic(const AtomicEvalOptions& o);

struct FunctionalEvalOptions {
  int kitchens = 100;            // random kitchens (wiring, 2-6 burners, 2-4 plugs, 2-4 remotes)
  std::uint64_t seed = 1;
};
int eval_functional(const FunctionalEvalOptions& o);

}  // namespace sgflow::tools
