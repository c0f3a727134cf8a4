// The task planners over scene graphs of papers 001-003 (plugin sgflow_task_planners):
//  - buildings (paper 001): building.world (a generated, JSON or Taskography building and its tasks),
//    planner.building (symbolic or LLM; single-shot or iterative; full or pruned graph) and
//    building.execute (the scene-graph simulator and the goal validator);
//  - functional scene graphs (paper 002): planner.functional (instructions run in the simulated kitchen,
//    ambiguity resolved by tests and the state-aware update);
//  - atomic actions (paper 003): planner.atomic (instruction + semantic network -> <operation, object>).
#include "atomic.hpp"
#include "building.hpp"
#include "functional.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>

namespace sgflow::building {

namespace {

Status load_graph(const msg::Text& t, std::unique_ptr<Building>& out) {
  try {
    out = std::make_unique<Building>(from_json(t.text, "the graph input"));
  } catch (const BuildingError& e) {
    return Status::error(e.what());
  }
  return Status::ok();
}

std::string percent(std::size_t a, std::size_t b) { return b ? std::to_string((100 * a + b / 2) / b) + " %" : "-"; }

}  // namespace

class WorldStage : public Stage {
 public:
  static constexpr Output<msg::Text> kGraph{"graph"};
  static constexpr Output<msg::Text> kInstruction{"instruction"};
  static Contract contract() {
    Contract c(
        "A building's 3D scene graph (paper 001) and its tasks: generated (floors of corridors and rooms, assets by room type, objects), read "
        "from its JSON form, or imported from a Taskography problem (whose goal becomes the first task). Emits the graph once (JSON, as "
        "documented in stages/planner/README.md), then one instruction per task, then ends.");
    c.output(kGraph, "the scene graph, in its JSON form");
    c.output(kInstruction, "one instruction per task");
    c.param<std::string>("source", "generate", "generate, json or taskography").one_of({"generate", "json", "taskography"});
    c.param<std::string>("path", "", "json: the graph file; taskography: the problem file");
    c.param<std::string>("domain", "", "taskography: the domain file (default: DIR.pddl beside the problem's folder DIR)");
    c.param<std::int64_t>("seed", 1, "generate: the building; and the generated tasks").at_least(0);
    c.param<std::int64_t>("floors", 2, "generate: floors").range(1, 20);
    c.param<std::int64_t>("rooms_per_floor", 8, "generate: rooms per floor besides corridors and stairs").range(1, 200);
    c.param<std::int64_t>("items_per_room", 3, "generate: objects per room").range(0, 50);
    c.param<std::vector<std::string>>("instructions", {}, "the tasks; when empty, `tasks` generated ones (and a Taskography problem's own goal first)");
    c.param<std::int64_t>("tasks", 5, "generated tasks when `instructions` is empty").range(0, 100000);
    c.param<std::string>("save", "", "also write the graph's JSON here (pretty)");
    return c;
  }
  Status open(const Params& p) override {
    const std::string source = p.get<std::string>("source");
    const std::string path = p.get<std::string>("path").empty() ? "" : p.input_path("path");
    try {
      std::string own;
      if (source == "generate") {
        GenerateOptions g;
        g.seed = static_cast<std::uint64_t>(p.get<std::int64_t>("seed"));
        g.floors = static_cast<int>(p.get<std::int64_t>("floors"));
        g.rooms_per_floor = static_cast<int>(p.get<std::int64_t>("rooms_per_floor"));
        g.items_per_room = static_cast<int>(p.get<std::int64_t>("items_per_room"));
        building_ = generate(g);
      } else if (path.empty()) {
        return Status::error("source " + source + " needs `path`");
      } else if (source == "json") {
        building_ = load(path);
      } else {
        std::string domain = p.get<std::string>("domain").empty() ? "" : p.input_path("domain");
        if (domain.empty()) {
          const auto dir = std::filesystem::path(path).parent_path();
          domain = (dir.parent_path() / (dir.filename().string() + ".pddl")).string();
        }
        Imported im = import_taskography(domain, path);
        building_ = std::move(im.building);
        own = im.instruction;
      }
      instructions_ = p.get<std::vector<std::string>>("instructions");
      if (instructions_.empty()) {
        if (!own.empty()) instructions_.push_back(own);
        TaskOptions t;
        t.seed = static_cast<std::uint64_t>(p.get<std::int64_t>("seed"));
        t.count = static_cast<int>(p.get<std::int64_t>("tasks"));
        for (const auto& task : generate_tasks(building_, t)) instructions_.push_back(task.instruction);
      }
    } catch (const BuildingError& e) {
      return Status::error(e.what());
    }
    if (const std::string save = p.get<std::string>("save"); !save.empty()) {
      const auto parent = std::filesystem::path(save).parent_path();
      std::error_code ec;
      if (!parent.empty()) std::filesystem::create_directories(parent, ec);
      std::ofstream out(save);
      out << to_json(building_, true) << "\n";
      if (!out) return Status::error("cannot write '" + save + "'");
    }
    return Status::ok();
  }
  // The graph with the first firing, then one instruction per firing (each its own sequence number).
  Status process(Context& ctx) override {
    if (!sent_graph_) {
      sent_graph_ = true;
      ctx.log_info(building_.name + ": " + std::to_string(building_.rooms.size()) + " rooms, " + std::to_string(building_.assets.size()) + " assets, " +
                   std::to_string(building_.items.size()) + " objects; " + std::to_string(instructions_.size()) + " tasks");
      ctx.emit(kGraph, msg::Text{to_json(building_)});
    }
    if (next_ < instructions_.size()) ctx.emit(kInstruction, msg::Text{instructions_[next_++]});
    return next_ >= instructions_.size() ? Status::stop() : Status::ok();
  }

