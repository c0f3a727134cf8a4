// sgflow plan: the planning core of planner.symbolic on PDDL files. Prints the plan, one "(action arg ...)"
// per line. Exit 0: a plan was found; 1: bad input, or the problem is unsolvable or a limit was hit; 2: usage
// (the scheme of every sgflow command, sgflow/exit_codes.hpp).
#include "pddl.hpp"
#include "search.hpp"

#include <CLI/CLI.hpp>

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

using namespace sgflow::pddl;

namespace {

// A fresh process touches tens of megabytes once (43 000 ground actions on a tiny1 problem): on the
// development machine's virtual machine the 4 KiB page faults took most of the process's time (7 500
// minor faults, 0.11 s). The heap is grown in one step of 512 MiB of address space (only pages touched
// are backed), large blocks come from it too, and the kernel is asked to back it with 2 MiB pages where
// transparent huge pages are enabled for madvise (about 500 faults, 0.06 s).
// Only this program does this; the library leaves the allocator alone. SGFLOW_PLAN_SMALL_PAGES=1 turns it off.
void prefer_huge_pages() {
  if (const char* off = std::getenv("SGFLOW_PLAN_SMALL_PAGES"); off && *off && *off != '0') return;
  constexpr std::size_t kPad = 512UL << 20;
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, static_cast<int>(kPad));
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // The C++ runtime has already made the heap: a block larger than its free top makes malloc grow it by
  // the block and the pad, and the new part is advised.
  void* probe = std::malloc(1 << 20);
  const std::uintptr_t huge = 2UL << 20;
  const std::uintptr_t from = (reinterpret_cast<std::uintptr_t>(probe) + huge - 1) & ~(huge - 1);
  const std::uintptr_t to = reinterpret_cast<std::uintptr_t>(sbrk(0)) & ~(huge - 1);
  // Only when the block came from the brk heap just grown (not, say, from a sanitizer's allocator).
  if (to > from && to - from <= kPad + (2UL << 20)) madvise(reinterpret_cast<void*>(from), to - from, MADV_HUGEPAGE);  // advice: failure changes nothing
  std::free(probe);
}

}  // namespace

