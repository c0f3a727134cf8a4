#include "coco_eval.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace sgflow::detector {

namespace {

using nlohmann::json;

json parse_text(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number no double holds
    throw std::runtime_error(source + ": not JSON (" + std::string(e.what()) + ")");
  }
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Field readers: each names the element it is reading in its error.
struct Reader {
  const std::string& source;
  [[noreturn]] void fail(const std::string& where, const std::string& what) const { throw std::runtime_error(source + ": " + where + ": " + what); }
  const json& field(const json& o, const std::string& where, const char* key) const {
    if (!o.is_object()) fail(where, "expected an object");
    const auto it = o.find(key);
    if (it == o.end()) fail(where, std::string("no \"") + key + "\"");
    return *it;
  }
  long long id(const json& o, const std::string& where, const char* key) const {
    const json& v = field(o, where, key);
    if (!v.is_number_integer()) fail(where + "." + key, "expected a whole number");
    return v.get<long long>();
  }
  double number(const json& v, const std::string& where) const {
    if (!v.is_number()) fail(where, "expected a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(where, "not a finite number");
    return d;
  }
  msg::Box2 box(const json& o, const std::string& where) const {
    const json& v = field(o, where, "bbox");
    if (!v.is_array() || v.size() != 4) fail(where + ".bbox", "expected [x, y, width, height]");
    const msg::Box2 b{number(v[0], where + ".bbox[0]"), number(v[1], where + ".bbox[1]"), number(v[2], where + ".bbox[2]"), number(v[3], where + ".bbox[3]")};
    if (b.width < 0 || b.height < 0) fail(where + ".bbox", "negative width or height");
    return b;
  }
  const json& array(const json& root, const char* key) const {
    if (!root.is_object()) throw std::runtime_error(source + ": expected a COCO annotation object {\"images\", \"categories\", \"annotations\"}");
    const auto it = root.find(key);
    if (it == root.end() || !it->is_array()) throw std::runtime_error(source + ": no \"" + key + "\" array");
    return *it;
  }
};

double area_of(const msg::Box2& b) { return b.width * b.height; }

double intersection(const msg::Box2& a, const msg::Box2& b) {
  const double w = std::min(a.x + a.width, b.x + b.width) - std::max(a.x, b.x);
  const double h = std::min(a.y + a.height, b.y + b.height) - std::max(a.y, b.y);
  return w > 0 && h > 0 ? w * h : 0.0;
}

// IoU of detection d with ground truth g; for a crowd region, the part of d inside it.
double overlap(const msg::Box2& d, const msg::Box2& g, bool crowd) {
  const double i = intersection(d, g);
  const double u = crowd ? area_of(d) : area_of(d) + area_of(g) - i;
  return u > 0 ? i / u : 0.0;
}

constexpr int kThresholds = 10;  // .50, .55, ..., .95
constexpr int kRecallPoints = 101;
// The thresholds and recall points as evenly spaced values are usually computed (i * step + start, the
// last one the end itself), so that an IoU or a recall that lands exactly on one compares as there.
double threshold(int t) { return t == kThresholds - 1 ? 0.95 : t * ((0.95 - 0.5) / (kThresholds - 1)) + 0.5; }
double recall_point(int k) { return k == kRecallPoints - 1 ? 1.0 : k * (1.0 / (kRecallPoints - 1)); }

struct AreaRange {
  double lo, hi;
};
constexpr std::array<AreaRange, 4> kAreas{{{0, 1e10}, {0, 32.0 * 32.0}, {32.0 * 32.0, 96.0 * 96.0}, {96.0 * 96.0, 1e10}}};  // all, small, medium, large

// One category in one area range: per IoU threshold, the 101 interpolated precisions, or nothing when
// the category has no non-ignored ground truth there.
struct Curve {
  bool defined = false;
  std::array<std::array<double, kRecallPoints>, kThresholds> precision{};
};

Curve evaluate_category(const std::vector<std::vector<const CocoAnnotation*>>& gt_per_image,
                        const std::vector<std::vector<const CocoDetection*>>& dt_per_image, const AreaRange& range) {
  Curve curve;
  struct Scored {
    double score;
    std::size_t order;  // image, then rank within it: ties keep this order
    std::array<signed char, kThresholds> state;  // 1 true positive, 0 false positive, -1 ignored
  };
  std::vector<Scored> all;
  int positives = 0;
  for (std::size_t img = 0; img < gt_per_image.size(); ++img) {
    // Ground truth: the non-ignored ones first (in input order), then the ignored.
    std::vector<const CocoAnnotation*> gts;
    std::vector<bool> ignored;
    for (int pass = 0; pass < 2; ++pass) {
      for (const auto* g : gt_per_image[img]) {
        const bool ig = g->iscrowd || g->area < range.lo || g->area > range.hi;
        if (ig != (pass == 1)) continue;
        gts.push_back(g);
        ignored.push_back(ig);
        if (!ig) ++positives;
      }
    }
    const auto& dts = dt_per_image[img];  // sorted by score, at most max_dets
    std::vector<std::vector<double>> iou(dts.size(), std::vector<double>(gts.size()));
    for (std::size_t d = 0; d < dts.size(); ++d)
      for (std::size_t g = 0; g < gts.size(); ++g) iou[d][g] = overlap(dts[d]->bbox, gts[g]->bbox, gts[g]->iscrowd);
    std::vector<Scored> rows(dts.size());
    for (std::size_t d = 0; d < dts.size(); ++d) rows[d] = {dts[d]->score, all.size() + d, {}};
    for (int t = 0; t < kThresholds; ++t) {
      std::vector<bool> used(gts.size(), false);
      for (std::size_t d = 0; d < dts.size(); ++d) {
        double best = std::min(threshold(t), 1 - 1e-10);
        int m = -1;
        for (std::size_t g = 0; g < gts.size(); ++g) {
          if (used[g] && !gts[g]->iscrowd) continue;
          if (m >= 0 && !ignored[static_cast<std::size_t>(m)] && ignored[g]) break;  // a real match beats any ignored one
          if (iou[d][g] < best) continue;
          best = iou[d][g];
          m = static_cast<int>(g);
        }
        signed char state;
        if (m >= 0) {
          used[static_cast<std::size_t>(m)] = true;
          state = ignored[static_cast<std::size_t>(m)] ? -1 : 1;
        } else {
          const double a = area_of(dts[d]->bbox);
          state = (a < range.lo || a > range.hi) ? -1 : 0;
        }
        rows[d].state[static_cast<std::size_t>(t)] = state;
      }
    }
    all.insert(all.end(), rows.begin(), rows.end());
  }
  if (positives == 0) return curve;
  curve.defined = true;
  std::stable_sort(all.begin(), all.end(), [](const Scored& x, const Scored& y) { return x.score > y.score; });
  for (int t = 0; t < kThresholds; ++t) {
    std::vector<double> recall, precision;
    double tp = 0, fp = 0;
    for (const auto& r : all) {
      const signed char s = r.state[static_cast<std::size_t>(t)];
      if (s < 0) continue;
      (s == 1 ? tp : fp) += 1;
      recall.push_back(tp / positives);
      precision.push_back(tp / (tp + fp + std::numeric_limits<double>::epsilon()));
    }
    for (std::size_t i = precision.size(); i-- > 1;) precision[i - 1] = std::max(precision[i - 1], precision[i]);
    auto& out = curve.precision[static_cast<std::size_t>(t)];
    for (int k = 0; k < kRecallPoints; ++k) {
      const double point = recall_point(k);
      const auto it = std::lower_bound(recall.begin(), recall.end(), point);  // first detection reaching the point
      out[static_cast<std::size_t>(k)] = it == recall.end() ? 0.0 : precision[static_cast<std::size_t>(it - recall.begin())];
    }
  }
  return curve;
}

// Mean of the precisions of the defined curves at the thresholds [t0, t1).
double mean_ap(const std::vector<const Curve*>& curves, int t0, int t1) {
  double sum = 0;
  long n = 0;
  for (const Curve* c : curves) {
    if (!c->defined) continue;
    for (int t = t0; t < t1; ++t) {
      for (double p : c->precision[static_cast<std::size_t>(t)]) sum += p;
      n += kRecallPoints;
    }
  }
  return n ? sum / static_cast<double>(n) : -1.0;
}

}  // namespace

CocoDataset parse_coco(const std::string& text, const std::string& source) {
  const json root = parse_text(text, source);
  const Reader r{source};
  CocoDataset out;
  std::set<long long> image_ids, category_ids, annotation_ids;
  const json& images = r.array(root, "images");
  for (std::size_t i = 0; i < images.size(); ++i) {
    const std::string where = "images[" + std::to_string(i) + "]";
    CocoImage im;
    im.id = r.id(images[i], where, "id");
    const json& f = r.field(images[i], where, "file_name");
    if (!f.is_string()) r.fail(where + ".file_name", "expected a string");
    im.file_name = f.get<std::string>();
    if (images[i].contains("width")) im.width = static_cast<int>(r.id(images[i], where, "width"));
    if (images[i].contains("height")) im.height = static_cast<int>(r.id(images[i], where, "height"));
    if (!image_ids.insert(im.id).second) r.fail(where + ".id", "image id " + std::to_string(im.id) + " appears twice");
    out.images.push_back(std::move(im));
  }
  const json& categories = r.array(root, "categories");
  for (std::size_t i = 0; i < categories.size(); ++i) {
    const std::string where = "categories[" + std::to_string(i) + "]";
    CocoCategory c;
    c.id = r.id(categories[i], where, "id");
    const json& n = r.field(categories[i], where, "name");
    if (!n.is_string()) r.fail(where + ".name", "expected a string");
    c.name = n.get<std::string>();
    if (!category_ids.insert(c.id).second) r.fail(where + ".id", "category id " + std::to_string(c.id) + " appears twice");
    out.categories.push_back(std::move(c));
  }
  const json& annotations = r.array(root, "annotations");
  for (std::size_t i = 0; i < annotations.size(); ++i) {
    const std::string where = "annotations[" + std::to_string(i) + "]";
    const json& o = annotations[i];
    CocoAnnotation a;
    a.id = o.is_object() && o.contains("id") ? r.id(o, where, "id") : static_cast<long long>(i) + 1;
    a.image_id = r.id(o, where, "image_id");
    a.category_id = r.id(o, where, "category_id");
    a.bbox = r.box(o, where);
    a.area = o.contains("area") ? r.number(o["area"], where + ".area") : area_of(a.bbox);
    if (o.contains("iscrowd")) {
      const json& c = o["iscrowd"];
      if (c.is_boolean()) a.iscrowd = c.get<bool>();
      else if (c.is_number_integer() && (c.get<long long>() == 0 || c.get<long long>() == 1)) a.iscrowd = c.get<long long>() == 1;
      else r.fail(where + ".iscrowd", "expected 0 or 1");
    }
    if (!image_ids.count(a.image_id)) r.fail(where + ".image_id", "no image " + std::to_string(a.image_id));
    if (!category_ids.count(a.category_id)) r.fail(where + ".category_id", "no category " + std::to_string(a.category_id));
    if (!annotation_ids.insert(a.id).second) r.fail(where + ".id", "annotation id " + std::to_string(a.id) + " appears twice");
    out.annotations.push_back(a);
  }
  return out;
}

CocoDataset read_coco(const std::string& path) { return parse_coco(read_text(path), path); }

std::vector<CocoDetection> parse_coco_results(const std::string& text, const std::string& source) {
  const json root = parse_text(text, source);
  const Reader r{source};
  if (!root.is_array()) throw std::runtime_error(source + ": expected an array of detections [{image_id, category_id, bbox, score}]");
  std::vector<CocoDetection> out;
  for (std::size_t i = 0; i < root.size(); ++i) {
    const std::string where = "[" + std::to_string(i) + "]";
    CocoDetection d;
    d.image_id = r.id(root[i], where, "image_id");
    d.category_id = r.id(root[i], where, "category_id");
    d.bbox = r.box(root[i], where);
    d.score = r.number(r.field(root[i], where, "score"), where + ".score");
    out.push_back(d);
  }
  return out;
}

std::vector<CocoDetection> read_coco_results(const std::string& path) { return parse_coco_results(read_text(path), path); }

CocoScores evaluate_coco(const CocoDataset& gt, const std::vector<CocoDetection>& detections, int max_dets) {
  CocoScores s;
  std::vector<long long> image_ids;
  for (const auto& im : gt.images) image_ids.push_back(im.id);
  std::sort(image_ids.begin(), image_ids.end());
  std::vector<CocoCategory> categories = gt.categories;
  std::sort(categories.begin(), categories.end(), [](const CocoCategory& a, const CocoCategory& b) { return a.id < b.id; });
  std::unordered_map<long long, std::size_t> image_index, category_index;
  for (std::size_t i = 0; i < image_ids.size(); ++i) image_index[image_ids[i]] = i;
  for (std::size_t c = 0; c < categories.size(); ++c) category_index[categories[c].id] = c;
  const std::size_t ni = image_ids.size(), nc = categories.size();
  // [category][image]
  std::vector<std::vector<std::vector<const CocoAnnotation*>>> gts(nc, std::vector<std::vector<const CocoAnnotation*>>(ni));
  std::vector<std::vector<std::vector<const CocoDetection*>>> dts(nc, std::vector<std::vector<const CocoDetection*>>(ni));
  s.images = static_cast<int>(ni);
  s.per_class.resize(nc);
  for (std::size_t c = 0; c < nc; ++c) s.per_class[c].name = categories[c].name;
  for (const auto& a : gt.annotations) {
    const auto i = image_index.find(a.image_id);
    const auto c = category_index.find(a.category_id);
    if (i == image_index.end() || c == category_index.end()) continue;
    gts[c->second][i->second].push_back(&a);
    if (!a.iscrowd) {
      ++s.truth;
      ++s.per_class[c->second].truth;
    }
  }
  for (const auto& d : detections) {
    const auto i = image_index.find(d.image_id);
    const auto c = category_index.find(d.category_id);
    if (i == image_index.end() || c == category_index.end()) continue;
    dts[c->second][i->second].push_back(&d);
  }
  for (auto& per_image : dts) {
    for (auto& list : per_image) {
      std::stable_sort(list.begin(), list.end(), [](const CocoDetection* a, const CocoDetection* b) { return a->score > b->score; });
      if (max_dets >= 0 && list.size() > static_cast<std::size_t>(max_dets)) list.resize(static_cast<std::size_t>(max_dets));
    }
  }
  std::vector<std::array<Curve, kAreas.size()>> curves(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    for (const auto& list : dts[c]) s.per_class[c].detections += static_cast<int>(list.size());
    s.detections += s.per_class[c].detections;
    for (std::size_t a = 0; a < kAreas.size(); ++a) curves[c][a] = evaluate_category(gts[c], dts[c], kAreas[a]);
    const std::vector<const Curve*> one{&curves[c][0]};
    s.per_class[c].ap = mean_ap(one, 0, kThresholds);
    s.per_class[c].ap50 = mean_ap(one, 0, 1);
    s.per_class[c].ap75 = mean_ap(one, 5, 6);
  }
  auto over_categories = [&](std::size_t a) {
    std::vector<const Curve*> out;
    for (const auto& c : curves) out.push_back(&c[a]);
    return out;
  };
  s.ap = mean_ap(over_categories(0), 0, kThresholds);
  s.ap50 = mean_ap(over_categories(0), 0, 1);
  s.ap75 = mean_ap(over_categories(0), 5, 6);
  s.ap_small = mean_ap(over_categories(1), 0, kThresholds);
  s.ap_medium = mean_ap(over_categories(2), 0, kThresholds);
  s.ap_large = mean_ap(over_categories(3), 0, kThresholds);
  return s;
}

}  // namespace sgflow::detector
