// E-RGCN (paper 000, Sec. III-E/F): link prediction between same-class nodes of the redundant scene
// graph G+ (two track ids of one physical object), in C++ with Eigen, forward and backward by hand.
//
//   x_i   = [id, class, t_start, t_end, p_x, p_y, p_z, t_end - t_start] (normalised per graph)   f_i
//   h^0   = ReLU(x W_in + b_in)                      the MLP input encoder (or h^0 = x without it)
//   g_k   : sorted(U_i {t_start^i, t_end^i}) = (t_1 .. t_K+1); node i in g_k iff t_start^i <= t_k and
//           t_end^i >= t_k+1; its edges: the 2DSGG triplets among its nodes seen in [t_k, t_k+1]  (eq. 3)
//   h^l+1_i,g_k = act(sum_r sum_{j in N_r^i} W_r h^l_j / c_i,r + W_0 h^l_i + b)                (eq. 2, 4)
//           W_r = sum_b a_rb V_b (basis decomposition); R = on, next_to, in, under and their inverses
//   alpha^k = softmax_k(t_k+1 - t_k); h^l+1_i = sum_k alpha^k h^l+1_i,g_k                         (eq. 5, 6)
//   D(s, o) = e_s^T M e_o, M full                                                              (eq. 7)
//           [+ w . (d/0.1, (d/0.1)^2) + b with pair_distance: d = |p_s - p_o| in metres; not in the
//            paper, the diagnostic of issue 18 item 3: the bilinear decoder of absolute positions
//            cannot form their distance, which the rule baseline decides by]
//   L = lambda * BCE + (1 - lambda) * mean_{positives} |sigma(D(s,o)) - sigma(D(o,s))|           (eq. 8-10)
//
// Two layers (ReLU, then linear: the embedding e). Where the paper's eq. 6 sums over all K sub-graphs,
// a node takes the sub-graphs it belongs to, their alphas renormalised; a node in none (seen in one frame
// only) keeps its self-connection alone. Without sub-graphs ("RGCN" rows of Table II) the whole graph is
// one sub-graph.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sgflow::ergcn {

inline constexpr int kInput = 8;
inline constexpr int kBaseRelations = 4;  // on, next_to, in, under
inline constexpr int kRelations = 8;      // and their inverses
int relation_index(const std::string& name);  // 0..3, or -1

struct Node {
  unsigned id = 0;
  std::string class_name;
  double t_start = 0, t_end = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::string truth;  // evaluation only
  std::vector<std::string> attributes;  // states its observations showed (an open door), sorted
};

struct Edge {
  unsigned subject = 0, object = 0;  // track ids
  int relation = 0;                  // 0..3
  double t = 0;                      // when it was observed (s)
  double confidence = 1;
};

struct Pair {
  unsigned s = 0, o = 0;  // track ids, same class
  int y = 0;              // 1: the same object
};

/// One redundant scene graph G+ (one capture sweep) with its candidate pairs.
struct Graph {
  std::string source;  // where it came from (scene, episode, step)
  std::vector<Node> nodes;
  std::vector<Edge> edges;
  std::vector<Pair> pairs;
};

/// Candidate pairs: same class, different ids, each unordered pair once (lower id first); labelled when
/// both nodes name their simulator instance.
std::vector<Pair> candidate_pairs(const std::vector<Node>& nodes);

struct Config {
  bool mlp = true;
  int hidden = 128;       // MLP width = embedding width (without MLP: kInput)
  bool subgraphs = true;  // SG
  bool l1 = true;         // L1 symmetry loss
  bool augment = true;    // DA: swapped copies of the training pairs
  int bases = 2;
  double lambda = 0.8;
  double learning_rate = 0.005;
  int epochs = 150;
  std::uint64_t seed = 1;
  bool pair_distance = false;  // the decoder also sees the pair's distance (not in the paper; see above)
  [[nodiscard]] int dim() const { return mlp ? hidden : kInput; }
};

/// A graph prepared for the network: features, sub-graphs with their edges and weights.
struct Prepared {
  struct Link {
    int i, j;  // message from node j to node i
    double w;  // 1 / c_i,r
  };
  struct SubGraph {
    std::vector<int> members;              // ascending node indices
    std::vector<double> alpha;             // each member's weight for this sub-graph (renormalised alpha^k)
    std::vector<std::vector<Link>> links;  // per relation
  };
  Eigen::MatrixXd x;                                        // N x kInput
  std::vector<SubGraph> subs;
  std::vector<std::vector<std::pair<int, double>>> member;  // per node: (sub-graph, alpha renormalised); empty without members
  std::vector<int> index_of_pair_s, index_of_pair_o;        // node indices of the graph's pairs
  // What inference needs instead of the member lists: node i is in the sub-graphs [covered[i].first,
  // covered[i].second); sub-graph k's weight exp(duration_k - max duration); alpha_k(i) = weight[k] / norm[i].
  std::vector<std::pair<std::size_t, std::size_t>> covered;
  std::vector<double> span_weight, norm;
  bool members = true;  // subs[k].members, subs[k].alpha and member are filled
};

