#include "ergcn_tools.hpp"

#include <algorithm>
#include <chrono>
#include <future>
#include <map>
#include <numeric>
#include <random>

namespace sgflow::tools {

ergcn::Model fit_ergcn(const ergcn::Config& config, const std::vector<ergcn::Graph>& graphs, bool progress, const std::function<bool()>& stop,
                       int* epochs) {
  ergcn::Model model(config, ergcn::class_vocabulary(graphs));
  std::vector<ergcn::Prepared> prepared;
  std::vector<std::vector<int>> s, o, y;
  for (const auto& g : graphs) {
    if (g.pairs.empty()) continue;
    prepared.push_back(ergcn::prepare(g, model.classes(), config.subgraphs));
    s.push_back(prepared.back().index_of_pair_s);
    o.push_back(prepared.back().index_of_pair_o);
    std::vector<int> labels;
    for (const auto& p : g.pairs) labels.push_back(p.y);
    y.push_back(std::move(labels));
  }
  const ergcn::TrainReport report = ergcn::train(model, prepared, s, o, y, progress, stop);
  if (epochs != nullptr) *epochs = static_cast<int>(report.loss_per_epoch.size());
  return model;
}

void PairScore::add(bool predicted, bool truth) {
  correct += predicted == truth ? 1 : 0;
  true_positive += predicted && truth ? 1 : 0;
  positives += truth ? 1 : 0;
  predicted_positive += predicted ? 1 : 0;
  ++total;
}

void PairScore::add(const PairScore& o) {
  correct += o.correct;
  total += o.total;
  true_positive += o.true_positive;
  positives += o.positives;
  predicted_positive += o.predicted_positive;
}

namespace {

// The graphs with labelled pairs, shuffled by the split seed: fold f holds every folds-th of them from f.
std::vector<const ergcn::Graph*> fold_order(const std::vector<ergcn::Graph>& graphs, std::uint64_t split_seed) {
  std::vector<const ergcn::Graph*> usable;
  for (const auto& g : graphs) {
    if (!g.pairs.empty()) usable.push_back(&g);
  }
  std::vector<std::size_t> order(usable.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(split_seed);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<const ergcn::Graph*> out;
  for (std::size_t k : order) out.push_back(usable[k]);
  return out;
}

void split_fold(const std::vector<const ergcn::Graph*>& order, int folds, int f, std::vector<ergcn::Graph>& train, std::vector<ergcn::Graph>& test) {
  for (std::size_t k = 0; k < order.size(); ++k) (static_cast<int>(k % static_cast<std::size_t>(folds)) == f ? test : train).push_back(*order[k]);
}

struct PairCue {
  double distance = 0;
  bool disjoint = false;
  bool same = false;
};

std::vector<PairCue> cues(const std::vector<ergcn::Graph>& graphs) {
  std::vector<PairCue> out;
  for (const auto& g : graphs) {
    std::map<unsigned, const ergcn::Node*> by_id;
    for (const auto& n : g.nodes) by_id[n.id] = &n;
    for (const auto& p : g.pairs) {
      const auto a = by_id.find(p.s), b = by_id.find(p.o);
      if (a == by_id.end() || b == by_id.end()) continue;
      PairCue c;
      c.distance = (a->second->position - b->second->position).norm();
      c.disjoint = !(a->second->t_start <= b->second->t_end && b->second->t_start <= a->second->t_end);
      c.same = p.y == 1;
      out.push_back(c);
    }
  }
  return out;
}

// The distance below which eligible pairs are merged that is right most often on `train` (ineligible
// pairs are never merged); midway between two neighbouring distances, or 0 when merging none is best.
double fit_threshold(const std::vector<PairCue>& train, bool only_disjoint) {
  std::vector<const PairCue*> eligible;
  for (const auto& c : train) {
    if (!only_disjoint || c.disjoint) eligible.push_back(&c);
  }
  std::sort(eligible.begin(), eligible.end(), [](const PairCue* a, const PairCue* b) { return a->distance < b->distance; });
  int gain = 0, best_gain = 0;
  double best = 0;
  for (std::size_t i = 0; i < eligible.size(); ++i) {
    gain += eligible[i]->same ? 1 : -1;
    if (i + 1 < eligible.size() && eligible[i + 1]->distance == eligible[i]->distance) continue;  // ties move together
    if (gain > best_gain) {
      best_gain = gain;
      best = i + 1 < eligible.size() ? 0.5 * (eligible[i]->distance + eligible[i + 1]->distance) : eligible[i]->distance * (1 + 1e-9) + 1e-12;
    }
  }
  return best;
}

}  // namespace

RuleBaselines cross_validate_rules(const std::vector<ergcn::Graph>& graphs, int folds, std::uint64_t split_seed) {
  const auto order = fold_order(graphs, split_seed);
  RuleBaselines r;
  for (int f = 0; f < folds; ++f) {
    std::vector<ergcn::Graph> train, test;
    split_fold(order, folds, f, train, test);
    const std::vector<PairCue> tr = cues(train);
    const double t_distance = fit_threshold(tr, false), t_both = fit_threshold(tr, true);
    r.distance_threshold += t_distance / folds;
    r.disjoint_distance_threshold += t_both / folds;
    for (const auto& c : cues(test)) {
      r.never.add(false, c.same);
      r.distance.add(c.distance < t_distance, c.same);
      r.disjoint.add(c.disjoint, c.same);
      r.disjoint_distance.add(c.disjoint && c.distance < t_both, c.same);
    }
  }
  return r;
}

PairScore score_ergcn(const ergcn::Model& model, const std::vector<ergcn::Graph>& graphs) {
  PairScore sc;
  for (const auto& g : graphs) {
    if (g.pairs.empty()) continue;
    const ergcn::Prepared p = ergcn::prepare(g, model.classes(), model.config().subgraphs);
    const Eigen::MatrixXd e = model.embed(p);
    const std::vector<double> prob = model.probabilities(e, p.index_of_pair_s, p.index_of_pair_o, &p);
    for (std::size_t k = 0; k < g.pairs.size(); ++k) sc.add(prob[k] > 0.5, g.pairs[k].y == 1);
  }
  return sc;
}

CvResult cross_validate(const ergcn::Config& config, const std::vector<ergcn::Graph>& graphs, int folds, std::uint64_t split_seed, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto order = fold_order(graphs, split_seed);
  auto run_fold = [&](int f) {
    std::vector<ergcn::Graph> train, test;
    split_fold(order, folds, f, train, test);
    const ergcn::Model m = fit_ergcn(config, train);
    double flops = 0;
    for (const auto& g : test) flops += m.flops(ergcn::prepare(g, m.classes(), config.subgraphs));
    return std::make_pair(score_ergcn(m, test), test.empty() ? 0.0 : flops / static_cast<double>(test.size()));
  };
  CvResult r;
  for (int f = 0; f < folds; f += threads) {
    std::vector<std::future<std::pair<PairScore, double>>> jobs;
    for (int t = 0; t < threads && f + t < folds; ++t) jobs.push_back(std::async(std::launch::async, run_fold, f + t));
    for (auto& j : jobs) {
      const auto [s, flops] = j.get();
      r.score.add(s);
      r.flops_per_graph += flops / folds;
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace sgflow::tools
