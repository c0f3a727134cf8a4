// planner.symbolic (instruction + G* -> TaskPlan, replanning from validation reports) and sequencer (one
// sub-task at a time to the world, each validated by diff; failures sent back to the planner).
#include "llm_planner.hpp"
#include "symbolic.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <algorithm>
#include <map>
#include <memory>
#include <optional>
#include <set>

namespace sgflow::planning {

namespace {

msg::Triplet to_msg(const Relation& r) { return msg::Triplet{r.subject, r.relation, r.object, 1.0}; }
Relation from_msg(const msg::Triplet& t) { return Relation{t.subject, t.relation, t.object}; }

msg::PlanStatus wire_status(PlanStatus s) {
  switch (s) {
    case PlanStatus::kOk: return msg::PlanStatus::kPlanOk;
    case PlanStatus::kAlreadySatisfied: return msg::PlanStatus::kAlreadySatisfied;
    case PlanStatus::kUnsolvable: return msg::PlanStatus::kUnsolvable;
    case PlanStatus::kLimit: return msg::PlanStatus::kLimit;
    case PlanStatus::kBadInput: return msg::PlanStatus::kBadInput;
    case PlanStatus::kBackendError: return msg::PlanStatus::kBackendError;
  }
  return msg::PlanStatus::kBadInput;
}

std::vector<Object> objects_of(const std::vector<msg::SceneNode>& nodes) {
  std::vector<Object> out;
  for (const auto& n : nodes) out.push_back(Object{n.name, n.class_name, n.position.x, n.position.y, n.position.z, n.attributes});
  return out;
}

}  // namespace

// What planner.symbolic and planner.llm share: the ports, the first plan over the first G*, replanning
// from validation reports up to max_replans, and the TaskPlan message.
class PlannerBase : public Stage {
 public:
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Input<msg::UnifiedSceneGraph> kGraph{"graph"};
  static constexpr Input<msg::ValidationReport> kReplan{"replan"};
  static constexpr Output<msg::TaskPlan> kPlan{"plan"};

  struct BaseSettings {
    std::int64_t max_replans = 5;
  };
  static void bind_base(ParamBinder<BaseSettings>& b) {
    b.param("max_replans", &BaseSettings::max_replans, "replanning iterations before the task is given up").range(0, 1000);
  }

  static void ports(Contract& c) {
    c.input(kInstruction, "the task's instruction (once)");
    c.input(kGraph, "G* of each sweep; the first one is planned over");
    c.optional_input(kReplan, "a failed validation (connect with feedback: true from the sequencer): replan from its objects and observed relations");
    c.output(kPlan, "the plan (revision 0), then one per replanning; feasible = false with a status saying why when there is none");
    declare_params(c, &bind_base);
  }

