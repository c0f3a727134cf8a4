// Planning over the 3D scene graph of a building (paper 001, after SayPlan): floors, rooms with their
// adjacency, assets (openable, switchable, passive), objects and the agent, with natural-language node
// ids (kitchen_11, fridge_3, apple_5). What is here:
//  - the graph and its JSON form (documented in stages/planner/README.md), Taskography import and a
//    procedural generator;
//  - the scene-graph simulator: goto / access / pickup / release / open / close / turn_on / turn_off
//    with the affordance rules of paper 001 Sec. 4, executed step by step, naming the first infeasible
//    step;
//  - goals of concrete tasks (this object at that asset) and open tasks (any object of a class), the
//    instruction grammar that reads them, a task generator and the goal validator;
//  - semantic-search pruning to the task-relevant rooms;
//  - the planners: symbolic (the building compiled to PDDL and solved by the shared search core) and LLM
//    (the scene graph and the rules in the prompt, a JSON list of steps back), each single-shot or
//    iterative (replanning from the simulator's and the validator's messages), on the full or the
//    pruned graph.
#pragma once

#include <chat_client.hpp>
#include <sgflow/messages.hpp>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace sgflow::building {

/// Bad input: a malformed graph file or an inconsistent graph, "SOURCE: what is wrong".
class BuildingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Affordance { kPassive, kOpenable, kSwitchable };
const char* affordance_name(Affordance a);

struct Room {
  std::string id;     // kitchen_11
  std::string floor;  // floor_A ("" when the building has one floor)
};

struct Asset {
  std::string id;    // fridge_3
  std::string room;
  Affordance affordance = Affordance::kPassive;
  bool open = false;  // openable assets: the door is open
  bool on = false;    // switchable assets
};

struct Item {
  std::string id;     // apple_5
  std::string at;     // the asset it is at or in, or the room it lies in; "" while the agent holds it
};

struct Agent {
  std::string room;
  std::string accessed;  // the asset the agent has accessed in its room ("" when none)
  std::string holding;   // the item in its hand ("" when none)
};

struct Building {
  std::string name;
  std::vector<std::string> floors;
  std::vector<Room> rooms;
  std::vector<std::pair<std::string, std::string>> connections;  // undirected room adjacency
  std::vector<Asset> assets;
  std::vector<Item> items;
  Agent agent;

  [[nodiscard]] const Room* room(const std::string& id) const;
  [[nodiscard]] const Asset* asset(const std::string& id) const;
  [[nodiscard]] Asset* asset(const std::string& id);
  [[nodiscard]] const Item* item(const std::string& id) const;
  [[nodiscard]] Item* item(const std::string& id);
  [[nodiscard]] bool adjacent(const std::string& a, const std::string& b) const;
  /// The room an item is in (its asset's room, or the agent's room while held).
  [[nodiscard]] std::string room_of_item(const Item& i) const;
  /// Rooms, assets, items and the agent.
  [[nodiscard]] std::size_t node_count() const;
  /// Checks references and unique ids; throws BuildingError naming the node.
  void check(const std::string& source) const;
};

/// The class of a node from its id: "potted_plant_38" -> "potted_plant".
std::string node_class(const std::string& id);

/// The JSON form: {"name", "floors", "rooms": [{"id", "floor"}], "room_connections": [[a, b]],
/// "assets": [{"id", "room", "affordance": "openable|switchable|passive", "state": "open|closed|on|off"}],
/// "objects": [{"id", "at"}], "agent": {"room", "accessed", "holding"}}.
std::string to_json(const Building& b, bool pretty = false);
Building from_json(const std::string& text, const std::string& source);
/// The graph as it travels on an edge (msg::BuildingGraph: its JSON form and a summary).
msg::BuildingGraph graph_message(const Building& b);
Building load(const std::string& path);

struct Goal {
  std::string item;       // concrete: this item ...
  std::string item_class; // open: ... or any item of this class
  std::string asset;      // ... at this asset; or, with switch_to / open_to set, this asset's state
  std::optional<bool> switch_to;  // turn the asset on (true) or off (false)
  std::optional<bool> open_to;    // open (true) or close (false) the openable asset
  /// A goal on the asset's state (switch or door), not a placement.
  [[nodiscard]] bool state_goal() const { return switch_to.has_value() || open_to.has_value(); }
};

/// A Taskography problem (taskographyv2 domains: rooms, places, locations, receptacles, items) as a
/// building graph: rooms and receptacles renamed to natural-language ids (room20_kitchen -> kitchen_20,
/// receptacle58_refrigerator -> refrigerator_58, item59_book_smallitem -> book_59), locations and places
/// folded into their rooms, receptacles with an opening type openable, sinks and toilets switchable. The
/// problem's goal atoms (inreceptacle item receptacle) are returned as an instruction.
struct Imported {
  Building building;
  std::string instruction;  // "" when the goal has no inreceptacle atoms
  std::vector<Goal> goals;  // the inreceptacle atoms themselves (what the instruction says)
};
Imported import_taskography(const std::string& domain_path, const std::string& problem_path);

struct GenerateOptions {
  std::uint64_t seed = 1;
  int floors = 2;
  int rooms_per_floor = 8;
  int items_per_room = 3;
};
/// A procedurally generated building: each floor a corridor spine with rooms branching off, floors
/// joined by staircases, assets by room type (kitchen: fridge, microwave, sink, table, ...), items on
/// and in them. Always connected.
Building generate(const GenerateOptions& o);

// ---------------------------------------------------------------------------------------------------
// Steps and the simulator.

