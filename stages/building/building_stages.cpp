// Buildings (paper 001), plugin sgflow_building: building.world (a generated, JSON or Taskography
// building and its tasks), planner.building (symbolic or LLM; single-shot or iterative; full or pruned
// graph) and building.execute (the scene-graph simulator and the goal validator).
#include "building.hpp"
#include "language.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>

namespace sgflow::building {

namespace {

Status load_graph(const msg::BuildingGraph& g, std::unique_ptr<Building>& out) {
  try {
    out = std::make_unique<Building>(from_json(g.json, "the graph input"));
  } catch (const BuildingError& e) {
    return Status::error(e.what());
  }
  return Status::ok();
}

std::string percent(std::size_t a, std::size_t b) { return b ? std::to_string((100 * a + b / 2) / b) + " %" : "-"; }

}  // namespace

class WorldStage : public Stage {
 public:
  static constexpr Output<msg::BuildingGraph> kGraph{"graph"};
  static constexpr Output<msg::Text> kInstruction{"instruction"};

  /// The generator's options as they are (its seed also seeds the generated tasks), the other sources
  /// and the tasks.
  struct Settings : GenerateOptions {
    std::string source = "generate";
    std::string path;
    std::string domain;
    std::vector<std::string> instructions;
    int tasks = 5;
    std::string save;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("source", &Settings::source, "generate, json or taskography").one_of({"generate", "json", "taskography"});
    b.input_path("path", &Settings::path, "json: the graph file; taskography: the problem file");
    b.input_path("domain", &Settings::domain, "taskography: the domain file (default: DIR.pddl beside the problem's folder DIR)");
    b.param("seed", &Settings::seed, "generate: the building; and the generated tasks").at_least(0);
    b.param("floors", &Settings::floors, "generate: floors").range(1, 20);
    b.param("rooms_per_floor", &Settings::rooms_per_floor, "generate: rooms per floor besides corridors and stairs").range(1, 200);
    b.param("items_per_room", &Settings::items_per_room, "generate: objects per room").range(0, 50);
    b.param("instructions", &Settings::instructions, "the tasks; when empty, `tasks` generated ones (and a Taskography problem's own goal first)");
    b.param("tasks", &Settings::tasks, "generated tasks when `instructions` is empty").range(0, 100000);
    b.param("save", &Settings::save, "also write the graph's JSON here (pretty)");
  }

  static Contract contract() {
    Contract c(
        "A building's 3D scene graph (paper 001) and its tasks: generated (floors of corridors and rooms, assets by room type, objects), read "
        "from its JSON form, or imported from a Taskography problem (whose goal becomes the first task). Emits the graph once (JSON, as "
        "documented in stages/building/README.md), then one instruction per task, then ends.");
    c.output(kGraph, "the scene graph, in its JSON form");
    c.output(kInstruction, "one instruction per task");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    const std::string& source = s.source;
    const std::string& path = s.path;
    try {
      std::string own;
      if (source == "generate") {
        building_ = generate(s);
      } else if (path.empty()) {
        return Status::error("source " + source + " needs `path`");
      } else if (source == "json") {
        building_ = load(path);
      } else {
        std::string domain = s.domain;
        if (domain.empty()) {
          const auto dir = std::filesystem::path(path).parent_path();
          domain = (dir.parent_path() / (dir.filename().string() + ".pddl")).string();
        }
        Imported im = import_taskography(domain, path);
        building_ = std::move(im.building);
        own = im.instruction;
      }
      instructions_ = s.instructions;
      if (instructions_.empty()) {
        if (!own.empty()) instructions_.push_back(own);
        TaskOptions t;
        t.seed = s.seed;
        t.count = s.tasks;
        for (const auto& task : generate_tasks(building_, t)) instructions_.push_back(task.instruction);
      }
    } catch (const BuildingError& e) {
      return Status::error(e.what());
    }
    if (const std::string& save = s.save; !save.empty()) {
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
      ctx.emit(kGraph, graph_message(building_));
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

class BuildingPlannerStage : public Stage {
 public:
  static constexpr Input<msg::BuildingGraph> kGraph{"graph"};
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};

  /// The planner's options as they are, the endpoint's as a group.
  static void bind(ParamBinder<PlanOptions>& b) {
    b.choice("backend", &PlanOptions::backend, {{"symbolic", Backend::kSymbolic}, {"llm", Backend::kLlm}}, "symbolic or llm");
    b.param("iterative", &PlanOptions::iterative, "replan from the simulator's and the validator's feedback");
    b.param("pruned", &PlanOptions::pruned, "plan over the task-relevant rooms only");
    b.param("max_rounds", &PlanOptions::max_rounds, "iterative: planning rounds in all").range(1, 100);
    b.param("time_limit_s", &PlanOptions::time_limit_s, "per round: search time, or the wait for the endpoint's reply").range(0.01, 3600.0);
    b.group(&PlanOptions::llm, llm::bind_params, "llm: ");
  }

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
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    o_ = read_params(p, &bind);
    return llm::check_options(o_.llm);  // the wait per round is also bounded by time_limit_s
  }
  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      if (Status s = load_graph(*ctx.get(kGraph), building_); !s.is_ok()) return s;
    }
    if (ctx.has(kInstruction.name) && ctx.fresh(kInstruction.name)) pending_.push_back(ctx.get(kInstruction)->text);
    o_.llm.deterministic = ctx.deterministic();  // a cache miss is announced in a --deterministic run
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
      out.code = r.code;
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
  static constexpr Input<msg::BuildingGraph> kGraph{"graph"};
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
      const Reading reading = read_instruction(*building_, p->instruction);
      std::string error = reading.ok() ? "" : reading.reason;
      const std::vector<Goal>& goals = reading.goals;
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

SGFLOW_PLUGIN("sgflow_building", sgflow::stage_type<sgflow::building::WorldStage>("building.world"),
              sgflow::stage_type<sgflow::building::BuildingPlannerStage>("planner.building"),
              sgflow::stage_type<sgflow::building::ExecuteStage>("building.execute"))
