// sgflow eval vtr-ground | vtr-repeat: paper 004's Table II (grounding per linguistic category, time
// per instruction) and Table III (repeat success and RMSE for every teach x repeat condition, one-row
// and two-row routes, and with all four conditions kept as experiences), on the simulated farm.
#pragma once

#include <string>
#include <vector>

namespace sgflow::tools {

struct VtrGroundOptions {
  std::string instructions;  // default examples/vtr/instructions.yaml
  std::string backend = "parser";
  std::string url;           // llm backend
  std::string model = "default";
  std::string cache_dir;     // llm: reply cache (a rerun sends no request)
  bool no_cache = false;     // llm: bypass the cache
  bool verbose = false;      // print every instruction with its answer
};
int eval_vtr_ground(const VtrGroundOptions& o);

struct VtrRepeatOptions {
  std::vector<std::string> routes = {"one", "two"};
  std::vector<std::string> teach = {"SMD", "SA", "CMD", "CA"};
  std::vector<std::string> repeat = {"SMD", "SA", "CMD", "CA"};
  bool multi_experience = true;
  double speed = 0.5;
  int threads = 2;
};
int eval_vtr_repeat(const VtrRepeatOptions& o);

}  // namespace sgflow::tools
