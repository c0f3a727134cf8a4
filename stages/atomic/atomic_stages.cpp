// Atomic actions (paper 003), plugin sgflow_atomic: planner.atomic (instruction + semantic network ->
// <operation, object> steps, replanned from the state the network shows).
#include "atomic.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

namespace sgflow::atomic {

class AtomicPlannerStage : public Stage {
 public:
  static constexpr Input<msg::SemanticNetwork> kNetwork{"network"};
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::StepPlan> kPlan{"plan"};
  static Contract contract() {
    Contract c(
        "Atomic-action task replanning (paper 003): the instruction (sorting, pour, wash tasks) over the digital twin's semantic network "
        "(JSON: attribute and relation triplets, the gripper's state among them) gives the remaining atomic actions <operation, object>, "
        "as steps \"operation(object)\". Every new network replans the last instruction from the state it shows (a scene change); every "
        "new instruction replans over the last network (a task switch). Run it with `sync: any`.");
    c.input(kNetwork, "the semantic network; its json is {\"attributes\": [[e, p, v]], \"relations\": [[s, r, o]]}");
    c.input(kInstruction, "the task");
    c.output(kPlan, "one StepPlan per replanning; found = false with the reason when the task cannot be done");
    return c;
  }
  Status process(Context& ctx) override {
    bool replan = false;
    if (ctx.has(kNetwork.name) && ctx.fresh(kNetwork.name)) {
      try {
        network_ = network_from_json(ctx.get(kNetwork)->json, "the network input");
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
    out.code = p.ok ? (p.actions.empty() ? msg::PlanStatus::kAlreadySatisfied : msg::PlanStatus::kPlanOk)
                    : (p.bad_input ? msg::PlanStatus::kBadInput : msg::PlanStatus::kUnsolvable);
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

SGFLOW_PLUGIN("sgflow_atomic", sgflow::stage_type<sgflow::atomic::AtomicPlannerStage>("planner.atomic"))
