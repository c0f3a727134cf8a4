// vision.tum_rgbd and vision.rgbd_folder through the stage harness, on tiny sequences written here with
// OpenCV: association, depth in metres, poses, intrinsics, stamps, and the bad-input messages.
#include "frame.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

using namespace sgflow;
namespace fs = std::filesystem;

namespace {

constexpr int kW = 8, kH = 6;

std::string fresh_dir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/sgflow_rgbd_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write_colour(const std::string& file, int blue, int w = kW, int h = kH) {
  fs::create_directories(fs::path(file).parent_path());
  ASSERT_TRUE(cv::imwrite(file, cv::Mat(h, w, CV_8UC3, cv::Scalar(blue, 10, 200))));  // BGR
}

void write_depth(const std::string& file, std::uint16_t value, int w = kW, int h = kH) {
  fs::create_directories(fs::path(file).parent_path());
  cv::Mat d(h, w, CV_16UC1, cv::Scalar(value));
  d.at<std::uint16_t>(0, 0) = 0;  // no measurement
  ASSERT_TRUE(cv::imwrite(file, d));
}

// Three colour frames at 1.00, 1.10, 1.20 s; depth at 1.005 (5000 = 1 m), 1.11 (10000 = 2 m) and 1.26
// (out of max_dt 0.02 for the third colour frame); groundtruth at 0.99, 1.01 (interpolated for the first
// frame), 1.10 (exact for the second) and none near 1.20.
std::string tum_sequence(const std::string& name) {
  const std::string dir = fresh_dir(name);
  for (int i = 0; i < 3; ++i) write_colour(dir + "/rgb/c" + std::to_string(i) + ".png", 50 * i);
  write_depth(dir + "/depth/d0.png", 5000);
  write_depth(dir + "/depth/d1.png", 10000);
  write_depth(dir + "/depth/d2.png", 2500);
  std::ofstream(dir + "/rgb.txt") << "# color images\n# file: 'test'\n# timestamp filename\n1.00 rgb/c0.png\n1.10 rgb/c1.png\n\n1.20 rgb/c2.png\n";
  std::ofstream(dir + "/depth.txt") << "# depth maps\n1.005 depth/d0.png\n1.11 depth/d1.png\n1.26 depth/d2.png\n";
  std::ofstream(dir + "/groundtruth.txt") << "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
                                             "0.99 1.0 0.0 0.0 0 0 0 1\n"
                                             "1.01 2.0 0.0 0.0 0 0 0.7071067811865476 0.7071067811865476\n"
                                             "1.10 0.5 0.25 -1.0 0 0 0 1\n";
  return dir;
}

const RunResult& run_expect_failure(sgflow::testing::StageHarness& h) {
  const auto& r = h.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  return r;
}

}  // namespace

