// Functional scene graphs (paper 002), plugin sgflow_functional: planner.functional (instructions run in
// the simulated kitchen, ambiguity resolved by tests and the state-aware update).
#include "functional.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

namespace sgflow::functional {

class FunctionalPlannerStage : public Stage {
 public:
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};
  static constexpr Output<msg::FunctionalGraph> kGraph{"graph"};

  /// The kitchen's options as they are, and how instructions are run in it.
  struct Settings : KitchenOptions {
    Knowledge knowledge = Knowledge::kUnified;
    Probe probe = Probe::kHalving;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("seed", &Settings::seed, "the kitchen's hidden wiring").at_least(0);
    b.param("burners", &Settings::burners, "burners on the stove (as many knobs)").range(1, 12);
    b.param("plugs", &Settings::plugs, "loose plugs, one of them the lamp's").range(1, 16);
    b.param("remotes", &Settings::remotes, "remotes, one of them the TV's").range(1, 16);
    b.choice("knowledge", &Settings::knowledge,
             {{"unified", Knowledge::kUnified}, {"spatial_only", Knowledge::kSpatialOnly}, {"functional_only", Knowledge::kFunctionalOnly}},
             "unified, spatial_only or functional_only (the ablations)");
    b.choice("probe", &Settings::probe, {{"halving", Probe::kHalving}, {"one_at_a_time", Probe::kOneAtATime}},
             "halving (test half the candidates at once) or one_at_a_time");
    b.param("broken", &Settings::broken, "a burner that never lights (e.g. burner_2)");
  }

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
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    kitchen_ = std::make_unique<Kitchen>(s);
    knowledge_ = s.knowledge;
    probe_ = s.probe;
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
    out.code = ep.success ? (ep.plan.empty() ? msg::PlanStatus::kAlreadySatisfied : msg::PlanStatus::kPlanOk)
                          : (ep.understood ? msg::PlanStatus::kUnsolvable : msg::PlanStatus::kBadInput);
    out.graph_nodes = static_cast<std::uint32_t>(graph_.nodes.size());
    out.planned_nodes = static_cast<std::uint32_t>(ep.task_graph.nodes.size());
    std::string plan;
    for (const auto& s : ep.plan) plan += (plan.empty() ? "" : ", ") + s;
    ctx.log_info("'" + instruction + "' -> " + (ep.success ? "done: " + plan : "failed: " + ep.status) + amb);
    ctx.count(ep.success ? "done" : "failed");
    ctx.emit(kPlan, std::move(out));
    ctx.emit(kGraph, graph_message(graph_));
    return Status::ok();
  }

 private:
  std::unique_ptr<Kitchen> kitchen_;
  Knowledge knowledge_ = Knowledge::kUnified;
  Probe probe_ = Probe::kHalving;
  Graph graph_;
};

}  // namespace sgflow::functional

SGFLOW_PLUGIN("sgflow_functional", sgflow::stage_type<sgflow::functional::FunctionalPlannerStage>("planner.functional"))
