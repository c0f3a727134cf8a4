#include "ergcn_tools.hpp"

#include <algorithm>
#include <chrono>
#include <future>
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

PairScore score_ergcn(const ergcn::Model& model, const std::vector<ergcn::Graph>& graphs) {
  PairScore sc;
  for (const auto& g : graphs) {
    if (g.pairs.empty()) continue;
    const ergcn::Prepared p = ergcn::prepare(g, model.classes(), model.config().subgraphs);
    const Eigen::MatrixXd e = model.embed(p);
    const std::vector<double> prob = model.probabilities(e, p.index_of_pair_s, p.index_of_pair_o);
    for (std::size_t k = 0; k < g.pairs.size(); ++k) {
      const bool predicted = prob[k] > 0.5;
      const bool truth = g.pairs[k].y == 1;
      sc.correct += predicted == truth ? 1 : 0;
      sc.true_positive += predicted && truth ? 1 : 0;
      sc.positives += truth ? 1 : 0;
      sc.predicted_positive += predicted ? 1 : 0;
      ++sc.total;
    }
  }
  return sc;
}

CvResult cross_validate(const ergcn::Config& config, const std::vector<ergcn::Graph>& graphs, int folds, std::uint64_t split_seed, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<const ergcn::Graph*> usable;
  for (const auto& g : graphs) {
    if (!g.pairs.empty()) usable.push_back(&g);
  }
  std::vector<std::size_t> order(usable.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(split_seed);
  std::shuffle(order.begin(), order.end(), rng);
  auto run_fold = [&](int f) {
    std::vector<ergcn::Graph> train, test;
    for (std::size_t k = 0; k < order.size(); ++k) (static_cast<int>(k % static_cast<std::size_t>(folds)) == f ? test : train).push_back(*usable[order[k]]);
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
      r.score.correct += s.correct;
      r.score.total += s.total;
      r.score.true_positive += s.true_positive;
      r.score.positives += s.positives;
      r.score.predicted_positive += s.predicted_positive;
      r.flops_per_graph += flops / folds;
    }
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace sgflow::tools
