// sgflow train palette's calibration on frames made here, whose colours and sizes are known.
#include "palette_calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace sgflow;
using namespace sgflow::tools;

namespace {

// A 60x40 frame seen straight down from 1 m (fx = fy = 100: 1 cm per pixel at the table), the camera's
// z axis pointing down. Instance 1 ("two_tone_1", class two_tone) covers a 10 x 6 pixel block standing
// 5 cm on the table, its left part one colour and its right part another, each lit at two brightnesses
// (shading); instance 2 ("grey_1") an 8 x 8 block of grey. Depth: the table at 1 m, the objects' tops
// 5 and 3 cm closer, and one row below each top where the camera sees its side down to 5 mm over the
// table.
msg::RgbdFrame frame(int shift) {
  msg::RgbdFrame f;
  const int w = 60, h = 40;
  f.intrinsics = {static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h), 100, 100, 30, 20};
  // Camera 1 m above the base origin looking down: x_cam = x_base, y_cam = -y_base, z_cam = -z_base.
  f.camera_in_base.position = {0, 0, 1.0};
  f.camera_in_base.orientation.w = 0.0;  // 180 degrees about x
  f.camera_in_base.orientation.x = 1.0;
  f.rgb.assign(static_cast<std::size_t>(3 * w * h), 20);
  f.depth.assign(static_cast<std::size_t>(w * h), 1.0F);
  f.instance_mask.assign(static_cast<std::size_t>(w * h), 0);
  f.instance_names = {"two_tone_1", "grey_1"};
  auto set = [&](int x, int y, std::uint16_t id, std::array<int, 3> rgb, float depth) {
    const std::size_t i = static_cast<std::size_t>(y * w + x);
    f.instance_mask[i] = id;
    for (std::size_t c = 0; c < 3; ++c) f.rgb[3 * i + c] = static_cast<std::uint8_t>(rgb[c]);
    f.depth[i] = depth;
  };
  for (int y = 10; y < 17; ++y) {
    for (int x = 10 + shift; x < 20 + shift; ++x) {
      const bool left = x < 17 + shift;  // 70 % in the first colour
      const double light = y % 2 == 0 ? 1.0 : 0.6;
      const std::array<double, 3> albedo = left ? std::array<double, 3>{0.8, 0.1, 0.1} : std::array<double, 3>{0.85, 0.65, 0.2};
      set(x, y, 1, {static_cast<int>(255 * 0.93 * light * albedo[0]), static_cast<int>(255 * 0.93 * light * albedo[1]), static_cast<int>(255 * 0.93 * light * albedo[2])},
          y == 16 ? 0.995F : 0.95F);
    }
  }
  for (int y = 20; y < 29; ++y) {
    for (int x = 35; x < 43; ++x) set(x, y, 2, {150, 150, 150}, y == 28 ? 0.995F : 0.97F);
  }
  return f;
}

detector::Palette classes() {
  return detector::Palette::parse("classes:\n"
                                  "  - {name: two_tone, colors: [[0, 0, 0], [0, 0, 0]], mix: [0.5, 0.5], size: [1, 1, 1], top: flat}\n"
                                  "  - {name: grey, colors: [[0, 0, 0]], size: [1, 1, 1], top: round}\n"
                                  "  - {name: unseen, colors: [[0, 0, 0]], size: [1, 1, 1]}\n",
                                  "classes.yaml");
}

}  // namespace

