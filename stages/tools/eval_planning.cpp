#include "eval_planning.hpp"

#include "common.hpp"
#include "eval_throughput.hpp"
#include "failure_check.hpp"
#include "goal_check.hpp"
#include <interrupt.hpp>
#include <progress.hpp>
#include "diff.hpp"
#include "pddl.hpp"
#include "scene.hpp"
#include "search.hpp"

#include <sgflow/testing.hpp>
#include <sgflow/engine.hpp>
#include <sgflow/messages.hpp>
#include <sgflow/stage.hpp>

#include <yaml-cpp/yaml.h>

#include <spawn.h>
#include <cerrno>
#include <sys/wait.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <tuple>
#include <sstream>
#include <stdexcept>

namespace sgflow::tools {

using evaluation::interrupted;
using evaluation::interrupted_exit;
using evaluation::Progress;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------
// Taskography.

// SIGINT (interrupt.hpp): each evaluation stops between problems or episodes and prints the rows of what
// it measured, the row under way counting only its finished trials, and returns 130.
namespace {

// Milliseconds of one `sgflow plan -d D -p P` run as a child process (its output discarded), start-up and
// exit included; negative when it could not be started or did not exit 0.
double process_ms(const std::string& sgflow, const std::string& domain, const std::string& problem, double time_limit) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  const std::string limit = std::to_string(time_limit);
  std::vector<std::string> args = {sgflow, "plan", "-d", domain, "-p", problem, "--time-limit", limit};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto t0 = Clock::now();
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, sgflow.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const double ms = ms_since(t0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? ms : -1;
}

}  // namespace

int eval_taskography(const TaskographyOptions& o) {
  evaluation::stop_between_units();
  Progress progress;
  const std::string dir = o.data.empty() ? project_file("../shared/data/taskography") : o.data;
  if (!std::filesystem::exists(dir)) {
    std::fprintf(stderr, "sgflow eval taskography: %s: not found (the shared Taskography problems; pass --data)\n", dir.c_str());
    return 1;
  }
  std::printf("sgflow plan on the Taskography v2 problems in %s (%.0f s limit per problem, one core; each plan simulated on the lifted task)\n",
              dir.c_str(), o.time_limit);
  std::error_code self_ec;
  const std::string sgflow = (std::filesystem::read_symlink("/proc/self/exe", self_ec).parent_path() / "sgflow").string();
  struct Row {
    std::string set;
    int problems = 0, solved = 0, valid = 0;
    double length = 0, first_length = 0;
    int proven = 0;                  // problems whose optimal length A* found (optimal_time > 0)
    double proven_length = 0, proven_ours = 0;
    std::vector<double> ms, ground_ms, parse_ms, search_ms, process_ms;
    int process_failed = 0;
    std::size_t max_actions = 0;
  };
  // Every set's folder and domain first, so that a typo fails at once and not after an hour of planning.
  auto domain_of = [&](const std::string& set) {
    std::string domain_file = dir + "/taskographyv2" + set + ".pddl";
    if (const auto cut = set.rfind("_test"); !std::filesystem::exists(domain_file) && cut != std::string::npos && cut + 5 == set.size()) {
      domain_file = dir + "/taskographyv2" + set.substr(0, cut) + ".pddl";  // a test split shares its set's domain
    }
    return domain_file;
  };
  for (const auto& set : o.sets) {
    for (const std::string& need : {dir + "/taskographyv2" + set, domain_of(set)}) {
      if (!std::filesystem::exists(need)) {
        std::fprintf(stderr, "sgflow eval taskography: set '%s': %s not found\n", set.c_str(), need.c_str());
        return 1;
      }
    }
  }
  std::vector<Row> rows;
  for (const auto& set : o.sets) {
    if (interrupted()) break;
    const std::string domain_file = domain_of(set);
    Row row;
    row.set = set;
    pddl::Domain d;
    try {
      d = pddl::load_domain(domain_file);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "sgflow eval taskography: %s\n", e.what());
      return 1;
    }
    std::vector<std::pair<int, std::string>> files;
    for (const auto& e : std::filesystem::directory_iterator(dir + "/taskographyv2" + set)) {
      const std::string n = e.path().filename().string();
      if (n.rfind("problem", 0) == 0 && e.path().extension() == ".pddl") files.emplace_back(std::stoi(n.substr(7)), e.path().string());
    }
    std::sort(files.begin(), files.end());
    if (o.limit > 0 && static_cast<int>(files.size()) > o.limit) files.resize(static_cast<std::size_t>(o.limit));
    std::printf("\n  %-8s %-10s %6s %6s %8s %8s %8s %9s %9s %9s %9s %9s %11s\n", set.c_str(), "problem", "solved", "valid", "first", "length", "optimal",
                "actions", "parse ms", "ground ms", "search ms", "total ms", "process ms");
    for (const auto& [k, file] : files) {
      if (interrupted()) break;
      ++row.problems;
      progress.update(set + ": problem " + std::to_string(k), static_cast<std::size_t>(row.problems - 1), files.size());
      const auto t0 = Clock::now();
      pddl::Problem p;
      try {
        p = pddl::load_problem(d, file);
      } catch (const std::exception& e) {
        progress.clear();
        std::fprintf(stderr, "sgflow eval taskography: %s\n", e.what());
        return 1;
      }
      pddl::SearchOptions so;
      so.time_limit_s = o.time_limit;
      const double parse = ms_since(t0);
      const pddl::PlanOutcome r = pddl::plan(d, p, so);
      const double ms = ms_since(t0);
      const double whole = o.process ? process_ms(sgflow, domain_file, file, o.time_limit) : 0.0;
      const bool solved = r.status == pddl::SearchStatus::kSolved;
      const bool valid = solved && pddl::validate_plan(d, p, r.plan).empty();
      row.solved += solved;
      row.valid += valid;
      if (valid) {
        row.length += static_cast<double>(r.plan.size());
        row.first_length += r.stats.first_plan_length;
      }
      std::string optimal = "-";
      if (o.optimal_time > 0) {
        pddl::SearchOptions a;
        a.algorithm = pddl::SearchOptions::Algorithm::kOptimal;
        a.time_limit_s = o.optimal_time;
        const pddl::PlanOutcome best = pddl::plan(d, p, a);
        if (best.status == pddl::SearchStatus::kSolved && pddl::validate_plan(d, p, best.plan).empty()) {
          optimal = std::to_string(best.plan.size());
          if (valid) {
            ++row.proven;
            row.proven_length += static_cast<double>(best.plan.size());
            row.proven_ours += static_cast<double>(r.plan.size());
          }
        } else {
          optimal = best.status == pddl::SearchStatus::kLimit ? "limit" : "failed";
        }
      }
      row.ms.push_back(ms);
      row.ground_ms.push_back(r.ground_ms);
      row.parse_ms.push_back(parse);
      row.search_ms.push_back(r.stats.search_ms);
      if (o.process) {
        if (whole >= 0) row.process_ms.push_back(whole);
        else ++row.process_failed;
      }
      row.max_actions = std::max(row.max_actions, r.actions);
      std::printf("  %-8s %-10d %6s %6s %8d %8zu %8s %9zu %9.1f %9.1f %9.1f %9.1f %11s\n", "", k, solved ? "yes" : "no", valid ? "yes" : "no",
                  r.stats.first_plan_length, r.plan.size(), optimal.c_str(), r.actions, parse,
                  r.ground_ms, r.stats.search_ms, ms, !o.process ? "-" : whole < 0 ? "failed" : std::to_string(static_cast<int>(whole + 0.5)).c_str());
      std::fflush(stdout);
    }
    progress.clear();
    rows.push_back(std::move(row));
  }
  std::printf("\n  %-11s %9s %7s %12s %11s %11s %11s %11s %13s %13s %13s %15s\n", "set", "problems", "solved", "valid/exec.", "first len.", "mean len.",
              "median ms", "max ms", "parse (med.)", "ground (med.)", "search (med.)", "process (med.)");
  for (const auto& r : rows) {
    char process[48] = "-";
    if (o.process && !r.process_ms.empty()) std::snprintf(process, sizeof process, "%.0f ms%s", median(r.process_ms), r.process_failed ? " *" : "");
    std::printf("  %-11s %9d %6.0f%% %11.0f%% %11.2f %11.2f %11.1f %11.0f %10.1f ms %10.1f ms %10.1f ms %15s\n", r.set.c_str(), r.problems,
                100.0 * r.solved / std::max(1, r.problems), 100.0 * r.valid / std::max(1, r.problems), r.valid ? r.first_length / r.valid : 0.0,
                r.valid ? r.length / r.valid : 0.0, median(r.ms),
                r.ms.empty() ? 0.0 : *std::max_element(r.ms.begin(), r.ms.end()), median(r.parse_ms), median(r.ground_ms), median(r.search_ms), process);
    if (r.process_failed) std::printf("  * %d runs of sgflow plan did not exit 0 (left out of the median)\n", r.process_failed);
  }
  std::printf("\n  first = the greedy search's plan; length = after shortening (cycles cut, redundant actions removed, single actions moved)\n");
  if (o.optimal_time > 0) {
    std::printf("  optimal = A* with the admissible h_max (%.0f s per problem; limit: not proven). On the problems it proved:\n", o.optimal_time);
    for (const auto& r : rows) {
      std::printf("    %-11s %d/%d proven, mean optimal %.2f, mean sgflow plan %.2f (+%.1f %%)\n", r.set.c_str(), r.proven, r.problems,
                  r.proven ? r.proven_length / r.proven : 0.0, r.proven ? r.proven_ours / r.proven : 0.0,
                  r.proven_length > 0 ? 100.0 * (r.proven_ours / r.proven_length - 1.0) : 0.0);
    }
  }
  if (o.process) {
    std::printf("\n  process = `%s plan -d D -p P` as its own process, from spawn to exit (start-up, parse, ground, search, printing), "
                "one after the in-process run of the same problem\n", sgflow.c_str());
  }
  std::printf(
      "\n  Published (Taskography paper and ../shared/design/EVALUATION.md), on the 55-problem *test* splits (sets tiny1_test and\n"
      "  tiny10_test; tiny1 and tiny10 are the 40 training problems each, whose lengths compare only loosely):\n"
      "    tiny1:  FF success 100%%, mean length 16.71; Fast Downward lmcut (optimal) 96.4%%, 15.77; lama-first 55/55, 16.42, median 10.7 s\n"
      "    tiny10: lama-first 52/55, median 13.7 s (up to 189k ground operators)\n");
  return interrupted() ? interrupted_exit() : 0;
}

