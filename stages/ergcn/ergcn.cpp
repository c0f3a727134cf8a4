#include "ergcn.hpp"

#include <nlohmann/json.hpp>

#include <cblas.h>

#include <Eigen/Dense>

#include <algorithm>
#include <mutex>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace sgflow::ergcn {

namespace {

constexpr const char* kRelationNames[kBaseRelations] = {"on", "next_to", "in", "under"};
constexpr const char* kFormat = "sgflow-ergcn";
constexpr int kVersion = 1;

double sigmoid(double x) { return x >= 0 ? 1.0 / (1.0 + std::exp(-x)) : std::exp(x) / (1.0 + std::exp(x)); }

Eigen::MatrixXd relu(const Eigen::MatrixXd& m) { return m.cwiseMax(0.0); }

// a * b (or a * b^T) through OpenBLAS, for inference: its kernels are chosen for the CPU at run time
// (AVX2/FMA where there is one), about 3x Eigen's in this build, which targets generic x86-64. One
// thread: the scheduler owns the cores. Training and the reference path keep Eigen's products.
Eigen::MatrixXd gemm(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, bool transpose_b = false) {
  static std::once_flag once;
  std::call_once(once, [] { openblas_set_num_threads(1); });
  const long k = a.cols(), m = a.rows(), n = transpose_b ? b.rows() : b.cols();
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(m, n);
  if (m == 0 || n == 0 || k == 0) return c;
  if ((transpose_b ? b.cols() : b.rows()) != k) throw std::logic_error("ergcn: inner dimensions of a product differ");
  cblas_dgemm(CblasColMajor, CblasNoTrans, transpose_b ? CblasTrans : CblasNoTrans, static_cast<blasint>(m), static_cast<blasint>(n), static_cast<blasint>(k), 1.0,
              a.data(), static_cast<blasint>(m), b.data(), static_cast<blasint>(b.rows()), 0.0, c.data(), static_cast<blasint>(m));
  return c;
}

}  // namespace

int relation_index(const std::string& name) {
  for (int k = 0; k < kBaseRelations; ++k) {
    if (name == kRelationNames[k]) return k;
  }
  return -1;
}

std::vector<Pair> candidate_pairs(const std::vector<Node>& nodes) {
  std::vector<Pair> out;
  for (std::size_t a = 0; a < nodes.size(); ++a) {
    for (std::size_t b = a + 1; b < nodes.size(); ++b) {
      if (nodes[a].class_name != nodes[b].class_name || nodes[a].id == nodes[b].id) continue;
      Pair p;
      p.s = std::min(nodes[a].id, nodes[b].id);
      p.o = std::max(nodes[a].id, nodes[b].id);
      p.y = !nodes[a].truth.empty() && nodes[a].truth == nodes[b].truth ? 1 : 0;
      out.push_back(p);
    }
  }
  return out;
}

// ---- preparation -----------------------------------------------------------------------------------

