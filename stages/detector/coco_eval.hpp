// COCO-style box detection metrics, written from the COCO detection evaluation's published definitions:
// AP averaged over IoU thresholds .50:.05:.95, AP50, AP75, AP for small (area < 32^2), medium (< 96^2)
// and large objects, and AP per category. `sgflow eval detector --coco` is built on this.
//
// Definitions, per category c, area range a and IoU threshold t:
//  * Per image, the detections of c are sorted by score (descending, ties in input order) and only the
//    first max_dets are kept. Ground truth is ignored when it is a crowd region or its area (the
//    annotation's "area", else w*h) lies outside a. Each detection in turn takes the still unmatched
//    ground-truth box of c with the highest IoU >= t, looking at ignored ground truth only when no
//    other box qualifies; a crowd region is never used up. The IoU with a crowd region is
//    intersection / detection area.
//  * A detection matched to ignored ground truth is ignored, and so is an unmatched detection whose
//    box area lies outside a.
//  * Over all images, the kept detections are sorted by score; precision and recall follow the
//    cumulative true and false positives over the non-ignored ones, recall relative to the
//    non-ignored ground truth. Precision is made non-increasing from the right, and read at the 101
//    recall points 0, 0.01, ..., 1 (the first detection whose recall reaches the point; 0 past the last
//    recall reached). AP is the mean of those 101 values.
//  * A category without non-ignored ground truth in a has no AP there (it is left out of the means);
//    a mean over nothing is -1.
#pragma once

#include <sgflow/msg/geometry.hpp>

#include <map>
#include <string>
#include <vector>

namespace sgflow::detector {

struct CocoImage {
  long long id = 0;
  std::string file_name;
  int width = 0, height = 0;
};

struct CocoCategory {
  long long id = 0;
  std::string name;
};

struct CocoAnnotation {
  long long id = 0, image_id = 0, category_id = 0;
  msg::Box2 bbox;     // x, y, w, h in pixels
  double area = 0;    // "area" when given, else w*h
  bool iscrowd = false;
};

struct CocoDataset {
  std::vector<CocoImage> images;
  std::vector<CocoCategory> categories;
  std::vector<CocoAnnotation> annotations;
};

/// A detection in the COCO results format.
struct CocoDetection {
  long long image_id = 0, category_id = 0;
  msg::Box2 bbox;
  double score = 0;
};

/// Parses a COCO annotation file's text: "images" (id, file_name, width, height), "categories" (id,
/// name) and "annotations" (id, image_id, category_id, bbox [x,y,w,h], area, iscrowd). Throws
/// std::runtime_error naming `source` and the element (e.g. "annotations[3].bbox") on malformed JSON, a
/// missing or mistyped field, a box with a negative size, a duplicate id or a reference to an image or
/// category that is not there.
CocoDataset parse_coco(const std::string& text, const std::string& source);
CocoDataset read_coco(const std::string& path);

/// Parses a COCO results file's text: an array of {image_id, category_id, bbox, score}. Errors as
/// parse_coco's.
std::vector<CocoDetection> parse_coco_results(const std::string& text, const std::string& source);
std::vector<CocoDetection> read_coco_results(const std::string& path);

struct CocoClassScore {
  std::string name;
  int truth = 0;        // non-crowd ground-truth boxes
  int detections = 0;
  double ap = -1, ap50 = -1, ap75 = -1;  // -1: no ground truth of the class
};

struct CocoScores {
  double ap = -1, ap50 = -1, ap75 = -1;
  double ap_small = -1, ap_medium = -1, ap_large = -1;
  std::vector<CocoClassScore> per_class;  // in category id order
  int images = 0, truth = 0, detections = 0;
};

/// The metrics of `detections` against `gt`. Detections of an image or a category that `gt` does not
/// have are left out.
CocoScores evaluate_coco(const CocoDataset& gt, const std::vector<CocoDetection>& detections, int max_dets = 100);

}  // namespace sgflow::detector
