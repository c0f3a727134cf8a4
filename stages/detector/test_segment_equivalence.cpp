// detector.segment against the segmenter it replaced (segment_reference.cpp, issue 21): the same
// segments, classes, scores, boxes, positions, extents, depths, pixel lists and counters, exactly (the
// new code computes every figure from the same values in the same order, so no tolerance is needed).
// Frames: every frame `sgflow eval detector` scores with its defaults (20 episodes from seed 1000 over the
// five tasks' scenes, 320x240, the episodes run through the stages as there), the 640x480 crowded table
// of `sgflow eval latency` and `sgflow eval segment-bench`, and noisy frames that fragment the regions.
#include "parts.hpp"
#include "segment.hpp"
#include "segment_reference.hpp"

#include "episodes.hpp"
#include "to_msg.hpp"
#include "world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

using namespace sgflow;
using namespace sgflow::detector;

namespace {

const std::string kSource = SGFLOW_SOURCE_DIR;
const std::string kPalette = kSource + "/examples/models/tabletop_palette.yaml";

// The scenes `sgflow eval detector` cycles through by default (stages/tools/common.hpp: task_scenes).
std::vector<std::string> task_scenes() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(kSource + "/examples/scenes/tabletop")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("task", 0) == 0 && e.path().extension() == ".yaml") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string describe(const msg::Vector3& v) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << v.x << ", " << v.y << ", " << v.z << ")";
  return s.str();
}

bool same(const msg::Vector3& a, const msg::Vector3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// "" when the detections are equal in every field, else the first difference.
std::string difference(const msg::Detection& a, const msg::Detection& b) {
  std::ostringstream s;
  s.precision(17);
  if (a.box.x != b.box.x || a.box.y != b.box.y || a.box.width != b.box.width || a.box.height != b.box.height) {
    s << "box (" << a.box.x << ", " << a.box.y << ", " << a.box.width << ", " << a.box.height << ") vs (" << b.box.x << ", " << b.box.y << ", "
      << b.box.width << ", " << b.box.height << ")";
  } else if (a.class_name != b.class_name) {
    s << "class " << a.class_name << " vs " << b.class_name;
  } else if (a.score != b.score) {
    s << "score " << a.score << " vs " << b.score;
  } else if (a.has_position != b.has_position || !same(a.position_in_base, b.position_in_base)) {
    s << "position " << describe(a.position_in_base) << " vs " << describe(b.position_in_base);
  } else if (!same(a.extent_min, b.extent_min) || !same(a.extent_max, b.extent_max)) {
    s << "extent " << describe(a.extent_min) << ".." << describe(a.extent_max) << " vs " << describe(b.extent_min) << ".." << describe(b.extent_max);
  } else if (a.depth != b.depth) {
    s << "depth " << a.depth << " vs " << b.depth;
  } else if (a.pixels != b.pixels) {
    s << "pixels " << a.pixels << " vs " << b.pixels;
  } else if (a.truth != b.truth) {
    s << "truth " << a.truth << " vs " << b.truth;
  }
  return s.str();
}

// "" when the results are equal, else what differs (new vs reference).
std::string difference(const SegmentResult& got, const SegmentResult& want) {
  std::ostringstream s;
  if (got.unknown != want.unknown) s << "unknown " << got.unknown << " vs " << want.unknown << "; ";
  if (got.foreground_pixels != want.foreground_pixels) s << "foreground " << got.foreground_pixels << " vs " << want.foreground_pixels << "; ";
  if (got.invalid_depth != want.invalid_depth) s << "invalid depth " << got.invalid_depth << " vs " << want.invalid_depth << "; ";
  if (got.segments.size() != want.segments.size()) {
    s << got.segments.size() << " segments vs " << want.segments.size();
    return s.str();
  }
  for (std::size_t k = 0; k < got.segments.size(); ++k) {
    const Segment& a = got.segments[k];
    const Segment& b = want.segments[k];
    if (const std::string d = difference(a.detection, b.detection); !d.empty()) s << "segment " << k << ": " << d << "; ";
    if (a.cost != b.cost) s << "segment " << k << ": cost differs; ";
    if (a.pixels != b.pixels) s << "segment " << k << ": pixel lists differ; ";
  }
  return s.str();
}

struct Tally {
  int frames = 0, segments = 0, unknown = 0;
};

void expect_same(const Segmenter& seg, const Palette& palette, const msg::RgbdFrame& f, const std::string& what, Tally& t) {
  const SegmentResult got = seg.segment(f);
  const SegmentResult want = reference::segment(palette, SegmentOptions{}, f);
  EXPECT_EQ(difference(got, want), "") << what;
  ++t.frames;
  t.segments += static_cast<int>(want.segments.size());
  t.unknown += want.unknown;
}

std::vector<msg::RgbdFrame> render(const std::string& scene, tabletop::WorldOptions o) {
  tabletop::TabletopWorld world(tabletop::load_scene(scene), o);
  std::vector<msg::RgbdFrame> frames;
  const auto views = world.capture();
  for (std::size_t i = 0; i < views.size(); ++i) {
    frames.push_back(tabletop::to_frame(views[i], world.objects(), 0, static_cast<int>(i), static_cast<int>(views.size()), true));
  }
  return frames;
}

}  // namespace