// ---------------------------------------------------------------------------------------------------
// The closed loop as a whole graph.

namespace {

// What the evaluation reads, kept by the SDK's collector under the collected port's name.
testing::Collector& sink() {
  static testing::Collector c;
  return c;
}

struct Episode {
  std::string scene;
  std::uint64_t seed = 1;
  bool randomize = true;
  double p_misplace = 0, p_grasp_miss = 0, p_drop = 0;
  bool single_view = false;
  bool merge = true;  // duplicate track ids merged by the --merge method (false: the ablation, no merge)
  int views = 8, width = 480, height = 360;
  std::vector<std::string> extra;  // the profile, the merge method and the user's overrides
};

// An episode of the loop options' size, seeded; `failures`: the per-action failure probability split
// half misplace, a quarter each grasp miss and drop.
Episode episode(const LoopOptions& o, const std::string& scene, std::uint64_t seed, bool failures) {
  Episode e;
  e.scene = scene;
  e.seed = seed;
  if (failures) {
    e.p_misplace = o.p_failure / 2;
    e.p_grasp_miss = o.p_failure / 4;
    e.p_drop = o.p_failure / 4;
  }
  e.views = o.views;
  e.width = o.width;
  e.height = o.height;
  e.extra = {"world.profile=" + o.profile, "unify.merge=" + o.merge};
  e.extra.insert(e.extra.end(), o.sets.begin(), o.sets.end());
  return e;
}

struct EpisodeRun {
  bool ran = false;
  std::string error;
  std::string outcome;
  std::vector<std::string> log;
  std::vector<msg::TaskPlan> plans;
  std::vector<msg::Expectation> expectations;
  std::vector<msg::ValidationReport> reports;
  std::vector<msg::ActionResult> results;
  std::vector<msg::UnifiedSceneGraph> truth;
};

// Episodes that did not run (the loop failed to open or stopped with an error). The first error ends
// the evaluation at once when no episode has run yet (a bad --set or a missing file: every episode
// would fail the same way); later ones are counted, and the evaluation exits 1 naming the first.
struct EpisodeErrors {
  int count = 0, ran = 0;
  std::string first;
  // False when the evaluation must stop now.
  bool note(const EpisodeRun& r) {
    if (r.ran) {
      ++ran;
      return true;
    }
    if (count++ == 0) first = r.error;
    if (ran == 0) {
      std::fprintf(stderr, "\nsgflow eval: the closed loop does not run: %s\n", r.error.c_str());
      return false;
    }
    return true;
  }
  [[nodiscard]] int exit_code(const char* what) const {
    if (count == 0) return 0;
    std::fprintf(stderr, "sgflow eval %s: %d episodes did not run (the first: %s); the table counts only those that ran\n", what, count,
                 first.c_str());
    return 1;
  }
};

// The closed loop exactly as graphs/tabletop_replan.yaml wires it, without its file outputs (views,
// Graphviz, JSON lines) and with collectors on what the evaluation reads.
std::string loop_yaml_unguarded(const std::string& path) {
  YAML::Node g = YAML::Load(without_file_outputs(path));
  YAML::Node stages = g["stages"];
  for (const char* k : {"sequencer.outcome", "sequencer.log", "planner.plan", "sequencer.expected", "diff.report", "world.results", "world.truth"}) {
    std::string id = std::string("c_") + k;
    std::replace(id.begin(), id.end(), '.', '_');
    YAML::Node c;
    c["type"] = "eval.collect";
    c["params"]["key"] = k;
    c["inputs"]["in"] = k;
    stages[id] = c;
  }
  YAML::Emitter out;
  out << g;
  return out.c_str();
}

// The project's own graph: the engine's loader checks the result; this only names the file if it was edited
// into something this rewrite cannot read.
std::string loop_yaml() {
  const std::string path = project_file("graphs/tabletop_replan.yaml");
  try {
    return loop_yaml_unguarded(path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

std::vector<std::string> overrides(const Episode& e) {
  auto num = [](double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  };
  std::vector<std::string> out = {"world.scene=" + e.scene,
          "world.views=" + std::to_string(e.views),
          "world.width=" + std::to_string(e.width),
          "world.height=" + std::to_string(e.height),
          "world.seed=" + std::to_string(e.seed),
          std::string("world.randomize=") + (e.randomize ? "true" : "false"),
          std::string("world.mode=") + (e.single_view ? "single_view" : "multi_view"),
          "world.p_misplace=" + num(e.p_misplace),
          "world.p_grasp_miss=" + num(e.p_grasp_miss),
          "world.p_drop=" + num(e.p_drop),
          "world.phrasing=-1",
          "world.max_actions=30",
          std::string("unify.threshold=") + (e.merge ? "0.5" : "1.0")};
  out.insert(out.end(), e.extra.begin(), e.extra.end());
  return out;
}

EpisodeRun run_episode(const Episode& e) {
  static std::shared_ptr<PluginRegistry> registry = [] {
    auto r = PluginRegistry::with_defaults();
    sink().install(*r, "eval.collect");
    return r;
  }();
  EpisodeRun out;
  sink().clear();
  try {
    static const std::string yaml = loop_yaml();
    LoadOptions lo;
    lo.overrides = overrides(e);
    auto p = Pipeline::from_string(yaml, project_file("graphs/tabletop_replan.yaml"), registry, lo, project_file("graphs"));
    RunOptions ro;
    ro.quiet = true;
    ro.threads = 2;
    const RunResult r = p->run(ro);
    if (r.outcome != RunResult::Outcome::kCompleted) {
      out.error = r.error;
      return out;
    }
  } catch (const std::exception& ex) {
    out.error = ex.what();
    return out;
  }
  out.ran = true;
  for (const auto& t : sink().take<msg::Text>("sequencer.outcome")) out.outcome = t.text;
  for (const auto& t : sink().take<msg::Text>("sequencer.log")) out.log.push_back(t.text);
  out.plans = sink().take<msg::TaskPlan>("planner.plan");
  out.expectations = sink().take<msg::Expectation>("sequencer.expected");
  out.reports = sink().take<msg::ValidationReport>("diff.report");
  out.results = sink().take<msg::ActionResult>("world.results");
  out.truth = sink().take<msg::UnifiedSceneGraph>("world.truth");
  return out;
}


std::string task_name(const std::string& scene) { return std::filesystem::path(scene).stem().string(); }

bool succeeded(const EpisodeRun& r) { return r.outcome.rfind("outcome: success", 0) == 0; }

int injected_failures(const EpisodeRun& r) {
  int n = 0;
  for (const auto& a : r.results) n += !a.injected_failure.empty() && !a.success;
  return n;
}

void write_log(const LoopOptions& o, const std::string& name, const EpisodeRun& r) {
  if (o.log_dir.empty()) return;
  std::filesystem::create_directories(o.log_dir);
  std::ofstream f(o.log_dir + "/" + name + ".log");
  for (const auto& l : r.log) f << l << "\n";
  if (!r.error.empty()) f << "error: " << r.error << "\n";
}

}  // namespace

int eval_replan(const LoopOptions& o0) {
  evaluation::stop_between_units();
  Progress progress;
  LoopOptions o = o0;
  if (o.scenes.empty()) o.scenes = task_scenes();
  std::printf("Table I of paper 000: planning and replanning success of the closed loop (graphs/tabletop_replan.yaml's stages), %d trials per\n"
              "task and phase, random configurations (seeds from %llu), %d views of %dx%d; replanning trials are episodes in which the world\n"
              "injected at least one failure (per action: misplace %.2f, grasp miss %.2f, drop %.2f). Success: the goal holds in the world's\n"
              "ground truth at the end (up to renaming same-class objects).\n",
              o.trials, static_cast<unsigned long long>(o.seed), o.views, o.width, o.height, o.p_failure / 2, o.p_failure / 4, o.p_failure / 4);
  std::printf("Sensing profile %s; duplicate track ids merged by %s.\n", o.profile.c_str(), o.merge.c_str());
  std::printf("\n  %-26s %10s %12s %9s %12s %9s\n", "task", "planning", "replanning", "episodes", "mean replans", "errors");
  int total = 0, ok_total = 0;
  EpisodeErrors failed;
  for (const auto& scene_file : o.scenes) {
    if (interrupted()) break;
    const tabletop::Scene scene = tabletop::load_scene(scene_file);
    const std::string name = task_name(scene_file);
    int plan_ok = 0, plan_n = 0, errors = 0;
    for (int t = 0; t < o.trials && !interrupted(); ++t) {
      progress.update(name + ": planning trials", static_cast<std::size_t>(t), static_cast<std::size_t>(o.trials));
      const EpisodeRun r = run_episode(episode(o, scene_file, o.seed + static_cast<std::uint64_t>(t), false));
      write_log(o, name + "_plan_" + std::to_string(t), r);
      if (!failed.note(r)) return 1;
      if (!r.ran) ++errors;
      if (!r.ran) continue;  // counted in errors, not as a planning failure
      plan_ok += succeeded(r) && !r.truth.empty() && goal_done(scene, r.truth.back());
      ++plan_n;
    }
    int re_ok = 0, re_n = 0, episodes = 0, replans = 0;
    const int cap = o.max_episodes > 0 ? o.max_episodes : 4 * o.trials;
    for (int t = 0; re_n < o.trials && t < cap && !interrupted(); ++t) {
      progress.update(name + ": replanning trials (episode " + std::to_string(t + 1) + ")", static_cast<std::size_t>(re_n),
                      static_cast<std::size_t>(o.trials));
      const EpisodeRun r = run_episode(episode(o, scene_file, o.seed + 100000 + static_cast<std::uint64_t>(t), true));
      ++episodes;
      write_log(o, name + "_replan_" + std::to_string(t), r);
      if (!failed.note(r)) return 1;
      if (!r.ran) ++errors;
      if (!r.ran || injected_failures(r) == 0) continue;
      ++re_n;
      replans += r.plans.empty() ? 0 : static_cast<int>(r.plans.back().revision);
      re_ok += succeeded(r) && !r.truth.empty() && goal_done(scene, r.truth.back());
    }
    progress.clear();
    std::printf("  %-26s %6d/%-3d %8d/%-3d %9d %12.2f %9d\n", name.c_str(), plan_ok, plan_n, re_ok, re_n, episodes,
                re_n ? static_cast<double>(replans) / re_n : 0.0, errors);
    std::fflush(stdout);
    total += plan_n + re_n;
    ok_total += plan_ok + re_ok;
  }
  std::printf("\n  all: %d/%d (%.1f%%). Paper 000 Table I: planning 85-95%%, replanning 70-95%% per task; target >= 95%% on every task, both phases.\n",
              ok_total, total, total ? 100.0 * ok_total / total : 0.0);
  return interrupted() ? interrupted_exit() : failed.exit_code("replan");
}

int eval_failures(const LoopOptions& o0) {
  evaluation::stop_between_units();
  Progress progress;
  LoopOptions o = o0;
  if (o.scenes.empty()) {
    for (const auto& s : task_scenes()) {
      if (s.find("_multi") == std::string::npos) o.scenes.push_back(s);
    }
  }
  struct Setting {
    std::string name;
    bool single_view, merge;
  };
  std::vector<Setting> settings = {{"multi-view", false, true}};
  if (o.single_view) settings.push_back({"single-view (harsh)", true, true});
  if (o.ablation) settings.push_back({"multi-view, no merge", false, false});
  std::printf("Table III of paper 000: failure detection D (a failure is reported) and reasoning R (the reported wrong results and fail\n"
              "reasons are exactly those of the ground truth), sub-task and final validation, %d failure scenarios per task and setting\n"
              "(episodes with per-action failure probability %.2f; a scenario is a validation at which the ground truth differs from the\n"
              "expectation, each world state and expectation counted once). Paper (multi-view): sub-task D 100 on every task, R 95/100/100/100/75; final D 100, R 95/100/100/100/70;\n"
              "single-view harsh R 0. Target: D = 100 and R >= 95 on every task, harsh included.\n"
              "The ground truth's report is the judge's (failure_check.cpp: plan objects bound to the simulator objects the world acted\n"
              "on under their names, else to the nearest of their class where last seen; relations read from the simulator; no diff code). \"validate\" counts where the diff's own function run on the\n"
              "ground truth disagrees with the judge: at a failure scenario / at a validation the judge finds no failure in.\n",
              o.trials, o.p_failure);
  std::printf("Sensing profile %s; duplicate track ids merged by %s (the \"no merge\" setting merges none).\n", o.profile.c_str(), o.merge.c_str());
  EpisodeErrors failed;
  for (const auto& st : settings) {
    if (interrupted()) break;
    std::printf("\n  %s\n  %-26s %10s %14s %14s %14s %14s %9s %7s %9s\n", st.name.c_str(), "task", "scenarios", "sub-task D", "sub-task R", "final D", "final R",
                "episodes", "errors", "validate");
    for (const auto& scene_file : o.scenes) {
      if (interrupted()) break;
      const std::string name = task_name(scene_file);
      int sub_n = 0, sub_d = 0, sub_r = 0, fin_n = 0, fin_d = 0, fin_r = 0, episodes = 0, errors = 0;
      int validate_differs = 0, validate_extra = 0;  // diff::validate on the ground truth against the judge
      const int cap = o.max_episodes > 0 ? o.max_episodes : 4 * o.trials;
      for (int t = 0; sub_n + fin_n < o.trials && t < cap && !interrupted(); ++t) {
        progress.update(st.name + ", " + name + ": scenarios (episode " + std::to_string(t + 1) + ")", static_cast<std::size_t>(sub_n + fin_n),
                        static_cast<std::size_t>(o.trials));
        Episode e = episode(o, scene_file, o.seed + 200000 + static_cast<std::uint64_t>(t), true);
        e.single_view = st.single_view;
        e.merge = st.merge;
        const EpisodeRun r = run_episode(e);
        ++episodes;
        write_log(o, name + "_" + (st.single_view ? "single" : st.merge ? "multi" : "noergcn") + "_" + std::to_string(t), r);
        if (!failed.note(r)) return 1;
        if (!r.ran) {
          ++errors;
          continue;
        }
        std::map<std::uint32_t, const msg::UnifiedSceneGraph*> truth_at;
        for (const auto& g : r.truth) truth_at[g.step] = &g;
        const std::size_t n = std::min(r.expectations.size(), r.reports.size());
        // A refused or blocked action validates the same world state again: count a state and
        // expectation once.
        std::set<std::tuple<std::uint32_t, bool, std::string>> seen;
        tools::Bindings acted_on;  // what the world acted on under each plan name, so far
        std::size_t next_result = 0;
        for (std::size_t k = 0; k < n && sub_n + fin_n < o.trials; ++k) {
          const auto& ex = r.expectations[k];
          // Each action's result comes before the expectation of its sub-task; a plan with no sub-task
          // validates with no action. The expectation of a pick_and_place names what it moved, that of
          // another action nothing (an open or close right after such a validation would be taken for
          // its action: it binds only the appliance).
          if (next_result < r.results.size()) {
            const auto& res = r.results[next_result];
            const bool moved = res.action == "pick_and_place" && !res.arguments.empty();
            if (moved ? ex.moved == res.arguments[0] : ex.moved.empty()) tools::add_bindings(r.results[next_result++], acted_on);
          }
          std::string expected_text;
          for (const auto& x : ex.expected) expected_text += x.subject + " " + x.relation + " " + x.object + ";";
          if (!seen.emplace(ex.step, ex.final_validation, expected_text).second) continue;
          const auto it = truth_at.find(ex.step);
          if (it == truth_at.end()) continue;
          // The expectation's objects were last seen at the previous validation (the sequencer takes them
          // from its report), or at the start.
          const auto before = truth_at.find(k == 0 ? 0U : r.reports[k - 1].step);
          if (before == truth_at.end()) continue;
          // The reference: the ground truth read by the judge of failure_check.hpp (no diff code). The
          // truth graph contains occluders in single-view mode; they are not plan objects.
          const tools::FailureKey truth = tools::true_failures(ex, *before->second, *it->second, acted_on);
          // The diff stage's own function on the ground truth, only to count where it and the judge differ.
          const tools::FailureKey by_validate = tools::failure_key(diff::validate(ex, *it->second));
          const bool validate_agrees = by_validate == truth;
          // One line per validation where two reports differ, in the log folder's FILE.
          const auto log_difference = [&](const char* file, const char* a_name, const tools::FailureKey& a, const char* b_name, const tools::FailureKey& b) {
            if (o.log_dir.empty()) return;
            auto join = [](const tools::FailureKey& v) {
              std::string j;
              for (const auto& x : v) j += (j.empty() ? "" : ", ") + x;
              return j;
            };
            std::ofstream f(o.log_dir + "/" + name + file, std::ios::app);
            f << st.name << " episode " << t << " step " << ex.step << (ex.final_validation ? " final" : " sub-task") << ": " << a_name << " {" << join(a)
              << "} " << b_name << " {" << join(b) << "}\n";
          };
          if (!validate_agrees) log_difference("_judge.txt", "judge", truth, "diff::validate on the truth", by_validate);
          if (truth.empty()) {
            validate_extra += !validate_agrees;
            continue;  // no real failure at this validation
          }
          validate_differs += !validate_agrees;
          const auto& rep = r.reports[k];
          const tools::FailureKey perceived = tools::failure_key(rep);
          const bool d = !rep.success;
          const bool reason = d && perceived == truth;
          // What perception and the ground truth said, for the cases that differ.
          if (!reason) log_difference("_reasoning.txt", "perceived", perceived, "truth", truth);
          if (ex.final_validation) {
            ++fin_n;
            fin_d += d;
            fin_r += reason;
          } else {
            ++sub_n;
            sub_d += d;
            sub_r += reason;
          }
        }
      }
      progress.clear();
      auto pct = [](int a, int b) {
        char buf[32];
        if (b == 0) std::snprintf(buf, sizeof buf, "-");
        else std::snprintf(buf, sizeof buf, "%5.1f (%d/%d)", 100.0 * a / b, a, b);
        return std::string(buf);
      };
      std::printf("  %-26s %10d %14s %14s %14s %14s %9d %7d %5d/%-3d\n", name.c_str(), sub_n + fin_n, pct(sub_d, sub_n).c_str(), pct(sub_r, sub_n).c_str(),
                  pct(fin_d, fin_n).c_str(), pct(fin_r, fin_n).c_str(), episodes, errors, validate_differs, validate_extra);
      std::fflush(stdout);
    }
  }
  return interrupted() ? interrupted_exit() : failed.exit_code("failures");
}

int eval_diff_bench() {
  std::printf("diff::validate on synthetic G* (100 classes, a chain of next_to edges plus on edges for a quarter of the nodes), the\n"
              "expectation naming one node in 100 with the relations of its neighbours; median of 9 runs, one core\n");
  std::printf("  %8s %8s %10s %12s %14s %12s\n", "nodes", "edges", "expected", "plan objects", "tensor entries", "ms");
  for (const int n : {100, 1000, 10000, 100000}) {
    msg::UnifiedSceneGraph g;
    msg::Expectation ex;
    g.nodes.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      msg::SceneNode node;
      node.class_name = "class" + std::to_string(i % 100);
      node.name = node.class_name + "_" + std::to_string(i / 100 + 1);
      node.id = static_cast<std::uint32_t>(i + 1);
      node.position = {0.01 * i, 0.001 * (i % 7), 0};
      g.nodes.push_back(node);
      if (i > 0) g.edges.push_back({node.name, "next_to", g.nodes[static_cast<std::size_t>(i - 1)].name, 1.0});
      if (i % 4 == 0 && i > 1) g.edges.push_back({node.name, "on", g.nodes[static_cast<std::size_t>(i - 2)].name, 1.0});
      if (i % 100 == 50) {
        ex.objects.push_back(node);
        ex.objects.push_back(g.nodes[static_cast<std::size_t>(i - 1)]);
        ex.expected.push_back({node.name, "next_to", g.nodes[static_cast<std::size_t>(i - 1)].name, 1.0});
        ex.expected.push_back({node.name, "in", g.nodes[static_cast<std::size_t>(i - 1)].name, 1.0});
      }
    }
    std::vector<double> ms;
    std::size_t entries = 0;
    for (int rep = 0; rep < 9; ++rep) {
      const auto t0 = Clock::now();
      const msg::ValidationReport r = diff::validate(ex, g);
      ms.push_back(ms_since(t0));
      entries = r.difference.entries.size();
    }
    std::printf("  %8d %8zu %10zu %12zu %14zu %12.3f\n", n, g.edges.size(), ex.expected.size(), ex.objects.size(), entries, median(ms));
  }
  return 0;
}

}  // namespace sgflow::tools
