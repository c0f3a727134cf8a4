// sgflow eval vtr-ground | vtr-repeat (sgflow-eval-vtr ground | repeat): paper 004's Table II (grounding per
// linguistic category, time per instruction) and Table III (repeat success and RMSE for every teach x repeat
// condition, one-row and two-row routes, and with all four conditions kept as experiences), on the simulated farm.
#include <evaluation.hpp>

#include <evaluation_main.hpp>

#include <CLI/CLI.hpp>
#include <progress.hpp>

#include <convert.hpp>
#include <ground.hpp>
#include <repeat.hpp>

#include <instruction_set.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>
#include <map>
#include <mutex>
#include <stdexcept>

namespace sgflow::vtr {

struct VtrGroundOptions {
  std::string instructions;  // default examples/vtr/instructions.yaml
  std::string backend = "parser";
  std::string url;           // llm backend
  std::string model = "default";
  std::string cache_dir;     // llm: reply cache (a rerun sends no request)
  bool no_cache = false;     // llm: bypass the cache
  bool verbose = false;      // print every instruction with its answer
  std::string split = "all"; // dev, test or all (dev and test, each with its own table)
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

namespace {

Map evaluation_map(const Farm& farm, const std::vector<int>& rows, Condition c, std::uint64_t seed) {
  TeachOptions o;
  o.route.rows = rows;
  o.route.close_loop = rows.size() % 2 == 0;
  o.condition = c;
  o.seed = seed;
  return teach(farm, o);
}

// The keyframes an instruction's targets mean on the map (nullopt: a refusal is expected).
std::optional<std::vector<int>> expected_keyframes(const GroundItem& item, const Map& map) {
  if (item.expect_refusal) return std::nullopt;
  std::vector<int> out;
  for (const auto& t : item.targets) {
    switch (t.kind) {
      case GroundTarget::Kind::kPlant: {
        const Line* l = map.line(t.number);
        if (l == nullptr || l->plants.empty()) throw std::invalid_argument(item.where + ": the evaluation map has no Line " + std::to_string(t.number));
        const int n = static_cast<int>(l->plants.size());
        const int index = t.plant == "first" ? 0 : t.plant == "last" ? n - 1 : t.plant == "middle" ? (n - 1) / 2 : std::stoi(t.plant);
        if (index < 0 || index >= n) throw std::invalid_argument(item.where + ": Line " + std::to_string(t.number) + " has no plant " + t.plant);
        out.push_back(map.plants[l->plants[index]].keyframe);
        break;
      }
      case GroundTarget::Kind::kPlants: {
        const Line* l = map.line(t.number);
        if (l == nullptr || l->plants.empty()) throw std::invalid_argument(item.where + ": the evaluation map has no Line " + std::to_string(t.number));
        const int n = static_cast<int>(l->plants.size());
        auto index_of = [&](const std::string& p) {
          const int i = p == "first" ? 0 : p == "last" ? n - 1 : p == "middle" ? (n - 1) / 2 : std::stoi(p);
          if (i < 0 || i >= n) throw std::invalid_argument(item.where + ": Line " + std::to_string(t.number) + " has no plant " + p);
          return i;
        };
        const int from = index_of(t.plant), to = index_of(t.to);
        std::vector<int> left_out;
        for (const auto& e : t.except) left_out.push_back(index_of(e));
        for (int i = from; i <= to; i += t.step) {
          if (std::find(left_out.begin(), left_out.end(), i) == left_out.end()) out.push_back(map.plants[l->plants[i]].keyframe);
        }
        break;
      }
      case GroundTarget::Kind::kLine: {
        const Line* l = map.line(t.number);
        if (l == nullptr || l->plants.empty()) throw std::invalid_argument(item.where + ": the evaluation map has no Line " + std::to_string(t.number));
        out.push_back(map.plants[l->plants.front()].keyframe);
        out.push_back(map.plants[l->plants.back()].keyframe);
        break;
      }
      case GroundTarget::Kind::kRow: {
        const Row* r = map.row(t.number);
        if (r == nullptr || r->keyframes.empty()) throw std::invalid_argument(item.where + ": the evaluation map has no driven Row " + std::to_string(t.number));
        out.push_back(r->keyframes.front());
        out.push_back(r->keyframes.back());
        break;
      }
    }
  }
  return out;
}

}  // namespace

int eval_vtr_ground(const VtrGroundOptions& o) {
  const std::string file = o.instructions.empty() ? evaluation::project_file("examples/vtr/instructions.yaml") : o.instructions;
  const auto categories = load_instruction_set(file);  // checked whole before the teach
  const Farm farm;
  const Map map = evaluation_map(farm, {0, 1}, Condition::kSunnyMidday, 1);
  std::printf("Grounding (paper 004 Table II) on the teach map of rows 0 and 1: %zu plants, %zu lines, %zu rows; backend %s\n", map.plants.size(),
              map.lines.size(), map.rows.size(), o.backend.c_str());
  std::printf("set: %s; split rule: an item's position in its category, even -> dev, odd -> test\n", file.c_str());
  std::printf("judge: an answer is correct when the set of keyframes it grounds to equals the set the item's targets mean on this map\n"
              "       (a refusal item: when it refuses); 'in order' also asks for the instruction's order. Deterministic: the\n"
              "       teach map (seed 1) and the parser involve no random draw, so one run is the figure (no seeds to average)\n\n");
  // Paper Table II: GPT-4o-mini, Gemini 2 Flash Lite, Gemma 2-2b score (of 10) and time (s).
  const std::map<std::string, std::string> paper = {{"DSGC", "10  0.6 | 10  0.5 | 10 10"}, {"CSGC", "10 1.16 | 10  0.5 |  6 15"},
                                                    {"SNI", "10    1 | 10  0.6 |  4 15"},  {"CR", "10    1 | 10  0.5 |  3 15"},
                                                    {"SR", "10    1 | 10  0.9 |  3 45"},   {"DCWC", "10    1 | 10  0.9 |  0 45"},
                                                    {"FAIL", "10  0.8 | 10  0.5 | 10 45"}};
  LlmEndpoint endpoint;
  endpoint.url = o.url;
  endpoint.model = o.model;
  endpoint.cache_dir = o.cache_dir;
  if (o.no_cache) endpoint.cache = llm::Options::Cache::kOff;
  std::vector<Split> splits;
  if (o.split != "test") splits.push_back(Split::kDev);
  if (o.split != "dev") splits.push_back(Split::kTest);
  auto join = [](const std::vector<int>& v) {
    std::string s;
    for (int k : v) s += (s.empty() ? "" : ",") + std::to_string(k);
    return s;
  };
  for (const Split split : splits) {
    const char* sname = split_name(split);
    std::printf("split %s, judge exact keyframe set:\n", sname);
    std::printf("%-6s %-5s %7s %9s %10s %10s   | paper (all 10 of a category): GPT-4o-mini | Gemini 2 FL | Gemma 2-2b (score, s)\n", "", "split", "set",
                "in order", "median us", "max us");
    int total = 0, correct = 0, ordered = 0;
    std::vector<double> all_us;
    std::vector<std::string> rows;
    for (const auto& category : categories) {
      if (evaluation::interrupted()) break;  // SIGINT (run_main): the categories so far
      const std::string& name = category.name;
      int score = 0, in_order = 0, n = 0;
      std::vector<double> us;
      for (const auto& item : category.items) {
        if (item.split != split) continue;
        const std::string& text = item.text;
        const auto expected = expected_keyframes(item, map);
        const auto t0 = std::chrono::steady_clock::now();
        const Grounding g = o.backend == "llm" ? ground_llm(text, map, endpoint) : ground(text, map);
        us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
        bool ok = !g.ok, ok_order = !g.ok;
        if (expected) {
          std::vector<int> a = g.keyframes, b = *expected;
          std::sort(a.begin(), a.end());
          a.erase(std::unique(a.begin(), a.end()), a.end());
          std::sort(b.begin(), b.end());
          b.erase(std::unique(b.begin(), b.end()), b.end());
          ok = g.ok && a == b;
          ok_order = g.ok && g.keyframes == *expected;
        }
        score += ok;
        in_order += ok_order;
        ++n;
        if (o.verbose || !ok || !ok_order) {
          const std::string got = g.ok ? join(g.keyframes) : "refused (" + g.status + ")";
          const std::string want = expected ? join(*expected) : "a refusal";
          rows.push_back(std::string("  ") + (ok ? (ok_order ? "ok   " : "ORDER") : "MISS ") + " " + sname + " " + name + " " + item.where + ": '" + text +
                         "' -> " + got + " (expected " + want + ")");
        }
      }
      if (n == 0) continue;
      std::sort(us.begin(), us.end());
      all_us.insert(all_us.end(), us.begin(), us.end());
      char set_score[32], order_score[32];
      std::snprintf(set_score, sizeof set_score, "%d/%d", score, n);
      std::snprintf(order_score, sizeof order_score, "%d/%d", in_order, n);
      std::printf("%-6s %-5s %7s %9s %10.1f %10.1f   | %s\n", name.c_str(), sname, set_score, order_score, us[us.size() / 2], us.back(),
                  paper.count(name) ? paper.at(name).c_str() : "-");
      total += n;
      correct += score;
      ordered += in_order;
    }
    std::sort(all_us.begin(), all_us.end());
    char set_score[32], order_score[32];
    std::snprintf(set_score, sizeof set_score, "%d/%d", correct, total);
    std::snprintf(order_score, sizeof order_score, "%d/%d", ordered, total);
    std::printf("%-6s %-5s %7s %9s %10.1f %10.1f   | 70/70 | 70/70 | 36/70 (all 70 of DSGC..FAIL)\n", "Total", sname, set_score, order_score,
                all_us.empty() ? 0.0 : all_us[all_us.size() / 2], all_us.empty() ? 0.0 : all_us.back());
    std::printf("%s rows (MISS: wrong set or refusal; ORDER: right set, another order%s):\n", sname, o.verbose ? "; ok: correct" : "");
    if (rows.empty()) std::printf("  none\n");
    for (const auto& r : rows) std::printf("%s\n", r.c_str());
    std::printf("\n");
  }
  return 0;
}

int eval_vtr_repeat(const VtrRepeatOptions& o) {
  const Farm farm;
  std::vector<Condition> teach, repeat;
  for (const auto& c : o.teach) teach.push_back(parse_condition(c));
  for (const auto& c : o.repeat) repeat.push_back(parse_condition(c));
  struct Cell {
    bool success = false;
    double rmse = 0;
    std::string status;
  };
  std::map<std::pair<std::string, std::string>, Cell> cells;  // (teach row label + route, repeat code)
  std::mutex mutex;
  std::vector<std::string> rows;
  struct Job {
    std::string label;
    std::string route;
    std::vector<Condition> teach;  // the first is privileged, the others experiences
  };
  std::vector<Job> jobs;
  for (const auto& route : o.routes) {
    if (route != "one" && route != "two") throw std::invalid_argument("--routes: 'one' or 'two', got '" + route + "'");
    for (auto t : teach) jobs.push_back(Job{condition_code(t), route, {t}});
    if (o.multi_experience) jobs.push_back(Job{"all 4", route, {kConditions[0], kConditions[1], kConditions[2], kConditions[3]}});
  }
  evaluation::Progress progress;
  std::size_t done = 0;
  auto run_job = [&](const Job& job) {
    const std::vector<int> rows_driven = job.route == "one" ? std::vector<int>{0} : std::vector<int>{0, 1};
    Map map = evaluation_map(farm, rows_driven, job.teach[0], 11);
    for (std::size_t e = 1; e < job.teach.size(); ++e) add_experience(map, farm, job.teach[e], 300 + e);
    // The route's goal: the end of the last row driven, from the start (the whole taught route, without
    // the loop-closing pass back into row 0).
    const Row* last = map.row(job.route == "one" ? 0 : 1);
    const int goal = last != nullptr && !last->keyframes.empty() ? last->keyframes.back() : map.privileged - 1;
    const ForwardRoute r = forward_route(map, 0, {goal});
    for (auto c : repeat) {
      if (evaluation::interrupted()) return;  // SIGINT (run_main): the repeats so far; the others stay '-'
      RepeatOptions ro;
      ro.condition = c;
      ro.speed = o.speed;
      ro.seed = 51;
      const RepeatRun run = vtr::repeat(farm, map, r, {goal}, ro);
      std::lock_guard lock(mutex);
      cells[{job.label + "/" + job.route, condition_code(c)}] = Cell{run.success, run.rmse, run.status};
      ++done;
      progress.update("vtr-repeat: repeats", done, jobs.size() * repeat.size());
    }
  };
  std::vector<std::future<void>> running;
  std::size_t next = 0;
  while (next < jobs.size() || !running.empty()) {
    while (next < jobs.size() && !evaluation::interrupted() && static_cast<int>(running.size()) < std::max(1, o.threads)) {
      running.push_back(std::async(std::launch::async, run_job, jobs[next++]));
    }
    if (running.empty()) break;
    running.front().get();
    running.erase(running.begin());
  }
  progress.clear();
  std::printf("Repeat (paper 004 Table III): success (S/F) and RMSE in metres of the true repeat path against the true teach path\n");
  std::printf("rows: teach condition (\"all 4\": SMD teach with SA, CMD, CA kept as experiences); columns: repeat condition x route\n\n");
  std::printf("%-8s", "teach");
  for (auto c : repeat) {
    for (const auto& route : o.routes) std::printf(" %11s", (condition_code(c) + " " + route + "-row").c_str());
  }
  std::printf("\n");
  int success = 0, total = 0;
  double worst = 0;
  std::vector<std::string> labels;
  for (const auto& j : jobs) {
    if (std::find(labels.begin(), labels.end(), j.label) == labels.end()) labels.push_back(j.label);
  }
  std::vector<std::string> failures;
  for (const auto& label : labels) {
    std::printf("%-8s", label.c_str());
    for (auto c : repeat) {
      for (const auto& route : o.routes) {
        const auto it = cells.find({label + "/" + route, condition_code(c)});
        if (it == cells.end()) {
          std::printf(" %11s", "-");
          continue;
        }
        char cell[32];
        std::snprintf(cell, sizeof cell, "%s (%.3f)", it->second.success ? "S" : "F", it->second.rmse);
        std::printf(" %11s", cell);
        ++total;
        success += it->second.success;
        if (it->second.success) worst = std::max(worst, it->second.rmse);
        else failures.push_back(label + " -> " + condition_code(c) + " " + route + "-row: " + it->second.status);
      }
    }
    std::printf("\n");
  }
  std::printf("\n%d/%d repeats succeeded; largest RMSE of a success %.3f m (paper: same-condition 0.11-0.15 m one row, 3.0-3.6 m two rows)\n", success,
              total, worst);
  for (const auto& f : failures) std::printf("  %s\n", f.c_str());
  return 0;
}

}  // namespace sgflow::vtr

using namespace sgflow::vtr;

int main(int argc, char** argv) {
  CLI::App app{"Paper 004's evaluations on the simulated farm: grounding (Table II) and teach and repeat (Table III)"};
  app.name("sgflow eval vtr");
  app.require_subcommand(1);
  VtrGroundOptions vg;
  auto* vground = app.add_subcommand("ground", "Table II of paper 004: grounding score per linguistic category and time per instruction, beside the paper");
  vground->add_option("--instructions", vg.instructions, "Instruction file (default examples/vtr/instructions.yaml)")->type_name("FILE");
  vground->add_option("--backend", vg.backend, "parser or llm")->capture_default_str()->check(CLI::IsMember({"parser", "llm"}));
  vground->add_option("--url", vg.url, "llm: OpenAI-compatible chat-completions endpoint")->type_name("URL");
  vground->add_option("--model", vg.model, "llm: model name")->capture_default_str();
  vground->add_option("--cache-dir", vg.cache_dir, "llm: reply cache folder; a rerun sends no request (see stages/llm)")->type_name("DIR");
  vground->add_flag("--no-cache", vg.no_cache, "llm: bypass the reply cache");
  vground->add_flag("--verbose", vg.verbose, "Print every instruction with its answer");
  vground->add_option("--split", vg.split, "dev, test or all (split rule: position in its category, even dev, odd test)")
      ->capture_default_str()->check(CLI::IsMember({"dev", "test", "all"}));
  VtrRepeatOptions vr;
  auto* vrepeat = app.add_subcommand("repeat", "Table III of paper 004: repeat success and RMSE for every teach x repeat condition, one- and two-row "
                                                   "routes, and with all conditions kept as experiences");
  vrepeat->add_option("--routes", vr.routes, "one and/or two")->expected(1, 2)->type_name("TEXT ...")->capture_default_str()
      ->check(CLI::IsMember({"one", "two"}));
  vrepeat->add_option("--teach", vr.teach, "Teach conditions: SMD (sunny midday), SA (sunny afternoon), CMD (cloudy midday), CA (cloudy afternoon)")
      ->expected(1, 4)->type_name("TEXT ...")->capture_default_str()->check(CLI::IsMember({"SMD", "SA", "CMD", "CA"}));
  vrepeat->add_option("--repeat", vr.repeat, "Repeat conditions (SMD SA CMD CA)")->expected(1, 4)->type_name("TEXT ...")->capture_default_str()
      ->check(CLI::IsMember({"SMD", "SA", "CMD", "CA"}));
  bool single_experience = false;
  vrepeat->add_flag("--no-multi-experience", single_experience, "Skip the teach with all four conditions as experiences");
  vrepeat->add_option("--speed", vr.speed, "Repeat speed, m/s")->capture_default_str()->check(CLI::Range(0.05, 5.0));
  vrepeat->add_option("--threads", vr.threads, "Teach maps evaluated at once")->capture_default_str()->check(CLI::Range(1, 64));

  return sgflow::evaluation::run_main(app, argc, argv, [&] {
    if (*vground) return eval_vtr_ground(vg);
    vr.multi_experience = !single_experience;
    return eval_vtr_repeat(vr);
  });
}
