// The world of paper 002 (MomaGraph): unified spatial-functional scene graphs (object and part-level
// nodes such as handle, knob, button, cord; spatial edges left, right, front, back, higher, lower, near,
// far, touching; functional edges open_or_close, adjust, control, activate, power_by, pair_with, directed
// from the triggering node to the affected one), one-to-many functional hypotheses ("one of these knobs
// adjusts this burner") pruned by the state-aware update U(G, a, s'), the simulated kitchen whose hidden
// wiring makes them ambiguous, and the paper's graph alignment scores. The language front end is
// language.hpp, the planner planner.hpp, the judge judge.hpp (which includes none of them).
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
  std::string label;   // what tells objects of one class apart in words ("desk" for the desk lamp), or ""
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
  int plugs = 4;        // loose plugs by the socket strip (at least 2): one is the desk lamp's, one the floor lamp's
  int remotes = 2;      // one controls the TV
  double p_on = 0.5;    // each switch, plug, door starts on / in / open with this probability (knobs: a third of it)
  bool distractors = true;   // a cup, a chair and a plant: objects with no functional edge
  std::string broken;        // a burner that never lights (its observations contradict the graph)
};

/// The simulated kitchen: what the robot can do (steps), what it sees (state), and the hidden wiring
/// that makes the perceived graph ambiguous. Three lamps (desk, floor: each powered by one of the loose
/// plugs; wall: its cord is cut, so it has no power source), a TV powered by its plug and controlled by
/// one of the remotes, a fridge, a microwave (plug, door, start/stop button), a stove.
class Kitchen {
 public:
  explicit Kitchen(const KitchenOptions& o);
  /// The graph a perception front end would give: nodes, spatial edges, unambiguous functional edges,
  /// and a hypothesis for every ambiguous mapping.
  [[nodiscard]] Graph perceived() const;
  /// The true task graph of a goal node (for the alignment scores).
  [[nodiscard]] Graph truth(const std::string& goal_node) const;
  /// Executes a step: "turn_on(knob_2)", "turn_off(knob_2)", "plug_in(plug_1)", "unplug(plug_1)",
  /// "press(button_3)", "press(remote_2)", "pull(handle_1)"; "" when done, else why not.
  std::string step(const std::string& s);
  /// The observable state, "node.attribute" -> value: burner_1.power on/off, knob_1.switch on/off,
  /// lamp_1.switch and lamp_1.power on/off, plug_1.plugged plugged/unplugged, tv_1.switch and tv_1.power,
  /// fridge_1.door open/closed, microwave_1.door open/closed, microwave_1.running on/off, and where the
  /// world put each burner, burner_1.place front_left / back_middle / ... (row, then column).
  [[nodiscard]] std::map<std::string, std::string> state() const;
  [[nodiscard]] const KitchenOptions& options() const { return o_; }
  /// Test access to the wiring.
  [[nodiscard]] std::string knob_of(const std::string& burner) const;
  [[nodiscard]] std::string lamp_plug(const std::string& lamp) const;  // "" for the wall lamp
  [[nodiscard]] const std::string& tv_remote() const { return tv_remote_; }

 private:
  KitchenOptions o_;
  std::vector<Node> nodes_;
  std::map<std::string, std::string> knob_burner_, lamp_plug_, place_;  // truth; place_: burner -> front_left, back_right, ...
  std::string tv_remote_;
  std::set<std::string> knobs_on_, plugged_, switched_;  // switched_: lamps and the TV
  bool fridge_open_ = false, microwave_open_ = false, microwave_running_ = false;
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
/// The update from a state alone (no steps): a lit lamp's plug is in, a switched-on dark lamp's plug is
/// out, a burner burns exactly while its knob is on. "" or why the state contradicts the graph.
std::string prune_by_state(Graph& g, const std::map<std::string, std::string>& state);

// ---------------------------------------------------------------------------------------------------
// Alignment (paper 002's reward terms, as scores in [0, 1]).

struct Alignment {
  double nodes = 0;   // IoU of the node sets
  double edges = 0;   // mean over truth edges of the best similarity to a predicted edge
  double action = 0;  // 1 when the final action (operation and object) matches
};
/// G_T: the goal nodes, every node with a functional edge or a hypothesis into one of them, and those
/// edges (a hypothesis counts as an edge from each of its candidates).
Graph task_graph(const Graph& g, const std::set<std::string>& goal_nodes);
/// S_edge(e, f) = (I[from] + I[relation] + I[to]) / 3.
double edge_similarity(const Edge& e, const Edge& f);
Alignment align(const Graph& predicted, const Graph& truth, const std::string& predicted_action, const std::string& true_action);

}  // namespace sgflow::functional