Prepared prepare(const Graph& g, const std::vector<std::string>& classes, bool subgraphs, bool members) {
  Prepared p;
  p.members = members;
  const int n = static_cast<int>(g.nodes.size());
  std::map<unsigned, int> index;
  for (int i = 0; i < n; ++i) {
    if (!index.emplace(g.nodes[static_cast<std::size_t>(i)].id, i).second) {
      throw std::invalid_argument(g.source + ": node id " + std::to_string(g.nodes[static_cast<std::size_t>(i)].id) + " appears twice");
    }
  }
  double t0 = 1e300, t1 = -1e300;
  unsigned max_id = 1;
  for (const auto& nd : g.nodes) {
    t0 = std::min(t0, nd.t_start);
    t1 = std::max(t1, nd.t_end);
    max_id = std::max(max_id, nd.id);
  }
  const double span = n > 0 && t1 > t0 ? t1 - t0 : 1.0;
  p.x.resize(n, kInput);
  for (int i = 0; i < n; ++i) {
    const Node& nd = g.nodes[static_cast<std::size_t>(i)];
    const auto it = std::lower_bound(classes.begin(), classes.end(), nd.class_name);
    const double cls = (it != classes.end() && *it == nd.class_name) ? static_cast<double>(it - classes.begin()) : static_cast<double>(classes.size());
    p.x.row(i) << static_cast<double>(nd.id) / max_id, cls / std::max<std::size_t>(1, classes.size()), (nd.t_start - t0) / span,
        (nd.t_end - t0) / span, nd.position.x(), nd.position.y(), nd.position.z(), (nd.t_end - nd.t_start) / span;
  }

  // Sub-graph intervals (eq. 3) or the whole graph.
  std::vector<std::pair<double, double>> spans;
  std::vector<double> ends;  // the distinct interval end points, ascending: span k is [ends[k], ends[k+1]]
  if (subgraphs) {
    std::set<double> points;
    for (const auto& nd : g.nodes) {
      points.insert(nd.t_start);
      points.insert(nd.t_end);
    }
    ends.assign(points.begin(), points.end());
    for (std::size_t k = 0; k + 1 < ends.size(); ++k) spans.emplace_back(ends[k], ends[k + 1]);
  }
  // A node is in span k when t_start <= ends[k] and t_end >= ends[k+1]: the spans [first_span, end_span).
  std::vector<std::pair<std::size_t, std::size_t>> covered(static_cast<std::size_t>(n), {0, 0});
  std::vector<double> durations;
  if (spans.empty()) {
    Prepared::SubGraph all;
    for (int i = 0; i < n; ++i) {
      all.members.push_back(i);
      covered[static_cast<std::size_t>(i)] = {0, 1};
    }
    all.links.resize(kRelations);
    p.subs.push_back(std::move(all));
    durations.push_back(0.0);
    spans.emplace_back(-1e300, 1e300);
  } else {
    p.subs.resize(spans.size());
    for (std::size_t k = 0; k < spans.size(); ++k) {
      p.subs[k].links.resize(kRelations);
      durations.push_back(spans[k].second - spans[k].first);
    }
    for (int i = 0; i < n; ++i) {
      const Node& nd = g.nodes[static_cast<std::size_t>(i)];
      const auto first = static_cast<std::size_t>(std::lower_bound(ends.begin(), ends.end(), nd.t_start) - ends.begin());
      const auto end = static_cast<std::size_t>(std::lower_bound(ends.begin(), ends.end(), nd.t_end) - ends.begin());
      covered[static_cast<std::size_t>(i)] = {first, std::max(first, end)};
      if (members) {
        for (std::size_t k = first; k < end; ++k) p.subs[k].members.push_back(i);  // ascending: i grows
      }
    }
  }
  // Edges: into every sub-graph whose interval holds the observation and both nodes; forward relation r
  // carries a message from the object to the subject, its inverse r + 4 from the subject to the object.
  std::vector<std::pair<int, int>> edge_nodes;
  for (const auto& e : g.edges) {
    const auto si = index.find(e.subject), oi = index.find(e.object);
    if (si == index.end() || oi == index.end()) {
      throw std::invalid_argument(g.source + ": an edge names track " + std::to_string(si == index.end() ? e.subject : e.object) + ", which is not a node");
    }
    if (e.relation < 0 || e.relation >= kBaseRelations) throw std::invalid_argument(g.source + ": an edge has relation index " + std::to_string(e.relation));
    edge_nodes.emplace_back(si->second, oi->second);
  }
  // Each edge goes to the spans whose interval holds its time (found by bisection, not by a scan of every
  // span) and that hold both its nodes.
  std::vector<std::vector<std::tuple<int, int, int>>> found_in(p.subs.size());  // (relation, receiver, sender)
  auto in_span = [&](int i, std::size_t k) { return covered[static_cast<std::size_t>(i)].first <= k && k < covered[static_cast<std::size_t>(i)].second; };
  for (std::size_t q = 0; q < g.edges.size(); ++q) {
    const auto& e = g.edges[q];
    const int a = edge_nodes[q].first, b = edge_nodes[q].second;
    if (a == b) continue;
    std::size_t k0 = 0, k1 = p.subs.size();  // the spans with first <= e.t <= second
    if (ends.size() >= 2) {  // else one sub-graph spans everything (no interval, or a single time point)
      // spans[k].second = ends[k+1] >= e.t  <=>  k >= (first index with ends >= e.t) - 1
      const auto ge = static_cast<std::size_t>(std::lower_bound(ends.begin(), ends.end(), e.t) - ends.begin());
      k0 = ge == 0 ? 0 : ge - 1;
      // spans[k].first = ends[k] <= e.t  <=>  k < (first index with ends > e.t)
      k1 = std::min(p.subs.size(), static_cast<std::size_t>(std::upper_bound(ends.begin(), ends.end(), e.t) - ends.begin()));
    }
    for (std::size_t k = k0; k < k1; ++k) {
      if (e.t < spans[k].first || e.t > spans[k].second || !in_span(a, k) || !in_span(b, k)) continue;
      found_in[k].emplace_back(e.relation, a, b);
      found_in[k].emplace_back(e.relation + kBaseRelations, b, a);
    }
  }
  for (std::size_t k = 0; k < p.subs.size(); ++k) {
    auto& s = p.subs[k];
    auto& found = found_in[k];
    std::sort(found.begin(), found.end());
    found.erase(std::unique(found.begin(), found.end()), found.end());
    for (std::size_t q = 0; q < found.size();) {
      std::size_t end = q;
      while (end < found.size() && std::get<0>(found[end]) == std::get<0>(found[q]) && std::get<1>(found[end]) == std::get<1>(found[q])) ++end;
      const double w = 1.0 / static_cast<double>(end - q);  // 1 / c_i,r
      for (std::size_t t = q; t < end; ++t) s.links[static_cast<std::size_t>(std::get<0>(found[t]))].push_back({std::get<1>(found[t]), std::get<2>(found[t]), w});
      q = end;
    }
  }
  // alpha^k = softmax of the durations (eq. 5), renormalised over the sub-graphs each node is in: one
  // exponential per sub-graph, each node's normaliser summed over its range in ascending order (the
  // member lists below divide by the same sums, so both paths see the same alphas).
  const double dmax = *std::max_element(durations.begin(), durations.end());
  p.span_weight.resize(p.subs.size());
  for (std::size_t k = 0; k < p.subs.size(); ++k) p.span_weight[k] = std::exp(durations[k] - dmax);
  p.covered = covered;
  p.norm.assign(static_cast<std::size_t>(n), 0.0);
  for (std::size_t i = 0; i < static_cast<std::size_t>(n); ++i) {
    for (std::size_t k = covered[i].first; k < covered[i].second; ++k) p.norm[i] += p.span_weight[k];
  }
  if (members) {
    p.member.assign(static_cast<std::size_t>(n), {});
    for (std::size_t k = 0; k < p.subs.size(); ++k) {
      for (const int i : p.subs[k].members) p.member[static_cast<std::size_t>(i)].emplace_back(static_cast<int>(k), p.span_weight[k] / p.norm[static_cast<std::size_t>(i)]);
    }
    for (auto& s : p.subs) s.alpha.assign(s.members.size(), 0.0);
    for (int i = 0; i < n; ++i) {
      for (const auto& [k, a] : p.member[static_cast<std::size_t>(i)]) {
        auto& s = p.subs[static_cast<std::size_t>(k)];
        s.alpha[static_cast<std::size_t>(std::lower_bound(s.members.begin(), s.members.end(), i) - s.members.begin())] = a;
      }
    }
  }
  for (const auto& pr : g.pairs) {
    const auto si = index.find(pr.s), oi = index.find(pr.o);
    if (si == index.end() || oi == index.end()) throw std::invalid_argument(g.source + ": a pair names a track that is not a node");
    p.index_of_pair_s.push_back(si->second);
    p.index_of_pair_o.push_back(oi->second);
  }
  return p;
}

