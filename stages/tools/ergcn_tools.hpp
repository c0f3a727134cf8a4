// E-RGCN training and cross-validation over `sgflow dataset ergcn` graphs, shared by `sgflow train ergcn`
// and `sgflow eval ergcn`.
#pragma once

#include "ergcn.hpp"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sgflow::tools {

/// Trains a model on the graphs' labelled pairs. `stop` is asked after every epoch (true: stop there);
/// `epochs`, when given, receives the number of epochs run.
ergcn::Model fit_ergcn(const ergcn::Config& config, const std::vector<ergcn::Graph>& graphs, bool progress = false,
                       const std::function<bool()>& stop = {}, int* epochs = nullptr);

struct PairScore {
  int correct = 0, total = 0, true_positive = 0, positives = 0, predicted_positive = 0;
  [[nodiscard]] double accuracy() const { return total ? static_cast<double>(correct) / total : 0.0; }
  /// F1 of the positive class (same object); 0 when there is nothing to find and nothing was predicted.
  [[nodiscard]] double f1() const { return positives + predicted_positive ? 2.0 * true_positive / (positives + predicted_positive) : 0.0; }
  void add(bool predicted, bool truth);
  void add(const PairScore& other);
};
/// Accuracy of sigma(D(s, o)) > 0.5 on the graphs' pairs (each in its canonical order, lower id first).
PairScore score_ergcn(const ergcn::Model& model, const std::vector<ergcn::Graph>& graphs);

/// k-fold cross-validation over the graphs that have labelled pairs, folds drawn with `split_seed`;
/// the folds run on `threads` threads. Returns the pooled score over all held-out pairs and the mean
/// inference FLOPs per graph.
struct CvResult {
  PairScore score;
  double flops_per_graph = 0;
  double seconds = 0;
};
CvResult cross_validate(const ergcn::Config& config, const std::vector<ergcn::Graph>& graphs, int folds, std::uint64_t split_seed, int threads);

/// The rules E-RGCN must beat, on the same folds as cross_validate (same graphs, same split seed): never
/// merge; merge two same-class tracks closer than a distance fitted on the training folds; merge when
/// their observation intervals are disjoint; both (disjoint, and closer than a distance fitted on the
/// training folds). Candidate pairs are same-class already, so "same class" holds for every rule.
struct RuleBaselines {
  PairScore never, distance, disjoint, disjoint_distance;
  double distance_threshold = 0, disjoint_distance_threshold = 0;  // metres, mean over the folds
};
RuleBaselines cross_validate_rules(const std::vector<ergcn::Graph>& graphs, int folds, std::uint64_t split_seed);

}  // namespace sgflow::tools