// The frames `sgflow eval detector` scores, with the options it runs with by default: what the stage
// emitted in the graph, and the segmenter called here, against the reference.
TEST(SegmentEquivalence, TheEvaluationFramesGiveTheReferenceOutput) {
  tools::EpisodeOptions o;
  o.scenes = task_scenes();
  o.palette = kPalette;
  o.seed = 1000;  // sgflow eval's defaults (stages/tools/eval_cli.cpp)
  o.episodes = 20;
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // Instrumented and unoptimised, the 20 episodes take 12 minutes on two cores (CI's ASan stage): there
  // the first 7, one per scene (episodes take the scenes in turn); the normal build checks all 20.
  o.episodes = 7;
  constexpr int kFrames = -1;
#else
  constexpr int kFrames = 472;  // the frame count `sgflow eval detector` reports
#endif
  ASSERT_EQ(o.scenes.size(), 7U);
  const Palette palette = Palette::load(kPalette);
  const Segmenter seg(palette, SegmentOptions{});
  Tally t;
  int stage_detections = 0;
  tools::run_episodes(o, [&](const tools::Sweep& s) {
    ASSERT_EQ(s.frames.size(), s.detections.size());
    for (std::size_t i = 0; i < s.frames.size(); ++i) {
      const std::string what = s.scene + " episode " + std::to_string(s.episode) + " step " + std::to_string(s.step) + " view " + std::to_string(i);
      expect_same(seg, palette, s.frames[i], what, t);
      // The stage (min_score 0 by default) emits every segment's detection, in order, after the step that
      // keeps articulated parts in their object (parts.hpp).
      SegmentResult want = reference::segment(palette, SegmentOptions{}, s.frames[i]);
      (void)resolve_parts(s.frames[i], palette, want);
      const auto& emitted = s.detections[i].detections;
      ASSERT_EQ(emitted.size(), want.segments.size()) << what;
      for (std::size_t k = 0; k < emitted.size(); ++k) EXPECT_EQ(difference(emitted[k], want.segments[k].detection), "") << what << " detection " << k;
      stage_detections += static_cast<int>(emitted.size());
    }
  });
  std::printf("evaluation frames: %d frames, %d segments (%d emitted by the stage), %d unknown, all as the reference\n", t.frames, t.segments,
              stage_detections, t.unknown);
  if (kFrames > 0) {
    EXPECT_EQ(t.frames, kFrames);
    EXPECT_GT(t.segments, 2000);
  } else {
    EXPECT_GT(t.frames, 100);
  }
}

// The benchmark's frames (640x480, 16 objects) and rougher ones: RGB and depth noise break the regions
// into many small ones, which exercises the absorption and the merges.
TEST(SegmentEquivalence, LargeAndNoisyFramesGiveTheReferenceOutput) {
  const Palette palette = Palette::load(kPalette);
  const Segmenter seg(palette, SegmentOptions{});
  Tally t;
  tabletop::WorldOptions big;
  big.views = 8;
  for (const auto& f : render(kSource + "/examples/scenes/tabletop/crowded.yaml", big)) expect_same(seg, palette, f, "crowded 640x480 view " + std::to_string(t.frames), t);
  const std::vector<std::string> scenes = task_scenes();
  for (int k = 0; k < 6; ++k) {
    tabletop::WorldOptions o;
    o.width = 320;
    o.height = 240;
    o.views = 4;
    o.randomize = true;
    o.seed = 77 + static_cast<std::uint64_t>(k);
    o.rgb_noise = k % 2 == 0 ? 2.0F : 4.0F;
    o.depth_noise = k < 3 ? 0.005F : 0.02F;
    const std::string& scene = scenes[static_cast<std::size_t>(k) % scenes.size()];
    int view = 0;
    for (const auto& f : render(scene, o)) expect_same(seg, palette, f, scene + " noisy seed " + std::to_string(o.seed) + " view " + std::to_string(view++), t);
  }
  std::printf("large and noisy frames: %d frames, %d segments, %d unknown, all as the reference\n", t.frames, t.segments, t.unknown);
  EXPECT_EQ(t.frames, 8 + 6 * 4);
}
