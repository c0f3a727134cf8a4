// Atomic-action task replanning over a digital twin's semantic network (paper 003, Alita): the network
// of attribute triplets <cup, stiffness, 200 N/m> and relation triplets <banana, in, bowl>, atomic
// actions <operation, object> with the operations approach, grasp, move_together, place, pour_into,
// push, stir and hold, the sorting, pour and wash tasks of the paper's Table II (and the two tasks of its
// Table IV), a tabletop simulator that executes atomic actions, a dataset generator with the paper's
// interference cases (scene changes and task switches mid-sequence), and the planner backend: a generic
// decomposition of the instruction over the network, which replans from whatever state the network
// shows (the completed actions are in it: what the gripper holds, where it moved).
#pragma once

#include <sgflow/messages.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace sgflow::atomic {

struct Triplet {
  std::string subject, predicate, object;  // <cup, stiffness, 200 N/m> or <banana, in, bowl>
  bool operator==(const Triplet&) const = default;
};

/// The semantic layer of the twin: attribute triplets (class, color, stiffness, x, content, clean) and
/// relation triplets (on, in, in_front_of; and the gripper's: <gripper, holding, X>, <gripper, at, Y>,
/// <gripper, near, X>).
struct SemanticNetwork {
  std::vector<Triplet> attributes;
  std::vector<Triplet> relations;
  [[nodiscard]] std::string attribute(const std::string& entity, const std::string& property) const;  // "" when absent
  [[nodiscard]] std::vector<std::string> subjects(const std::string& predicate, const std::string& object) const;
  [[nodiscard]] std::string object_of(const std::string& subject, const std::string& predicate) const;  // "" when absent
  [[nodiscard]] std::vector<std::string> entities() const;  // every entity with a class attribute
};
std::string to_json(const SemanticNetwork& n);
/// {"attributes": [[e, p, v], ...], "relations": [[s, r, o], ...]}; throws std::runtime_error naming `source`.
SemanticNetwork network_from_json(const std::string& text, const std::string& source);
/// The network as it travels on an edge (msg::SemanticNetwork: its JSON form and counts).
msg::SemanticNetwork network_message(const SemanticNetwork& n);

struct Action {
  std::string operation;  // approach, grasp, move_together, place, pour_into, push, stir, hold
  std::string object;
  bool operator==(const Action&) const = default;
};
std::string text(const Action& a);                 // "<approach, kettle>"
std::string text(const std::vector<Action>& seq);  // "<approach, kettle>, <grasp, kettle>, ..."
const std::vector<std::string>& operations();

// ---------------------------------------------------------------------------------------------------
// The simulated tabletop.

/// The catalogue's classes that things go into, the fruits, and the surfaces things stand on.
extern const std::set<std::string> kContainers;
extern const std::set<std::string> kFruits;
extern const std::set<std::string> kSurfaces;
/// container, fruit, surface, lid or tool.
std::string category(const std::string& id);

struct Thing {
  std::string id;          // also its class: one object per class, as in the paper's scenes
  std::string color;
  double x = 0;            // left to right on the table, m
  double stiffness = 0;    // N/m
  bool container = false;  // bowl, cup, kettle: things go in; water can be poured in
  std::string content;     // "water" or ""
  bool clean = false;
};

struct Scene {
  std::vector<Thing> things;                   // without the fixed table and basin
  std::map<std::string, std::string> support;  // what each thing stands on or is in: table, plate, bowl, kettle (a lid)
  std::set<std::pair<std::string, std::string>> in_front;  // (obstacle, target): approach target only after push(obstacle)
  std::string holding, near, at;               // the gripper: held object, approached object, where it moved to

  [[nodiscard]] const Thing* thing(const std::string& id) const;
  Thing* thing(const std::string& id);
  [[nodiscard]] bool exists(const std::string& id) const;  // a thing, the table or the basin
  [[nodiscard]] std::vector<std::string> inside(const std::string& container) const;  // things in or on it, by x
};

/// The network the twin shows for a scene.
SemanticNetwork network_of(const Scene& s);

/// The scene a network describes (the planner's model of the twin); throws std::runtime_error on an
/// attribute that is not a number.
Scene scene_of(const SemanticNetwork& n);
/// Applies one atomic action: "" when it was feasible, else why not. Pouring into the basin empties the
/// held container.
std::string apply(Scene& s, const Action& a);
/// The fruits of the scene (or its green ones) from left to right.
std::vector<std::string> fruits_by_x(const Scene& s, bool green_only);

