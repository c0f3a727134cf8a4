// sgflow eval building: paper 001's Table 1 metrics for the planner backends over building scene graphs
// (generated buildings, Taskography tiny1 and tiny10), printed beside the paper's, and the hand-written
// instruction set (tasks/instructions.yaml) per dev/test split; every success is decided by the judge
// (judge/judge.cpp) from the simulator's final state against goal predicates given as data.
#include "building.hpp"
#include "judge.hpp"
#include "language.hpp"
#include "tasks.hpp"

#include <evaluation.hpp>
#include <progress.hpp>

#include <evaluation_main.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace sgflow::building {

struct BuildingEvalOptions {
  int buildings = 10;            // generated buildings
  int tasks = 10;                // generated tasks per building (and per Taskography problem)
  std::uint64_t seed = 1;
  std::string taskography;       // folder of taskographyv2tiny1 / tiny10 (default ../shared/data/taskography); "none": skip
  std::vector<std::string> taskography_sets = {"tiny1"};  // tiny10 by --taskography-sets (its own goals are slow: see README)
  std::string instructions;      // the instruction set (default stages/building/tasks/instructions.yaml); "none": skip
  std::string split = "both";    // dev, test or both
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

using evaluation::median;
using evaluation::project_file;

// The judge's view of a building: plain maps built from the simulator's state.
judging::State judge_state(const Building& b) {
  judging::State s;
  for (const auto& i : b.items) s.where[i.id] = i.at;
  for (const auto& a : b.assets)
    s.assets[a.id] = a.affordance == Affordance::kOpenable ? (a.open ? "open" : "closed") : a.affordance == Affordance::kSwitchable ? (a.on ? "on" : "off") : "";
  s.holding = b.agent.holding;
  return s;
}

// Goals written by a generator or an importer (data, not a parse) as the judge's predicates.
std::vector<judging::Predicate> predicates(const std::vector<Goal>& goals) {
  std::vector<judging::Predicate> out;
  for (const auto& g : goals) {
    judging::Predicate p;
    if (g.state_goal()) {
      p.placement = false;
      p.asset = g.asset;
      p.value = g.switch_to ? (*g.switch_to ? "on" : "off") : (*g.open_to ? "open" : "closed");
    } else {
      if (!g.item.empty()) p.objects = {g.item};
      p.object_class = g.item.empty() ? g.item_class : "";
      p.places = {g.asset};
    }
    out.push_back(p);
  }
  return out;
}

// Does a goal read by a front end say what a data predicate says?
bool same(const Goal& g, const judging::Predicate& p) {
  auto in = [](const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); };
  if (g.state_goal()) {
    const std::string v = g.switch_to ? (*g.switch_to ? "on" : "off") : (*g.open_to ? "open" : "closed");
    return !p.placement && p.asset == g.asset && p.value == v;
  }
  if (!p.placement || !in(p.places, g.asset)) return false;
  if (!g.item.empty()) return (p.objects.empty() || in(p.objects, g.item)) && (p.object_class.empty() || node_class(g.item) == p.object_class);
  return p.objects.empty() && p.object_class == g.item_class;
}

bool same_goals(const std::vector<Goal>& read, const std::vector<judging::Predicate>& data) {
  if (read.size() != data.size()) return false;
  std::vector<bool> used(data.size(), false);
  std::function<bool(std::size_t)> match = [&](std::size_t k) -> bool {
    if (k == read.size()) return true;
    for (std::size_t j = 0; j < data.size(); ++j) {
      if (used[j] || !same(read[k], data[j])) continue;
      used[j] = true;
      if (match(k + 1)) return true;
      used[j] = false;
    }
    return false;
  };
  return match(0);
}

}  // namespace

