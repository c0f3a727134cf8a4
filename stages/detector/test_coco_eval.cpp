// COCO-style detection metrics (coco_eval.hpp) on hand-made annotation sets; every expected value is
// worked out by hand in the comments. Recall points are 0, 0.01, ..., 1 (101 of them); "r <= 1/3" counts
// the 34 points 0 .. 0.33, "1/3 < r <= 2/3" the 33 points 0.34 .. 0.66, "r > 2/3" the 34 points 0.67 .. 1.
#include "coco_eval.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>

using namespace sgflow::detector;

namespace {

// Four images, two categories (cup 1, bowl 2). Boxes are 40x40 (area 1600: medium) unless noted.
//  image 1: cups G1 [0,0,40,40], G2 [100,0,40,40].
//           D1 = G1 exactly, score .9; D2 [108,0,40,40], score .8: IoU with G2 = 32*40 / (3200 - 1280) = 2/3,
//           a true positive at IoU .50-.65 (4 thresholds), a false positive at .70-.95 (6).
//  image 2: bowl G3 [0,0,40,40]. F [200,200,40,40], score .9, overlaps nothing (ranked first); D3 = G3, score .5.
//  image 3: cup G4 [0,0,40,40] and a cup crowd region C [100,100,100,100].
//           D4 [110,110,30,30], score .95, lies inside C (IoU with a crowd region = 900/900 = 1): ignored.
//           D5 = G4, score .7.
//  image 4: bowls G5 [0,0,100,100] (area 10000: large), G6 [200,0,20,20] (area 400: small, missed).
//           D6 = G5, score .6.
const char* kAnnotations = R"({
  "images": [{"id": 1, "file_name": "a.png", "width": 320, "height": 240}, {"id": 2, "file_name": "b.png", "width": 320, "height": 240},
             {"id": 3, "file_name": "c.png", "width": 320, "height": 240}, {"id": 4, "file_name": "d.png", "width": 320, "height": 240}],
  "categories": [{"id": 1, "name": "cup"}, {"id": 2, "name": "bowl"}],
  "annotations": [
    {"id": 1, "image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "area": 1600, "iscrowd": 0},
    {"id": 2, "image_id": 1, "category_id": 1, "bbox": [100, 0, 40, 40], "area": 1600, "iscrowd": 0},
    {"id": 3, "image_id": 2, "category_id": 2, "bbox": [0, 0, 40, 40], "area": 1600, "iscrowd": 0},
    {"id": 4, "image_id": 3, "category_id": 1, "bbox": [0, 0, 40, 40], "area": 1600, "iscrowd": 0},
    {"id": 5, "image_id": 3, "category_id": 1, "bbox": [100, 100, 100, 100], "area": 10000, "iscrowd": 1},
    {"id": 6, "image_id": 4, "category_id": 2, "bbox": [0, 0, 100, 100], "area": 10000, "iscrowd": 0},
    {"id": 7, "image_id": 4, "category_id": 2, "bbox": [200, 0, 20, 20], "area": 400, "iscrowd": 0}
  ]})";

const char* kDetections = R"([
  {"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.9},
  {"image_id": 1, "category_id": 1, "bbox": [108, 0, 40, 40], "score": 0.8},
  {"image_id": 2, "category_id": 2, "bbox": [200, 200, 40, 40], "score": 0.9},
  {"image_id": 2, "category_id": 2, "bbox": [0, 0, 40, 40], "score": 0.5},
  {"image_id": 3, "category_id": 1, "bbox": [110, 110, 30, 30], "score": 0.95},
  {"image_id": 3, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.7},
  {"image_id": 4, "category_id": 2, "bbox": [0, 0, 100, 100], "score": 0.6}
])";

CocoDataset one_image(const std::string& annotations) {
  return parse_coco(R"({"images": [{"id": 1, "file_name": "x.png"}], "categories": [{"id": 1, "name": "cup"}], "annotations": [)" + annotations + "]}",
                    "<test>");
}
std::vector<CocoDetection> dets(const std::string& list) { return parse_coco_results("[" + list + "]", "<test>"); }

}  // namespace

// One image, G1 and G2 (above, image 1), D1 and D2. IoU .50-.65: both true positives, precision 1 up to
// recall 1: AP 1. IoU .70-.95: D1 TP (recall .5, precision 1), D2 FP (recall .5, precision .5): precision
// 1 at the 51 points r <= .5, 0 above: AP = 51/101. AP50 = 1, AP75 = 51/101 (about .5);
// AP@[.5:.95] = (4 * 1 + 6 * 51/101) / 10 = 710/1010.
TEST(CocoEval, Ap50IsOneButAp75IsAboutHalf) {
  const auto gt = one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40]}, {"image_id": 1, "category_id": 1, "bbox": [100, 0, 40, 40]})");
  const auto s = evaluate_coco(gt, dets(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.9},
                                           {"image_id": 1, "category_id": 1, "bbox": [108, 0, 40, 40], "score": 0.8})"));
  EXPECT_NEAR(s.ap50, 1.0, 1e-12);
  EXPECT_NEAR(s.ap75, 51.0 / 101, 1e-12);
  EXPECT_NEAR(s.ap, 710.0 / 1010, 1e-12);
  EXPECT_NEAR(s.ap_medium, 710.0 / 1010, 1e-12);  // both boxes are medium
  EXPECT_EQ(s.ap_small, -1);                      // no small ground truth
  EXPECT_EQ(s.ap_large, -1);
}

