// Detection metrics against simulator ground truth: precision, recall and mAP@0.5 (all-point
// interpolated average precision per class, PASCAL VOC 2010+ / COCO style at one IoU threshold).
#pragma once

#include <sgflow/msg/perception.hpp>

#include <map>
#include <string>
#include <vector>

namespace sgflow::detector {

struct GroundTruthBox {
  std::string instance;
  std::string class_name;
  msg::Box2 box;
};

/// Ground-truth boxes of a simulator frame: instances with at least `min_pixels` visible pixels.
std::vector<GroundTruthBox> truth_boxes(const msg::RgbdFrame& frame, unsigned min_pixels);

struct ClassScore {
  int truth = 0, detections = 0, true_positives = 0;
  double ap = 0;
};

struct DetectionScore {
  int truth = 0, detections = 0, true_positives = 0;
  double precision = 0, recall = 0, map50 = 0;
  std::map<std::string, ClassScore> per_class;
};

class DetectionEvaluator {
 public:
  explicit DetectionEvaluator(double iou_threshold = 0.5) : iou_(iou_threshold) {}
  /// One frame: detections are matched greedily by score to unmatched same-class truth with IoU >= threshold.
  void add(const std::vector<msg::Detection>& detections, const std::vector<GroundTruthBox>& truth);
  [[nodiscard]] DetectionScore score() const;

 private:
  struct Scored {
    double score;
    bool tp;
  };
  double iou_;
  std::map<std::string, std::vector<Scored>> scored_;
  std::map<std::string, int> truth_;
};

}  // namespace sgflow::detector