// ---------------------------------------------------------------------------------------------------
// Tasks, and the language front end that reads them (language.cpp).

enum class TaskKind {
  kOrganize,  // every fruit (but `except`) onto `target` (the plate unless named)
  kPut,       // `object` onto or into `target`
  kGetWater,  // water into the cup
  kPour,      // water from `object` ("": a container with water) into `target`
  kWash,      // `object`, or every (green) fruit but `except`
  kEmpty,     // the water of `object` into the basin
  kKeepOff,   // `object` not on or in `target` (taken to the table if it is there)
  kNothing,   // a negated request on its own: nothing to do
};
struct Task {
  TaskKind kind = TaskKind::kPut;
  std::string object;
  std::string target;
  bool green_fruits = false;     // wash: the green fruits
  bool all_fruits = false;       // wash: every fruit
  std::set<std::string> except;  // organize, wash the fruits: left as they are
  std::string color;             // organize, wash the fruits: only the fruits of this colour ("" any)
  bool operator==(const Task&) const = default;
};
/// The language front end: an instruction into the tasks it asks for, in order. Reads synonyms (mug,
/// dish, desk, sink, place/set/move, rinse/scrub, tidy/organize/clear), negation and opposites (take
/// off/out of, keep off, do not put, empty vs fill, "should not be dirty"), state sentences ("the cup
/// should be full"), exclusions ("every fruit but the lime", "leave the apple where it is"), several
/// objects and several clauses ("and", "then", "it", "them"). nullopt with `error` naming the words it
/// cannot read, or the clause it cannot make into a task.
std::optional<std::vector<Task>> read_instruction(const std::string& instruction, std::string& error);
/// The one task of an instruction (nullopt with `error` when it is unreadable or asks for several).
std::optional<Task> parse_task(const std::string& instruction, std::string& error);
/// The template grammar of the first version (organize the desktop; put X onto/into Y; get a cup of
/// water; pour water [from X] into Y; wash X; wash the green fruits), kept as the instruction set's
/// baseline.
std::optional<Task> parse_template(const std::string& instruction, std::string& error);

/// Empty when the task's goal holds in `s` (and the hand is empty), else what does not.
std::string goal_unmet(const Scene& s, const Task& t);
std::string goal_unmet(const Scene& s, const std::vector<Task>& tasks);
/// Executes `actions` from `s` in the simulator: true when every one is feasible and the instruction's
/// goal holds at the end.
bool reaches_goal(const Scene& s, const std::string& instruction, const std::vector<Action>& actions);

// ---------------------------------------------------------------------------------------------------
// The planner backend.

struct AtomicPlan {
  bool ok = false;
  std::vector<Action> actions;
  std::string status;  // "ok" or why there is no plan
  bool bad_input = false;  // the instruction or the network could not be read (else: the task cannot be done here)
  double us = 0;       // inference time
};
/// The remaining atomic actions for the instruction from the state the network shows (planner.cpp).
AtomicPlan plan(const SemanticNetwork& n, const std::string& instruction);
/// The same for tasks already read (by read_instruction or another front end).
AtomicPlan plan_tasks(const SemanticNetwork& n, const std::vector<Task>& tasks);

// ---------------------------------------------------------------------------------------------------
// The dataset.

struct Sample {
  int task = 1;                  // 1-8: the paper's task numbers
  std::string instruction;
  Scene scene;                   // the state planned from
  std::vector<Action> expected;  // the annotation
  std::string interference;      // "" or what changed mid-sequence before this state
};
/// The paper's tasks: #1 organize the desktop, #2 get a cup of water, #3 wash the bowl, #4 put banana
/// onto plate, #5 pour water from cup into bowl, #6 wash the green fruits; the unseen #7 put orange into
/// bowl and #8 pour water into kettle.
const std::map<int, std::string>& task_instructions();
/// `count` samples of task `task` on random scenes; with `interference`, each sample is taken mid-
/// sequence after one of the interference cases (an object dropped into the target, a lid put on it, an
/// obstacle in front of the next object, a new object to sort, a task switch).
std::vector<Sample> generate_samples(int task, int count, std::uint64_t seed, bool interference);
/// The annotation protocol (per task, written from the tasks' definitions): what an annotator writes
/// for the instruction from a state.
std::vector<Action> annotate(const Scene& s, int task);

}  // namespace sgflow::atomic