// ---- parameters ----------------------------------------------------------------------------------

Eigen::MatrixXd& Parameters::operator[](const std::string& name) {
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (names[k] == name) return values[k];
  }
  throw std::out_of_range("no parameter " + name);
}
const Eigen::MatrixXd& Parameters::operator[](const std::string& name) const { return const_cast<Parameters&>(*this)[name]; }

Model::Model(Config config, std::vector<std::string> classes) : config_(config), classes_(std::move(classes)) {
  std::sort(classes_.begin(), classes_.end());
  std::mt19937_64 rng(config_.seed);
  const int d = config_.dim();
  auto glorot = [&](int rows, int cols) {
    const double limit = std::sqrt(6.0 / (rows + cols));
    std::uniform_real_distribution<double> u(-limit, limit);
    Eigen::MatrixXd m(rows, cols);
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) m(i, j) = u(rng);
    }
    return m;
  };
  auto add = [&](const std::string& name, Eigen::MatrixXd m) {
    params_.names.push_back(name);
    params_.values.push_back(std::move(m));
  };
  if (config_.mlp) {
    add("W_in", glorot(kInput, d));
    add("b_in", Eigen::MatrixXd::Zero(1, d));
  }
  for (int l = 0; l < 2; ++l) {
    const std::string L = std::to_string(l + 1);
    for (int b = 0; b < config_.bases; ++b) add("V" + L + "_" + std::to_string(b), glorot(d, d));
    add("a" + L, glorot(kRelations, config_.bases));
    add("W0_" + L, glorot(d, d));
    add("bias" + L, Eigen::MatrixXd::Zero(1, d));
  }
  add("M", glorot(d, d));
  if (config_.pair_distance) {
    add("w_pair", Eigen::MatrixXd::Zero(1, 2));
    add("b_pair", Eigen::MatrixXd::Zero(1, 1));
  }
}

namespace {
// The pair's distance features: metres over 0.1 m and their square.
Eigen::Vector2d pair_features(const Prepared& p, int s, int o) {
  const double d = (p.x.row(s).segment<3>(4) - p.x.row(o).segment<3>(4)).norm() / 0.1;
  return {d, d * d};
}
}  // namespace

double Model::pair_term(const Prepared* p, int s, int o) const {
  if (!config_.pair_distance) return 0.0;
  if (p == nullptr) throw std::invalid_argument("E-RGCN with pair_distance: the prepared graph is needed for the pair's distance");
  const Eigen::Vector2d f = pair_features(*p, s, o);
  const Eigen::MatrixXd& w = params_["w_pair"];
  return w(0, 0) * f(0) + w(0, 1) * f(1) + params_["b_pair"](0, 0);
}