TEST(VisionTumRgbd, AssociatesDepthAndInterpolatesTheGroundtruth) {
  const std::string dir = tum_sequence("tum");
  sgflow::testing::StageHarness h("type: vision.tum_rgbd\nparams: {folder: " + dir + "}\n");
  const auto& r = h.run();
  ASSERT_NE(r.outcome, RunResult::Outcome::kFailed) << r.error;
  const auto frames = h.values<msg::RgbdFrame>("frames");
  ASSERT_EQ(frames.size(), 3u);  // missing_depth and missing_pose default to keep
  EXPECT_EQ(frames[0].stamp_ns, 1000000000u);
  EXPECT_EQ(frames[1].stamp_ns, 1100000000u);
  EXPECT_EQ(frames[2].stamp_ns, 1200000000u);
  for (const auto& f : frames) {
    EXPECT_EQ(f.intrinsics.width, static_cast<std::uint32_t>(kW));
    EXPECT_EQ(f.intrinsics.height, static_cast<std::uint32_t>(kH));
    EXPECT_DOUBLE_EQ(f.intrinsics.fx, 517.3);
    EXPECT_DOUBLE_EQ(f.intrinsics.fy, 516.5);
    EXPECT_DOUBLE_EQ(f.intrinsics.cx, 318.6);
    EXPECT_DOUBLE_EQ(f.intrinsics.cy, 255.3);
    EXPECT_EQ(f.rgb.size(), static_cast<std::size_t>(3 * kW * kH));
  }
  // Colour order: RGB. Frame 1 was written with blue 50.
  EXPECT_EQ(frames[1].rgb[0], 200);
  EXPECT_EQ(frames[1].rgb[2], 50);
  // Depth in metres, 0 kept as no measurement; the third frame's only candidate (1.26) is 0.06 s away.
  ASSERT_EQ(frames[0].depth.size(), static_cast<std::size_t>(kW * kH));
  EXPECT_FLOAT_EQ(frames[0].depth[1], 1.0f);
  EXPECT_FLOAT_EQ(frames[0].depth[0], 0.0f);
  ASSERT_EQ(frames[1].depth.size(), static_cast<std::size_t>(kW * kH));
  EXPECT_FLOAT_EQ(frames[1].depth[5], 2.0f);
  EXPECT_TRUE(frames[2].depth.empty());
  EXPECT_TRUE(vision::check_frame(frames[0]).empty()) << vision::check_frame(frames[0]);
  EXPECT_TRUE(vision::check_frame(frames[2], false).empty());
  // Pose at 1.00: half-way between 0.99 (x 1, identity) and 1.01 (x 2, 90 degrees about z): x 1.5, 45 degrees.
  const auto& p0 = frames[0].camera_in_base;
  EXPECT_NEAR(p0.position.x, 1.5, 1e-9);
  EXPECT_NEAR(p0.orientation.w, std::cos(M_PI / 8), 1e-9);
  EXPECT_NEAR(p0.orientation.z, std::sin(M_PI / 8), 1e-9);
  const auto& p1 = frames[1].camera_in_base;
  EXPECT_NEAR(p1.position.x, 0.5, 1e-12);
  EXPECT_NEAR(p1.position.y, 0.25, 1e-12);
  EXPECT_NEAR(p1.position.z, -1.0, 1e-12);
  // No groundtruth within 0.02 s of 1.20: the identity.
  EXPECT_NEAR(frames[2].camera_in_base.position.x, 0.0, 1e-12);
  EXPECT_NEAR(frames[2].camera_in_base.orientation.w, 1.0, 1e-12);
  EXPECT_EQ(frames[2].camera_in_base.parent, "base");
}

TEST(VisionTumRgbd, SkipsFramesWithoutDepthOrPoseAndTakesParameters) {
  const std::string dir = tum_sequence("tum_skip");
  {
    sgflow::testing::StageHarness h("type: vision.tum_rgbd\nparams: {folder: " + dir + ", missing_depth: skip, depth_factor: 1000, fx: 100, fy: 101, cx: -1, cy: 2.5}\n");
    h.run();
    const auto frames = h.values<msg::RgbdFrame>("frames");
    ASSERT_EQ(frames.size(), 2u);
    EXPECT_FLOAT_EQ(frames[0].depth[1], 5.0f);
    EXPECT_DOUBLE_EQ(frames[0].intrinsics.fx, 100.0);
    EXPECT_DOUBLE_EQ(frames[0].intrinsics.fy, 101.0);
    EXPECT_DOUBLE_EQ(frames[0].intrinsics.cx, 0.5 * (kW - 1));
    EXPECT_DOUBLE_EQ(frames[0].intrinsics.cy, 2.5);
  }
  {
    // A wider max_dt gives the third frame the 1.26 depth frame; nearest pose instead of interpolation.
    sgflow::testing::StageHarness h("type: vision.tum_rgbd\nparams: {folder: " + dir + ", max_dt: 0.1, interpolate_pose: false, missing_pose: skip}\n");
    h.run();
    const auto frames = h.values<msg::RgbdFrame>("frames");
    ASSERT_EQ(frames.size(), 3u);
    EXPECT_FLOAT_EQ(frames[2].depth[1], 0.5f);
    EXPECT_NEAR(frames[0].camera_in_base.position.x, 1.0, 1e-12);  // 0.99 and 1.01 tie: the earlier sample
    EXPECT_NEAR(frames[2].camera_in_base.position.x, 0.5, 1e-12);  // 1.10 is 0.1 from 1.20
  }
  {
    sgflow::testing::StageHarness h("type: vision.tum_rgbd\nparams: {folder: " + dir + ", missing_pose: skip}\n");
    h.run();
    EXPECT_EQ(h.values<msg::RgbdFrame>("frames").size(), 2u);
  }
}

