// The detector family: palette files, segmentation of rendered tabletop views against their ground
// truth, the stages through the harness (bad frames, missing files), the metrics, and the OpenCV DNN
// backends (Yolo-Fastest on the shared photos; a tiny ONNX model the test writes).
#include "dnn.hpp"
#include "evaluate.hpp"
#include "segment.hpp"
#include "segment_reference.hpp"

#include "frame.hpp"
#include "testing/onnx_builder.hpp"
#include "to_msg.hpp"
#include "world.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <regex>
#include <sstream>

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

// Found by tests/fuzz/fuzz_palette: a tag alone (`name: !kiwi`) is an empty name, and `.nan`/`.inf` read as
// numbers, so a palette with a nameless class or a NaN size was accepted.
TEST(Palette, RefusesEmptyNamesNonFiniteNumbersAndNegativeShares) {
  const std::string ok_colors = "colors: [[0.1, 0.2, 0.3]]";
  for (const auto& [entry, expect] : std::vector<std::pair<std::string, std::string>>{
           {"{name: !kiwi, " + ok_colors + ", size: [0.1, 0.1, 0.1]}", "non-empty"},
           {"{name: a, " + ok_colors + ", size: [.nan, 0.1, 0.1]}", "finite"},
           {"{name: a, " + ok_colors + ", size: [0.1, .inf, 0.1]}", "finite"},
           {"{name: a, colors: [[0.1, .nan, 0.3]], size: [0.1, 0.1, 0.1]}", "finite"},
           {"{name: a, colors: [[0.1, 0.2, 0.3], [0.5, 0.5, 0.5]], mix: [1.5, -0.5], size: [0.1, 0.1, 0.1]}", "negative"},
           {"{name: a, " + ok_colors + ", size: [0.1, 0.1, 0.1], parts: [{name: door, size: [0.3, 0.02, .nan], state: open}]}", "finite"},
           {"{name: a, " + ok_colors + ", size: [0.1, 0.1, 0.1], parts: [{name: door, size: [0.3, 0.02, 0.2], state: ''}]}", "non-empty"}}) {
    try {
      (void)Palette::parse("classes:\n  - " + entry + "\n", "p.yaml");
      ADD_FAILURE() << "accepted " << entry;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << entry << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find("p.yaml:2:"), std::string::npos) << e.what();
    }
  }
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

TEST(Denoise, FillsSmallDepthHolesKeepsDepthStepsAndRemovesColourSpeckles) {
  // A 20x10 frame: depth 0.5 m left of column 10 and 0.7 m from it, with two single-pixel holes and a
  // 5x5 hole far from valid depth on the right; grey RGB with one speckle.
  msg::RgbdFrame f;
  f.intrinsics = {20, 10, 100, 100, 9.5, 4.5};
  f.rgb.assign(20 * 10 * 3, 100);
  f.depth.resize(200);
  for (int y = 0; y < 10; ++y) {
    for (int x = 0; x < 20; ++x) f.depth[static_cast<std::size_t>(y * 20 + x)] = x < 10 ? 0.5F : 0.7F;
  }
  f.depth[3 * 20 + 3] = 0.0F;
  f.depth[6 * 20 + 12] = 0.0F;
  for (int y = 0; y < 10; ++y) {
    for (int x = 15; x < 20; ++x) f.depth[static_cast<std::size_t>(y * 20 + x)] = y >= 2 && y < 8 ? 0.0F : 0.7F;
  }
  f.rgb[3 * (5 * 20 + 5)] = 255;
  msg::RgbdFrame g;
  denoise_frame(f, g);
  ASSERT_EQ(g.depth.size(), 200u);
  ASSERT_EQ(g.rgb.size(), 600u);
  EXPECT_FLOAT_EQ(g.depth[3 * 20 + 3], 0.5F);   // filled from its neighbours
  EXPECT_FLOAT_EQ(g.depth[6 * 20 + 12], 0.7F);
  for (int y = 0; y < 10; ++y) {
    EXPECT_FLOAT_EQ(g.depth[static_cast<std::size_t>(y * 20 + 9)], 0.5F) << y;  // the step stays where it was
    EXPECT_FLOAT_EQ(g.depth[static_cast<std::size_t>(y * 20 + 10)], 0.7F) << y;
  }
  EXPECT_EQ(g.depth[5 * 20 + 19], 0.0F);  // too few valid depths around: still no return
  EXPECT_EQ(g.rgb[3 * (5 * 20 + 5)], 100);  // the speckle is gone
}