 private:
  Building building_;
  std::vector<std::string> instructions_;
  std::size_t next_ = 0;
  bool sent_graph_ = false;
};

class PlannerStage : public Stage {
 public:
  static constexpr Input<msg::Text> kGraph{"graph"};
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};
  static Contract contract() {
    Contract c(
        "Plans over a building's 3D scene graph (paper 001): backend symbolic (the graph compiled to PDDL, solved by the shared search core) "
        "or llm (the scene graph, the room adjacencies and the rules in the prompt to an OpenAI-compatible endpoint; a JSON list of steps "
        "back); single-shot or iterative (the simulator's and the validator's messages sent back for a new plan); on the full graph or the "
        "pruned one (the rooms the instruction's nodes and classes are in). Unreadable instructions, unknown nodes and unreachable rooms give "
        "plans with found = false and the reason. Run it with `sync: any`.");
    c.input(kGraph, "the scene graph (JSON)");
    c.input(kInstruction, "instructions (queued until the graph has come)");
    c.output(kPlan, "one StepPlan per instruction");
    c.param<std::string>("backend", "symbolic", "symbolic or llm").one_of({"symbolic", "llm"});
    c.param<bool>("iterative", false, "replan from the simulator's and the validator's feedback");
    c.param<bool>("pruned", false, "plan over the task-relevant rooms only");
    c.param<std::int64_t>("max_rounds", 3, "iterative: planning rounds in all").range(1, 100);
    c.param<double>("time_limit_s", 20.0, "per round: search time, or the wait for the endpoint's reply").range(0.01, 3600.0);
    c.param<std::string>("url", "http://127.0.0.1:8080/v1/chat/completions", "llm: the chat-completions endpoint");
    c.param<std::string>("model", "default", "llm: model name");
    c.param<std::string>("api_key", "", "llm: bearer token (empty: none)");
    return c;
  }
  Status open(const Params& p) override {
    o_.backend = p.get<std::string>("backend") == "llm" ? Backend::kLlm : Backend::kSymbolic;
    o_.iterative = p.get<bool>("iterative");
    o_.pruned = p.get<bool>("pruned");
    o_.max_rounds = static_cast<int>(p.get<std::int64_t>("max_rounds"));
    o_.time_limit_s = p.get<double>("time_limit_s");
    o_.llm.url = p.get<std::string>("url");
    o_.llm.model = p.get<std::string>("model");
    o_.llm.api_key = p.get<std::string>("api_key");
    o_.llm.timeout_s = o_.time_limit_s;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      if (Status s = load_graph(*ctx.get(kGraph), building_); !s.is_ok()) return s;
    }
    if (ctx.has(kInstruction.name) && ctx.fresh(kInstruction.name)) pending_.push_back(ctx.get(kInstruction)->text);
    while (building_ && !pending_.empty()) {
      const std::string instruction = pending_.front();
      pending_.pop_front();
      const PlanResult r = plan(*building_, instruction, o_);
      msg::StepPlan out;
      out.instruction = instruction;
      out.backend = o_.backend == Backend::kLlm ? "llm" : "symbolic";
      out.configuration = std::string(o_.iterative ? "iterative" : "single-shot") + ", " + (o_.pruned ? "pruned" : "full");
      for (const auto& s : r.steps) out.steps.push_back(step_text(s));
      out.found = r.found;
      out.parseable = r.parseable;
      out.rounds = static_cast<std::uint32_t>(r.rounds);
      out.status = r.status;
      out.planning_ms = r.ms;
      out.graph_nodes = static_cast<std::uint32_t>(r.graph_nodes);
      out.planned_nodes = static_cast<std::uint32_t>(r.planned_nodes);
      std::string steps;
      for (const auto& s : r.steps) steps += (steps.empty() ? "" : ", ") + step_text(s);
      ctx.log_info("'" + instruction + "' -> " + (r.found ? std::to_string(r.steps.size()) + " steps" : "no plan: " + r.status) + " (" +
                   std::to_string(static_cast<int>(r.ms)) + " ms, " + std::to_string(r.planned_nodes) + "/" + std::to_string(r.graph_nodes) + " nodes)" +
                   (r.found ? ": " + steps : ""));
      ctx.count(r.found ? "planned" : "refused");
      ctx.emit(kPlan, std::move(out));
    }
    return Status::ok();
  }

 private:
  PlanOptions o_;
  std::unique_ptr<Building> building_;
  std::deque<std::string> pending_;
};