TEST(VisionTumRgbd, EachDepthFrameIsUsedOnce) {
  const std::string dir = fresh_dir("tum_once");
  for (int i = 0; i < 2; ++i) write_colour(dir + "/rgb/c" + std::to_string(i) + ".png", 0);
  write_depth(dir + "/depth/d0.png", 5000);
  std::ofstream(dir + "/rgb.txt") << "1.000 rgb/c0.png\n1.015 rgb/c1.png\n";
  std::ofstream(dir + "/depth.txt") << "1.012 depth/d0.png\n";
  sgflow::testing::StageHarness h("type: vision.tum_rgbd\nparams: {folder: " + dir + "}\n");
  h.run();
  const auto frames = h.values<msg::RgbdFrame>("frames");
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_TRUE(frames[0].depth.empty());  // 0.012 away; the second colour frame is closer (0.003)
  EXPECT_FALSE(frames[1].depth.empty());
  EXPECT_NEAR(frames[0].camera_in_base.orientation.w, 1.0, 1e-12);  // no groundtruth.txt: identity
}

TEST(VisionTumRgbd, BadInputsAreErrorsNamingFileAndLine) {
  const auto error_of = [](const std::string& dir, const std::string& extra = "") {
    sgflow::testing::StageHarness h("type: vision.tum_rgbd\nparams: {folder: " + dir + extra + "}\n");
    return run_expect_failure(h).error;
  };
  {
    const std::string dir = fresh_dir("tum_nolist");
    EXPECT_NE(error_of(dir).find("rgb.txt: not found"), std::string::npos) << error_of(dir);
  }
  {
    const std::string dir = tum_sequence("tum_badline");
    std::ofstream(dir + "/depth.txt") << "# depth\n1.005 depth/d0.png\nabc depth/d1.png\n";
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("depth.txt:3: expected 'timestamp filename', got 'abc depth/d1.png'"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_missingfile");
    std::ofstream(dir + "/rgb.txt") << "1.00 rgb/c0.png\n1.10 rgb/nothere.png\n";
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("rgb.txt:2: "), std::string::npos) << e;
    EXPECT_NE(e.find("rgb/nothere.png: no such file"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_badgt");
    std::ofstream(dir + "/groundtruth.txt") << "# gt\n1.0 1 2 3 0 0 0\n";
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("groundtruth.txt:2: expected 'timestamp tx ty tz qx qy qz qw'"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_zeroq");
    std::ofstream(dir + "/groundtruth.txt") << "1.0 1 2 3 0 0 0 0\n";
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("groundtruth.txt:1: the quaternion (qx qy qz qw) is zero"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_8bit");
    ASSERT_TRUE(cv::imwrite(dir + "/depth/d1.png", cv::Mat(kH, kW, CV_8UC1, cv::Scalar(7))));
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("d1.png: a depth image must be a 16-bit single-channel PNG, this one is 8-bit unsigned, 1 channel"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_size");
    write_depth(dir + "/depth/d0.png", 5000, kW * 2, kH);
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("d0.png: depth is 16x6 but its colour image"), std::string::npos) << e;
    EXPECT_NE(e.find("c0.png is 8x6"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_undecodable");
    std::ofstream(dir + "/rgb/c2.png") << "not a png";
    const std::string e = error_of(dir);
    EXPECT_NE(e.find("c2.png: cannot be decoded as an image"), std::string::npos) << e;
  }
  {
    const std::string dir = tum_sequence("tum_allskipped");
    const std::string e = error_of(dir, ", max_dt: 0, missing_depth: skip");
    EXPECT_NE(e.find("no frame left"), std::string::npos) << e;
  }
}

TEST(VisionRgbdFolder, MatchesByStemWithPosesAndIntrinsics) {
  const std::string dir = fresh_dir("folder");
  write_colour(dir + "/color/000001.png", 0);
  write_colour(dir + "/color/000002.jpg", 0);
  write_colour(dir + "/color/000003.png", 0);
  write_depth(dir + "/depth/000001.png", 1500);
  write_depth(dir + "/depth/000002.png", 250);
  write_depth(dir + "/depth/000009.png", 250);  // no colour image: ignored
  std::ofstream(dir + "/poses.txt") << "# stem tx ty tz qx qy qz qw\n000001 1 2 3 0 0 0 1\n000003 0 0 1 1 0 0 0\n";
  sgflow::testing::StageHarness h("type: vision.rgbd_folder\nparams: {folder: " + dir + ", poses: " + dir +
                                  "/poses.txt, fx: 50, fy: 51, cx: 3.5, rate_hz: 10}\n");
  const auto& r = h.run();
  ASSERT_NE(r.outcome, RunResult::Outcome::kFailed) << r.error;
  const auto frames = h.values<msg::RgbdFrame>("frames");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_FLOAT_EQ(frames[0].depth[1], 1.5f);  // millimetres by default
  EXPECT_FLOAT_EQ(frames[1].depth[1], 0.25f);
  EXPECT_TRUE(frames[2].depth.empty());
  EXPECT_EQ(frames[0].stamp_ns, 0u);
  EXPECT_EQ(frames[2].stamp_ns, 200000000u);
  EXPECT_DOUBLE_EQ(frames[0].intrinsics.fx, 50.0);
  EXPECT_DOUBLE_EQ(frames[0].intrinsics.fy, 51.0);
  EXPECT_DOUBLE_EQ(frames[0].intrinsics.cx, 3.5);
  EXPECT_DOUBLE_EQ(frames[0].intrinsics.cy, 0.5 * (kH - 1));
  EXPECT_NEAR(frames[0].camera_in_base.position.y, 2.0, 1e-12);
  EXPECT_NEAR(frames[1].camera_in_base.orientation.w, 1.0, 1e-12);  // no pose for 000002: identity (keep)
  EXPECT_NEAR(std::abs(frames[2].camera_in_base.orientation.x), 1.0, 1e-12);
  EXPECT_NEAR(frames[2].camera_in_base.position.z, 1.0, 1e-12);

  sgflow::testing::StageHarness skip("type: vision.rgbd_folder\nparams: {folder: " + dir + ", poses: " + dir +
                                     "/poses.txt, fx: 50, fy: 50, depth_scale: 0.0002, missing_depth: skip, missing_pose: skip}\n");
  skip.run();
  const auto kept = skip.values<msg::RgbdFrame>("frames");
  ASSERT_EQ(kept.size(), 1u);  // 000002 has no pose, 000003 no depth
  EXPECT_FLOAT_EQ(kept[0].depth[1], 0.3f);
}

TEST(VisionRgbdFolder, BadInputsAreErrorsNamingFileAndLine) {
  const auto error_of = [](const std::string& yaml) {
    sgflow::testing::StageHarness h(yaml);
    return run_expect_failure(h).error;
  };
  const std::string dir = fresh_dir("folder_bad");
  write_colour(dir + "/rgb/a.png", 0);
  write_depth(dir + "/d/a.png", 1000, kW, kH + 1);
  const std::string base = "type: vision.rgbd_folder\nparams: {folder: " + dir + ", fx: 10, fy: 10";
  {
    const std::string e = error_of(base + "}\n");
    EXPECT_NE(e.find("/color: not a folder"), std::string::npos) << e;
  }
  {
    const std::string e = error_of(base + ", color: rgb, depth: d}\n");
    EXPECT_NE(e.find("a.png: depth is 8x7 but its colour image"), std::string::npos) << e;
  }
  {
    std::ofstream(dir + "/poses.txt") << "a 1 2 3 0 0 0 1\nb 1 2 3 0 0 0 1\n";
    const std::string e = error_of(base + ", color: rgb, depth: d, poses: " + dir + "/poses.txt}\n");
    EXPECT_NE(e.find("poses.txt:2: no colour image with the stem 'b'"), std::string::npos) << e;
  }
  {
    std::ofstream(dir + "/poses.txt") << "a 1 2 x 0 0 0 1\n";
    const std::string e = error_of(base + ", color: rgb, depth: d, poses: " + dir + "/poses.txt}\n");
    EXPECT_NE(e.find("poses.txt:1: expected 'stem tx ty tz qx qy qz qw', got 'a 1 2 x 0 0 0 1'"), std::string::npos) << e;
  }
  {
    const std::string e = error_of(base + ", color: rgb, depth: d, poses: " + dir + "/nothere.txt}\n");
    EXPECT_NE(e.find("nothere.txt: cannot be read"), std::string::npos) << e;
  }
  {
    write_colour(dir + "/rgb/a.jpg", 0);
    const std::string e = error_of(base + ", color: rgb, depth: d}\n");
    EXPECT_NE(e.find("two colour images with the stem 'a'"), std::string::npos) << e;
  }
}
