// The unified scene graph G* (paper 000, Sec. III-E): track ids that E-RGCN links are merged into one
// node (union of observation intervals, averaged positions), relations are remapped and deduplicated,
// and the merge map is kept for explanations.
#pragma once

#include "ergcn.hpp"

#include <sgflow/msg/perception.hpp>
#include <sgflow/msg/scene_graph.hpp>

#include <map>
#include <string>
#include <limits>
#include <vector>

namespace sgflow::ergcn {

/// The redundant graph G+ of one sweep: every track of its last Tracks message as a node, every triplet
/// of its local scene graphs ("class#id") as an edge at its frame's time. Triplets that name a track the
/// tracks do not list are left out (counted in `unknown`).
Graph redundant_graph(const msg::Tracks& last, const std::vector<msg::LocalSceneGraph>& frames, const std::vector<double>& frame_times,
                      int* unknown = nullptr);

/// Probabilities of the graph's candidate pairs (same class, different ids) under the model.
std::vector<double> link_probabilities(const Model& model, const Graph& g);

/// G*: pairs with probability > threshold are merged (transitively). Nodes are named class_k in the order
/// of their smallest track id; per ordered pair of nodes the relation observed in most frames is kept.
/// `max_distance` (metres) is a physical guard on the transitive merges: two groups are joined only when
/// every pair of their members lies within it (complete linkage), so a chain of likely pairs cannot
/// fuse two distant objects of one class into one node.
/// `class_max_distance` tightens that guard per class (metres, by class name; classes not in it keep
/// max_distance): the stage sets it to a multiple of each class's catalogue size, so two kiwis side by
/// side in one bowl stay two objects while the pieces of one bowl still merge.
msg::UnifiedSceneGraph unify(const Graph& g, const std::vector<double>& probabilities, double threshold,
                             double max_distance = std::numeric_limits<double>::infinity(),
                             const std::map<std::string, double>& class_max_distance = {});

/// The largest horizontal size (metres) of each class of a palette file's `classes:` list (`size: [x, y,
/// z]`; classes without one are left out). Throws std::runtime_error naming the file and line of a
/// malformed entry, or when no class has a size.
std::map<std::string, double> catalogue_sizes(const std::string& palette_file);

}  // namespace sgflow::ergcn