// A false positive ranked first: FP (recall 0, precision 0), then the TP (recall 1, precision .5). Made
// non-increasing from the right, precision is .5 everywhere: AP = .5 at every IoU.
TEST(CocoEval, FalsePositiveRankedFirstHalvesPrecision) {
  const auto gt = one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40]})");
  const auto s = evaluate_coco(gt, dets(R"({"image_id": 1, "category_id": 1, "bbox": [200, 200, 40, 40], "score": 0.9},
                                           {"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.5})"));
  EXPECT_NEAR(s.ap, 0.5, 1e-12);
  EXPECT_NEAR(s.ap50, 0.5, 1e-12);
  EXPECT_NEAR(s.ap75, 0.5, 1e-12);
  // Ranked last instead, the false positive costs nothing: AP 1.
  const auto t = evaluate_coco(gt, dets(R"({"image_id": 1, "category_id": 1, "bbox": [200, 200, 40, 40], "score": 0.1},
                                           {"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.5})"));
  EXPECT_NEAR(t.ap, 1.0, 1e-12);
}

// Image 3: D4 inside the crowd region is ignored, D5 is the only counted detection, a TP: AP 1. With the
// same region not marked as a crowd, D4 (IoU 900/10000 = .09) is a false positive ranked first and the
// region is a second, missed object: FP (r 0, p 0), TP (r .5, p .5): precision .5 at the 51 points
// r <= .5: AP = .5 * 51/101.
TEST(CocoEval, CrowdRegionIsIgnored) {
  const std::string g = R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40]}, {"image_id": 1, "category_id": 1, "bbox": [100, 100, 100, 100], "iscrowd": )";
  const auto d = dets(R"({"image_id": 1, "category_id": 1, "bbox": [110, 110, 30, 30], "score": 0.95},
                         {"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.7})");
  const auto crowd = evaluate_coco(one_image(g + "1}"), d);
  EXPECT_NEAR(crowd.ap, 1.0, 1e-12);
  EXPECT_EQ(crowd.truth, 1);
  const auto plain = evaluate_coco(one_image(g + "0}"), d);
  EXPECT_NEAR(plain.ap, 0.5 * 51 / 101, 1e-12);
  EXPECT_EQ(plain.truth, 2);
}

// Two objects, one detected exactly: recall .5 at precision 1: AP = 51/101 at every IoU.
TEST(CocoEval, MissedObjectHalvesRecall) {
  const auto gt = one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40]}, {"image_id": 1, "category_id": 1, "bbox": [100, 0, 40, 40]})");
  const auto s = evaluate_coco(gt, dets(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.9})"));
  EXPECT_NEAR(s.ap, 51.0 / 101, 1e-12);
  // No detection at all: recall 0, AP 0 (not -1: there is ground truth).
  EXPECT_NEAR(evaluate_coco(gt, {}).ap, 0.0, 1e-12);
}

