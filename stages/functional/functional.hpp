// Unified spatial-functional scene graphs (paper 002, MomaGraph): object and part-level nodes (handle,
// knob, button), spatial edges (left, right, front, back, higher, lower, near, far, touching) and
// functional edges (open_or_close, adjust, control, activate, power_by, pair_with) in one graph, edges
// directed from the triggering node to the affected one; one-to-many functional hypotheses ("one of
// these knobs adjusts this burner") pruned by the state-aware update U(G, a, s') from observed state
// changes; a kitchen world whose hidden wiring makes them ambiguous; a graph-then-plan planner that
// treats functional edges as prerequisites (plug in before switching on) and resolves ambiguity in as
// few interactions as the observations allow; and the paper's graph alignment scores.
#pragma once

#include <sgflow/messages.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace sgflow::functional {

const std::vector<std::string>& spatial_relations();     // left, right, front, back, higher, lower, near, far, touching
const std::vector<std::string>& functional_relations();  // open_or_close, adjust, control, activate, power_by, pair_with

struct Node {
  std::string id;
  std::string cls;     // burner, knob, lamp, plug, socket, tv, remote, fridge, handle, microwave, button, ...
  std::string parent;  // part-level nodes: the object they belong to ("" for objects)
  double x = 0, y = 0, z = 0;  // m; y grows away from the robot (front = smaller y)
};

struct Edge {
  std::string from, relation, to;  // from triggers / is located relative to `to`
  bool operator==(const Edge&) const = default;
  auto operator<=>(const Edge&) const = default;
};

/// One-to-many: `to` is affected (relation) by exactly one of `candidates`. Hypotheses of one `group`
/// are a bijection (the knobs of one stove: each knob adjusts one burner).
struct Hypothesis {
  std::string relation;
  std::string to;
  std::vector<std::string> candidates;
  std::string group;
};

struct Graph {
  std::vector<Node> nodes;
  std::vector<Edge> spatial;
  std::vector<Edge> functional;          // confirmed
  std::vector<Hypothesis> hypotheses;    // open (more than one candidate)
  [[nodiscard]] const Node* node(const std::string& id) const;
  [[nodiscard]] const Hypothesis* hypothesis(const std::string& relation, const std::string& to) const;
  /// The confirmed source of (relation, to), or "" when there is none or it is still ambiguous.
  [[nodiscard]] std::string source(const std::string& relation, const std::string& to) const;
};
std::string to_json(const Graph& g);
Graph graph_from_json(const std::string& text, const std::string& source);  // throws std::runtime_error
/// The graph as it travels on an edge (msg::FunctionalGraph: its JSON form and counts).
msg::FunctionalGraph graph_message(const Graph& g);

/// Spatial edges from node positions: directional relations between nodes of one class aligned on an
/// axis (left/right in a row, front/back in a column, higher/lower in a stack), and near (< 0.6 m),
/// touching (< 0.05 m) and far (> 2 m) between objects and parts of different objects.
std::vector<Edge> spatial_edges(const std::vector<Node>& nodes);

// ---------------------------------------------------------------------------------------------------
// The kitchen.

struct KitchenOptions {
  std::uint64_t seed = 1;
  int burners = 4;      // on a stove, in a grid two deep; as many knobs in a row in front
  int plugs = 3;        // loose plugs by the socket strip; one is the lamp's
  int remotes = 3;      // one controls the TV
  double p_unplugged = 0.5;  // the TV and the microwave start unplugged with this probability
  std::string broken;        // a burner that never lights (its observations contradict the graph)
};

/// The simulated kitchen: what the robot can do (steps), what it sees (state), and the hidden wiring
/// that makes the perceived graph ambiguous.
class Kitchen {
 public:
  explicit Kitchen(const KitchenOptions& o);
  /// The graph a perception front end would give: nodes, spatial edges, unambiguous functional edges,
  /// and a hypothesis for every ambiguous mapping.
  [[nodiscard]] Graph perceived() const;
  /// The true task graph of a goal node (for the alignment scores): the node, the true sources of the
  /// functional edges into it, and those edges.
  [[nodiscard]] Graph truth(const std::string& goal_node) const;
  /// Executes a step: "turn_on(knob_2)", "turn_off(knob_2)", "plug_in(plug_1)", "unplug(plug_1)",
  /// "press(button_3)", "press(remote_2)", "pull(handle_1)"; "" when done, else why not.
  std::string step(const std::string& s);
  /// The observable state: "burner_1" -> "on"/"off", "lamp_1" -> "on"/"off", "fridge_1" -> "open"/"closed", ...
  [[nodiscard]] std::map<std::string, std::string> state() const;
  [[nodiscard]] const KitchenOptions& options() const { return o_; }
  /// Test access to the wiring.
  [[nodiscard]] std::string knob_of(const std::string& burner) const;
  [[nodiscard]] const std::string& lamp_plug() const { return lamp_plug_; }
  [[nodiscard]] const std::string& tv_remote() const { return tv_remote_; }