  Status open(const Params& p) override {
    max_replans_ = read_params(p, &bind_base).max_replans;
    return open_backend(p);
  }

  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name) && !first_graph_) first_graph_ = ctx.get(kGraph);
    if (ctx.has(kInstruction.name) && ctx.fresh(kInstruction.name)) instruction_ = ctx.get(kInstruction)->text;
    if (!planned_ && first_graph_ && instruction_) {
      planned_ = true;
      const auto objects = objects_of(first_graph_->nodes);
      std::vector<Relation> observed;
      for (const auto& e : first_graph_->edges) observed.push_back(from_msg(e));
      msg::TaskPlan tp;
      tp.instruction = *instruction_;
      fill(tp, first_plan(ctx, *instruction_, objects, observed), first_graph_->nodes);
      emit(ctx, std::move(tp));
    }
    if (ctx.has(kReplan.name) && ctx.fresh(kReplan.name)) {
      const auto rep = ctx.get(kReplan);
      msg::TaskPlan tp;
      tp.instruction = instruction_.value_or("");
      tp.revision = ++revision_;
      if (revision_ > static_cast<std::uint32_t>(max_replans_)) {
        tp.feasible = false;
        tp.code = msg::PlanStatus::kReplanLimit;
        tp.status = "iteration limit: " + std::to_string(max_replans_) + " replans did not complete the task";
      } else {
        std::vector<Relation> observed, wrong, fail;
        for (const auto& e : rep->observed) observed.push_back(from_msg(e));
        for (const auto& e : rep->wrong_results) wrong.push_back(from_msg(e));
        for (const auto& e : rep->fail_reasons) fail.push_back(from_msg(e));
        Plan p = replan(ctx, tp.instruction, objects_of(rep->objects), observed, wrong, fail);
        // An object whose carry was blocked is first put down elsewhere on the table, from where the
        // world finds another path.
        for (const auto& name : rep->blocked) {
          if (!p.feasible()) break;
          p.subtasks.insert(p.subtasks.begin(), SubTask{"pick_and_place", {name, "table"}, {}, "(move aside)"});
          p.status = PlanStatus::kOk;
        }
        fill(tp, p, rep->objects);
      }
      emit(ctx, std::move(tp));
    }
    return Status::ok();
  }

 protected:
  virtual Status open_backend(const Params& p) = 0;
  virtual Plan first_plan(Context& ctx, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed) = 0;
  virtual Plan replan(Context& ctx, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
                      const std::vector<Relation>& wrong, const std::vector<Relation>& fail) = 0;

 private:
  void fill(msg::TaskPlan& tp, const Plan& p, const std::vector<msg::SceneNode>& objects) {
    tp.feasible = p.feasible();
    tp.code = wire_status(p.status);
    tp.status = p.feasible() ? (p.status == PlanStatus::kAlreadySatisfied ? "ok: the goal already holds" : "ok") : p.reason;
    tp.planning_ms = p.planning_ms;
    for (const auto& s : p.subtasks) {
      msg::SubTask st;
      st.action = s.action;
      st.arguments = s.arguments;
      for (const auto& r : s.expected) st.expected.push_back(to_msg(r));
      tp.subtasks.push_back(std::move(st));
    }
    for (const auto& r : p.goal) tp.goal.push_back(to_msg(r));
    tp.objects = objects;
  }

  void emit(Context& ctx, msg::TaskPlan tp) {
    // The planning time is a measurement of this machine, not an output: a --deterministic run reports
    // 0 so its plans (and the sequencer's log of them) are identical run after run and on replay.
    if (ctx.deterministic()) tp.planning_ms = 0;
    Header h = ctx.default_header();
    h.sequence = tp.revision;
    ctx.emit_packet(kPlan.name, make_packet<msg::TaskPlan>(std::move(tp), h));
  }

  std::int64_t max_replans_ = 5;
  std::shared_ptr<const msg::UnifiedSceneGraph> first_graph_;
  std::optional<std::string> instruction_;
  bool planned_ = false;
  std::uint32_t revision_ = 0;
};

class SymbolicPlanner : public PlannerBase {
 public:
  struct Settings {
    std::string domain = "examples/domains/tabletop.pddl";
    double time_limit = 5.0;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.input_path("domain", &Settings::domain, "PDDL domain (looked up beside the graph file, then in the working directory)");
    b.param("time_limit", &Settings::time_limit, "seconds per planning call").range(0.001, 3600.0);
  }

  static Contract contract() {
    Contract c("planner.symbolic (paper 000 Sec. III-C): the instruction becomes goal relations R* through a grammar over the tabletop "
               "vocabulary; the first G* becomes a PDDL problem over the tabletop domain, solved by the FF-heuristic planner; the plan is "
               "emitted as sub-tasks T_m with expected relations R_m. A validation report on `replan` is planned again from its observed "
               "state, up to max_replans times. Run it with `sync: any`.");
    ports(c);
    declare_params(c, &bind);
    return c;
  }

 protected:
  Status open_backend(const Params& p) override {
    const Settings s = read_params(p, &bind);
    try {
      domain_ = pddl::load_domain(s.domain);
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    options_.time_limit_s = s.time_limit;
    options_.improve = true;  // tabletop state spaces are small: the bounded rounds finish and return shortest plans
    options_.improve_time_s = std::min(0.2, options_.time_limit_s / 10);
    return Status::ok();
  }

  Plan first_plan(Context& ctx, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed) override {
    const Goal goal = parse_instruction(instruction, objects, observed);
    if (!goal.understood) {
      ctx.log_warn("instruction \"" + instruction + "\": " + goal.error);
      Plan p;
      p.reason = goal.error;
      return p;
    }
    goal_ = goal.relations;
    return plan_tabletop(domain_, objects, observed, goal_, options_);
  }

  Plan replan(Context&, const std::string&, const std::vector<Object>& objects, const std::vector<Relation>& observed, const std::vector<Relation>&,
              const std::vector<Relation>&) override {
    return plan_tabletop(domain_, objects, observed, goal_, options_);
  }

 private:
  pddl::Domain domain_;
  pddl::SearchOptions options_;
  std::vector<Relation> goal_;
};

class LlmPlanner : public PlannerBase {
 public:
  static void bind(ParamBinder<LlmOptions>& b) {
    b.group(&LlmOptions::client, llm::bind_params);
    b.param("max_attempts", &LlmOptions::max_attempts, "tries per plan when replies are malformed").range(1, 20);
  }

