// 2D scene-graph generation (paper 000, Sec. III-D): for every ordered pair of objects visible in a
// frame, one of on, next_to, in, under or none, from box geometry, depth statistics and 3D extents.
// The pair features, the rule-based baseline, the learned model (OpenCV random trees) and the interface
// for a user's ONNX model live here; OpenCV stays in the .cpp files.
#pragma once

#include "interior.hpp"

#include <sgflow/msg/perception.hpp>
#include <sgflow/msg/scene_graph.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace sgflow::sgg2d {

/// Relation labels in model output order.
inline constexpr std::array<const char*, 5> kRelations{"none", "on", "next_to", "in", "under"};
int relation_index(const std::string& name);  // -1 when unknown
static_assert(kRelations[InteriorCheck::kNextTo][0] == 'n' && kRelations[InteriorCheck::kIn][1] == 'n');  // next_to, in

/// The pair features of subject a and object b (both visible in the frame), kFeatures values:
/// 2D box offsets, size ratios and overlaps; depth difference and ratio; 3D centroid offset; vertical
/// gaps between the observed extents; horizontal overlap and gap of the footprints; the objects' sizes.
inline constexpr int kFeatures = 26;
std::array<float, kFeatures> pair_features(const msg::Track& a, const msg::Track& b);
/// Names of the features, for documentation and the dataset header.
const std::array<const char*, kFeatures>& feature_names();

/// One classifier of ordered pairs. Returns the relation index and its confidence.
class PairClassifier {
 public:
  virtual ~PairClassifier();
  struct Verdict {
    int relation;
    double confidence;
  };
  virtual std::vector<Verdict> classify(const std::vector<std::array<float, kFeatures>>& pairs) = 0;
};

/// The rule-based baseline: the tabletop relation definitions applied to the observed 3D extents.
class GeometricClassifier : public PairClassifier {
 public:
  struct Options {
    double contact = 0.02;     // on: |bottom(a) - top(b)| within this
    double next_to = 0.10;     // next_to: footprint gap within this
  };
  explicit GeometricClassifier(Options o) : o_(o) {}
  GeometricClassifier() : GeometricClassifier(Options{}) {}
  std::vector<Verdict> classify(const std::vector<std::array<float, kFeatures>>& pairs) override;

 private:
  Options o_;
};

/// The learned model: OpenCV random trees over the pair features. The file is OpenCV's YAML/XML storage
/// with an sgflow header (format, version, feature count, relation names) checked on load.
class ForestClassifier : public PairClassifier {
 public:
  /// Throws std::runtime_error naming the file when it is missing, not a model, or of another version.
  static std::unique_ptr<ForestClassifier> load(const std::string& path);
  struct TrainOptions {
    int trees = 120;
    int max_depth = 14;
    int min_samples = 3;
    bool balance = true;       // weight classes inversely to their frequency
  };
  /// Trains on rows of features with labels (relation indices).
  static std::unique_ptr<ForestClassifier> train(const std::vector<std::array<float, kFeatures>>& x, const std::vector<int>& y,
                                                 const TrainOptions& options);
  void save(const std::string& path, const std::string& provenance) const;
  std::vector<Verdict> classify(const std::vector<std::array<float, kFeatures>>& pairs) override;
  ~ForestClassifier() override;
  struct Impl;

 private:
  ForestClassifier();
  std::unique_ptr<Impl> impl_;
};

/// A user's ONNX relation model through OpenCV DNN: input [N, kFeatures] float32, output [N, 5] scores
/// in kRelations order (logits or probabilities; the arg-max is taken, the confidence is the softmax).
class OnnxClassifier : public PairClassifier {
 public:
  explicit OnnxClassifier(const std::string& path);
  ~OnnxClassifier() override;
  std::vector<Verdict> classify(const std::vector<std::array<float, kFeatures>>& pairs) override;
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// The local scene graph of one frame: every ordered pair of visible tracks, classified; pairs whose
/// verdict is `none` or below min_confidence are left out. Track names are class#id. With `interiors`,
/// an "in" whose subject is not inside the container's interior (interior.hpp) becomes next_to: the
/// subject is beside the container, with the verdict's confidence.
msg::LocalSceneGraph local_graph(const msg::Tracks& tracks, PairClassifier& classifier, double min_confidence,
                                 const InteriorCheck* interiors = nullptr);
std::string track_name(const msg::Track& t);

}  // namespace sgflow::sgg2d
