#include "evaluate.hpp"

#include "frame.hpp"

#include <algorithm>
#include <numeric>

namespace sgflow::detector {

std::vector<GroundTruthBox> truth_boxes(const msg::RgbdFrame& f, unsigned min_pixels) {
  std::vector<GroundTruthBox> out;
  for (std::size_t i = 0; i < f.instance_names.size() && i < f.instance_boxes.size() && i < f.instance_pixels.size(); ++i) {
    if (f.instance_pixels[i] < min_pixels) continue;
    out.push_back({f.instance_names[i], i < f.instance_classes.size() ? f.instance_classes[i] : "", f.instance_boxes[i]});
  }
  return out;
}

void DetectionEvaluator::add(const std::vector<msg::Detection>& detections, const std::vector<GroundTruthBox>& truth) {
  for (const auto& t : truth) ++truth_[t.class_name];
  std::vector<std::size_t> order(detections.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return detections[a].score > detections[b].score; });
  std::vector<char> used(truth.size(), 0);
  for (const std::size_t i : order) {
    const auto& d = detections[i];
    double best = iou_;
    int match = -1;
    for (std::size_t t = 0; t < truth.size(); ++t) {
      if (used[t] || truth[t].class_name != d.class_name) continue;
      const double o = vision::iou(d.box, truth[t].box);
      if (o >= best) {
        best = o;
        match = static_cast<int>(t);
      }
    }
    if (match >= 0) used[static_cast<std::size_t>(match)] = 1;
    scored_[d.class_name].push_back({d.score, match >= 0});
  }
}

DetectionScore DetectionEvaluator::score() const {
  DetectionScore s;
  std::map<std::string, int> classes = truth_;
  for (const auto& [name, list] : scored_) classes.emplace(name, 0);
  int with_truth = 0;
  for (const auto& [name, n_truth] : classes) {
    ClassScore c;
    c.truth = n_truth;
    std::vector<Scored> list;
    if (auto it = scored_.find(name); it != scored_.end()) list = it->second;
    std::stable_sort(list.begin(), list.end(), [](const Scored& a, const Scored& b) { return a.score > b.score; });
    c.detections = static_cast<int>(list.size());
    // Precision/recall curve, then the area under its monotone (interpolated) envelope.
    std::vector<double> prec, rec;
    int tp = 0;
    for (std::size_t k = 0; k < list.size(); ++k) {
      tp += list[k].tp ? 1 : 0;
      prec.push_back(static_cast<double>(tp) / static_cast<double>(k + 1));
      rec.push_back(n_truth > 0 ? static_cast<double>(tp) / n_truth : 0.0);
    }
    c.true_positives = tp;
    if (n_truth > 0) {
      for (std::size_t k = prec.size(); k-- > 1;) prec[k - 1] = std::max(prec[k - 1], prec[k]);
      double prev_r = 0;
      for (std::size_t k = 0; k < prec.size(); ++k) {
        c.ap += (rec[k] - prev_r) * prec[k];
        prev_r = rec[k];
      }
      s.map50 += c.ap;
      ++with_truth;
    }
    s.truth += c.truth;
    s.detections += c.detections;
    s.true_positives += c.true_positives;
    s.per_class[name] = c;
  }
  if (with_truth > 0) s.map50 /= with_truth;
  s.precision = s.detections > 0 ? static_cast<double>(s.true_positives) / s.detections : 0.0;
  s.recall = s.truth > 0 ? static_cast<double>(s.true_positives) / s.truth : 0.0;
  return s;
}

}  // namespace sgflow::detector