class ExecuteStage : public Stage {
 public:
  static constexpr Input<msg::Text> kGraph{"graph"};
  static constexpr Input<msg::StepPlan> kPlan{"plan"};
  static constexpr Output<msg::StepOutcome> kOutcome{"outcome"};
  static Contract contract() {
    Contract c(
        "The scene-graph simulator (paper 001 Sec. 4): executes each plan step by step from the graph's state (room adjacency, access, "
        "openable/switchable affordances, one object in hand), names the first infeasible step, and validates the final state against the "
        "instruction's goals (concrete: this object at that asset; open: any object of the class). Logs the running valid and executable "
        "rates. Run it with `sync: any`.");
    c.input(kGraph, "the scene graph (JSON)");
    c.input(kPlan, "plans (queued until the graph has come)");
    c.output(kOutcome, "one StepOutcome per plan");
    return c;
  }
  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      if (Status s = load_graph(*ctx.get(kGraph), building_); !s.is_ok()) return s;
    }
    if (ctx.has(kPlan.name) && ctx.fresh(kPlan.name)) pending_.push_back(ctx.get(kPlan));
    while (building_ && !pending_.empty()) {
      const auto p = pending_.front();
      pending_.pop_front();
      msg::StepOutcome o;
      o.instruction = p->instruction;
      o.length = static_cast<std::uint32_t>(p->steps.size());
      std::string error;
      const std::vector<Goal> goals = parse_instruction(*building_, p->instruction, error);
      if (!p->found) {
        o.reason = "no plan: " + p->status;
      } else {
        std::vector<Step> steps;
        for (std::size_t k = 0; k < p->steps.size() && error.empty(); ++k) {
          auto s = parse_step(p->steps[k], error);
          if (s) steps.push_back(*s);
          else error = "step " + std::to_string(k + 1) + ": " + error;
        }
        if (!error.empty() && steps.size() != p->steps.size()) {
          o.reason = error;
          o.failed_step = static_cast<std::int32_t>(steps.size() + 1);
        } else {
          const Execution ex = execute(*building_, steps);
          o.executable = ex.executable;
          o.failed_step = ex.failed_step;
          o.reason = ex.reason;
          if (ex.executable) {
            o.reason = error.empty() ? check_goals(ex.final, goals) : "the instruction's goals cannot be read: " + error;
            o.valid = o.reason.empty();
          }
        }
      }
      ++plans_;
      executable_ += o.executable;
      valid_ += o.valid;
      ctx.count(o.valid ? "valid" : o.executable ? "executable_not_valid" : "not_executable");
      ctx.log_info("'" + o.instruction + "': " + (o.valid ? "valid, " + std::to_string(o.length) + " steps" : o.reason) + " [" + std::to_string(valid_) +
                   " of " + std::to_string(plans_) + " valid, " + percent(executable_, plans_) + " executable]");
      ctx.emit(kOutcome, std::move(o));
    }
    return Status::ok();
  }
 private:
  std::unique_ptr<Building> building_;
  std::deque<std::shared_ptr<const msg::StepPlan>> pending_;
  std::size_t plans_ = 0, executable_ = 0, valid_ = 0;
};

}  // namespace sgflow::building