// The four images together.
// cup (all areas): 3 counted objects G1 G2 G4 (C is a crowd). By score: D4 .95 (ignored), D1 .9 TP, D2 .8,
//   D5 .7 TP. IoU .50-.65: three TPs, AP 1. IoU .70-.95: D1 TP (r 1/3, p 1), D2 FP (r 1/3, p 1/2), D5 TP
//   (r 2/3, p 2/3); from the right: p = 1, 2/3, 2/3; r <= 1/3: 1 (34 points), 1/3 < r <= 2/3: 2/3 (33),
//   above: 0. AP = (34 + 22)/101 = 56/101. cup AP = (4 + 6 * 56/101)/10 = 740/1010; AP50 1; AP75 56/101.
// bowl (all areas): 3 objects G3 G5 G6. By score: F .9 FP (r 0, p 0), D6 .6 TP (r 1/3, p 1/2), D3 .5 TP
//   (r 2/3, p 2/3), at every IoU; from the right p = 2/3 everywhere up to r 2/3: 67 points of 2/3:
//   AP = AP50 = AP75 = 134/303.
// Mean over the categories: AP = (740/1010 + 134/303)/2, AP50 = (1 + 134/303)/2, AP75 = (56/101 + 134/303)/2.
// small (< 32^2): only G6 counts (cup: none, left out). F (1600, unmatched) is outside the range:
//   ignored; D6 and D3 match ignored ground truth: ignored. Nothing counted, recall 0: AP_small = 0.
// medium: cup as in all areas (740/1010). bowl: only G3 counts; F (1600) a FP ranked first, D6 matched
//   to G5 (ignored here), D3 TP: p .5 everywhere: .5. AP_medium = (740/1010 + .5)/2.
// large (> 96^2): cup: none (C is a crowd), left out. bowl: G5 counts; D6 TP; F and D3 unmatched or
//   matched to ignored ground truth, and F (1600) is outside the range: AP_large = 1.
TEST(CocoEval, HandMadeSetOfFourImagesAndTwoCategories) {
  const auto gt = parse_coco(kAnnotations, "<annotations>");
  const auto s = evaluate_coco(gt, parse_coco_results(kDetections, "<detections>"));
  const double cup = 740.0 / 1010, bowl = 134.0 / 303;
  EXPECT_NEAR(s.ap, (cup + bowl) / 2, 1e-12);
  EXPECT_NEAR(s.ap50, (1 + bowl) / 2, 1e-12);
  EXPECT_NEAR(s.ap75, (56.0 / 101 + bowl) / 2, 1e-12);
  EXPECT_NEAR(s.ap_small, 0.0, 1e-12);
  EXPECT_NEAR(s.ap_medium, (cup + 0.5) / 2, 1e-12);
  EXPECT_NEAR(s.ap_large, 1.0, 1e-12);
  ASSERT_EQ(s.per_class.size(), 2u);
  EXPECT_EQ(s.per_class[0].name, "cup");
  EXPECT_NEAR(s.per_class[0].ap, cup, 1e-12);
  EXPECT_NEAR(s.per_class[0].ap50, 1.0, 1e-12);
  EXPECT_NEAR(s.per_class[0].ap75, 56.0 / 101, 1e-12);
  EXPECT_EQ(s.per_class[0].truth, 3);
  EXPECT_EQ(s.per_class[0].detections, 4);
  EXPECT_EQ(s.per_class[1].name, "bowl");
  EXPECT_NEAR(s.per_class[1].ap, bowl, 1e-12);
  EXPECT_EQ(s.images, 4);
  EXPECT_EQ(s.truth, 6);
  EXPECT_EQ(s.detections, 7);
}

// max_dets: per image and category, only the best-scoring ones count. With max_dets 1 in the first test's
// image, D2 is dropped: recall .5 at precision 1 at every IoU: 51/101.
TEST(CocoEval, MaxDetsKeepsTheBestScoringPerImage) {
  const auto gt = one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40]}, {"image_id": 1, "category_id": 1, "bbox": [100, 0, 40, 40]})");
  const auto d = dets(R"({"image_id": 1, "category_id": 1, "bbox": [100, 0, 40, 40], "score": 0.8},
                         {"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40], "score": 0.9})");
  EXPECT_NEAR(evaluate_coco(gt, d, 1).ap, 51.0 / 101, 1e-12);
  EXPECT_NEAR(evaluate_coco(gt, d, 100).ap, 1.0, 1e-12);
}

// Malformed files: the error names the source and the element.
TEST(CocoEval, MalformedInputIsNamed) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([] { parse_coco("{", "ann.json"); }).rfind("ann.json: not JSON", 0), 0u);
  EXPECT_EQ(message([] { parse_coco("{\"images\": [], \"x\": 1e400}", "ann.json"); }).rfind("ann.json: not JSON", 0), 0u);  // a number no double holds
  EXPECT_EQ(message([] { parse_coco(R"({"images": [], "categories": []})", "ann.json"); }), "ann.json: no \"annotations\" array");
  EXPECT_EQ(message([] { one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40]})"); }),
            "<test>: annotations[0].bbox: expected [x, y, width, height]");
  EXPECT_EQ(message([] { one_image(R"({"image_id": 2, "category_id": 1, "bbox": [0, 0, 4, 4]})"); }), "<test>: annotations[0].image_id: no image 2");
  EXPECT_EQ(message([] { one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, -4, 4]})"); }), "<test>: annotations[0].bbox: negative width or height");
  EXPECT_EQ(message([] { parse_coco_results(R"([{"image_id": 1, "category_id": 1, "bbox": [0, 0, 4, 4]}])", "det.json"); }), "det.json: [0]: no \"score\"");
  EXPECT_EQ(message([] { read_coco("/nonexistent/ann.json"); }), "/nonexistent/ann.json: cannot read");
}

// An IoU exactly on a threshold counts as reaching it: D [0,0,40,30] on G [0,0,40,40] has IoU 1200/1600
// = .75 exactly: a TP at the six thresholds .50-.75 (AP 1 each), a FP above (AP 0): AP75 = 1, AP = .6.
TEST(CocoEval, AnIouExactlyOnAThresholdReachesIt) {
  const auto gt = one_image(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 40]})");
  const auto s = evaluate_coco(gt, dets(R"({"image_id": 1, "category_id": 1, "bbox": [0, 0, 40, 30], "score": 0.9})"));
  EXPECT_NEAR(s.ap75, 1.0, 1e-12);
  EXPECT_NEAR(s.ap, 0.6, 1e-12);
}