namespace {

// What the forward pass keeps for the backward pass.
struct LayerCache {
  Eigen::MatrixXd in;                   // N x d
  std::vector<Eigen::MatrixXd> hv;      // per basis: in * V_b
  std::vector<Eigen::MatrixXd> hw;      // per relation: sum_b a_rb hv_b
  Eigen::MatrixXd self;                 // in * W0 + bias
  std::vector<Eigen::MatrixXd> z;       // per sub-graph: pre-activation of its members (|g_k| x d)
};
struct Cache {
  Eigen::MatrixXd pre;  // MLP pre-activation
  LayerCache layer[2];
  Eigen::MatrixXd e;
};

// Inference's aggregation (eq. 2, 4-6) over the links only. A sub-graph k changes member i's row only
// where a link ends at i; elsewhere z_k(i) = self(i). Since a member's weights sum to one,
//   h(i) = f(self(i)) + sum over (k, i) with links of alpha_k(i) * (f(self(i) + msg_k(i)) - f(self(i)))
// with f = ReLU in the first layer and the identity in the second: O(links x dim + N x dim) instead of
// O(sum of sub-graph sizes x dim). The same values as the per-sub-graph loop up to rounding (the
// training path, which keeps every z_k for the backward pass, still runs that loop).
// The relation weights W_r = sum_b a_rb V_b are applied per link from the basis products h V_b, so no
// N x dim matrix per relation is formed.
Eigen::MatrixXd aggregate_sparse(const Prepared& p, const LayerCache& lc, const Eigen::MatrixXd& a, bool relu_layer) {
  const long n = lc.self.rows(), d = lc.self.cols();
  Eigen::MatrixXd out = relu_layer ? Eigen::MatrixXd(lc.self.cwiseMax(0.0)) : lc.self;
  std::vector<int> row_of(static_cast<std::size_t>(n), -1);  // a receiver's row in `msg` for this sub-graph
  std::vector<int> touched;
  Eigen::MatrixXd msg;  // msg_k: one row per receiver of this sub-graph's links
  for (std::size_t k = 0; k < p.subs.size(); ++k) {
    const auto& s = p.subs[k];
    std::size_t links = 0;
    for (const auto& per_relation : s.links) links += per_relation.size();
    if (links == 0) continue;  // every member keeps f(self)
    touched.clear();
    for (const auto& per_relation : s.links) {
      for (const auto& lk : per_relation) {
        if (row_of[static_cast<std::size_t>(lk.i)] < 0) {
          row_of[static_cast<std::size_t>(lk.i)] = static_cast<int>(touched.size());
          touched.push_back(lk.i);
        }
      }
    }
    msg.setZero(static_cast<long>(touched.size()), d);
    for (std::size_t r = 0; r < s.links.size(); ++r) {
      for (const auto& lk : s.links[r]) {
        auto row = msg.row(row_of[static_cast<std::size_t>(lk.i)]);
        for (std::size_t b = 0; b < lc.hv.size(); ++b) row += (lk.w * a(static_cast<long>(r), static_cast<long>(b))) * lc.hv[b].row(lk.j);
      }
    }
    for (std::size_t t = 0; t < touched.size(); ++t) {
      const int i = touched[t];
      const double alpha = p.span_weight[k] / p.norm[static_cast<std::size_t>(i)];
      const auto m = msg.row(static_cast<long>(t));
      if (relu_layer) out.row(i) += alpha * ((lc.self.row(i) + m).cwiseMax(0.0) - lc.self.row(i).cwiseMax(0.0));
      else out.row(i) += alpha * m;
      row_of[static_cast<std::size_t>(i)] = -1;
    }
  }
  return out;
}

Eigen::MatrixXd forward(const Model& m, const Prepared& p, Cache* cache, bool reference = false) {
  const Config& c = m.config();
  const Parameters& P = m.parameters();
  const long n = p.x.rows();
  const int d = c.dim();
  Eigen::MatrixXd h;
  if (c.mlp) {
    Eigen::MatrixXd pre = p.x * P["W_in"];
    pre.rowwise() += P["b_in"].row(0);
    h = relu(pre);
    if (cache) cache->pre = std::move(pre);
  } else {
    h = p.x;
  }
  for (int l = 0; l < 2; ++l) {
    const std::string L = std::to_string(l + 1);
    LayerCache lc;
    lc.in = h;
    const Eigen::MatrixXd& a = P["a" + L];
    if (cache == nullptr && !reference) {
      // The bases and the self term in one product: h [V_0 .. V_B-1 W0].
      Eigen::MatrixXd w(h.cols(), static_cast<long>(c.bases + 1) * d);
      for (int b = 0; b < c.bases; ++b) w.middleCols(static_cast<long>(b) * d, d) = P["V" + L + "_" + std::to_string(b)];
      w.rightCols(d) = P["W0_" + L];
      const Eigen::MatrixXd all = gemm(h, w);
      for (int b = 0; b < c.bases; ++b) lc.hv.push_back(all.middleCols(static_cast<long>(b) * d, d));
      lc.self = all.rightCols(d);
      lc.self.rowwise() += P["bias" + L].row(0);
      h = aggregate_sparse(p, lc, a, l == 0);
      continue;
    }
    if (!p.members) throw std::logic_error("ergcn: training and the reference path need a graph prepared with its member lists");
    for (int b = 0; b < c.bases; ++b) lc.hv.push_back(h * P["V" + L + "_" + std::to_string(b)]);
    lc.self = h * P["W0_" + L];
    lc.self.rowwise() += P["bias" + L].row(0);
    for (int r = 0; r < kRelations; ++r) {
      Eigen::MatrixXd w = Eigen::MatrixXd::Zero(n, d);
      for (int b = 0; b < c.bases; ++b) w += a(r, b) * lc.hv[static_cast<std::size_t>(b)];
      lc.hw.push_back(std::move(w));
    }
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(n, d);
    std::vector<int> local(static_cast<std::size_t>(n), -1);
    for (std::size_t k = 0; k < p.subs.size(); ++k) {
      const auto& s = p.subs[k];
      for (std::size_t q = 0; q < s.members.size(); ++q) local[static_cast<std::size_t>(s.members[q])] = static_cast<int>(q);
      Eigen::MatrixXd z(static_cast<long>(s.members.size()), d);
      for (std::size_t q = 0; q < s.members.size(); ++q) z.row(static_cast<long>(q)) = lc.self.row(s.members[q]);
      for (int r = 0; r < kRelations; ++r) {
        for (const auto& lk : s.links[static_cast<std::size_t>(r)]) z.row(local[static_cast<std::size_t>(lk.i)]) += lk.w * lc.hw[static_cast<std::size_t>(r)].row(lk.j);
      }
      // Each member mixes this sub-graph in with its weight (eq. 6).
      for (std::size_t q = 0; q < s.members.size(); ++q) {
        if (l == 0) out.row(s.members[q]) += s.alpha[q] * z.row(static_cast<long>(q)).cwiseMax(0.0);
        else out.row(s.members[q]) += s.alpha[q] * z.row(static_cast<long>(q));
      }
      if (cache) lc.z.push_back(std::move(z));
    }
    for (long i = 0; i < n; ++i) {
      if (!p.member[static_cast<std::size_t>(i)].empty()) continue;
      if (l == 0) out.row(i) = lc.self.row(i).cwiseMax(0.0);
      else out.row(i) = lc.self.row(i);
    }
    h = std::move(out);
    if (cache) cache->layer[l] = std::move(lc);
  }
  if (cache) cache->e = h;
  return h;
}

// Adds dL/dparams into grad given dL/de.
void backward(const Model& m, const Prepared& p, const Cache& cache, Eigen::MatrixXd de, std::vector<Eigen::MatrixXd>& grad, double weight) {
  const Config& c = m.config();
  const Parameters& P = m.parameters();
  const long n = p.x.rows();
  const int d = c.dim();
  auto g = [&](const std::string& name) -> Eigen::MatrixXd& {
    for (std::size_t k = 0; k < P.names.size(); ++k) {
      if (P.names[k] == name) return grad[k];
    }
    throw std::out_of_range(name);
  };
  Eigen::MatrixXd dh = std::move(de);
  for (int l = 1; l >= 0; --l) {
    const std::string L = std::to_string(l + 1);
    const LayerCache& lc = cache.layer[l];
    Eigen::MatrixXd dself = Eigen::MatrixXd::Zero(n, d);
    std::vector<Eigen::MatrixXd> dhw(kRelations, Eigen::MatrixXd::Zero(n, d));
    // Scatter dh through the per-node mixtures into each sub-graph's pre-activations.
    std::vector<Eigen::MatrixXd> dz(p.subs.size());
    for (std::size_t k = 0; k < p.subs.size(); ++k) {
      const auto& s = p.subs[k];
      dz[k].resize(static_cast<long>(s.members.size()), d);
      for (std::size_t q = 0; q < s.members.size(); ++q) {
        const long qq = static_cast<long>(q);
        if (l == 0) dz[k].row(qq) = s.alpha[q] * dh.row(s.members[q]).cwiseProduct((lc.z[k].row(qq).array() > 0).cast<double>().matrix());
        else dz[k].row(qq) = s.alpha[q] * dh.row(s.members[q]);
      }
    }
    for (long i = 0; i < n; ++i) {
      if (!p.member[static_cast<std::size_t>(i)].empty()) continue;
      if (l == 0) dself.row(i) += dh.row(i).cwiseProduct((lc.self.row(i).array() > 0).cast<double>().matrix());
      else dself.row(i) += dh.row(i);
    }
    std::vector<int> local(static_cast<std::size_t>(n), -1);
    for (std::size_t k = 0; k < p.subs.size(); ++k) {
      const auto& s = p.subs[k];
      for (std::size_t q = 0; q < s.members.size(); ++q) {
        local[static_cast<std::size_t>(s.members[q])] = static_cast<int>(q);
        dself.row(s.members[q]) += dz[k].row(static_cast<long>(q));
      }
      for (int r = 0; r < kRelations; ++r) {
        for (const auto& lk : s.links[static_cast<std::size_t>(r)]) dhw[static_cast<std::size_t>(r)].row(lk.j) += lk.w * dz[k].row(local[static_cast<std::size_t>(lk.i)]);
      }
    }
    g("W0_" + L) += weight * lc.in.transpose() * dself;
    g("bias" + L) += weight * dself.colwise().sum();
    const Eigen::MatrixXd& a = P["a" + L];
    Eigen::MatrixXd din = dself * P["W0_" + L].transpose();
    Eigen::MatrixXd& da = g("a" + L);
    for (int b = 0; b < c.bases; ++b) {
      Eigen::MatrixXd dhv = Eigen::MatrixXd::Zero(n, d);
      for (int r = 0; r < kRelations; ++r) {
        dhv += a(r, b) * dhw[static_cast<std::size_t>(r)];
        da(r, b) += weight * (lc.hv[static_cast<std::size_t>(b)].array() * dhw[static_cast<std::size_t>(r)].array()).sum();
      }
      const std::string V = "V" + L + "_" + std::to_string(b);
      g(V) += weight * lc.in.transpose() * dhv;
      din += dhv * P[V].transpose();
    }
    dh = std::move(din);
  }
  if (c.mlp) {
    const Eigen::MatrixXd dpre = dh.cwiseProduct((cache.pre.array() > 0).cast<double>().matrix());
    g("W_in") += weight * p.x.transpose() * dpre;
    g("b_in") += weight * dpre.colwise().sum();
  }
}

}  // namespace