// The instruction set: per split and configuration, the front end's reading against the data, the plan
// executed on the simulator, the judge on its final state.
int eval_instructions(const BuildingEvalOptions& o) {
  const std::string path = o.instructions.empty() ? project_file("stages/building/tasks/instructions.yaml") : o.instructions;
  const judging::TaskSet set = judging::load_tasks(path);
  std::map<std::string, Building> buildings;
  for (const auto& [name, file] : set.buildings) buildings.emplace(name, load(project_file(file)));
  std::map<std::string, std::map<std::string, int>> count;  // split -> kind -> tasks
  for (const auto& t : set.tasks) ++count[t.split][t.kind], ++count[t.split]["all"];
  auto hard = [&](const std::string& sp) { return count[sp]["paraphrase"] + count[sp]["negation"] + count[sp]["opposite"]; };
  std::printf("Instruction set %s: %zu instructions on %zu hand-written buildings; dev = odd lines (%d: %d paraphrase/negation/opposite, %d relational, %d multi-goal, "
              "%d refusals, %d not possible), test = even lines (%d: %d, %d, %d, %d, %d). Judge: %s on the simulator's final state against the file's goal predicates.\n",
              path.c_str(), set.tasks.size(), set.buildings.size(), count["dev"]["all"], hard("dev"), count["dev"]["relational"], count["dev"]["multi"], count["dev"]["refuse"],
              count["dev"]["infeasible"], count["test"]["all"], hard("test"), count["test"]["relational"], count["test"]["multi"], count["test"]["refuse"],
              count["test"]["infeasible"], judging::judge_name());
  struct Config {
    std::string name;
    int front;  // 0: read_instruction, 1: the template grammar (parse_instruction), 2: refuse everything
    bool iterative, pruned;
  };
  const std::vector<Config> configs{{"language, single-shot, full", 0, false, false}, {"language, single-shot, pruned", 0, false, true},
                                    {"language, iterative, full", 0, true, false},    {"language, iterative, pruned", 0, true, true},
                                    {"template grammar, iterative, full", 1, true, false}, {"do nothing (refuse all)", 2, false, false}};
  std::vector<std::string> splits;
  if (o.split != "test") splits.push_back("dev");
  if (o.split != "dev") splits.push_back("test");
  std::printf("%-5s %-34s %13s %13s %13s %13s %13s %13s %13s %13s %13s  %s\n", "split", "configuration (symbolic)", "parse right", "goal valid", "executable", "parseable",
              "neg/opp/para", "relat/multi", "refusals", "not possible", "overall", "judge");
  std::vector<std::string> failures;
  for (const auto& sp : splits) {
    for (const auto& c : configs) {
      int n = 0, parse_right = 0, goal_n = 0, valid = 0, executable = 0, parseable = 0, hard_n = 0, hard_valid = 0, rel_n = 0, rel_valid = 0, refuse_n = 0,
          refuse_right = 0, inf_n = 0, inf_right = 0;
      for (const auto& t : set.tasks) {
        if (t.split != sp || evaluation::interrupted()) continue;
        ++n;
        const Building& b = buildings.at(t.building);
        // Read.
        Reading reading;
        if (c.front == 0) {
          reading = read_instruction(b, t.text);
        } else if (c.front == 1) {
          std::string error;
          reading.goals = parse_instruction(b, t.text, error);
          reading.outcome = error.empty() ? Reading::Outcome::kGoals : Reading::Outcome::kRefused;
          reading.reason = error;
          if (!error.empty()) reading.goals.clear();
        } else {
          reading.outcome = Reading::Outcome::kRefused;
          reading.reason = "refuses everything";
        }
        bool read_right = false;
        if (t.refuse) {
          read_right = reading.outcome == Reading::Outcome::kRefused;
          for (const auto& w : t.unread) read_right = read_right && reading.reason.find("'" + w + "'") != std::string::npos;
        } else if (t.infeasible) {
          read_right = reading.outcome != Reading::Outcome::kRefused;
        } else {
          read_right = reading.ok() && same_goals(reading.goals, t.goal);
        }
        parse_right += read_right;
        // Act.
        Building final = b;
        PlanResult r;
        bool planned = false;
        if (reading.ok()) {
          PlanOptions po;
          po.iterative = c.iterative;
          po.pruned = c.pruned;
          po.max_rounds = o.max_rounds;
          po.time_limit_s = o.time_limit;
          po.improve_s = o.improve;
          r = plan_goals(b, reading.goals, t.text, po);
          planned = r.found;
        }
        bool ran = false;
        std::string why;
        if (planned) {
          const Execution ex = execute(b, r.steps);
          ran = ex.executable;
          final = ex.final;
          if (!ran) why = ex.reason;
        }
        const judging::State before = judge_state(b), after = judge_state(final);
        bool right = false;
        if (t.refuse || t.infeasible) {
          const judging::Verdict v = judging::judge_untouched(before, after);
          const bool answered = t.refuse ? reading.outcome == Reading::Outcome::kRefused && read_right
                                         : reading.outcome == Reading::Outcome::kImpossible || (reading.ok() && !planned && r.code == msg::PlanStatus::kUnsolvable);
          right = answered && v.pass;
          if (t.refuse) ++refuse_n, refuse_right += right;
          else ++inf_n, inf_right += right;
          if (!right)
            why = !v.pass ? v.reason
                          : reading.ok() ? (planned ? "a plan was made (" + std::to_string(r.steps.size()) + " steps)" : "no plan: " + r.status)
                                         : (reading.outcome == Reading::Outcome::kRefused ? "refused: " : "not possible: ") + reading.reason;
        } else {
          ++goal_n;
          parseable += planned;
          executable += ran;
          const judging::Verdict v = judging::judge_goal(before, after, t.goal);
          right = ran && v.pass;
          valid += right;
          if (!right) why = !reading.ok() ? (reading.outcome == Reading::Outcome::kRefused ? "refused: " : "not possible: ") + reading.reason
                            : !planned        ? "no plan: " + r.status
                            : !ran            ? "not executable: " + why
                                              : "judge: " + v.reason;
          if (t.kind == "paraphrase" || t.kind == "negation" || t.kind == "opposite") ++hard_n, hard_valid += right;
          if (t.kind == "relational" || t.kind == "multi") ++rel_n, rel_valid += right;
        }
        if (!right && c.front == 0)
          failures.push_back(sp + "  " + c.name + "  line " + std::to_string(t.line) + " (" + t.kind + ") \"" + t.text + "\": " + why);
      }
      auto cell = [](int a, int m) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%5.1f%% (%d)", m ? 100.0 * a / m : 0.0, m);
        return std::string(buf);
      };
      const int right_all = valid + refuse_right + inf_right;
      std::printf("%-5s %-34s %13s %13s %13s %13s %13s %13s %13s %13s %13s  %s\n", sp.c_str(), c.name.c_str(), cell(parse_right, n).c_str(), cell(valid, goal_n).c_str(),
                  cell(executable, goal_n).c_str(), cell(parseable, goal_n).c_str(), cell(hard_valid, hard_n).c_str(), cell(rel_valid, rel_n).c_str(),
                  cell(refuse_right, refuse_n).c_str(), cell(inf_right, inf_n).c_str(), cell(right_all, n).c_str(), judging::judge_name());
      std::fflush(stdout);
    }
  }
  std::printf("Parse right: the goals read equal the file's predicates (refusals: refused, naming the file's unread words; not possible: not refused). Goal valid: "
              "the plan executes and the judge passes (a refusal is a failure); executable / parseable: of the goal tasks. Refusals / not possible: the expected "
              "answer, and the judge finds the world untouched. Overall: every task right.\n");
  std::printf("Failures of the language rows (%zu):\n", failures.size());
  for (const auto& f : failures) std::printf("  %s\n", f.c_str());
  std::printf("\n");
  return 0;
}