struct Step {
  std::string action;    // goto, access, pickup, release, open, close, turn_on, turn_off
  std::string argument;
};
std::string step_text(const Step& s);  // "goto(kitchen_11)"
/// "goto(kitchen_11)" -> Step; nullopt with `error` when it is not "action(argument)" with a known action.
std::optional<Step> parse_step(const std::string& text, std::string& error);

struct Execution {
  bool executable = false;
  int failed_step = 0;    // 1-based; 0 when every step was feasible
  std::string reason;     // "step 3 goto(room_14): room_10 and room_14 are not adjacent! Follow room transition rules."
  Building final;         // the state after the last feasible step
};
/// Executes the plan step by step from `b`'s state.
Execution execute(const Building& b, const std::vector<Step>& plan);

// ---------------------------------------------------------------------------------------------------
// Tasks.

struct Task {
  std::string instruction;
  std::vector<Goal> goals;
};

/// Reads the goals of an instruction: clauses "move/bring/put ITEMS to/on/in ASSET [in ROOM]" and "turn
/// on/off ASSET", joined by ", and", "and then", "then" or ";"; ITEMS are item ids or "a/an CLASS"
/// joined by "and". Unknown node ids, a room that does not hold the asset, a class no item has, or a
/// clause without an asset give a reason in `error` and no goals.
std::vector<Goal> parse_instruction(const Building& b, const std::string& instruction, std::string& error);

/// Empty when every goal holds in `b` (open goals are matched to distinct items), else what is wrong, in
/// the paper's feedback form: "bowl_10 is not at chair_11, replan!".
std::string check_goals(const Building& b, const std::vector<Goal>& goals);

struct TaskOptions {
  std::uint64_t seed = 1;
  int count = 10;
  double open_fraction = 0.4;  // tasks naming a class instead of an item
  double multi_fraction = 0.3; // tasks with two goals
};
/// Generated tasks with their instruction and goals; parse_instruction(instruction) gives the goals back.
std::vector<Task> generate_tasks(const Building& b, const TaskOptions& o);

// ---------------------------------------------------------------------------------------------------
// Pruning and planning.

struct Pruned {
  Building building;           // every room and connection; assets and items of the relevant rooms only
  std::vector<std::string> relevant_rooms;
  std::size_t nodes_before = 0, nodes_after = 0;
  std::size_t chars_before = 0, chars_after = 0;  // JSON size (what a prompt carries)
};
/// Semantic search over node ids and classes: the rooms of the nodes the instruction names, the rooms
/// holding items of the classes it names, and the agent's room.
Pruned prune(const Building& b, const std::string& instruction);

enum class Backend { kSymbolic, kLlm };
struct PlanOptions {
  Backend backend = Backend::kSymbolic;
  bool iterative = false;      // replan from the simulator's and the validator's feedback
  bool pruned = false;         // plan over the pruned graph
  int max_rounds = 3;          // iterative: planning rounds in all
  double time_limit_s = 20;    // per round; a round past it is a timeout
  double improve_s = 0.05;     // symbolic: time for shortening the first plan (weighted A* rounds); 0: keep it
  llm::Options llm;            // the LLM backend's endpoint (stages/llm)
};

struct PlanResult {
  bool found = false;          // a plan came back (it may still not execute)
  bool parseable = true;       // LLM: the last reply parsed as a JSON list of steps
  bool timeout = false;
  std::vector<Step> steps;
  std::string status;          // "ok" or why there is no plan
  msg::PlanStatus code = msg::PlanStatus::kBadInput;
  int rounds = 0;
  double ms = 0;
  std::size_t graph_nodes = 0, planned_nodes = 0;
  std::size_t prompt_chars = 0;
  std::string transcript;      // LLM: the exchange
};

PlanResult plan(const Building& b, const std::string& instruction, const PlanOptions& o);
/// The same from goals already read (by language.hpp's front end): `instruction` only feeds pruning's
/// semantic search and the LLM's prompt.
PlanResult plan_goals(const Building& b, const std::vector<Goal>& goals, const std::string& instruction, const PlanOptions& o);

/// The length of a shortest plan, computed apart from the planners: each placement is a leg (shortest
/// room path to the object, access and open its asset if needed, pickup, shortest path to the target,
/// access and open it if needed, release), each switch goal a leg, minimized over the order of the legs
/// and the choice of objects for open goals. -1 when it is not computed: the agent starts holding
/// something, more than four goals, or a goal cannot be reached.
int optimal_plan_length(const Building& b, const std::vector<Goal>& goals);

/// Empty when every goal's rooms can be reached from the agent's room, else which cannot.
std::string unreachable(const Building& b, const std::vector<Goal>& goals);

/// The symbolic backend alone: the building and goals compiled to PDDL (the domain is
/// examples/domains/building.pddl's, built in), grounded and searched by the shared core.
PlanResult plan_symbolic(const Building& b, const std::vector<Goal>& goals, double time_limit_s, double improve_s = 0.05);
/// The PDDL domain and problem the symbolic backend solves (for `sgflow plan` and inspection).
std::string pddl_domain();
std::string pddl_problem(const Building& b, const std::vector<Goal>& goals);

/// The LLM backend's prompts and reply parser.
std::string llm_system_prompt();
std::string llm_user_prompt(const Building& b, const std::string& instruction);
/// A JSON list of "action(argument)" strings, possibly inside a ```json fence; nullopt with `error`.
std::optional<std::vector<Step>> parse_llm_plan(const std::string& reply, std::string& error);

}  // namespace sgflow::building