/// Builds the features and sub-graphs. `classes` is the model's class vocabulary (unknown classes take
/// index classes.size()). Throws std::invalid_argument for a pair or edge naming an id that is not a node.
/// With `members` false the per-sub-graph member lists (which training and the reference path need; their
/// size is the sum of the sub-graph sizes) are left out: Model::embed needs only the links and `covered`.
Prepared prepare(const Graph& g, const std::vector<std::string>& classes, bool subgraphs, bool members = true);

/// The parameters as named matrices (order fixed by the configuration).
struct Parameters {
  std::vector<std::string> names;
  std::vector<Eigen::MatrixXd> values;
  Eigen::MatrixXd& operator[](const std::string& name);
  [[nodiscard]] const Eigen::MatrixXd& operator[](const std::string& name) const;
};

class Model {
 public:
  Model(Config config, std::vector<std::string> classes);
  [[nodiscard]] const Config& config() const { return config_; }
  [[nodiscard]] const std::vector<std::string>& classes() const { return classes_; }
  Parameters& parameters() { return params_; }
  [[nodiscard]] const Parameters& parameters() const { return params_; }

  /// Node embeddings e (N x dim).
  [[nodiscard]] Eigen::MatrixXd embed(const Prepared& p) const;
  /// The same through the per-sub-graph loop that training runs (the baseline embed() is checked and
  /// timed against).
  [[nodiscard]] Eigen::MatrixXd embed_reference(const Prepared& p) const;
  /// sigma(D(s, o)) for node indices. `p` is the prepared graph e was embedded from; a model with
  /// pair_distance needs it (std::invalid_argument without it).
  [[nodiscard]] double probability(const Eigen::MatrixXd& e, int s, int o, const Prepared* p = nullptr) const;
  /// sigma(D(s_k, o_k)) for every pair k at once: e M is formed once (N x dim x dim), then each pair is a
  /// dot product, instead of one dim x dim product per pair.
  [[nodiscard]] std::vector<double> probabilities(const Eigen::MatrixXd& e, const std::vector<int>& s, const std::vector<int>& o,
                                                  const Prepared* p = nullptr) const;

  /// The loss over the graph's pairs (with swapped copies when augment) and, when `grad` is given, its
  /// gradient added into `grad` scaled by `weight`.
  double loss(const Prepared& p, const std::vector<int>& pair_s, const std::vector<int>& pair_o, const std::vector<int>& y,
              std::vector<Eigen::MatrixXd>* grad, double weight = 1.0) const;

  /// Floating-point operations of one forward pass over a prepared graph (for Fig. 5).
  [[nodiscard]] double flops(const Prepared& p) const;

  /// The versioned text format (see README): header, configuration, classes, matrices.
  void save(const std::string& path) const;
  static Model load(const std::string& path);

 private:
  // The pair_distance term of D(s, o) (0 without it) and its features.
  [[nodiscard]] double pair_term(const Prepared* p, int s, int o) const;
  Config config_;
  std::vector<std::string> classes_;
  Parameters params_;
};

struct TrainReport {
  std::vector<double> loss_per_epoch;
  double seconds = 0;
};

/// Full-batch Adam over the training graphs' labelled pairs. `stop`, when given, is asked after every
/// epoch: true ends the training there (the model is the one after the epochs in loss_per_epoch).
TrainReport train(Model& model, const std::vector<Prepared>& graphs, const std::vector<std::vector<int>>& s,
                  const std::vector<std::vector<int>>& o, const std::vector<std::vector<int>>& y, bool progress = false,
                  const std::function<bool()>& stop = {});

/// The class vocabulary of a dataset, sorted.
std::vector<std::string> class_vocabulary(const std::vector<Graph>& graphs);

/// Reads / writes the dataset format of `sgflow dataset ergcn` (JSON lines, one graph per line).
std::vector<Graph> read_dataset(const std::string& path);
void write_graph_line(std::ostream& out, const Graph& g);

}  // namespace sgflow::ergcn