  static Contract contract() {
    Contract c("planner.llm (paper 000 eq. (1)): asks an OpenAI-compatible chat-completions endpoint (llama.cpp server, Ollama, vLLM) for the "
               "sub-tasks T_m with their expected relations R_m and the final goal R*, given the instruction T, the detected objects F and the "
               "observed relations; replans with the wrong results and fail reasons of a failed validation. Replies are parsed and checked "
               "against the scene; a malformed one is asked again with the error. Waits are bounded; an endpoint that is down, slow or "
               "answers garbage gives an infeasible plan whose status says so. Run it with `sync: any`.");
    ports(c);
    declare_params(c, &bind);
    return c;
  }

 protected:
  Status open_backend(const Params& p) override {
    o_ = read_params(p, &bind);
    return llm::check_options(o_.client);
  }

  Plan first_plan(Context& ctx, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed) override {
    o_.client.deterministic = ctx.deterministic();  // a cache miss is announced in a --deterministic run
    return run(ctx, plan_llm(o_, instruction, objects, observed));
  }

  Plan replan(Context& ctx, const std::string& instruction, const std::vector<Object>& objects, const std::vector<Relation>& observed,
              const std::vector<Relation>& wrong, const std::vector<Relation>& fail) override {
    o_.client.deterministic = ctx.deterministic();
    return run(ctx, plan_llm(o_, instruction, objects, observed, wrong, fail));
  }

 private:
  Plan run(Context& ctx, LlmPlanResult r) {
    ctx.count("llm_requests", r.attempts);
    if (!r.plan.feasible()) ctx.log_warn(r.plan.reason);
    return std::move(r.plan);
  }

  LlmOptions o_;
};

class Sequencer : public Stage {
 public:
  struct Settings {
    std::uint64_t episode = 0;
  };
  static void bind(ParamBinder<Settings>& b) { b.param("episode", &Settings::episode, "episode id in the commands and expectations").at_least(0); }

  static constexpr Input<msg::TaskPlan> kPlan{"plan"};
  static constexpr Input<msg::ValidationReport> kReport{"report"};
  static constexpr Input<msg::ActionResult> kResults{"results"};
  static constexpr Output<msg::ActionCommand> kActions{"actions"};
  static constexpr Output<msg::Expectation> kExpected{"expected"};
  static constexpr Output<msg::ValidationReport> kReplan{"replan"};
  static constexpr Output<msg::Text> kOutcome{"outcome"};
  static constexpr Output<msg::Text> kLog{"log"};

  static Contract contract() {
    Contract c("The closed loop of paper 000 (Fig. 2): sends one sub-task at a time to the world, waits for its result, has diff validate the "
               "next G* against R_m (R* after the last sub-task), and on a failure sends the report to the planner, until the task succeeds "
               "or the planner gives up. Door actions (open, close) are checked by the world's action result: the relation vocabulary has no "
               "door state. Every step is logged. Run it with `sync: any`.");
    c.input(kPlan, "plans from the planner (revision 0, then replans)");
    c.input(kReport, "diff's validation of each sub-task");
    c.input(kResults, "the world's result of each action");
    c.output(kActions, "actions for the world (connect to its `actions` input with feedback: true); done = true ends the episode");
    c.output(kExpected, "what diff should validate (connect with feedback: true)");
    c.output(kReplan, "failed validations for the planner (connect with feedback: true)");
    c.output(kOutcome, "one line at the end: success or failure, actions, replans");
    c.output(kLog, "the episode's log, one line per event (instruction, plan, validations, failures, replans, outcome)");
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    episode_ = read_params(p, &bind).episode;
    return Status::ok();
  }

  Status process(Context& ctx) override {
    if (finished_) return Status::ok();
    if (ctx.has(kPlan.name) && ctx.fresh(kPlan.name)) on_plan(ctx, ctx.get(kPlan));
    if (ctx.has(kResults.name) && ctx.fresh(kResults.name)) on_result(ctx, *ctx.get(kResults));
    if (ctx.has(kReport.name) && ctx.fresh(kReport.name)) on_report(ctx, *ctx.get(kReport));
    return Status::ok();
  }

