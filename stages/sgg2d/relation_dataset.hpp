// Relation datasets for `sgflow eval sgg2d --relations FILE`: a JSON file of annotated images (object
// boxes with classes, optional 3D centroids, extents and depths, subject-predicate-object triples), a
// mapping from the dataset's predicate names to the stages' relations, and the per-relation scores of a
// pair classifier over every ordered pair of objects. The form is documented in README.md ("Evaluation
// on a relation dataset").
#pragma once

#include "relations.hpp"

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sgflow::sgg2d {

constexpr std::size_t kRelationCount = kRelations.size();  // none and the four relations

/// One annotated object, as the track the stages would receive for it.
struct DatasetObject {
  long long id = 0;
  msg::Track track;  // class, box; position_now, extent and depth only where the file gives them
  bool has_centroid = false, has_extent = false, has_depth = false;
};

/// One annotated triple as written, with its JSON path for messages (images[0].relations[2]).
struct DatasetTriple {
  long long subject = 0, object = 0;
  std::string predicate, where;
};

struct DatasetImage {
  std::string where;  // images[3]
  std::vector<DatasetObject> objects;
  std::vector<DatasetTriple> triples;
};

struct RelationDataset {
  std::string source;
  std::vector<DatasetImage> images;
};

/// Reads the JSON form. Throws std::runtime_error "FILE: JSON.PATH: what is wrong" on bad input.
RelationDataset read_relation_dataset(const std::string& path);
RelationDataset parse_relation_dataset(const std::string& text, const std::string& source);

/// Dataset predicate name -> relation index (1..4) or kIgnore. Without a file, the identity on the
/// stages' relation names.
struct PredicateMapping {
  static constexpr int kIgnore = 0;
  std::string source;  // empty: the identity
  std::map<std::string, int> relation_of;
  static PredicateMapping identity();
};

/// Reads a mapping file: a YAML (or JSON) map from predicate names to on, next_to, in, under or ignore.
PredicateMapping read_predicate_mapping(const std::string& path);
PredicateMapping parse_predicate_mapping(const std::string& text, const std::string& source);

enum class Unmapped { kError, kIgnore };

/// Counts and scores of one classifier. Precision is undefined without predictions, recall without
/// support; F1 = 2 TP / (2 TP + FP + FN), undefined only when both are zero.
struct RelationScore {
  long support = 0, predicted = 0, tp = 0;
  std::optional<double> precision, recall, f1;
};
struct ClassifierScores {
  std::string name;
  std::array<RelationScore, kRelationCount> relation;  // index 0 (none) unused
  RelationScore micro;                                 // over the four relations
};

/// What was read, for the header lines.
struct DatasetStats {
  int images = 0, objects = 0, objects_with_centroid = 0, objects_with_extent = 0, objects_with_depth = 0;
  long pairs = 0, annotated_pairs = 0, pairs_with_several = 0;
  long pairs_without_centroid = 0;  // one or both objects without a centroid
  int triples = 0, ignored_by_mapping = 0;
  int repeated = 0;                     // triples whose relation their pair already had
  std::map<std::string, int> unmapped;  // --unmapped ignore: predicate -> triples left out
};

struct NamedClassifier {
  std::string name;
  PairClassifier* classifier;
};

struct Evaluation {
  DatasetStats stats;
  std::array<long, kRelationCount> support{};  // annotated pairs per relation
  /// One per classifier, in order, then the baselines: never a relation (what the majority of pairs,
  /// none, gives) and always the relation with the most support (the first in kRelations on a tie).
  std::vector<ClassifierScores> scores;
};

/// Scores every classifier over every ordered pair of distinct objects of every image. A pair's truth is
/// the set of relations its triples map to (empty: none); a verdict r counts as a true positive of r when
/// r is in that set, else as a false positive of r; each relation of the set the verdict is not counts as
/// a false negative of it. A verdict below min_confidence counts as none (the stages leave such triplets
/// out). An unmapped predicate throws std::runtime_error naming the dataset, the triple's JSON path, the
/// predicate and the mapping file, before any classifier runs, unless `unmapped` is kIgnore.
Evaluation evaluate(const RelationDataset& data, const PredicateMapping& mapping, Unmapped unmapped, const std::vector<NamedClassifier>& classifiers,
                    double min_confidence);

/// The table and the --json object of `sgflow eval sgg2d --relations`.
std::string format_table(const RelationDataset& data, const PredicateMapping& mapping, const Evaluation& ev);
std::string format_json(const RelationDataset& data, const PredicateMapping& mapping, const Evaluation& ev);

}  // namespace sgflow::sgg2d