 private:
  KitchenOptions o_;
  std::vector<Node> nodes_;
  std::map<std::string, std::string> knob_burner_;  // truth
  std::string lamp_plug_, tv_remote_;
  std::set<std::string> knobs_on_, plugged_;
  bool lamp_switch_ = false, tv_on_ = false, fridge_open_ = false, microwave_open_ = false, microwave_running_ = false;
};

// ---------------------------------------------------------------------------------------------------
// The state-aware update.

/// A test: the steps done, and the states observed before and after.
struct Observation {
  std::vector<std::string> steps;
  std::map<std::string, std::string> before, after;
};
/// U(G, a, s'): prunes the hypotheses inconsistent with the observed changes, confirms singletons as
/// functional edges and propagates one-to-one groups. Returns "" or why the observation contradicts the
/// graph (a hypothesis left without candidates, a change nothing in the test can explain); the graph is
/// then left unchanged.
std::string update(Graph& g, const Observation& obs);

// ---------------------------------------------------------------------------------------------------
// Alignment (paper 002's reward terms, as scores in [0, 1]).

struct Alignment {
  double nodes = 0;   // IoU of the node sets
  double edges = 0;   // mean over truth edges of the best similarity to a predicted edge
  double action = 0;  // 1 when the final action (operation and object) matches
};
/// S_edge(e, f) = (I[from] + I[relation] + I[to]) / 3.
double edge_similarity(const Edge& e, const Edge& f);
Alignment align(const Graph& predicted, const Graph& truth, const std::string& predicted_action, const std::string& true_action);

// ---------------------------------------------------------------------------------------------------
// Graph-then-plan.

enum class Knowledge { kUnified, kSpatialOnly, kFunctionalOnly };
enum class Probe { kHalving, kOneAtATime };

struct Ambiguity {
  std::string what;      // "burner_3 adjust"
  int hypotheses = 0;    // candidates at the start
  int interactions = 0;  // tests needed
};

struct Episode {
  bool success = false;
  std::string status;                 // "ok" or why not
  bool understood = true;             // false: the instruction could not be grounded in the graph
  std::vector<std::string> steps;     // every step done, tests included
  std::vector<std::string> plan;      // the final plan's steps
  bool needed_prerequisite = false;   // the plan included a functional prerequisite (plug in, close the door)
  std::vector<Ambiguity> ambiguities;
  Graph task_graph;                   // G_T after the updates
  Graph task_graph_before;            // G_T as first predicted
  std::vector<std::string> plan_before;  // the plan G_T gave before any test (unresolved edges: their first hypothesis)
  Alignment before, after;            // G_T and the plan against the true task graph and plan, before and after the updates
};

/// Runs an instruction in the kitchen: ground it over the graph (spatial references such as "the front
/// left burner"), build the task graph, resolve the ambiguity on the functional edges it needs by tests
/// and updates, then plan with functional edges as prerequisites and execute; success = the goal holds
/// and nothing else the tests changed is left changed.
/// With `graph`, planning starts from it (when not empty) and leaves the updated graph there: what one
/// episode learns about the wiring serves the next.
Episode run(Kitchen& k, const std::string& instruction, Knowledge knowledge = Knowledge::kUnified, Probe probe = Probe::kHalving, Graph* graph = nullptr);

/// The goal of an instruction ("turn on the front left burner", "turn on burner_3", "turn on the lamp",
/// "turn on the tv", "open the fridge", "start the microwave"): the node and the state it must reach.
struct Goal {
  std::string node, state;
};
std::optional<Goal> ground(const Graph& g, const std::string& instruction, Knowledge knowledge, std::string& error);

}  // namespace sgflow::functional