 private:
  void log(Context& ctx, const std::string& line) {
    ctx.log_info(line);
    emit(ctx, kLog, msg::Text{line});
  }

  template <class T>
  void emit(Context& ctx, const Output<T>& port, T value) {
    Header h = ctx.default_header();
    h.sequence = seq_++;
    h.episode = episode_;
    ctx.emit_packet(port.name, make_packet<T>(std::move(value), h));
  }

  void finish(Context& ctx, bool success, const std::string& why) {
    finished_ = true;
    const std::string line = std::string(success ? "outcome: success" : "outcome: failure") + " (" + std::to_string(actions_) + " actions, " +
                             std::to_string(replans_) + " replans)" + (why.empty() ? "" : ": " + why);
    log(ctx, line);
    emit(ctx, kOutcome, msg::Text{line});
    msg::ActionCommand done;
    done.episode = episode_;
    done.done = true;
    emit(ctx, kActions, std::move(done));
  }

  void on_plan(Context& ctx, std::shared_ptr<const msg::TaskPlan> p) {
    if (p->revision == 0) log(ctx, "instruction: " + p->instruction);
    if (!p->feasible) {
      log(ctx, (p->revision ? "replan " + std::to_string(p->revision) + ": " : "plan: ") + "none: " + p->status);
      finish(ctx, false, p->status);
      return;
    }
    plan_ = p;
    if (p->revision == 0) objects_ = p->objects;
    if (p->revision > 0) replans_ = static_cast<int>(p->revision);
    char ms[32];
    std::snprintf(ms, sizeof ms, "%.1f", p->planning_ms);
    log(ctx, std::string(p->revision ? "replan " + std::to_string(p->revision) : "plan") + " (" + std::to_string(p->subtasks.size()) + " sub-tasks, " + ms + " ms):");
    for (std::size_t m = 0; m < p->subtasks.size(); ++m) {
      const auto& s = p->subtasks[m];
      SubTask st{s.action, s.arguments, {}, {}};
      std::string exp;
      for (const auto& e : s.expected) exp += (exp.empty() ? "" : ", ") + relation_text(from_msg(e));
      log(ctx, "  T" + std::to_string(m + 1) + " " + subtask_text(st) + "   R" + std::to_string(m + 1) + " = {" + exp + "}");
    }
    std::string goal;
    for (const auto& g : p->goal) goal += (goal.empty() ? "" : ", ") + relation_text(from_msg(g));
    log(ctx, "  R* = {" + goal + "}");
    m_ = 0;
    next(ctx);
  }

  void next(Context& ctx) {
    if (m_ >= plan_->subtasks.size()) {
      // Nothing (left) to do: the final validation on the current G*.
      expect(ctx, true, "", {});
      return;
    }
    const auto& s = plan_->subtasks[m_];
    msg::ActionCommand cmd;
    cmd.episode = episode_;
    cmd.step = static_cast<std::uint32_t>(m_ + 1);
    cmd.action = s.action;
    cmd.arguments = s.arguments;
    // The robot acts where it perceived each object (the world resolves class and position).
    for (const auto& a : s.arguments) {
      const auto* o = object(a);
      cmd.positions.push_back(o ? o->position : msg::Vector3{});
    }
    if (!all_known(s.arguments)) cmd.positions.clear();
    ++actions_;
    emit(ctx, kActions, std::move(cmd));
  }

  bool all_known(const std::vector<std::string>& names) {
    for (const auto& n : names) {
      if (n != "table" && !object(n)) return false;
    }
    return true;
  }

  msg::SceneNode* object(const std::string& name) {
    for (auto& o : objects_) {
      if (o.name == name) return &o;
    }
    return nullptr;
  }

  void expect(Context& ctx, bool final_validation, const std::string& moved, const msg::Vector3& to) {
    msg::Expectation ex;
    ex.episode = episode_;
    ex.step = world_step_;
    ex.subtask = static_cast<std::uint32_t>(m_ + 1);
    ex.final_validation = final_validation;
    std::set<std::tuple<std::string, std::string, std::string>> seen;
    auto add = [&](const msg::Triplet& t) {
      if (seen.emplace(t.subject, t.relation, t.object).second) ex.expected.push_back(t);
    };
    if (m_ < plan_->subtasks.size()) {
      for (const auto& t : plan_->subtasks[m_].expected) add(t);
    }
    if (final_validation) {
      for (const auto& t : plan_->goal) add(t);
    }
    ex.objects = objects_;
    ex.moved = moved;
    ex.moved_to = to;
    emit(ctx, kExpected, std::move(ex));
  }