TEST(Denoise, EqualsTheReferenceFilterOnRealisticFramesAndOnRandomOnesOfEverySmallSize) {
  std::vector<msg::RgbdFrame> frames;
  {
    tabletop::WorldOptions wo;
    wo.width = 160;
    wo.height = 120;
    wo.views = 3;
    wo.profile = "realistic";
    tabletop::TabletopWorld world(tabletop::load_scene(std::string(SGFLOW_SOURCE_DIR) + "/examples/scenes/tabletop/identity_fruit.yaml"), wo);
    const auto rendered = world.capture();
    for (std::size_t i = 0; i < rendered.size(); ++i) {
      frames.push_back(tabletop::to_frame(rendered[i], world.objects(), 0, static_cast<int>(i), static_cast<int>(rendered.size()), false));
    }
  }
  // Random frames: depths with holes, NaN, infinities and negative values, ties, and every size to 7x7.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  for (int w = 1; w <= 7; ++w) {
    for (int h = 1; h <= 7; ++h) {
      msg::RgbdFrame f;
      f.intrinsics = {static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h), 100, 100, 0.5 * w, 0.5 * h};
      for (int i = 0; i < 3 * w * h; ++i) f.rgb.push_back(static_cast<std::uint8_t>(rng() % 256));
      for (int i = 0; i < w * h; ++i) {
        const float r = u(rng);
        f.depth.push_back(r < 0.1F ? 0.0F : r < 0.13F ? std::numeric_limits<float>::quiet_NaN() : r < 0.16F ? std::numeric_limits<float>::infinity()
                                     : r < 0.18F ? -0.5F : r < 0.4F ? 0.75F : 0.3F + u(rng));
      }
      frames.push_back(std::move(f));
    }
  }
  ASSERT_GT(frames.size(), 49u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    msg::RgbdFrame a, b;
    denoise_frame(frames[k], a);
    reference::denoise_frame(frames[k], b);
    EXPECT_EQ(a.rgb, b.rgb) << "frame " << k;
    ASSERT_EQ(a.depth.size(), b.depth.size());
    for (std::size_t i = 0; i < a.depth.size(); ++i) ASSERT_EQ(a.depth[i], b.depth[i]) << "frame " << k << " pixel " << i;  // never NaN
    std::vector<float> scalar;  // the path a machine without SSE2 takes
    sgflow::detector::detail::median5x5_depth(frames[k].depth, scalar, static_cast<int>(frames[k].intrinsics.width), static_cast<int>(frames[k].intrinsics.height), false);
    EXPECT_EQ(scalar, b.depth) << "frame " << k;
  }
  msg::RgbdFrame bad = frames.back(), out;
  bad.depth.pop_back();
  EXPECT_THROW(denoise_frame(bad, out), std::invalid_argument);
}

TEST(FitPlane, LevelsAReportedPoseThatIsOffByADegreeOnTheTable) {
  // A frame rendered from the true pose, reported with a pose turned by 1.2 degrees and shifted 5 mm:
  // the table seen through the reported pose is off by more than the 6 mm foreground cut somewhere,
  // and within 2 mm everywhere once levelled.
  auto frames = sweep("task2_fruit_bowl.yaml", 3);
  msg::RgbdFrame f = frames[1];
  Eigen::Isometry3d error = Eigen::Isometry3d::Identity();
  error.translate(Eigen::Vector3d(0.003, -0.002, 0.005));
  error.rotate(Eigen::AngleAxisd(1.2 * 3.14159265358979 / 180.0, Eigen::Vector3d(1.0, 0.5, 0.0).normalized()));
  f.camera_in_base = vision::to_pose(vision::to_isometry(f.camera_in_base) * error, f.camera_in_base.parent, f.camera_in_base.child);
  auto worst_table_height = [](const msg::RgbdFrame& frame) {
    const vision::CameraModel cam = vision::CameraModel::of(frame);
    double worst = 0;
    for (int v = 0; v < cam.height; v += 3) {
      for (int u = 0; u < cam.width; u += 3) {
        const std::size_t i = static_cast<std::size_t>(v * cam.width + u);
        if (frame.instance_mask[i] != 0 || frame.depth[i] <= 0) continue;
        const Eigen::Vector3d p = cam.backproject(u, v, frame.depth[i]);
        if (std::abs(p.x() - 0.55) > 0.38 || std::abs(p.y()) > 0.58 || std::abs(p.z()) > 0.1) continue;  // the table top only
        worst = std::max(worst, std::abs(p.z()));
      }
    }
    return worst;
  };
  EXPECT_LT(worst_table_height(frames[1]), 1e-3);
  EXPECT_GT(worst_table_height(f), 0.006);
  ASSERT_TRUE(level_on_support_plane(f, 0.0));
  EXPECT_LT(worst_table_height(f), 0.002);
  // A frame with no table in view is left as it was.
  msg::RgbdFrame empty = frames[1];
  std::fill(empty.depth.begin(), empty.depth.end(), 0.0F);
  EXPECT_FALSE(level_on_support_plane(empty, 0.0));
}