namespace sgflow::atomic {

class PlannerStage : public Stage {
 public:
  static constexpr Input<msg::Text> kNetwork{"network"};
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};
  static Contract contract() {
    Contract c(
        "Atomic-action task replanning (paper 003): the instruction (sorting, pour, wash tasks) over the digital twin's semantic network "
        "(JSON: attribute and relation triplets, the gripper's state among them) gives the remaining atomic actions <operation, object>, "
        "as steps \"operation(object)\". Every new network replans the last instruction from the state it shows (a scene change); every "
        "new instruction replans over the last network (a task switch). Run it with `sync: any`.");
    c.input(kNetwork, "the semantic network, {\"attributes\": [[e, p, v]], \"relations\": [[s, r, o]]}");
    c.input(kInstruction, "the task");
    c.output(kPlan, "one StepPlan per replanning; found = false with the reason when the task cannot be done");
    return c;
  }
  Status process(Context& ctx) override {
    bool replan = false;
    if (ctx.has(kNetwork.name) && ctx.fresh(kNetwork.name)) {
      try {
        network_ = network_from_json(ctx.get(kNetwork)->text, "the network input");
      } catch (const std::exception& e) {
        return Status::error(e.what());
      }
      have_network_ = replan = true;
    }
    if (ctx.has(kInstruction.name) && ctx.fresh(kInstruction.name)) {
      instruction_ = ctx.get(kInstruction)->text;
      replan = true;
    }
    if (!replan || !have_network_ || instruction_.empty()) return Status::ok();
    const AtomicPlan p = plan(network_, instruction_);
    msg::StepPlan out;
    out.instruction = instruction_;
    out.backend = "atomic";
    out.configuration = "decomposition over the semantic network";
    for (const auto& a : p.actions) out.steps.push_back(a.operation + "(" + a.object + ")");
    out.found = p.ok;
    out.parseable = true;
    out.rounds = ++rounds_;
    out.status = p.status;
    out.planning_ms = p.us / 1000;
    out.graph_nodes = out.planned_nodes = static_cast<std::uint32_t>(network_.entities().size());
    ctx.log_info("'" + instruction_ + "' -> " + (p.ok ? text(p.actions) : "no plan: " + p.status));
    ctx.count(p.ok ? "planned" : "refused");
    ctx.emit(kPlan, std::move(out));
    return Status::ok();
  }

 private:
  SemanticNetwork network_;
  bool have_network_ = false;
  std::string instruction_;
  std::uint32_t rounds_ = 0;
};

}  // namespace sgflow::atomic