Eigen::MatrixXd Model::embed(const Prepared& p) const { return forward(*this, p, nullptr); }

Eigen::MatrixXd Model::embed_reference(const Prepared& p) const { return forward(*this, p, nullptr, true); }

double Model::probability(const Eigen::MatrixXd& e, int s, int o, const Prepared* p) const {
  return sigmoid(e.row(s).dot(params_["M"] * e.row(o).transpose()) + pair_term(p, s, o));
}

std::vector<double> Model::probabilities(const Eigen::MatrixXd& e, const std::vector<int>& s, const std::vector<int>& o, const Prepared* p) const {
  // e_s^T M e_o = (e M^T)_o . e_s: one matrix product for all pairs.
  // Transposed, so that each node's vector is contiguous (a row of a column-major matrix is strided).
  const Eigen::MatrixXd left = e.transpose(), right = gemm(e, params_["M"], true).transpose();
  std::vector<double> out(s.size());
  for (std::size_t k = 0; k < s.size(); ++k) out[k] = sigmoid(left.col(s[k]).dot(right.col(o[k])) + pair_term(p, s[k], o[k]));
  return out;
}

double Model::loss(const Prepared& p, const std::vector<int>& ps, const std::vector<int>& po, const std::vector<int>& y,
                   std::vector<Eigen::MatrixXd>* grad, double weight) const {
  Cache cache;
  const Eigen::MatrixXd e = forward(*this, p, grad ? &cache : nullptr);
  const Eigen::MatrixXd& M = params_["M"];
  std::vector<std::tuple<int, int, int>> samples;
  for (std::size_t k = 0; k < ps.size(); ++k) {
    samples.emplace_back(ps[k], po[k], y[k]);
    if (config_.augment) samples.emplace_back(po[k], ps[k], y[k]);
  }
  if (samples.empty()) return 0.0;
  const double lambda = config_.l1 ? config_.lambda : 1.0;
  Eigen::MatrixXd de = Eigen::MatrixXd::Zero(e.rows(), e.cols());
  Eigen::MatrixXd dM = Eigen::MatrixXd::Zero(M.rows(), M.cols());
  Eigen::MatrixXd dw_pair = Eigen::MatrixXd::Zero(1, 2), db_pair = Eigen::MatrixXd::Zero(1, 1);
  auto add_dD = [&](int s, int o, double g) {  // d/dD(s, o) = g
    de.row(s) += g * (M * e.row(o).transpose()).transpose();
    de.row(o) += g * (M.transpose() * e.row(s).transpose()).transpose();
    dM += g * e.row(s).transpose() * e.row(o);
    if (config_.pair_distance) {
      dw_pair += g * pair_features(p, s, o).transpose();
      db_pair(0, 0) += g;
    }
  };
  auto D_of = [&](int s, int o) { return e.row(s).dot(M * e.row(o).transpose()) + pair_term(&p, s, o); };
  double bce = 0;
  const double nb = static_cast<double>(samples.size());
  for (const auto& [s, o, yy] : samples) {
    const double pr = sigmoid(D_of(s, o));
    bce -= (yy ? std::log(std::max(pr, 1e-12)) : std::log(std::max(1.0 - pr, 1e-12))) / nb;
    if (grad) add_dD(s, o, lambda * (pr - yy) / nb);
  }
  double l1 = 0;
  if (config_.l1) {
    int positives = 0;
    for (std::size_t k = 0; k < ps.size(); ++k) positives += y[k] == 1 ? 1 : 0;
    for (std::size_t k = 0; k < ps.size() && positives > 0; ++k) {
      if (y[k] != 1) continue;
      const int s = ps[k], o = po[k];
      const double a = sigmoid(D_of(s, o)), b = sigmoid(D_of(o, s));
      l1 += std::abs(a - b) / positives;
      if (grad) {
        const double sg = a > b ? 1.0 : (a < b ? -1.0 : 0.0);
        add_dD(s, o, (1 - lambda) * sg * a * (1 - a) / positives);
        add_dD(o, s, -(1 - lambda) * sg * b * (1 - b) / positives);
      }
    }
  }
  if (grad) {
    for (std::size_t k = 0; k < params_.names.size(); ++k) {
      if (params_.names[k] == "M") (*grad)[k] += weight * dM;
      if (params_.names[k] == "w_pair") (*grad)[k] += weight * dw_pair;
      if (params_.names[k] == "b_pair") (*grad)[k] += weight * db_pair;
    }
    backward(*this, p, cache, weight * de, *grad, 1.0);
  }
  return lambda * bce + (1 - lambda) * l1;
}