TEST(Segment, SplitsAStackOfTouchingBlocksAndAKiwiInABowl) {
  const auto frames = sweep("task2_fruit_bowl.yaml", 2, 320, 240);  // fruit beside a bowl
  tabletop::WorldOptions o;
  o.width = 320;
  o.height = 240;
  o.views = 3;
  tabletop::TabletopWorld world(tabletop::parse_scene(R"(world: tabletop
objects:
  - {class: block, color: red, at: [0.5, -0.1]}
  - {class: block, color: blue, on: red_block_1}
  - {class: bowl, at: [0.6, 0.15]}
  - {class: kiwi, in: bowl_1}
)", "stack.yaml"), o);
  const Segmenter seg(Palette::load(kPalette), SegmentOptions{});
  const auto views = world.capture();
  for (std::size_t i = 0; i < views.size(); ++i) {
    const auto f = tabletop::to_frame(views[i], world.objects(), 0, static_cast<int>(i), 3, true);
    std::map<std::string, std::string> found;  // truth -> class
    for (const auto& s : seg.segment(f).segments) found[s.detection.truth] = s.detection.class_name;
    EXPECT_EQ(found["red_block_1"], "red_block") << "view " << i;
    EXPECT_EQ(found["blue_block_1"], "blue_block") << "view " << i;
    EXPECT_EQ(found["bowl_1"], "bowl") << "view " << i;
    EXPECT_EQ(found["kiwi_1"], "kiwi") << "view " << i;
  }
  (void)frames;
}

TEST(Segment, PositionsAndExtentsAreInTheBaseFrame) {
  const auto frames = sweep("task1_stack.yaml", 3);
  tabletop::TabletopWorld world(tabletop::load_scene(kSource + "/examples/scenes/tabletop/task1_stack.yaml"), tabletop::WorldOptions{});
  const Segmenter seg(Palette::load(kPalette), SegmentOptions{});
  int checked = 0;
  for (const auto& f : frames) {
    for (const auto& s : seg.segment(f).segments) {
      for (const auto& o : world.objects()) {
        if (o.name != s.detection.truth) continue;
        const auto& d = s.detection;
        ASSERT_TRUE(d.has_position);
        // The observed surface lies within the object's bounds (2 cm slack for the yaw).
        EXPECT_GE(d.extent_min.z, o.bottom() - 0.01) << o.name;
        EXPECT_LE(d.extent_max.z, o.top() + 0.01) << o.name;
        EXPECT_LT(std::hypot(d.position_in_base.x - o.position.x(), d.position_in_base.y - o.position.y()), 0.5 * o.size.head<2>().norm() + 0.02) << o.name;
        EXPECT_GT(d.depth, 0.2);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 6);
}

TEST(SegmentStage, EmitsOneDetectionListPerFrameAndEmptyOnesForBadFrames) {
  auto frames = sweep("task3_microwave.yaml", 2);
  sgflow::testing::StageHarness h("type: detector.segment\nparams: {palette: " + kPalette + "}\n");
  h.feed("frames", frames[0]);
  msg::RgbdFrame empty;
  h.feed("frames", empty);                              // no pixels
  msg::RgbdFrame cut = frames[1];
  cut.depth.resize(10);                                 // sizes do not match
  h.feed("frames", cut);
  msg::RgbdFrame nan = frames[1];
  for (std::size_t i = 0; i < nan.depth.size(); i += 7) nan.depth[i] = std::numeric_limits<float>::quiet_NaN();
  h.feed("frames", nan);                                // NaN depth: no return there
  h.run();
  const auto out = h.values<msg::Detections>("detections");
  ASSERT_EQ(out.size(), 4u);
  EXPECT_GE(out[0].detections.size(), 3u);
  EXPECT_TRUE(out[1].detections.empty());
  EXPECT_TRUE(out[2].detections.empty());
  EXPECT_GE(out[3].detections.size(), 3u);
  const auto& counters = h.result().stage("stage")->counters;
  EXPECT_EQ(counters.at("bad_frames"), 2);
  EXPECT_GT(counters.at("invalid_depth_pixels"), 1000);
}

// Issue 18, item 5: an open microwave door is part of the microwave. Alone in a view it once made a
// second microwave; joined to the body it stretched the body's bounds over the table in front, where a
// kiwi put down beside the microwave then looked "in" it.
TEST(SegmentStage, AnOpenDoorStaysInItsMicrowaveAndGivesItsState) {
  auto frames_of = [](const std::string& door) {
    tabletop::WorldOptions o;
    o.width = 320;
    o.height = 240;
    o.views = 8;
    tabletop::TabletopWorld world(tabletop::parse_scene("world: tabletop\nobjects:\n"
                                                        "  - {class: microwave, at: [0.78, -0.20], door: " + door + "}\n"
                                                        "  - {class: kiwi, at: [0.45, -0.22]}\n"
                                                        "  - {class: lemon, at: [0.52, 0.36]}\n",
                                                        "door.yaml"),
                                  o);
    std::vector<msg::RgbdFrame> frames;
    const auto views = world.capture();
    for (std::size_t i = 0; i < views.size(); ++i) frames.push_back(tabletop::to_frame(views[i], world.objects(), 0, static_cast<int>(i), 8, true));
    return frames;
  };
  for (const std::string door : {"open", "closed"}) {
    SCOPED_TRACE("door " + door);
    sgflow::testing::StageHarness h("type: detector.segment\nparams: {palette: " + kPalette + "}\n");
    const auto frames = frames_of(door);
    for (const auto& f : frames) h.feed("frames", f);
    h.run();
    const auto out = h.values<msg::Detections>("detections");
    ASSERT_EQ(out.size(), frames.size());
    int microwaves = 0, open = 0;
    for (const auto& ds : out) {
      int here = 0;
      for (const auto& d : ds.detections) {
        if (d.truth != "microwave_1") {
          EXPECT_TRUE(d.attributes.empty()) << d.class_name << " in view " << ds.view;
          continue;
        }
        ++here;
        EXPECT_EQ(d.class_name, "microwave") << "view " << ds.view;
        // The body spans x 0.62..0.94 and y -0.40..0.00; the open door stands out to x = 0.32.
        EXPECT_GE(d.extent_min.x, 0.58) << "view " << ds.view << ": the door is in the body's bounds";
        EXPECT_GE(d.extent_min.y, -0.44) << "view " << ds.view;
        open += d.attributes == std::vector<std::string>{"open"} ? 1 : 0;
        if (door == "closed") {
          EXPECT_TRUE(d.attributes.empty()) << "view " << ds.view;
        }
      }
      EXPECT_LE(here, 1) << "view " << ds.view << ": a second microwave";
      microwaves += here;
    }
    EXPECT_GE(microwaves, 4);
    const auto& counters = h.result().stage("stage")->counters;
    const auto count = [&](const char* k) { return counters.count(k) ? counters.at(k) : 0; };
    if (door == "open") {
      EXPECT_GE(open, 3) << "the open door was seen in few views";
      EXPECT_GT(count("parts_detached") + count("parts_split"), 0);
    } else {
      EXPECT_EQ(count("parts_detached") + count("parts_split"), 0);
    }
  }
}

TEST(Palette, PartsNeedANameASizeWidthFirstAndAState) {
  const auto bad = [](const std::string& parts) {
    try {
      (void)Palette::parse("classes:\n  - {name: oven, colors: [[0.5, 0.5, 0.5]], size: [0.4, 0.4, 0.3], parts: " + parts + "}\n", "p.yaml");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(bad("[{name: door, size: [0.3, 0.02, 0.25]}]").find("p.yaml:2:"), std::string::npos);
  EXPECT_NE(bad("[{name: door, size: [0.02, 0.3, 0.25], state: open}]").find("width first"), std::string::npos);
  EXPECT_NE(bad("door").find("parts must be a list"), std::string::npos);
  const Palette ok = Palette::parse("classes:\n  - {name: oven, colors: [[0.5, 0.5, 0.5]], size: [0.4, 0.4, 0.3], parts: [{name: door, size: [0.3, 0.02, 0.25], state: open}]}\n", "p.yaml");
  ASSERT_EQ(ok.classes.at(0).parts.size(), 1u);
  EXPECT_EQ(ok.classes.at(0).parts[0].state, "open");
}

// Issue 18: on the realistic profile, regions of the floor or a wall beyond the table, seen at an image's
// edge, were named box or bowl 1.1-1.4 m from every object, and "the box" became ambiguous. The
// workspace drops a segment whose centre lies outside it, and nothing else.
TEST(SegmentStage, TheWorkspaceDropsExactlyTheSegmentsCentredOutsideIt) {
  const auto frames = sweep("task5_bowl_next_to_box.yaml", 3);
  auto run = [&](const std::string& extra) {
    sgflow::testing::StageHarness h("type: detector.segment\nparams: {palette: " + kPalette + extra + "}\n");
    for (const auto& f : frames) h.feed("frames", f);
    EXPECT_EQ(h.run().outcome, RunResult::Outcome::kCompleted);
    const auto& counters = h.result().stage("stage")->counters;
    const auto it = counters.find("outside_workspace");
    return std::make_pair(h.values<msg::Detections>("detections"), it == counters.end() ? std::int64_t{0} : it->second);
  };
  const auto [all, none_outside] = run("");
  const auto [left, outside] = run(", workspace: [0.1, 1.0, 0.0, 0.65]");  // the table's half at y >= 0
  EXPECT_EQ(none_outside, 0);
  ASSERT_EQ(all.size(), frames.size());
  ASSERT_EQ(left.size(), frames.size());
  std::size_t kept = 0, dropped = 0;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    std::vector<std::string> want, got;
    auto key = [](const msg::Detection& d) {
      return d.class_name + "@" + std::to_string(d.box.x) + "," + std::to_string(d.box.y) + "," + std::to_string(d.box.width);
    };
    for (const auto& d : all[f].detections) {
      if (d.position_in_base.y >= 0.0) want.push_back(key(d));
      else ++dropped;
    }
    for (const auto& d : left[f].detections) {
      EXPECT_GE(d.position_in_base.y, 0.0) << d.class_name;
      got.push_back(key(d));
    }
    std::sort(want.begin(), want.end());
    std::sort(got.begin(), got.end());
    EXPECT_EQ(got, want) << "frame " << f;
    kept += got.size();
  }
  EXPECT_GT(kept, 3u);
  EXPECT_GT(dropped, 3u);  // the scene has objects on both halves: the test can fail both ways
  EXPECT_GE(outside, static_cast<std::int64_t>(dropped));

  for (const char* bad : {", workspace: [0.1, 1.0, 0.0]", ", workspace: [1.0, 0.1, 0.0, 0.65]"}) {
    sgflow::testing::StageHarness h("type: detector.segment\nparams: {palette: " + kPalette + bad + "}\n");
    h.feed("frames", frames[0]);
    const auto& r = h.run();
    EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed) << bad;
    EXPECT_NE(r.error.find("workspace"), std::string::npos) << r.error;
  }
}

TEST(SegmentStage, AMissingOrBrokenPaletteFailsAtOpenNamingTheFile) {
  sgflow::testing::StageHarness missing("type: detector.segment\nparams: {palette: /nonexistent/palette.yaml}\n");
  missing.feed("frames", msg::RgbdFrame{});
  const auto& r = missing.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("/nonexistent/palette.yaml"), std::string::npos) << r.error;

  const std::string bad = ::testing::TempDir() + "/bad_palette.yaml";
  std::ofstream(bad) << "classes:\n  - {name: x, colors: red, size: [1, 1, 1]}\n";
  sgflow::testing::StageHarness broken("type: detector.segment\nparams: {palette: " + bad + "}\n");
  broken.feed("frames", msg::RgbdFrame{});
  const auto& r2 = broken.run();
  EXPECT_EQ(r2.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r2.error.find("bad_palette.yaml:2:"), std::string::npos) << r2.error;
}

TEST(Metrics, AveragePrecisionOfARankedListIsTheAreaUnderItsEnvelope) {
  // Two truths; detections ranked TP, FP, TP: precision 1, 1/2, 2/3 at recall 1/2, 1/2, 1 -> AP = 1/2 + 1/2 * 2/3.
  DetectionEvaluator ev;
  std::vector<msg::Detection> d(3);
  d[0].box = {0, 0, 10, 10};
  d[0].score = 0.9;
  d[1].box = {50, 50, 10, 10};
  d[1].score = 0.8;
  d[2].box = {100, 0, 10, 10};
  d[2].score = 0.7;
  for (auto& x : d) x.class_name = "a";
  ev.add(d, {{"a_1", "a", {0, 0, 10, 10}}, {"a_2", "a", {100, 0, 10, 10}}});
  const auto s = ev.score();
  EXPECT_NEAR(s.map50, 0.5 + 0.5 * 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.precision, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.recall, 1.0, 1e-12);
}

TEST(Nms, KeepsTheBestOfOverlappingSameClassBoxesOnly) {
  const std::vector<msg::Box2> boxes{{0, 0, 10, 10}, {1, 1, 10, 10}, {1, 1, 10, 10}, {50, 50, 5, 5}};
  const auto kept = non_max_suppression(boxes, {0.8, 0.9, 0.7, 0.5}, {0, 0, 1, 0}, 0.45);
  EXPECT_EQ(kept, (std::vector<int>{1, 2, 3}));  // box 0 overlaps the better box 1; box 2 is another class
}

// ---- OpenCV DNN backends ---------------------------------------------------------------------------

namespace {

const std::string kYolo = kSource + "/../shared/data/yolo-fastest-1.1";

bool have_yolo() {
  std::error_code ec;
  return std::filesystem::is_regular_file(kYolo + "/yolo-fastest-1.1.weights", ec);
}

msg::RgbdFrame photo(const std::string& path) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error("cannot read " + path);
  msg::RgbdFrame f;
  f.intrinsics = {static_cast<std::uint32_t>(bgr.cols), static_cast<std::uint32_t>(bgr.rows), 500, 500, bgr.cols / 2.0, bgr.rows / 2.0};
  f.camera_in_base.orientation = {1, 0, 0, 0};
  f.rgb.resize(bgr.total() * 3);
  for (int i = 0; i < static_cast<int>(bgr.total()); ++i) {
    const auto& p = bgr.at<cv::Vec3b>(i / bgr.cols, i % bgr.cols);
    f.rgb[3 * static_cast<std::size_t>(i)] = p[2];
    f.rgb[3 * static_cast<std::size_t>(i) + 1] = p[1];
    f.rgb[3 * static_cast<std::size_t>(i) + 2] = p[0];
  }
  return f;
}

const msg::Detection* best_of(const std::vector<msg::Detection>& dets, const std::string& cls) {
  const msg::Detection* best = nullptr;
  for (const auto& d : dets) {
    if (d.class_name == cls && (!best || d.score > best->score)) best = &d;
  }
  return best;
}

// A YOLOv8-shaped ONNX model (output [1, 4 + 2, 16]) on a 64x64 input: a 16x16-stride convolution
// scores each cell's mean redness (R - G - B) and blueness (B - R - G); a constant adds each cell's box
// (centre of the cell, 16 x 16 pixels). A red patch filling a cell is therefore detected there.
std::string write_cell_detector(const std::string& path) {
  using namespace sgflow::testing::onnx;
  constexpr int C = 6, K = 16, G = 4;
  Tensor w{"W", {C, 3, K, K}, std::vector<float>(static_cast<std::size_t>(C) * 3 * K * K, 0.0F), {}};
  for (int y = 0; y < K * K; ++y) {
    const float a = 1.0F / (K * K);
    w.floats[static_cast<std::size_t>((4 * 3 + 0) * K * K + y)] = a;    // red: +R
    w.floats[static_cast<std::size_t>((4 * 3 + 1) * K * K + y)] = -a;   //      -G
    w.floats[static_cast<std::size_t>((4 * 3 + 2) * K * K + y)] = -a;   //      -B
    w.floats[static_cast<std::size_t>((5 * 3 + 2) * K * K + y)] = a;    // blue: +B
    w.floats[static_cast<std::size_t>((5 * 3 + 0) * K * K + y)] = -a;
    w.floats[static_cast<std::size_t>((5 * 3 + 1) * K * K + y)] = -a;
  }
  Tensor b{"B", {C}, std::vector<float>(C, 0.0F), {}};
  Tensor cells{"cells", {1, C, G, G}, std::vector<float>(static_cast<std::size_t>(C) * G * G, 0.0F), {}};
  for (int i = 0; i < G; ++i) {
    for (int j = 0; j < G; ++j) {
      cells.floats[static_cast<std::size_t>(0 * G * G + i * G + j)] = static_cast<float>(j * K + K / 2);
      cells.floats[static_cast<std::size_t>(1 * G * G + i * G + j)] = static_cast<float>(i * K + K / 2);
      cells.floats[static_cast<std::size_t>(2 * G * G + i * G + j)] = K;
      cells.floats[static_cast<std::size_t>(3 * G * G + i * G + j)] = K;
    }
  }
  Tensor shape{"shape", {3}, {}, {1, C, G * G}};
  Model m;
  m.input_name = "images";
  m.input_dims = {1, 3, G * K, G * K};
  m.output_name = "output0";
  m.output_dims = {1, C, G * G};
  m.initializers = {w, b, cells, shape};
  m.nodes = {Node{"Conv", {"images", "W", "B"}, {"conv"}, {{"kernel_shape", std::vector<std::int64_t>{K, K}}, {"strides", std::vector<std::int64_t>{K, K}}}},
             Node{"Add", {"conv", "cells"}, {"boxes"}, {}}, Node{"Reshape", {"boxes", "shape"}, {"output0"}, {}}};
  m.save(path);
  return path;
}

}  // namespace

TEST(Darknet, YoloFastestFindsTheDogAndThePersonInTheSharedPhotos) {
  if (!have_yolo()) GTEST_SKIP() << kYolo << " is absent (the shared data is not beside this checkout)";
  DnnOptions o;
  o.format = DnnFormat::kDarknet;
  o.model = kYolo + "/yolo-fastest-1.1.cfg";
  o.weights = kYolo + "/yolo-fastest-1.1.weights";
  o.classes_file = kYolo + "/coco.names";
  o.score_threshold = 0.3;
  DnnDetector det(o);
  EXPECT_EQ(det.model_classes(), 80);
  EXPECT_EQ(det.input_width(), 320);

  const auto dog = det.detect(photo(kYolo + "/dog.jpg"));
  const msg::Detection* d = best_of(dog, "dog");
  ASSERT_NE(d, nullptr) << "no dog in dog.jpg";
  // dog.jpg (768x576): the dog sits in the lower left quarter.
  EXPECT_LT(d->box.x + d->box.width / 2, 768 * 0.5);
  EXPECT_GT(d->box.y + d->box.height / 2, 576 * 0.5);
  EXPECT_GT(d->box.width * d->box.height, 0.03 * 768 * 576);
  EXPECT_NE(best_of(dog, "bicycle"), nullptr);

  const auto people = det.detect(photo(kYolo + "/person.jpg"));
  const msg::Detection* p = best_of(people, "person");
  ASSERT_NE(p, nullptr) << "no person in person.jpg";
  EXPECT_GT(p->box.height, p->box.width);  // a standing person
  EXPECT_NE(best_of(people, "dog"), nullptr);
  // The horse on the right: Yolo-Fastest (COCO mAP@0.5 24.4) calls it a sheep; any large animal there counts.
  bool animal = false;
  for (const auto& x : people) {
    animal = animal || ((x.class_name == "horse" || x.class_name == "sheep" || x.class_name == "cow") && x.box.x > 640 * 0.5 && x.box.height > 100);
  }
  EXPECT_TRUE(animal);
  for (const auto* list : {&dog, &people}) {
    for (const auto& x : *list) std::printf("  %s %.2f [%.0f %.0f %.0f %.0f]\n", x.class_name.c_str(), x.score, x.box.x, x.box.y, x.box.width, x.box.height);
  }
}

TEST(Darknet, AClassFileThatDoesNotMatchTheModelIsRefusedAtOpen) {
  if (!have_yolo()) GTEST_SKIP() << kYolo << " is absent (the shared data is not beside this checkout)";
  const std::string names = ::testing::TempDir() + "/three.names";
  std::ofstream(names) << "a\nb\nc\n";
  sgflow::testing::StageHarness h("type: detector.darknet\nparams: {cfg: " + kYolo + "/yolo-fastest-1.1.cfg, weights: " + kYolo +
                                  "/yolo-fastest-1.1.weights, classes: " + names + "}\n");
  h.feed("frames", msg::RgbdFrame{});
  const auto& r = h.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("lists 3 class names but"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("80 classes"), std::string::npos) << r.error;
}

TEST(Onnx, DecodesAYoloV8OutputWithLetterboxAndNms) {
  const std::string model = write_cell_detector(::testing::TempDir() + "/cells.onnx");
  const std::string names = ::testing::TempDir() + "/cells.names";
  std::ofstream(names) << "red_thing\nblue_thing\n";
  // A 128x128 grey frame (the model sees it at 64x64: one cell is 32x32 frame pixels) with a red patch
  // filling cell (row 1, column 2) and a blue one filling cell (3, 0).
  msg::RgbdFrame f;
  f.intrinsics = {128, 128, 100, 100, 64, 64};
  f.camera_in_base.orientation = {1, 0, 0, 0};
  f.rgb.assign(128 * 128 * 3, 128);
  for (int y = 0; y < 128; ++y) {
    for (int x = 0; x < 128; ++x) {
      auto* px = &f.rgb[3 * static_cast<std::size_t>(y * 128 + x)];
      if (y >= 32 && y < 64 && x >= 64 && x < 96) px[0] = 255, px[1] = 0, px[2] = 0;
      if (y >= 96 && x < 32) px[0] = 0, px[1] = 0, px[2] = 255;
    }
  }
  f.depth.assign(128 * 128, 2.0F);
  sgflow::testing::StageHarness h("type: detector.onnx\nparams: {model: " + model + ", classes: " + names + ", input_width: 64, input_height: 64, score_threshold: 0.5}\n");
  h.feed("frames", f);
  h.run();
  const auto out = h.values<msg::Detections>("detections");
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].detections.size(), 2u);
  const msg::Detection* red = best_of(out[0].detections, "red_thing");
  const msg::Detection* blue = best_of(out[0].detections, "blue_thing");
  ASSERT_TRUE(red && blue);
  EXPECT_NEAR(red->box.x, 64, 1e-3);
  EXPECT_NEAR(red->box.y, 32, 1e-3);
  EXPECT_NEAR(red->box.width, 32, 1e-3);
  EXPECT_NEAR(red->score, 1.0, 0.02);
  EXPECT_NEAR(blue->box.x, 0, 1e-3);
  EXPECT_NEAR(blue->box.y, 96, 1e-3);
  EXPECT_TRUE(red->has_position);
  EXPECT_NEAR(red->depth, 2.0, 1e-6);

  // A class file with another number of classes is refused with both counts.
  const std::string three = ::testing::TempDir() + "/cells3.names";
  std::ofstream(three) << "a\nb\nc\n";
  sgflow::testing::StageHarness bad("type: detector.onnx\nparams: {model: " + model + ", classes: " + three + ", input_width: 64, input_height: 64}\n");
  bad.feed("frames", f);
  const auto& r = bad.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("lists 3 class names but"), std::string::npos) << r.error;

  // A file that is not ONNX is refused naming it.
  const std::string junk = ::testing::TempDir() + "/junk.onnx";
  std::ofstream(junk) << "not a model";
  sgflow::testing::StageHarness broken("type: detector.onnx\nparams: {model: " + junk + ", classes: " + names + "}\n");
  broken.feed("frames", f);
  const auto& r2 = broken.run();
  EXPECT_EQ(r2.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r2.error.find("junk.onnx"), std::string::npos) << r2.error;
}

