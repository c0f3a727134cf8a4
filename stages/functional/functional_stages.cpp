// Functional scene graphs (paper 002), plugin sgflow_functional: planner.functional (instructions run in
// the simulated kitchen, ambiguity resolved by tests and the state-aware update).
#include "functional.hpp"
#include "planner.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <set>

namespace sgflow::functional {

class FunctionalPlannerStage : public Stage {
 public:
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};
  static constexpr Output<msg::FunctionalGraph> kGraph{"graph"};

  /// The kitchen's options as they are, and how instructions are run in it.
  struct Settings : KitchenOptions {
    Probe probe = Probe::kHalving;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("seed", &Settings::seed, "the kitchen's hidden wiring and initial state").at_least(0);
    b.param("burners", &Settings::burners, "burners on the stove (as many knobs)").range(1, 12);
    b.param("plugs", &Settings::plugs, "loose plugs, two of them the desk and floor lamps'").range(2, 16);
    b.param("remotes", &Settings::remotes, "remotes, one of them the TV's").range(1, 16);
    b.param("p_on", &Settings::p_on, "probability that a switch, plug or door starts on / in / open").range(0.0, 1.0);
    b.choice("probe", &Settings::probe, {{"halving", Probe::kHalving}, {"one_at_a_time", Probe::kOneAtATime}, {"guess", Probe::kGuess}},
             "halving (test half the candidates at once), one_at_a_time, or guess (no tests: the first candidate, an ablation)");
    b.param("broken", &Settings::broken, "a burner that never lights (e.g. burner_2)");
  }

  static Contract contract() {
    Contract c(
        "Graph-then-plan over a unified spatial-functional scene graph (paper 002) in the simulated kitchen: each instruction is read into goal "
        "predicates (negations, opposites, synonyms, spatial references such as 'the front left burner'; unreadable words are refused by name), "
        "the hypotheses its plan needs are resolved by tests and the state-aware update U(G, a, s'), and the plan is found by search over "
        "actions whose preconditions come from the functional edges (plug in before switching on), then executed; no plan: not possible. What "
        "one instruction learns about the wiring serves the next. Contradictory observations (a broken burner) end the instruction with the reason.");
    c.input(kInstruction, "instructions: turn off the desk lamp, close the refrigerator, stop the microwave, turn on the front left burner / burner_3, ...");
    c.output(kPlan, "one StepPlan per instruction: every step done (tests included), found = the goal was reached, rounds = tests");
    c.output(kGraph, "the scene graph (JSON) after each instruction");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    kitchen_ = std::make_unique<Kitchen>(s);
    options_.probe = s.probe;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const std::string instruction = ctx.get(kInstruction)->text;
    const Episode ep = run(*kitchen_, instruction, options_, &graph_);
    msg::StepPlan out;
    out.instruction = instruction;
    out.backend = "functional";
    out.configuration = options_.probe == Probe::kHalving ? "halving" : options_.probe == Probe::kOneAtATime ? "one at a time" : "guess";
    out.steps = ep.steps;
    out.found = ep.reached;
    out.parseable = true;
    int tests = 0;
    std::string amb;
    for (const auto& a : ep.ambiguities) {
      tests += a.interactions;
      amb += "; " + a.what + ": " + std::to_string(a.hypotheses) + " hypotheses, " + std::to_string(a.interactions) + " tests";
    }
    out.rounds = static_cast<std::uint32_t>(tests);
    out.status = ep.status;
    out.code = ep.reached ? (ep.plan.empty() ? msg::PlanStatus::kAlreadySatisfied : msg::PlanStatus::kPlanOk)
                          : (ep.understood ? msg::PlanStatus::kUnsolvable : msg::PlanStatus::kBadInput);
    out.graph_nodes = static_cast<std::uint32_t>(graph_.nodes.size());
    std::set<std::string> planned;
    for (const auto& p : ep.goal) planned.insert(p.node);
    for (const auto& e : graph_.functional)
      if (planned.count(e.to)) planned.insert(e.from);
    out.planned_nodes = static_cast<std::uint32_t>(planned.size());
    std::string plan;
    for (const auto& s : ep.plan) plan += (plan.empty() ? "" : ", ") + s;
    ctx.log_info("'" + instruction + "' -> " + (ep.reached ? "done: " + plan : "failed: " + ep.status) + amb);
    ctx.count(ep.reached ? "done" : !ep.understood ? "refused" : ep.infeasible ? "not possible" : "failed");
    ctx.emit(kPlan, std::move(out));
    ctx.emit(kGraph, graph_message(graph_));
    return Status::ok();
  }

 private:
  std::unique_ptr<Kitchen> kitchen_;
  PlannerOptions options_;
  Graph graph_;
};

}  // namespace sgflow::functional

SGFLOW_PLUGIN("sgflow_functional", sgflow::stage_type<sgflow::functional::FunctionalPlannerStage>("planner.functional"))