double Model::flops(const Prepared& p) const {
  const double n = static_cast<double>(p.x.rows()), d = config_.dim();
  double f = config_.mlp ? 2 * n * kInput * d : 0;
  for (int l = 0; l < 2; ++l) {
    f += 2 * n * d * d * config_.bases + 2 * kRelations * config_.bases * n * d + 2 * n * d * d;  // bases, mixing, self
    for (const auto& s : p.subs) {
      for (const auto& links : s.links) f += 2 * static_cast<double>(links.size()) * d;
    }
    for (const auto& [first, end] : p.covered) f += static_cast<double>(end - first) * d * 2;  // the sum of the sub-graph sizes
  }
  f += static_cast<double>(p.index_of_pair_s.size()) * (2 * d * d + 2 * d);
  return f;
}

void Model::save(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write the model");
  out << kFormat << " " << kVersion << "\n";
  out << "mlp " << config_.mlp << "\nhidden " << config_.hidden << "\nsubgraphs " << config_.subgraphs << "\nl1 " << config_.l1 << "\naugment "
      << config_.augment << "\nbases " << config_.bases << "\nlambda " << config_.lambda << "\nseed " << config_.seed << "\n";
  if (config_.pair_distance) out << "pair_distance 1\n";  // only then, so that files of the paper's model stay as they were
  out << "classes " << classes_.size();
  for (const auto& c : classes_) out << " " << c;
  out << "\n";
  char buf[40];
  for (std::size_t k = 0; k < params_.names.size(); ++k) {
    const auto& m = params_.values[k];
    out << "matrix " << params_.names[k] << " " << m.rows() << " " << m.cols() << "\n";
    for (long i = 0; i < m.rows(); ++i) {
      for (long j = 0; j < m.cols(); ++j) {
        std::snprintf(buf, sizeof buf, "%.17g", m(i, j));
        out << (j ? " " : "") << buf;
      }
      out << "\n";
    }
  }
  out << "end\n";
}

