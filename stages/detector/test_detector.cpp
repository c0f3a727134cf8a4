// The detector family: palette files, segmentation of rendered tabletop views against their ground
// truth, the stages through the harness (bad frames, missing files), the metrics, and the OpenCV DNN
// backends (Yolo-Fastest on the shared photos; a tiny ONNX model the test writes).
#include "dnn.hpp"
#include "evaluate.hpp"
#include "segment.hpp"

#include "to_msg.hpp"
#include "world.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

using namespace sgflow;
using namespace sgflow::detector;

namespace {

const std::string kSource = SGFLOW_SOURCE_DIR;
const std::string kPalette = kSource + "/examples/models/tabletop_palette.yaml";

std::vector<msg::RgbdFrame> sweep(const std::string& scene, int views, int width = 320, int height = 240) {
  tabletop::WorldOptions o;
  o.width = width;
  o.height = height;
  o.views = views;
  tabletop::TabletopWorld world(tabletop::load_scene(kSource + "/examples/scenes/tabletop/" + scene), o);
  std::vector<msg::RgbdFrame> frames;
  const auto views_now = world.capture();
  for (std::size_t i = 0; i < views_now.size(); ++i) {
    frames.push_back(tabletop::to_frame(views_now[i], world.objects(), 0, static_cast<int>(i), static_cast<int>(views_now.size()), true));
  }
  return frames;
}

DetectionScore evaluate_segmenter(const std::vector<msg::RgbdFrame>& frames) {
  const Segmenter seg(Palette::load(kPalette), SegmentOptions{});
  DetectionEvaluator ev;
  for (const auto& f : frames) {
    std::vector<msg::Detection> dets;
    for (const auto& s : seg.segment(f).segments) dets.push_back(s.detection);
    ev.add(dets, truth_boxes(f, 150));
  }
  return ev.score();
}

}  // namespace

TEST(Palette, ParsesTheShippedPaletteAndNamesTheLineOfABadEntry) {
  const Palette p = Palette::load(kPalette);
  EXPECT_GT(p.classes.size(), 30u);
  try {
    Palette::parse("classes:\n  - {name: a, colors: [[0.1, 0.2, 0.3]], size: [0.1, 0.1, 0.1]}\n  - {name: b, colors: [[2, 0, 0]], size: [0.1, 0.1, 0.1]}\n", "p.yaml");
    FAIL() << "accepted a colour component of 2";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("p.yaml:3:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Palette::parse("classes: []\n", "p.yaml"), std::runtime_error);
  EXPECT_THROW(Palette::load("/nonexistent/palette.yaml"), std::runtime_error);
}

TEST(Segment, FindsTheObjectsOfEveryTaskWithTheirClasses) {
  for (const char* scene : {"task1_stack.yaml", "task2_fruit_bowl.yaml", "task3_microwave.yaml", "task4_tower.yaml", "task5_bowl_next_to_box.yaml"}) {
    const DetectionScore s = evaluate_segmenter(sweep(scene, 4));
    std::printf("%-28s truth %3d  detections %3d  precision %.3f  recall %.3f  mAP@0.5 %.3f\n", scene, s.truth, s.detections, s.precision, s.recall, s.map50);
    for (const auto& [name, c] : s.per_class) {
      if (c.true_positives < c.truth || c.true_positives < c.detections) std::printf("    %-14s truth %d det %d tp %d\n", name.c_str(), c.truth, c.detections, c.true_positives);
    }
    EXPECT_GE(s.precision, 0.8) << scene;
    EXPECT_GE(s.recall, 0.8) << scene;
  }
}