int eval_building(const BuildingEvalOptions& o) {
  using namespace sgflow::building;
  if (o.instructions != "none") eval_instructions(o);
  struct Case {
    std::size_t world;
    std::string instruction;
    std::vector<Goal> goals;  // the generator's or the importer's goals: the judge's data
    std::string source;       // generated, tiny1, tiny10
  };
  std::vector<Building> worlds;
  worlds.reserve(static_cast<std::size_t>(o.buildings) + 128);
  std::vector<Case> cases;
  for (int k = 0; k < o.buildings; ++k) {
    GenerateOptions g;
    g.seed = o.seed + static_cast<std::uint64_t>(k);
    worlds.push_back(generate(g));
    TaskOptions t;
    t.seed = g.seed;
    t.count = o.tasks;
    for (const auto& task : generate_tasks(worlds.back(), t)) cases.push_back(Case{worlds.size() - 1, task.instruction, task.goals, "generated"});
  }
  std::vector<std::string> sources;
  if (o.buildings > 0) sources.emplace_back("generated");
  const std::size_t generated = cases.size();
  std::string tg = o.taskography.empty() ? project_file("../shared/data/taskography") : o.taskography;
  std::map<std::string, std::size_t> imported, own_goals;
  if (tg != "none") {
    for (const std::string& tset : o.taskography_sets) {
      const auto dir = std::filesystem::path(tg) / ("taskographyv2" + tset);
      const auto domain = std::filesystem::path(tg) / ("taskographyv2" + tset + ".pddl");
      if (!std::filesystem::exists(domain) || !std::filesystem::is_directory(dir)) {
        std::printf("Taskography %s: %s is absent; skipped\n", tset.c_str(), domain.string().c_str());
        continue;
      }
      sources.push_back(tset);
      std::vector<std::string> problems;
      for (const auto& e : std::filesystem::directory_iterator(dir))
        if (e.path().extension() == ".pddl") problems.push_back(e.path().string());
      std::sort(problems.begin(), problems.end());
      if (o.taskography_limit > 0 && static_cast<int>(problems.size()) > o.taskography_limit) problems.resize(static_cast<std::size_t>(o.taskography_limit));
      for (const auto& p : problems) {
        Imported im = import_taskography(domain.string(), p);
        worlds.push_back(std::move(im.building));
        ++imported[tset];
        if (!im.instruction.empty()) {
          cases.push_back(Case{worlds.size() - 1, im.instruction, im.goals, tset});
          ++own_goals[tset];
        }
        TaskOptions t;
        t.seed = o.seed + imported[tset];
        t.count = o.tasks;
        for (const auto& task : generate_tasks(worlds.back(), t)) cases.push_back(Case{worlds.size() - 1, task.instruction, task.goals, tset});
      }
    }
  }
  std::printf("Building planning (paper 001 Sec. 5.2 metrics): %zu tasks = %zu on %d generated buildings", cases.size(), generated, o.buildings);
  for (const auto& [tset, k] : imported) std::printf(" + Taskography %s: %zu buildings (%zu with the problem's own goal)", tset.c_str(), k, own_goals[tset]);
  std::printf("; generated tasks %d per building, their goals (the generator's, or the problem's inreceptacle atoms) are the judge's data\n", o.tasks);
  // Graph sizes, full and pruned.
  double nodes = 0, nodes_pruned = 0, chars = 0, chars_pruned = 0;
  for (const auto& c : cases) {
    const Pruned p = prune(worlds[c.world], c.instruction);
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
  for (const auto& c : cases) {
    optimal.push_back(optimal_plan_length(worlds[c.world], c.goals));
    if (optimal.back() >= 0) {
      optimal_sum += optimal.back();
      ++optimal_n;
    }
  }
  std::printf("Shortest plans (computed apart from the planners, %d of %zu tasks): mean length %.2f\n\n", optimal_n, cases.size(), optimal_n ? optimal_sum / optimal_n : 0.0);
  std::printf("%-9s %-22s %-10s %-5s %8s %11s %10s %8s %10s %10s %12s %10s  %s\n", "backend", "configuration", "buildings", "split", "valid", "executable", "parseable",
              "timeout", "mean time", "median", "mean length", "shortest", "judge");
  evaluation::Progress progress;
  // SIGINT (run_main): the task under way finishes, its configuration's row covers the tasks done.
  for (const std::string& backend : o.backends) {
    if (evaluation::interrupted()) break;
    if (backend == "llm" && o.url.empty()) {
      std::printf("%-9s %-22s not run: no --url (an OpenAI-compatible endpoint) was given\n", "llm", "(all four)");
      continue;
    }
    for (bool iterative : {false, true}) {
      for (bool pruned : {false, true}) {
        if (evaluation::interrupted()) break;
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
        std::map<std::string, Row> rows;
        std::map<std::string, int> at_optimum, compared;
        for (std::size_t c = 0; c < cases.size() && !evaluation::interrupted(); ++c) {
          progress.update(backend + (iterative ? ", iterative" : ", single-shot") + (pruned ? ", pruned" : ", full") + ": tasks", c, cases.size());
          const Case& k = cases[c];
          const Building& b = worlds[k.world];
          const PlanResult r = plan(b, k.instruction, po);
          Row& row = rows[k.source];
          ++row.n;
          row.parseable += r.parseable && r.found;
          row.timeout += r.timeout;
          row.ms += r.ms;
          row.times.push_back(r.ms);
          if (r.found) {
            const Execution ex = execute(b, r.steps);
            row.executable += ex.executable;
            if (ex.executable && judging::judge_goal(judge_state(b), judge_state(ex.final), predicates(k.goals)).pass) {
              ++row.valid;
              if (optimal[c] >= 0) {
                ++compared[k.source];
                at_optimum[k.source] += static_cast<int>(r.steps.size()) == optimal[c];
              }
            }
            row.steps += static_cast<long>(r.steps.size());
            ++row.plans;
          }
        }
        std::string config = std::string(iterative ? "iterative" : "single-shot") + ", " + (pruned ? "pruned" : "full");
        progress.clear();
        if (rows.empty() && evaluation::interrupted()) break;
        for (const auto& source : sources) {
          const Row& row = rows[source];
          std::printf("%-9s %-22s %-10s %-5s %7.1f%% %10.1f%% %9.1f%% %7.1f%% %7.1f ms %7.1f ms %12.2f %9.1f%%  %s (%d tasks)\n", backend.c_str(), config.c_str(),
                      source.c_str(), "all", pct(row.valid, row.n), pct(row.executable, row.n), pct(row.parseable, row.n), pct(row.timeout, row.n),
                      row.ms / std::max(1, row.n), median(row.times), row.plans ? static_cast<double>(row.steps) / row.plans : 0.0,
                      pct(at_optimum[source], compared[source]), judging::judge_name(), row.n);
        }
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
      "Valid: executable and the judge (judge/judge.cpp) passes on the simulator's final state against the generator's or the problem's goals; executable: every step feasible; parseable: a plan came back in the "
      "expected form; timeout: a round over --time-limit; shortest: valid plans as short as the shortest plan. Split: these tasks are generated, "
      "not split (all); the instruction set above is.\n");
  return 0;
}

}  // namespace sgflow::building

using namespace sgflow::building;

int main(int argc, char** argv) {
  sgflow::building::BuildingEvalOptions be;
  CLI::App app{"Paper 001's Table 1 metrics (valid, executable, parseable, timeout, mean time, mean length) for single-shot/"
                                            "iterative x full/pruned planning over building scene graphs: generated buildings and the Taskography tiny1 ones"};
  app.name("sgflow eval building");
  app.add_option("--buildings", be.buildings, "Generated buildings")->capture_default_str()->check(CLI::Range(0, 100000));
  app.add_option("--tasks", be.tasks, "Generated tasks per building")->capture_default_str()->check(CLI::Range(0, 100000));
  app.add_option("--seed", be.seed, "First building's seed")->capture_default_str();
  app.add_option("--taskography", be.taskography, "Folder with taskographyv2tiny1.pddl and its problems (default ../shared/data/taskography; none: skip)");
  app.add_option("--taskography-limit", be.taskography_limit, "Taskography problems per set at most (0: all)")->check(CLI::Range(0, 100000));
  app.add_option("--taskography-sets", be.taskography_sets, "Taskography sets (tiny1, tiny10)")->capture_default_str()->check(CLI::IsMember({"tiny1", "tiny10"}));
  app.add_option("--instructions", be.instructions, "Instruction set (default stages/building/tasks/instructions.yaml; none: skip)");
  app.add_option("--split", be.split, "Instruction set split: dev, test or both")->capture_default_str()->check(CLI::IsMember({"dev", "test", "both"}));
  app.add_option("--backends", be.backends, "symbolic and/or llm")->check(CLI::IsMember({"symbolic", "llm"}));
  app.add_option("--url", be.url, "llm: OpenAI-compatible chat-completions endpoint");
  app.add_option("--model", be.model, "llm: model name");
  app.add_option("--cache-dir", be.cache_dir, "llm: reply cache folder; a rerun sends no request (see stages/llm)");
  app.add_flag("--no-cache", be.no_cache, "llm: bypass the reply cache");
  app.add_option("--time-limit", be.time_limit, "Seconds per planning round")->capture_default_str()->check(CLI::Range(0.01, 3600.0));
  app.add_option("--improve", be.improve, "Symbolic: seconds spent shortening the first plan (0: none)")->capture_default_str()->check(CLI::Range(0.0, 600.0));
  app.add_option("--max-rounds", be.max_rounds, "Iterative: planning rounds in all")->capture_default_str()->check(CLI::Range(1, 100));

  return sgflow::evaluation::run_main(app, argc, argv, [&] { return eval_building(be); });
}