TEST(VisionImages, ReadsAFolderInNameOrderAndRefusesAnUndecodableFile) {
  const std::string dir = ::testing::TempDir() + "/sgflow_images";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  cv::Mat a(40, 60, CV_8UC3, cv::Scalar(255, 0, 0));  // blue in BGR
  cv::Mat b(40, 60, CV_8UC3, cv::Scalar(0, 0, 255));  // red
  cv::imwrite(dir + "/b.png", b);
  cv::imwrite(dir + "/a.png", a);
  std::ofstream(dir + "/notes.txt") << "not an image";
  sgflow::testing::StageHarness h("type: vision.images\nparams: {folder: " + dir + ", hfov_deg: 90}\n");
  h.run();
  const auto frames = h.values<msg::RgbdFrame>("frames");
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].intrinsics.width, 60u);
  EXPECT_NEAR(frames[0].intrinsics.fx, 30.0, 1e-9);  // 90 degrees across 60 pixels
  EXPECT_EQ(frames[0].rgb[2], 255);                   // a.png first, blue, as RGB
  EXPECT_EQ(frames[1].rgb[0], 255);
  EXPECT_TRUE(frames[0].depth.empty());
  EXPECT_TRUE(vision::check_frame(frames[0], false).empty());

  std::ofstream(dir + "/c.jpg") << "broken";
  sgflow::testing::StageHarness broken("type: vision.images\nparams: {folder: " + dir + "}\n");
  const auto& r = broken.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("c.jpg: cannot be decoded"), std::string::npos) << r.error;
}