  void on_result(Context& ctx, const msg::ActionResult& r) {
    if (!plan_ || m_ >= plan_->subtasks.size()) return;
    const auto& s = plan_->subtasks[m_];
    action_error_.clear();
    if (r.executed) ++world_step_;
    std::string line = "T" + std::to_string(m_ + 1) + " " + subtask_text(SubTask{s.action, s.arguments, {}, {}}) + ": " + r.outcome;
    if (!r.error.empty()) line += " (" + r.error + ")";
    log(ctx, line);
    if (!r.executed) action_error_ = "the world refused " + s.action + ": " + r.error;
    move_aside_.clear();
    if (r.outcome == "blocked" && s.action == "pick_and_place" && !s.arguments.empty()) {
      action_error_ = s.action + " was blocked: " + r.error;
      move_aside_ = s.arguments[0];
    }
    if (s.action == "open" || s.action == "close") {
      if (r.success) {
        if (auto* o = object(s.arguments.at(0))) o->attributes = {s.action == "open" ? "open" : "closed"};
      } else if (action_error_.empty()) {
        action_error_ = s.action + " " + s.arguments.at(0) + " failed: " + (r.error.empty() ? r.outcome : r.error);
      }
    }
    msg::Vector3 to{};
    std::string moved;
    if (s.action == "pick_and_place" && s.arguments.size() == 2) {
      moved = s.arguments[0];
      if (const auto* t = object(s.arguments[1])) to = t->position;
      else if (const auto* a = object(s.arguments[0])) to = a->position;
    }
    expect(ctx, m_ + 1 == plan_->subtasks.size(), moved, to);
  }

  void on_report(Context& ctx, const msg::ValidationReport& rep) {
    if (!plan_) return;
    // Keep the door states the sequencer knows about from its own actions: G* reports a door only when it
    // sees it open (the detector cannot tell a shut door from the body), and the diff copies G*'s states.
    std::map<std::string, std::vector<std::string>> doors;
    for (const auto& o : objects_) {
      if (!o.attributes.empty()) doors[o.name] = o.attributes;
    }
    objects_ = rep.objects;
    for (auto& o : objects_) {
      if (const auto it = doors.find(o.name); it != doors.end()) o.attributes = it->second;
    }
    const std::string what = rep.final_validation ? "final validation" : "validation of T" + std::to_string(m_ + 1);
    const bool ok = rep.success && action_error_.empty();
    std::string line = what + ": " + (ok ? "ok" : "failure detected");
    log(ctx, line);
    for (const auto& s : rep.sentences) log(ctx, "  " + s);
    if (!action_error_.empty()) log(ctx, "  " + action_error_);
    if (ok) {
      if (rep.final_validation) {
        finish(ctx, true, "");
        return;
      }
      ++m_;
      next(ctx);
      return;
    }
    msg::ValidationReport out = rep;
    out.objects = objects_;
    if (!action_error_.empty()) out.sentences.push_back(action_error_);
    if (!move_aside_.empty()) out.blocked.push_back(move_aside_);
    log(ctx, "replanning from the observed state");
    emit(ctx, kReplan, std::move(out));
  }

  std::uint64_t episode_ = 0;
  std::uint64_t seq_ = 0;
  std::shared_ptr<const msg::TaskPlan> plan_;
  std::vector<msg::SceneNode> objects_;
  std::size_t m_ = 0;
  std::uint32_t world_step_ = 0;
  int actions_ = 0, replans_ = 0;
  std::string action_error_;
  std::string move_aside_;  // the object whose carry was blocked
  bool finished_ = false;
};

}  // namespace sgflow::planning

SGFLOW_PLUGIN("sgflow_planner", sgflow::stage_type<sgflow::planning::SymbolicPlanner>("planner.symbolic"),
              sgflow::stage_type<sgflow::planning::LlmPlanner>("planner.llm"),
              sgflow::stage_type<sgflow::planning::Sequencer>("planner.sequencer"))