int main(int argc, char** argv) {
  prefer_huge_pages();
  CLI::App app{
      "sgflow plan: find a plan for a PDDL problem (typed STRIPS with negative preconditions and '=') by grounding with\n"
      "relaxed reachability and greedy best-first search with the FF heuristic and preferred operators, then shorten it\n"
      "(cycles cut, redundant actions removed, single actions moved where that lets more go, --shorten-time; optionally\n"
      "weighted A* rounds bounded by the plan found, --improve-time). --search optimal: A* with h_max, a shortest plan.\n"
      "Prints one \"(action arg ...)\" per line."};
  app.name("sgflow plan");
  app.footer("Exit status: 0 plan found (or --validate: the plan is valid), 1 invalid input or failed run (a file that is missing or does "
             "not parse, unsolvable, limit reached, invalid plan), 2 usage error (unknown command or option, bad argument), 130 interrupted "
             "(SIGINT).");
  std::string domain_file, problem_file, validate_file;
  SearchOptions o;
  bool stats = false, check = false;
  std::string algorithm = "gbfs";
  double improve = -1;
  app.add_option("--domain,-d", domain_file, "Domain file (.pddl)")->required();
  app.add_option("--problem,-p", problem_file, "Problem file (.pddl)")->required();
  app.add_option("--time-limit,-t", o.time_limit_s, "Seconds for grounding and search together (0: none)")->capture_default_str()->check(CLI::Range(0.0, 86400.0));
  app.add_option("--max-expansions", o.max_expansions, "Stop after this many expansions (0: none)")->capture_default_str()->check(CLI::NonNegativeNumber);
  app.add_option("--search", algorithm,
                 "gbfs (greedy best-first, the default), wastar (weighted A* with h_FF, see --weight) or optimal (A* with the admissible "
                 "h_max: a shortest plan, slowly)")
      ->check(CLI::IsMember({"gbfs", "wastar", "optimal"}))->capture_default_str();
  app.add_option("--weight", o.weight, "Weight of h in weighted A* (1: A* with the inadmissible FF heuristic)")->capture_default_str()->check(CLI::Range(1.0, 100.0));
  app.add_option("--improve-time", improve, "Seconds for weighted A* rounds bounded by the first plan's length, looking for a shorter one (default 0: none; they seldom finish on Taskography)")
      ->check(CLI::Range(0.0, 86400.0));
  app.add_option("--shorten-time", o.shorten_time_s,
                 "Seconds for shortening the first plan: cycles cut, redundant actions removed, single actions moved where that lets "
                 "more go (0: only redundant actions removed)")
      ->capture_default_str()->check(CLI::Range(0.0, 86400.0));
  app.add_flag("--stats", stats, "Print grounding and search statistics to stderr");
  app.add_flag("--check", check, "Simulate the plan on the lifted task before printing it (exit 1 if it is invalid: a planner bug)");
  app.add_option("--validate", validate_file, "Do not plan: check this plan file against the problem (exit 0 valid, 1 invalid)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help: 0; a usage error: 2
  }
  o.algorithm = algorithm == "wastar"    ? SearchOptions::Algorithm::kWeightedAStar
                : algorithm == "optimal" ? SearchOptions::Algorithm::kOptimal
                                         : SearchOptions::Algorithm::kGreedy;
  if (improve >= 0) {
    o.improve = improve > 0;
    o.improve_time_s = improve;
  }
  const auto t0 = std::chrono::steady_clock::now();
  Domain d;
  Problem p;
  try {
    d = load_domain(domain_file);
    p = load_problem(d, problem_file);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow plan: %s\n", e.what());
    return 1;
  }
  const double parse_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!validate_file.empty()) {
    std::ifstream in(validate_file);
    if (!in) {
      std::fprintf(stderr, "sgflow plan: %s: cannot open plan file\n", validate_file.c_str());
      return 1;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    try {
      const auto steps = parse_plan(ss.str(), validate_file);
      const std::string why = validate_plan(d, p, steps);
      if (why.empty()) {
        std::printf("valid plan of %zu steps\n", steps.size());
        return 0;
      }
      std::printf("invalid: %s\n", why.c_str());
      return 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "sgflow plan: %s\n", e.what());
      return 1;
    }
  }
  if (o.time_limit_s > 0) o.time_limit_s = std::max(0.001, o.time_limit_s - parse_ms / 1000.0);
  const PlanOutcome r = plan(d, p, o);
  if (stats) {
    std::fprintf(stderr,
                 "parse %.1f ms, ground %.1f ms (%zu facts, %zu actions), search %.1f ms (%lld expanded, %lld evaluated, %lld generated; "
                 "initial h %d; first plan %d steps, %d weighted A* rounds)\n",
                 parse_ms, r.ground_ms, r.facts, r.actions, r.stats.search_ms, static_cast<long long>(r.stats.expanded),
                 static_cast<long long>(r.stats.evaluated), static_cast<long long>(r.stats.generated), r.stats.initial_h,
                 r.stats.first_plan_length, r.stats.improvement_rounds);
  }
  if (r.status != SearchStatus::kSolved) {
    std::fprintf(stderr, "sgflow plan: %s: %s: %s\n", problem_file.c_str(), r.status == SearchStatus::kLimit ? "no plan within the limit" : "unsolvable",
                 r.reason.c_str());
    return 1;
  }
  if (check) {
    const std::string why = validate_plan(d, p, r.plan);
    if (!why.empty()) {
      std::fprintf(stderr, "sgflow plan: the plan found does not validate: %s\n", why.c_str());
      return 1;
    }
  }
  for (const auto& s : r.plan) std::printf("%s\n", step_text(s).c_str());
  if (stats) std::fprintf(stderr, "plan length %zu, total %.1f ms\n", r.plan.size(), std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