TEST(VisionAnnotate, WritesOnePngPerFrameWithTheDetectionsDrawn) {
  const auto frames = sweep("task1_stack.yaml", 2);
  const Segmenter seg(Palette::load(kPalette), SegmentOptions{});
  const std::string dir = ::testing::TempDir() + "/sgflow_annotate";
  std::filesystem::remove_all(dir);
  sgflow::testing::StageHarness h("type: vision.annotate\nparams: {out: " + dir + "}\n");
  for (const auto& f : frames) {
    msg::Detections d;
    for (const auto& s : seg.segment(f).segments) d.detections.push_back(s.detection);
    h.feed("frames", f);
    h.feed("detections", d);
  }
  h.run();
  for (int v = 0; v < 2; ++v) {
    const std::string file = dir + "/view_00_00" + std::to_string(v) + ".png";
    const cv::Mat img = cv::imread(file);
    ASSERT_FALSE(img.empty()) << file;
    EXPECT_EQ(img.cols, 320 + 260);  // the view and the relation panel
  }
  EXPECT_GE(h.result().stage("stage")->counters.at("objects_drawn"), 6);
}

// Issue 26: no yaml-cpp exception escapes the palette reader; every error names FILE:LINE:COL.
TEST(Palette, MutatedPalettesGiveOnlyPositionedErrors) {
  std::ifstream in(kPalette);
  std::stringstream text;
  text << in.rdbuf();
  std::size_t tried = 0, refused = 0;
  for (const auto& m : sgflow::testing::yaml_mutations(text.str(), 600)) {
    ++tried;
    try {
      Palette::parse(m.text, "p.yaml");
    } catch (const std::runtime_error& e) {
      ++refused;
      EXPECT_TRUE(std::regex_search(e.what(), std::regex("^p\\.yaml:[0-9]+:[0-9]+: "))) << m.what << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).find("bad conversion"), std::string::npos) << m.what << ": " << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << m.what << ": escaped " << e.what();
    }
  }
  EXPECT_GT(tried, 100u);
  EXPECT_GT(refused, tried / 2);
  auto message = [](const std::string& yaml) {
    try {
      Palette::parse(yaml, "p.yaml");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message("classes:\n  - {name: [a], colors: [[0.1, 0.2, 0.3]], size: [0.1, 0.1, 0.1]}\n"), "p.yaml:2:12: a class's name must be a single, non-empty value");
  EXPECT_EQ(message("classes:\n  - {name: a, colors: [[0.1, 0.2, 0.3]], mix: [{x: 1}], size: [0.1, 0.1, 0.1]}\n"),
            "p.yaml:2:48: class 'a': a share of mix must be a number");
  EXPECT_EQ(message("classes: {name: a}\n"), "p.yaml:1:1: a palette file is a mapping with a `classes:` list");
  EXPECT_EQ(message("classes:\n  - ~\n"), "p.yaml:2:5: a class needs name, colors and size");
}