namespace sgflow::functional {

class PlannerStage : public Stage {
 public:
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};
  static constexpr Output<msg::Text> kGraph{"graph"};
  static Contract contract() {
    Contract c(
        "Graph-then-plan over a unified spatial-functional scene graph (paper 002) in the simulated kitchen: each instruction is grounded "
        "(spatial references such as 'the front left burner'), the functional edges it needs are disambiguated by tests (several knobs, "
        "several plugs, several remotes) and the state-aware update U(G, a, s'), then planned with functional edges as prerequisites (plug in "
        "before switching on) and executed. What one instruction learns about the wiring serves the next. Contradictory observations (a "
        "broken burner) end the instruction with the reason.");
    c.input(kInstruction, "instructions: turn on the front left burner / burner_3, turn on the lamp, turn on the tv, open the fridge, start the microwave");
    c.output(kPlan, "one StepPlan per instruction: every step done (tests included), found = the goal was reached, rounds = tests");
    c.output(kGraph, "the scene graph (JSON) after each instruction");
    c.param<std::int64_t>("seed", 1, "the kitchen's hidden wiring").at_least(0);
    c.param<std::int64_t>("burners", 4, "burners on the stove (as many knobs)").range(1, 12);
    c.param<std::int64_t>("plugs", 3, "loose plugs, one of them the lamp's").range(1, 16);
    c.param<std::int64_t>("remotes", 3, "remotes, one of them the TV's").range(1, 16);
    c.param<std::string>("knowledge", "unified", "unified, spatial_only or functional_only (the ablations)").one_of({"unified", "spatial_only", "functional_only"});
    c.param<std::string>("probe", "halving", "halving (test half the candidates at once) or one_at_a_time").one_of({"halving", "one_at_a_time"});
    c.param<std::string>("broken", "", "a burner that never lights (e.g. burner_2)");
    return c;
  }
  Status open(const Params& p) override {
    KitchenOptions o;
    o.seed = static_cast<std::uint64_t>(p.get<std::int64_t>("seed"));
    o.burners = static_cast<int>(p.get<std::int64_t>("burners"));
    o.plugs = static_cast<int>(p.get<std::int64_t>("plugs"));
    o.remotes = static_cast<int>(p.get<std::int64_t>("remotes"));
    o.broken = p.get<std::string>("broken");
    kitchen_ = std::make_unique<Kitchen>(o);
    const std::string k = p.get<std::string>("knowledge");
    knowledge_ = k == "spatial_only" ? Knowledge::kSpatialOnly : k == "functional_only" ? Knowledge::kFunctionalOnly : Knowledge::kUnified;
    probe_ = p.get<std::string>("probe") == "one_at_a_time" ? Probe::kOneAtATime : Probe::kHalving;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const std::string instruction = ctx.get(kInstruction)->text;
    const Episode ep = run(*kitchen_, instruction, knowledge_, probe_, &graph_);
    msg::StepPlan out;
    out.instruction = instruction;
    out.backend = "functional";
    out.configuration = std::string(knowledge_ == Knowledge::kUnified ? "unified" : knowledge_ == Knowledge::kSpatialOnly ? "spatial only" : "functional only") + ", " +
                        (probe_ == Probe::kHalving ? "halving" : "one at a time");
    out.steps = ep.steps;
    out.found = ep.success;
    out.parseable = true;
    int tests = 0;
    std::string amb;
    for (const auto& a : ep.ambiguities) {
      tests += a.interactions;
      amb += "; " + a.what + ": " + std::to_string(a.hypotheses) + " hypotheses, " + std::to_string(a.interactions) + " tests";
    }
    out.rounds = static_cast<std::uint32_t>(tests);
    out.status = ep.status;
    out.graph_nodes = static_cast<std::uint32_t>(graph_.nodes.size());
    out.planned_nodes = static_cast<std::uint32_t>(ep.task_graph.nodes.size());
    std::string plan;
    for (const auto& s : ep.plan) plan += (plan.empty() ? "" : ", ") + s;
    ctx.log_info("'" + instruction + "' -> " + (ep.success ? "done: " + plan : "failed: " + ep.status) + amb);
    ctx.count(ep.success ? "done" : "failed");
    ctx.emit(kPlan, std::move(out));
    ctx.emit(kGraph, msg::Text{to_json(graph_)});
    return Status::ok();
  }

 private:
  std::unique_ptr<Kitchen> kitchen_;
  Knowledge knowledge_ = Knowledge::kUnified;
  Probe probe_ = Probe::kHalving;
  Graph graph_;
};

}  // namespace sgflow::functional

SGFLOW_PLUGIN("sgflow_task_planners", sgflow::stage_type<sgflow::building::WorldStage>("building.world"),
              sgflow::stage_type<sgflow::building::PlannerStage>("planner.building"),
              sgflow::stage_type<sgflow::building::ExecuteStage>("building.execute"),
              sgflow::stage_type<sgflow::functional::PlannerStage>("planner.functional"),
              sgflow::stage_type<sgflow::atomic::PlannerStage>("planner.atomic"))