Model Model::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the E-RGCN model");
  std::string format;
  int version = 0;
  in >> format >> version;
  if (format != kFormat) throw std::runtime_error(path + ": not an E-RGCN model (expected a '" + std::string(kFormat) + " <version>' header)");
  if (version != kVersion) {
    throw std::runtime_error(path + ": E-RGCN model version " + std::to_string(version) + ", this build reads version " + std::to_string(kVersion) +
                             "; retrain it with `sgflow train ergcn`");
  }
  Config c;
  std::vector<std::string> classes;
  std::string key;
  auto expect = [&](const char* k) {
    in >> key;
    if (key != k) throw std::runtime_error(path + ": expected '" + std::string(k) + "', found '" + key + "'");
  };
  expect("mlp");
  in >> c.mlp;
  expect("hidden");
  in >> c.hidden;
  expect("subgraphs");
  in >> c.subgraphs;
  expect("l1");
  in >> c.l1;
  expect("augment");
  in >> c.augment;
  expect("bases");
  in >> c.bases;
  expect("lambda");
  in >> c.lambda;
  expect("seed");
  in >> c.seed;
  in >> key;
  if (key == "pair_distance") {
    in >> c.pair_distance;
    in >> key;
  }
  if (key != "classes") throw std::runtime_error(path + ": expected 'classes', found '" + key + "'");
  std::size_t nc = 0;
  in >> nc;
  if (!in || nc > 100000 || c.hidden < 1 || c.hidden > 4096 || c.bases < 1 || c.bases > 64) throw std::runtime_error(path + ": malformed header");
  // The matrices are allocated before their numbers are read: a header may not ask for more than 16 M
  // parameters (128 MiB; hidden 4096 with 64 bases would be 17 GiB). The paper's model has 0.1 M.
  const double d = c.dim(), parameters = (c.mlp ? (kInput + 1) * d : 0) + 2 * ((c.bases + 1) * d * d + kRelations * c.bases + d) + d * d;
  if (parameters > 16e6) {
    throw std::runtime_error(path + ": the header asks for " + std::to_string(static_cast<long long>(parameters)) +
                             " parameters (hidden " + std::to_string(c.hidden) + ", bases " + std::to_string(c.bases) + "), more than 16 M");
  }
  classes.resize(nc);
  for (auto& s : classes) in >> s;
  Model m(c, classes);
  for (std::size_t k = 0; k < m.params_.names.size(); ++k) {
    std::string name;
    long rows = 0, cols = 0;
    expect("matrix");
    in >> name >> rows >> cols;
    auto& v = m.params_.values[k];
    if (name != m.params_.names[k] || rows != v.rows() || cols != v.cols()) {
      throw std::runtime_error(path + ": matrix " + name + " " + std::to_string(rows) + "x" + std::to_string(cols) + " where the configuration needs " +
                               m.params_.names[k] + " " + std::to_string(v.rows()) + "x" + std::to_string(v.cols()));
    }
    for (long i = 0; i < rows; ++i) {
      for (long j = 0; j < cols; ++j) in >> v(i, j);
    }
    if (!in) throw std::runtime_error(path + ": matrix " + name + " is truncated");
  }
  expect("end");
  return m;
}

// ---- training ------------------------------------------------------------------------------------