TEST(PaletteCalibration, RecoversColoursSharesAndSizesAndLeavesOutWhatItNeverSaw) {
  const std::map<std::string, std::string> label_of{{"two_tone_1", "two_tone"}, {"grey_1", "grey"}};
  std::map<std::string, ClassObservations> seen;
  const PaletteCalibration options{20, 400, 3};
  for (int sweep = 0; sweep < 2; ++sweep) {
    SweepPoints points;
    for (int view = 0; view < 3; ++view) observe_frame(frame(0), label_of, {}, options, seen, points);
    finish_sweep(points, seen);
  }
  std::vector<std::string> left_out;
  const detector::Palette p = calibrate_palette(classes(), seen, options, 1, &left_out);
  EXPECT_EQ(left_out, std::vector<std::string>{"unseen"});
  ASSERT_EQ(p.classes.size(), 2u);
  const auto& two = p.classes[0];
  EXPECT_EQ(two.name, "two_tone");
  EXPECT_EQ(two.top, detector::PaletteClass::Top::kFlat);
  ASSERT_EQ(two.colors.size(), 2u);  // the two albedos, not two shadings of one
  EXPECT_NEAR(two.colors[0].x(), 0.8, 0.02);
  EXPECT_NEAR(two.colors[0].y(), 0.1, 0.02);
  EXPECT_NEAR(two.colors[1].y(), 0.65, 0.02);
  ASSERT_EQ(two.mix.size(), 2u);
  EXPECT_NEAR(two.mix[0], 0.7, 1e-9);
  // Its points span x from -0.199 (the side row's first pixel) to -0.1045 m and y from 0.0398 to
  // 0.095 m; the 2 % trimmed at each end leave x from -0.19 (the first column) to -0.1045; 5 cm tall
  // from the table.
  EXPECT_NEAR(two.size.z(), 0.05, 0.002);
  EXPECT_NEAR(two.size.x(), 0.0855, 0.003);
  EXPECT_NEAR(two.size.y(), 0.0552, 0.008);
  const auto& grey = p.classes[1];
  ASSERT_EQ(grey.colors.size(), 1u);
  EXPECT_TRUE(grey.mix.empty());
  EXPECT_NEAR(grey.colors[0].x(), 150.0 / 255 / 0.93, 0.01);  // brightness through the detector's 0.93
  EXPECT_NEAR(grey.size.z(), 0.03, 0.002);

  // What it writes reads back as the same palette.
  const detector::Palette back = detector::Palette::parse(palette_yaml(p, "# test\n"), "calibrated.yaml");
  ASSERT_EQ(back.classes.size(), 2u);
  EXPECT_NEAR(back.classes[0].colors[1].z(), two.colors[1].z(), 1e-3);
  EXPECT_NEAR(back.classes[1].size.z(), grey.size.z(), 1e-3);
}

TEST(PaletteCalibration, AnOpenDoorGivesColoursButNoSizeAndAFrameWithoutMasksIsRefused) {
  const std::map<std::string, std::string> label_of{{"two_tone_1", "two_tone"}, {"grey_1", "grey"}};
  std::map<std::string, ClassObservations> seen;
  SweepPoints points;
  for (int view = 0; view < 3; ++view) observe_frame(frame(view), label_of, {{"two_tone_1", false}}, {20, 400, 3}, seen, points);
  finish_sweep(points, seen);
  EXPECT_EQ(seen["two_tone"].views, 3);
  EXPECT_FALSE(seen["two_tone"].colours.empty());
  EXPECT_TRUE(seen["two_tone"].heights.empty());
  EXPECT_EQ(seen["grey"].heights.size(), 1u);
  std::vector<std::string> left_out;
  (void)calibrate_palette(classes(), seen, {20, 400, 3}, 1, &left_out);
  EXPECT_EQ(left_out, (std::vector<std::string>{"two_tone", "unseen"}));

  msg::RgbdFrame bare = frame(0);
  bare.instance_mask.clear();
  EXPECT_THROW(observe_frame(bare, label_of, {}, {}, seen, points), std::invalid_argument);
}

// A box seen from one side, turned 30 degrees: its top and the two faces towards the camera. The
// principal axes of such points lean towards the diagonal (the 0.32 x 0.40 m microwave measured 0.47 m
// long that way); the least-area rectangle finds the box's own axes.
TEST(PaletteCalibration, ABoxSeenFromOneSideGetsItsOwnFootprintNotItsDiagonal) {
  const double L = 0.40, W = 0.32, H = 0.26, t = 30 * M_PI / 180;
  std::vector<Eigen::Vector3d> pts;
  auto add = [&](double u, double v, double z) {
    pts.emplace_back(0.6 + std::cos(t) * u - std::sin(t) * v, 0.1 + std::sin(t) * u + std::cos(t) * v, z);
  };
  for (int i = 0; i <= 40; ++i) {
    for (int j = 0; j <= 32; ++j) add(-L / 2 + L * i / 40, -W / 2 + W * j / 32, H);  // the top
    for (int k = 0; k <= 26; ++k) add(-L / 2 + L * i / 40, -W / 2, H * k / 26);     // a long face
  }
  for (int j = 0; j <= 32; ++j) {
    for (int k = 0; k <= 26; ++k) add(L / 2, -W / 2 + W * j / 32, H * k / 26);  // a short face
  }
  SweepPoints sweep;
  sweep.of["box_1"] = {"box", pts};
  std::map<std::string, ClassObservations> seen;
  finish_sweep(sweep, seen);
  ASSERT_EQ(seen["box"].e1.size(), 1u);
  // The 2-98 % range: between 96 % of each side (points evenly spread) and all of it (the faces' points
  // lie on the sides' ends).
  EXPECT_GE(seen["box"].e1[0], 0.955 * L);
  EXPECT_LE(seen["box"].e1[0], 1.005 * L);
  EXPECT_GE(seen["box"].e2[0], 0.955 * W);
  EXPECT_LE(seen["box"].e2[0], 1.005 * W);
  EXPECT_NEAR(seen["box"].heights[0], H, 0.01);
}