TrainReport train(Model& model, const std::vector<Prepared>& graphs, const std::vector<std::vector<int>>& s, const std::vector<std::vector<int>>& o,
                  const std::vector<std::vector<int>>& y, bool progress, const std::function<bool()>& stop) {
  TrainReport report;
  const auto t0 = std::chrono::steady_clock::now();
  auto& P = model.parameters();
  std::vector<Eigen::MatrixXd> m1, m2;
  for (const auto& v : P.values) {
    m1.push_back(Eigen::MatrixXd::Zero(v.rows(), v.cols()));
    m2.push_back(Eigen::MatrixXd::Zero(v.rows(), v.cols()));
  }
  std::size_t total = 0;
  for (const auto& v : s) total += v.size();
  if (total == 0) throw std::invalid_argument("E-RGCN training: no labelled candidate pairs (same class, different ids) in the training graphs");
  const double b1 = 0.9, b2 = 0.999, eps = 1e-8, lr = model.config().learning_rate;
  for (int epoch = 1; epoch <= model.config().epochs; ++epoch) {
    std::vector<Eigen::MatrixXd> grad;
    for (const auto& v : P.values) grad.push_back(Eigen::MatrixXd::Zero(v.rows(), v.cols()));
    double loss = 0;
    for (std::size_t g = 0; g < graphs.size(); ++g) {
      if (s[g].empty()) continue;
      const double w = static_cast<double>(s[g].size()) / static_cast<double>(total);
      loss += w * model.loss(graphs[g], s[g], o[g], y[g], &grad, w);
    }
    for (std::size_t k = 0; k < P.values.size(); ++k) {
      m1[k] = b1 * m1[k] + (1 - b1) * grad[k];
      m2[k] = b2 * m2[k] + (1 - b2) * grad[k].cwiseAbs2();
      const double c1 = 1 - std::pow(b1, epoch), c2 = 1 - std::pow(b2, epoch);
      P.values[k].array() -= lr * (m1[k].array() / c1) / ((m2[k].array() / c2).sqrt() + eps);
    }
    report.loss_per_epoch.push_back(loss);
    if (progress && (epoch % 25 == 0 || epoch == 1)) std::fprintf(stderr, "  epoch %4d  loss %.5f\n", epoch, loss);
    if (stop && epoch < model.config().epochs && stop()) break;
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

std::vector<std::string> class_vocabulary(const std::vector<Graph>& graphs) {
  std::set<std::string> c;
  for (const auto& g : graphs) {
    for (const auto& n : g.nodes) c.insert(n.class_name);
  }
  return {c.begin(), c.end()};
}

// ---- dataset ---------------------------------------------------------------------------------------

void write_graph_line(std::ostream& out, const Graph& g) {
  nlohmann::json j;
  j["source"] = g.source;
  j["nodes"] = nlohmann::json::array();
  for (const auto& n : g.nodes) {
    j["nodes"].push_back({{"id", n.id}, {"class", n.class_name}, {"t_start", n.t_start}, {"t_end", n.t_end},
                          {"position", {n.position.x(), n.position.y(), n.position.z()}}, {"truth", n.truth}});
  }
  j["edges"] = nlohmann::json::array();
  for (const auto& e : g.edges) {
    j["edges"].push_back({{"s", e.subject}, {"r", kRelationNames[e.relation]}, {"o", e.object}, {"t", e.t}, {"confidence", e.confidence}});
  }
  j["pairs"] = nlohmann::json::array();
  for (const auto& p : g.pairs) j["pairs"].push_back({{"s", p.s}, {"o", p.o}, {"y", p.y}});
  out << j.dump() << "\n";
}

std::vector<Graph> read_dataset(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the E-RGCN dataset");
  std::vector<Graph> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(n) + ": ";
    try {
      const auto j = nlohmann::json::parse(line);
      Graph g;
      g.source = j.value("source", where);
      for (const auto& nd : j.at("nodes")) {
        Node node;
        node.id = nd.at("id").get<unsigned>();
        node.class_name = nd.at("class").get<std::string>();
        node.t_start = nd.at("t_start").get<double>();
        node.t_end = nd.at("t_end").get<double>();
        const auto& p = nd.at("position");
        if (!p.is_array() || p.size() != 3) throw std::runtime_error("a node's position has " + std::to_string(p.size()) + " values, not 3");
        node.position = {p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
        node.truth = nd.value("truth", "");
        if (node.t_end < node.t_start) throw std::runtime_error("node " + std::to_string(node.id) + " ends before it starts");
        g.nodes.push_back(node);
      }
      for (const auto& e : j.at("edges")) {
        Edge edge;
        edge.subject = e.at("s").get<unsigned>();
        edge.object = e.at("o").get<unsigned>();
        edge.relation = relation_index(e.at("r").get<std::string>());
        if (edge.relation < 0) throw std::runtime_error("unknown relation '" + e.at("r").get<std::string>() + "'");
        edge.t = e.at("t").get<double>();
        edge.confidence = e.value("confidence", 1.0);
        g.edges.push_back(edge);
      }
      for (const auto& p : j.at("pairs")) g.pairs.push_back({p.at("s").get<unsigned>(), p.at("o").get<unsigned>(), p.at("y").get<int>()});
      out.push_back(std::move(g));
    } catch (const std::exception& e) {
      throw std::runtime_error(where + e.what());
    }
  }
  return out;
}

}  // namespace sgflow::ergcn
