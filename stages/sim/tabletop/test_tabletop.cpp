// The tabletop world: relations, rendering, motion planning, actions with failure injection, scene-file
// errors, and the sim.tabletop stage through the stage harness.
#include "motion.hpp"
#include "world.hpp"

#include <sgflow/engine.hpp>
#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

using namespace sgflow::tabletop;

namespace {

const std::string kScenes = std::string(SGFLOW_SOURCE_DIR) + "/examples/scenes/tabletop/";

sgflow::msg::ActionCommand cmd(std::uint32_t step, std::string action, std::vector<std::string> args) {
  sgflow::msg::ActionCommand c;
  c.step = step;
  c.action = std::move(action);
  c.arguments = std::move(args);
  return c;
}

Scene scene_of(const std::string& body) { return parse_scene("world: tabletop\n" + body, "test.yaml"); }

bool has(const std::vector<Relation>& rels, const std::string& s, const std::string& r, const std::string& o) {
  return std::find(rels.begin(), rels.end(), Relation{s, r, o}) != rels.end();
}

std::string problems_of(const std::string& body) {
  try {
    scene_of(body);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

WorldOptions small(int views = 2) {
  WorldOptions o;
  o.width = 160;
  o.height = 120;
  o.views = views;
  return o;
}

const Object& find(const TabletopWorld& w, const std::string& name) {
  for (const auto& o : w.objects()) {
    if (o.name == name) return o;
  }
  throw std::runtime_error("no " + name);
}

}  // namespace

// ---- relations ---------------------------------------------------------------------------------------

TEST(TabletopRelations, OnAndUnderInAStack) {
  const Scene s = scene_of(R"(objects:
  - {class: block, color: red, at: [0.5, 0.0]}
  - {class: block, color: green, on: red_block_1}
  - {class: block, color: blue, on: green_block_1}
)");
  const auto r = relations(s.objects);
  EXPECT_TRUE(has(r, "green_block_1", "on", "red_block_1"));
  EXPECT_TRUE(has(r, "blue_block_1", "on", "green_block_1"));
  EXPECT_FALSE(has(r, "blue_block_1", "on", "red_block_1"));  // on is direct support only
  EXPECT_TRUE(has(r, "red_block_1", "under", "green_block_1"));
  EXPECT_TRUE(has(r, "red_block_1", "under", "blue_block_1"));  // under reaches up the stack
  EXPECT_FALSE(has(r, "green_block_1", "next_to", "red_block_1"));
  EXPECT_EQ(r.size(), 5u);
}

TEST(TabletopRelations, InAContainerAndNextToWithinTenCentimetres) {
  const Scene s = scene_of(R"(objects:
  - {class: bowl, at: [0.5, 0.0]}
  - {class: kiwi, in: bowl_1}
  - {class: block, color: red, at: [0.5, 0.2]}
  - {class: block, color: blue, at: [0.5, 0.4]}
)");
  const auto r = relations(s.objects);
  EXPECT_TRUE(has(r, "kiwi_1", "in", "bowl_1"));
  EXPECT_FALSE(has(r, "kiwi_1", "on", "bowl_1"));
  // Bowl radius 0.13, block half-width 0.025: gap 0.2 - 0.13 - 0.025 = 0.045.
  EXPECT_TRUE(has(r, "red_block_1", "next_to", "bowl_1"));
  EXPECT_TRUE(has(r, "bowl_1", "next_to", "red_block_1"));
  // 0.2 apart, 0.15 gap: not next to. The kiwi is in the bowl: not next to what is outside.
  EXPECT_FALSE(has(r, "red_block_1", "next_to", "blue_block_1"));
  EXPECT_FALSE(has(r, "kiwi_1", "next_to", "red_block_1"));
}

TEST(TabletopRelations, NextToUsesTheFootprintGapNotTheCentres) {
  // Two blocks 0.149 m apart centre to centre: gap 0.099 (next to); 0.151: gap 0.101 (not).
  for (const auto& [dy, expected] : {std::pair{0.149, true}, std::pair{0.151, false}}) {
    const Scene s = scene_of("objects:\n  - {class: block, color: red, at: [0.5, 0.0]}\n  - {class: block, color: blue, at: [0.5, " +
                             std::to_string(dy) + "]}\n");
    EXPECT_EQ(has(relations(s.objects), "red_block_1", "next_to", "blue_block_1"), expected) << dy;
  }
}

TEST(TabletopRelations, ObjectInsideTheMicrowaveIsNotUnderWhatIsOnIt) {
  const Scene s = scene_of(R"(objects:
  - {class: microwave, at: [0.7, 0.0], door: open}
  - {class: kiwi, in: microwave_1}
  - {class: block, color: red, on: microwave_1}
)");
  const auto r = relations(s.objects);
  EXPECT_TRUE(has(r, "kiwi_1", "in", "microwave_1"));
  EXPECT_TRUE(has(r, "red_block_1", "on", "microwave_1"));
  EXPECT_TRUE(has(r, "microwave_1", "under", "red_block_1"));
  EXPECT_FALSE(has(r, "kiwi_1", "under", "red_block_1"));
}

// ---- scene files ---------------------------------------------------------------------------------------

TEST(TabletopScene, EveryExampleSceneLoads) {
  for (const char* f : {"task1_stack", "task1_stack_multi", "task2_fruit_bowl", "task2_fruit_bowl_multi", "task3_microwave", "task4_tower",
                        "task5_bowl_next_to_box"}) {
    const Scene s = load_scene(kScenes + f + ".yaml");
    EXPECT_FALSE(s.task.instructions.empty()) << f;
    EXPECT_GE(s.task.instructions.size(), 3u) << f;
    EXPECT_FALSE(s.task.goal.empty()) << f;
  }
}

TEST(TabletopScene, BadInputNamesFileLineAndCause) {
  EXPECT_NE(problems_of("objects:\n  - {class: blok, at: [0.5, 0]}\n").find("test.yaml:3:"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: blok, at: [0.5, 0]}\n").find("unknown class 'blok'; did you mean 'block'?"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: block, colour: red, at: [0.5, 0]}\n").find("unknown key 'colour'"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: block, color: mauve, at: [0.5, 0]}\n").find("unknown color 'mauve'"), std::string::npos);
  const std::string overlap = problems_of("objects:\n  - {class: block, at: [0.5, 0]}\n  - {class: block, color: blue, at: [0.52, 0.01]}\n");
  EXPECT_NE(overlap.find("test.yaml:3:1: red_block_1 overlaps blue_block_1"), std::string::npos) << overlap;
  const std::string off = problems_of("objects:\n  - {class: block, at: [0.5, 0]}\n  - {class: kiwi, at: [0.5, 0.9]}\n");
  EXPECT_NE(off.find("test.yaml:4:1: kiwi_1 is off the table"), std::string::npos) << off;
  const std::string floating = problems_of("objects:\n  - {class: block, at: [0.5, 0, 0.2]}\n");
  EXPECT_NE(floating.find("floating"), std::string::npos) << floating;
  const std::string blind = problems_of("camera: {look_at: [0.5, 0, 3.0], height: 2.0}\nobjects:\n  - {class: block, at: [0.5, 0]}\n");
  EXPECT_NE(blind.find("test.yaml:2:1: the camera path sees none of the objects"), std::string::npos) << blind;
  const std::string goal = problems_of("task: {instructions: [x], goal: [[red_block_1, ontop, blue_block_1]]}\nobjects:\n  - {class: block, at: [0.5, 0]}\n");
  EXPECT_NE(goal.find("unknown relation 'ontop'"), std::string::npos) << goal;
  EXPECT_NE(goal.find("goal names unknown object 'blue_block_1'"), std::string::npos) << goal;
  EXPECT_NE(problems_of("objects:\n  - {class: block, at: [0.5, 0]}\n  - {class: kiwi, on: ball_1}\n").find("on: unknown object 'ball_1'"),
            std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: ball, at: [0.5, 0]}\n  - {class: kiwi, on: red_ball_1}\n").find("has no flat top"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: block, name: block_7, at: [0.5, 0]}\n").find("must be red_block_N"), std::string::npos);
  EXPECT_NE(problems_of("objects: [\n").find("YAML syntax"), std::string::npos);
}

TEST(TabletopScene, RandomConfigurationsAreSeededValidAndRespectFixedObjects) {
  const Scene s = load_scene(kScenes + "task3_microwave.yaml");
  const auto a = random_configuration(s, 7), b = random_configuration(s, 7), c = random_configuration(s, 8);
  ASSERT_EQ(a.size(), s.objects.size());
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position, b[i].position);
    differs = differs || (a[i].position - c[i].position).norm() > 1e-6;
    if (a[i].name == "microwave_1") {
      EXPECT_EQ(a[i].position, s.objects[i].position);
    }
  }
  EXPECT_TRUE(differs);
  for (std::uint64_t seed = 0; seed < 50; ++seed) EXPECT_TRUE(check_layout(s.table, random_configuration(s, seed)).empty()) << seed;
}

// ---- rendering ---------------------------------------------------------------------------------------

TEST(TabletopRender, DepthOfTheTablePlaneIsItsDistanceAlongTheOpticalAxis) {
  TabletopWorld w(scene_of("objects:\n  - {class: block, at: [0.25, 0.5]}\n"), small());
  const auto cam = sgflow::world::Camera::look_at({0.55, 0.0, 0.5}, {0.55, 0.0, 0.0}, 160, 120, 60.0, Eigen::Vector3d::UnitX());
  const auto v = w.render_view(cam, 0);
  // Looking straight down from 0.5 m: every table pixel is 0.5 m deep (z-depth, not range).
  for (const auto& [x, y] : {std::pair{80, 60}, std::pair{10, 10}, std::pair{150, 110}, std::pair{20, 100}}) {
    EXPECT_NEAR(v.image.depth[static_cast<std::size_t>(y) * 160 + x], 0.5, 1e-4) << x << "," << y;
  }
}

TEST(TabletopRender, MasksAndBoxesSeeABoxAndLoseItBehindAnOccluder) {
  const std::string base = "objects:\n  - {class: block, color: red, at: [0.6, 0.0]}\n";
  const auto cam = sgflow::world::Camera::look_at({0.1, 0.0, 0.06}, {0.6, 0.0, 0.03}, 160, 120, 60.0);
  TabletopWorld open(scene_of(base), small());
  const auto seen = open.render_view(cam, 0);
  ASSERT_EQ(seen.image.boxes.size(), 1u);
  EXPECT_GT(seen.image.boxes[0].pixels, 100u);
  // The box projects around the image centre.
  const auto c = cam.project({0.6, 0.0, 0.025});
  ASSERT_TRUE(c);
  EXPECT_GE(c->x(), seen.image.boxes[0].x0);
  EXPECT_LE(c->x(), seen.image.boxes[0].x1);
  TabletopWorld hidden(scene_of(base + "  - {class: cereal_box, at: [0.35, 0.0]}\n"), small());
  const auto occluded = hidden.render_view(cam, 0);
  EXPECT_EQ(occluded.image.boxes[0].pixels, 0u);
  EXPECT_GT(occluded.image.boxes[1].pixels, seen.image.boxes[0].pixels);
}

TEST(TabletopRender, IdenticalSeedsGiveIdenticalFramesAndNoiseDependsOnTheSeed) {
  const Scene s = load_scene(kScenes + "task2_fruit_bowl.yaml");
  WorldOptions o = small(3);
  o.rgb_noise = 4.0F;
  o.depth_noise = 0.003F;
  o.randomize = true;
  TabletopWorld a(s, o), b(s, o);
  o.seed = 2;
  TabletopWorld c(s, o);
  const auto va = a.capture(), vb = b.capture(), vc = c.capture();
  ASSERT_EQ(va.size(), 3u);
  for (std::size_t i = 0; i < va.size(); ++i) {
    EXPECT_EQ(va[i].image.rgb, vb[i].image.rgb);
    EXPECT_EQ(va[i].image.depth, vb[i].image.depth);
    EXPECT_EQ(va[i].image.mask, vb[i].image.mask);
    EXPECT_NE(va[i].image.rgb, vc[i].image.rgb);
  }
}

// ---- sensing profiles ----------------------------------------------------------------------------------

TEST(TabletopSensing, CleanProfileRendersExactlyWhatTheRendererAloneDoes) {
  const Scene s = load_scene(kScenes + "task3_microwave.yaml");
  WorldOptions o = small(3);
  TabletopWorld plain(s, o);
  o.profile = "clean";
  TabletopWorld clean(s, o);
  EXPECT_EQ(clean.sensing().name, "clean");
  EXPECT_EQ(clean.options().views, 3);
  const auto cams = clean.cameras();
  ASSERT_EQ(cams.size(), 3u);
  sgflow::world::RenderOptions ro;  // the renderer's defaults: no noise, no dropout, exposure 1
  for (int i = 0; i < 3; ++i) {
    const auto a = plain.render_view(cams[static_cast<std::size_t>(i)], i);
    const auto b = clean.render_view(cams[static_cast<std::size_t>(i)], i);
    const auto direct = sgflow::world::render(clean.ray_scene(), cams[static_cast<std::size_t>(i)], sgflow::world::Lighting{}, ro,
                                              static_cast<std::uint16_t>(clean.objects().size()));
    EXPECT_EQ(a.image.rgb, direct.rgb);
    EXPECT_EQ(a.image.depth, direct.depth);
    EXPECT_EQ(b.image.rgb, direct.rgb);
    EXPECT_EQ(b.image.depth, direct.depth);
    EXPECT_TRUE(b.true_pose.isApprox(cams[static_cast<std::size_t>(i)].pose, 0.0));
  }
  EXPECT_THROW(sensing_profile("foggy"), std::invalid_argument);
}

TEST(TabletopSensing, DepthNoiseAndQuantisationHaveTheDocumentedSpread) {
  // The table plane seen straight down from 0.8 m: depth is quantised to disparity steps (values
  // 1 / (k * step)) and its spread is the noise (sd depth_noise * z^2) with the step's (step * z^2 / sqrt 12).
  TabletopWorld w(scene_of("objects:\n  - {class: block, at: [0.25, 0.5]}\n"), small());
  const auto cam = sgflow::world::Camera::look_at({0.55, 0.0, 0.8}, {0.55, 0.0, 0.0}, 160, 120, 40.0, Eigen::Vector3d::UnitX());
  const SensingProfile p = sensing_profile("realistic");
  sgflow::world::RenderOptions ro;
  ro.shadows = false;
  ro.depth_noise = p.depth_noise;
  ro.depth_step = p.depth_step;
  ro.noise_seed = 11;
  const auto img = sgflow::world::render(w.ray_scene(), cam, sgflow::world::Lighting{}, ro, 1);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (const float z : img.depth) {
    ASSERT_GT(z, 0.0F);
    const double k = 1.0 / (p.depth_step * z);
    EXPECT_NEAR(k, std::round(k), 1e-2) << z;
    sum += z;
    sum2 += static_cast<double>(z) * z;
    ++n;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  const double z2 = 0.8 * 0.8;
  const double expected = std::sqrt(std::pow(p.depth_noise * z2, 2) + std::pow(p.depth_step * z2, 2) / 12.0);
  EXPECT_NEAR(mean, 0.8, 0.0005);
  EXPECT_NEAR(sd, expected, 0.2 * expected) << "measured " << sd << " expected " << expected;
}

TEST(TabletopSensing, DepthIsMissingBesideEdgesAndOnDarkSurfacesOnly) {
  // A white and a black block seen from above at 0.6 m. The second imager's shadow: a band of no depth
  // on the table left of each block, as wide as the disparity difference f * b * (1/z_top - 1/z_table).
  // The white block stands left in the image (+y), so that its left image edge is its top's edge.
  TabletopWorld w(scene_of("objects:\n  - {class: block, color: white, at: [0.55, 0.06]}\n  - {class: block, color: black, at: [0.55, -0.08]}\n"), small());
  const auto cam = sgflow::world::Camera::look_at({0.55, 0.0, 0.6}, {0.55, 0.0, 0.0}, 320, 240, 40.0, Eigen::Vector3d::UnitX());
  const SensingProfile p = sensing_profile("realistic");
  sgflow::world::RenderOptions exact;
  exact.shadows = false;
  sgflow::world::RenderOptions ro = sensor_options(p);  // the dropouts alone: no noise, no quantisation
  ro.shadows = false;
  ro.rgb_noise = ro.depth_noise = ro.depth_step = 0.0F;
  ro.noise_seed = 5;
  const auto truth = sgflow::world::render(w.ray_scene(), cam, sgflow::world::Lighting{}, exact, 2);
  const auto img = sgflow::world::render(w.ray_scene(), cam, sgflow::world::Lighting{}, ro, 2);
  const int width = 320, height = 240;
  const int reach = static_cast<int>(cam.fx * p.stereo_baseline * (1.0 / 0.55 - 1.0 / 0.6)) + 1;  // the widest shadow
  int lost_white = 0, white = 0, lost_black = 0, black = 0, lost_far = 0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * width + x);
      ASSERT_GT(truth.depth[i], 0.0F);
      const bool lost = img.depth[i] == 0.0F;
      if (!lost) {
        EXPECT_EQ(img.depth[i], truth.depth[i]);  // no noise asked for: what is kept is exact
      }
      // Near a discontinuity: some pixel within `reach` columns (or one row) jumps by more than edge_jump.
      bool near_edge = false;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= reach; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= width || yy >= height) continue;
          near_edge |= std::abs(truth.depth[static_cast<std::size_t>(yy * width + xx)] - truth.depth[i]) > p.edge_jump;
        }
      }
      // Surfaces facing the camera (the blocks' tops, the table); a block's side faces are seen at a
      // grazing angle and may lose their depth.
      const std::uint16_t inst = truth.mask[i];
      const bool top = std::abs(truth.depth[i] - 0.55F) < 1e-3F, table = std::abs(truth.depth[i] - 0.6F) < 1e-3F;
      if (!(top || table)) continue;
      if (inst == 1 && !near_edge) {
        ++white;
        lost_white += lost;
      } else if (inst == 2 && !near_edge) {
        ++black;
        lost_black += lost;
      } else if (inst == 0 && !near_edge) {
        lost_far += lost;
      }
    }
  }
  EXPECT_GT(white, 50);
  EXPECT_GT(black, 50);
  EXPECT_EQ(lost_white, 0);   // a bright flat top keeps its depth
  EXPECT_EQ(lost_far, 0);     // so does the table away from the edges
  EXPECT_NEAR(static_cast<double>(lost_black) / black, p.dark_dropout, 0.12);
  // The shadow band left of the white block, on its middle row.
  const auto c = cam.project({0.55, 0.06, 0.05});
  ASSERT_TRUE(c);
  const int row = static_cast<int>(std::lround(c->y()));
  int first = -1;
  for (int x = 0; x < width; ++x) {
    if (truth.mask[static_cast<std::size_t>(row * width + x)] == 1) {
      first = x;
      break;
    }
  }
  ASSERT_GT(first, 0);
  int band = 0;
  for (int x = first - 1; x >= 0 && img.depth[static_cast<std::size_t>(row * width + x)] == 0.0F; --x) ++band;
  const double expected = cam.fx * p.stereo_baseline * (1.0 / 0.55 - 1.0 / 0.6);
  EXPECT_NEAR(band, expected, 1.5) << "band " << band << " px, expected " << expected;
}

TEST(TabletopSensing, RealisticProfileRendersFromAPerturbedPoseAndReportsTheCommandedOne) {
  const Scene s = load_scene(kScenes + "task2_fruit_bowl.yaml");
  WorldOptions o = small(0);
  o.width = 32;
  o.height = 24;
  o.profile = "realistic";
  TabletopWorld w(s, o);
  const SensingProfile& p = w.sensing();
  EXPECT_EQ(w.options().views, p.views);  // the profile's sparser sweep
  // Views aim alternately to either side of look_at.
  const auto cams = w.cameras();
  ASSERT_EQ(static_cast<int>(cams.size()), p.views);
  std::vector<double> dt;
  std::vector<double> angles;
  for (int round = 0; round < 60; ++round) {
    o.seed = static_cast<std::uint64_t>(round + 1);
    TabletopWorld wr(s, o);
    for (int i = 0; i < p.views; ++i) {
      const auto v = wr.render_view(cams[static_cast<std::size_t>(i)], i);
      EXPECT_TRUE(v.camera.pose.isApprox(cams[static_cast<std::size_t>(i)].pose));  // what perception is told
      const Eigen::Isometry3d e = cams[static_cast<std::size_t>(i)].pose.inverse() * v.true_pose;
      for (int k = 0; k < 3; ++k) dt.push_back(e.translation()[k]);
      angles.push_back(Eigen::AngleAxisd(e.linear()).angle() * 180.0 / 3.14159265358979);
    }
  }
  double s2 = 0;
  for (const double d : dt) s2 += d * d;
  const double sd_m = std::sqrt(s2 / static_cast<double>(dt.size()));
  double a2 = 0;
  for (const double a : angles) a2 += a * a;
  const double rms_deg = std::sqrt(a2 / static_cast<double>(angles.size()));
  EXPECT_NEAR(sd_m, p.pose_sd_m, 0.15 * p.pose_sd_m);
  EXPECT_NEAR(rms_deg, p.pose_sd_deg, 0.15 * p.pose_sd_deg);
  // The views look alternately left and right of look_at by the profile's scan.
  for (std::size_t i = 0; i + 1 < cams.size(); ++i) {
    const Eigen::Vector3d a = cams[i].pose.linear().col(2), b = cams[i + 1].pose.linear().col(2);
    const Eigen::Vector3d to_a = s.camera.look_at - cams[i].pose.translation(), to_b = s.camera.look_at - cams[i + 1].pose.translation();
    const double side_a = a.cross(to_a.normalized()).z(), side_b = b.cross(to_b.normalized()).z();
    EXPECT_LT(side_a * side_b, 0.0) << i;
  }
}

TEST(TabletopRender, ShadowsDarkenTheTableBesideAnObject) {
  const std::string scene = "objects:\n  - {class: cereal_box, at: [0.55, 0.0]}\n";
  WorldOptions lit = small();
  WorldOptions flat = small();
  flat.shadows = false;
  TabletopWorld with(scene_of(scene), lit), without(scene_of(scene), flat);
  const auto cam = sgflow::world::Camera::look_at({0.55, 0.0, 1.2}, {0.55, 0.0, 0.0}, 160, 120, 60.0, Eigen::Vector3d::UnitX());
  const auto a = with.render_view(cam, 0), b = without.render_view(cam, 0);
  long darker = 0;
  for (std::size_t i = 0; i < a.image.mask.size(); ++i) {
    if (a.image.mask[i] == 0 && a.image.rgb[3 * i] + 20 < b.image.rgb[3 * i]) ++darker;
  }
  EXPECT_GT(darker, 200);  // the box's shadow on the table
}

TEST(TabletopRender, SingleViewOccludersHideAKeyObject) {
  const Scene s = load_scene(kScenes + "task4_tower.yaml");
  WorldOptions harsh = small();
  harsh.single_view = true;
  TabletopWorld w(s, harsh);
  const auto v = w.capture();
  ASSERT_EQ(v.size(), 1u);
  WorldOptions multi = small(8);
  TabletopWorld m(s, multi);
  std::uint32_t best = 0;
  for (const auto& view : m.capture()) best = std::max(best, view.image.boxes[0].pixels);  // red_block_1 is object 0
  EXPECT_GT(best, 50u);
  EXPECT_LT(v[0].image.boxes[0].pixels, best / 10);
}

// ---- motion ------------------------------------------------------------------------------------------

TEST(TabletopMotion, RrtConnectPathAvoidsAnObstacleAndIsDeterministic) {
  const Eigen::Vector3d obstacle(0.0, 0.0, 0.0);
  sgflow::world::MotionRequest req;
  req.start = {-0.5, 0.0, 0.0};
  req.goal = {0.5, 0.0, 0.0};
  req.valid = [&](const Eigen::Vector3d& p) { return (p - obstacle).norm() > 0.3; };
  req.seed = 5;
  const auto plan = sgflow::world::plan_motion(req);
  ASSERT_TRUE(plan.solved) << plan.failure;
  EXPECT_FALSE(sgflow::world::segment_valid(req.start, req.goal, req.valid, req.resolution));  // the straight line is blocked
  for (std::size_t i = 1; i < plan.waypoints.size(); ++i) {
    EXPECT_TRUE(sgflow::world::segment_valid(plan.waypoints[i - 1], plan.waypoints[i], req.valid, req.resolution));
  }
  EXPECT_GT(plan.waypoints.size(), 2u);
  const auto again = sgflow::world::plan_motion(req);
  EXPECT_EQ(plan.waypoints, again.waypoints);
  req.goal = obstacle;
  EXPECT_EQ(sgflow::world::plan_motion(req).failure, "goal in collision");
}

TEST(TabletopMotion, CarryGoesAroundATallObstacleInTheEmbreeScene) {
  TabletopWorld w(scene_of(R"(objects:
  - {class: block, color: red, at: [0.40, 0.0]}
  - {class: cereal_box, at: [0.55, 0.0], yaw_deg: 0}
  - {class: block, color: blue, at: [0.70, 0.0]}
)"),
                  small());
  const auto r = w.execute("pick_and_place", {"red_block_1", "blue_block_1"});
  ASSERT_TRUE(r.success) << r.error;
  // Every waypoint keeps the gripper clear of the cereal box (0.06 x 0.2 x 0.3 at x = 0.55).
  bool went_around = false;
  for (const auto& p : r.path) {
    const bool over_box_footprint = std::abs(p.x() - 0.55) < 0.03 + 0.02 && std::abs(p.y()) < 0.1 + 0.02;
    EXPECT_FALSE(over_box_footprint && p.z() < 0.3 + 0.02) << p.transpose();
    went_around = went_around || std::abs(p.y()) > 0.1 || p.z() > 0.3;
  }
  EXPECT_TRUE(went_around);
  EXPECT_TRUE(has(w.truth(), "red_block_1", "on", "blue_block_1"));
}

// ---- actions -----------------------------------------------------------------------------------------

TEST(TabletopActions, EveryTaskIsAchievableByItsPlan) {
  const std::map<std::string, std::vector<std::pair<std::string, std::vector<std::string>>>> plans = {
      {"task1_stack", {{"pick_and_place", {"red_block_1", "blue_block_1"}}}},
      {"task1_stack_multi", {{"pick_and_place", {"red_block_1", "blue_block_1"}}, {"pick_and_place", {"red_block_2", "blue_block_2"}}}},
      {"task2_fruit_bowl", {{"pick_and_place", {"kiwi_1", "bowl_1"}}, {"pick_and_place", {"apple_1", "bowl_1"}}}},
      {"task2_fruit_bowl_multi", {{"pick_and_place", {"kiwi_1", "bowl_1"}}, {"pick_and_place", {"kiwi_2", "bowl_1"}}}},
      {"task3_microwave", {{"open", {"microwave_1"}}, {"pick_and_place", {"kiwi_1", "microwave_1"}}}},
      {"task4_tower", {{"pick_and_place", {"green_block_1", "red_block_1"}}, {"pick_and_place", {"yellow_block_1", "green_block_1"}}}},
      {"task5_bowl_next_to_box", {{"pick_and_place", {"orange_1", "bowl_1"}}}},
  };
  for (const auto& [task, steps] : plans) {
    for (bool randomize : {false, true}) {
      WorldOptions o = small();
      o.randomize = randomize;
      o.seed = 11;
      TabletopWorld w(load_scene(kScenes + task + ".yaml"), o);
      for (const auto& [action, args] : steps) {
        const auto r = w.execute(action, args);
        EXPECT_TRUE(r.success) << task << " " << action << ": " << r.outcome << " " << r.error;
      }
      for (const auto& g : w.scene().task.goal) EXPECT_TRUE(has(w.truth(), g.subject, g.relation, g.object)) << task << " " << g.subject;
    }
  }
}

TEST(TabletopActions, TheMicrowaveDoorMustBeOpenAndCanBeClosedAgain) {
  TabletopWorld w(load_scene(kScenes + "task3_microwave.yaml"), small());
  auto r = w.execute("pick_and_place", {"kiwi_1", "microwave_1"});
  EXPECT_EQ(r.outcome, "blocked");
  EXPECT_EQ(r.blocking, "microwave_1 (its door is closed)");
  EXPECT_FALSE(has(w.truth(), "kiwi_1", "in", "microwave_1"));
  EXPECT_EQ(w.execute("close", {"microwave_1"}).error, "microwave_1's door is already closed");
  EXPECT_TRUE(w.execute("open", {"microwave_1"}).success);
  EXPECT_TRUE(find(w, "microwave_1").door_open());
  EXPECT_TRUE(w.execute("pick_and_place", {"kiwi_1", "microwave_1"}).success);
  EXPECT_TRUE(w.execute("close", {"microwave_1"}).success);
  r = w.execute("pick_and_place", {"kiwi_1", "table"});
  EXPECT_EQ(r.outcome, "refused");
  EXPECT_NE(r.error.find("whose door is closed"), std::string::npos);
}

TEST(TabletopActions, ImpossibleActionsAreRefusedWithTheReason) {
  TabletopWorld w(load_scene(kScenes + "task4_tower.yaml"), small());
  const auto step = w.step();
  EXPECT_EQ(w.execute("pick_and_place", {"red_blok_1", "blue_block_1"}).error, "there is no object named 'red_blok_1'; did you mean 'red_block_1'?");
  EXPECT_EQ(w.execute("pick_and_place", {"red_block_1", "red_block_1"}).error, "cannot place red_block_1 on or in itself");
  EXPECT_NE(w.execute("pick_and_place", {"red_block_1"}).error.find("takes 2 arguments"), std::string::npos);
  EXPECT_NE(w.execute("open", {"red_block_1"}).error.find("has no door"), std::string::npos);
  EXPECT_NE(w.execute("fly", {}).error.find("unknown action 'fly'"), std::string::npos);
  EXPECT_TRUE(w.execute("pick_and_place", {"green_block_1", "red_block_1"}).success);
  const auto under = w.execute("pick_and_place", {"red_block_1", "blue_block_1"});
  EXPECT_EQ(under.outcome, "refused");
  EXPECT_EQ(under.error, "cannot pick red_block_1: green_block_1 is on it; move that first");
  EXPECT_EQ(w.step(), step + 1);  // refusals do not advance the world
  TabletopWorld fruit(load_scene(kScenes + "task2_fruit_bowl.yaml"), small());
  EXPECT_NE(fruit.execute("pick_and_place", {"kiwi_1", "apple_1"}).error.find("has no flat top and is not a container"), std::string::npos);
}

TEST(TabletopActions, PlacingOnAnOccupiedTopIsBlockedByTheOccupant) {
  TabletopWorld w(scene_of(R"(objects:
  - {class: block, color: red, at: [0.40, 0.1]}
  - {class: block, color: blue, at: [0.60, 0.0]}
  - {class: ball, color: green, on: blue_block_1}
)"),
                  small());
  const auto r = w.execute("pick_and_place", {"red_block_1", "blue_block_1"});
  EXPECT_EQ(r.outcome, "blocked");
  EXPECT_EQ(r.blocking, "green_ball_1");
  EXPECT_NEAR(find(w, "red_block_1").position.x(), 0.40, 1e-9);
}

TEST(TabletopActions, InjectedFailureRatesMatchTheirProbabilitiesOver1000Trials) {
  const Scene s = load_scene(kScenes + "task1_stack.yaml");
  WorldOptions o = small(1);
  o.failures = {0.1, 0.15, 0.2, 0.05};
  std::map<std::string, int> counts;
  for (std::uint64_t seed = 0; seed < 1000; ++seed) {
    o.seed = seed;
    TabletopWorld w(s, o);
    const Eigen::Vector3d before = find(w, "red_block_1").position;
    const auto r = w.execute("pick_and_place", {"red_block_1", "blue_block_1"});
    ++counts[r.outcome];
    const auto rel = w.truth();
    const Eigen::Vector3d after = find(w, "red_block_1").position;
    EXPECT_TRUE(check_layout(s.table, w.objects()).empty()) << seed;
    if (r.outcome == "success") {
      EXPECT_TRUE(has(rel, "red_block_1", "on", "blue_block_1"));
    } else if (r.outcome == "grasp_miss" || r.outcome == "blocked") {
      EXPECT_EQ(before, after) << r.outcome;
      if (r.outcome == "blocked") {
        EXPECT_FALSE(r.blocking.empty());
      }
    } else if (r.outcome == "dropped") {
      EXPECT_FALSE(has(rel, "red_block_1", "on", "blue_block_1"));
      EXPECT_GT((after - before).norm(), 0.01);
    } else if (r.outcome == "misplaced") {
      EXPECT_TRUE(has(rel, "red_block_1", "next_to", "blue_block_1"));
      EXPECT_FALSE(has(rel, "red_block_1", "on", "blue_block_1"));
    } else {
      ADD_FAILURE() << "outcome " << r.outcome << ": " << r.error;
    }
    EXPECT_EQ(r.injected.empty(), r.outcome == "success") << r.outcome;
  }
  // Binomial, n = 1000: four standard deviations.
  auto near = [&](const std::string& k, double p) {
    const double sd = std::sqrt(1000 * p * (1 - p));
    EXPECT_NEAR(counts[k], 1000 * p, 4 * sd) << k;
  };
  near("grasp_miss", 0.1);
  near("dropped", 0.15);
  near("misplaced", 0.2);
  near("blocked", 0.05);
  near("success", 0.5);
}

// ---- the stage ---------------------------------------------------------------------------------------

TEST(TabletopStage, OneSweepWithTruthAndInstructionWithoutActions) {
  sgflow::testing::StageHarness h("type: sim.tabletop\nparams: {scene: " + kScenes +
                                  "task1_stack.yaml, views: 3, width: 64, height: 48, phrasing: 1, episode: 4}\n");
  ASSERT_EQ(h.run().outcome, sgflow::RunResult::Outcome::kCompleted) << h.result().error;
  const auto frames = h.values<sgflow::msg::RgbdFrame>("frames");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[2].view, 2u);
  EXPECT_EQ(frames[0].views, 3u);
  EXPECT_EQ(frames[0].rgb.size(), 64u * 48u * 3u);
  EXPECT_EQ(frames[0].depth.size(), 64u * 48u);
  EXPECT_EQ(frames[0].instance_names.size(), 4u);
  EXPECT_EQ(frames[0].instance_classes[0], "red_block");
  EXPECT_EQ(h.outputs("frames")[0].header.episode, 4u);
  const auto truth = h.values<sgflow::msg::UnifiedSceneGraph>("truth");
  ASSERT_EQ(truth.size(), 1u);
  EXPECT_EQ(truth[0].nodes.size(), 4u);
  EXPECT_EQ(h.values<sgflow::msg::Text>("instruction").at(0).text, "stack the red block on top of the blue block");
}

TEST(TabletopStage, ExecutesActionsAndReportsResults) {
  sgflow::testing::StageHarness h("type: sim.tabletop\nparams: {scene: " + kScenes + "task3_microwave.yaml, views: 2, width: 48, height: 32}\n");
  h.feed("actions", cmd(1, "pick_and_place", {"kiwi_1", "microwave_1"}));
  h.feed("actions", cmd(2, "open", {"microwave_1"}));
  h.feed("actions", cmd(3, "pick_and_place", {"kiwi_1", "microwave_1"}));
  h.feed("actions", cmd(4, "pick_and_place", {"kiwi_9", "microwave_1"}));
  ASSERT_EQ(h.run().outcome, sgflow::RunResult::Outcome::kCompleted) << h.result().error;
  const auto results = h.values<sgflow::msg::ActionResult>("results");
  ASSERT_EQ(results.size(), 4u);
  EXPECT_EQ(results[0].outcome, "blocked");
  EXPECT_EQ(results[0].blocking_object, "microwave_1 (its door is closed)");
  EXPECT_TRUE(results[1].success);
  EXPECT_TRUE(results[2].success);
  EXPECT_EQ(results[3].outcome, "refused");
  EXPECT_FALSE(results[3].executed);
  // A sweep at start and after each executed action (the refused one does not change the world).
  EXPECT_EQ(h.outputs("frames").size(), 2u * 4u);
  const auto truth = h.values<sgflow::msg::UnifiedSceneGraph>("truth");
  ASSERT_EQ(truth.size(), 4u);
  const auto& last = truth.back();
  EXPECT_EQ(last.step, 3u);
  EXPECT_TRUE(std::any_of(last.edges.begin(), last.edges.end(),
                          [](const auto& e) { return e.subject == "kiwi_1" && e.relation == "in" && e.object == "microwave_1"; }));
  EXPECT_EQ(last.nodes[0].attributes.at(0), "open");
}

// What the evaluations' judge reads (stages/tools/failure_check.hpp): each result names the command's
// arguments and the world objects they were resolved to, by position when the command gives positions.
TEST(TabletopStage, ResultsNameTheWorldObjectsTheArgumentsWereResolvedTo) {
  const std::string stage = "type: sim.tabletop\nparams: {scene: " + kScenes + "task3_microwave.yaml, views: 2, width: 48, height: 32}\n";
  sgflow::testing::StageHarness first(stage);
  ASSERT_EQ(first.run().outcome, sgflow::RunResult::Outcome::kCompleted) << first.result().error;
  const auto truth = first.values<sgflow::msg::UnifiedSceneGraph>("truth");
  ASSERT_EQ(truth.size(), 1u);
  sgflow::msg::Vector3 kiwi{}, microwave{};
  for (const auto& n : truth[0].nodes) {
    if (n.name == "kiwi_1") kiwi = n.position;
    if (n.name == "microwave_1") microwave = n.position;
  }
  sgflow::testing::StageHarness h(stage);
  auto open = cmd(1, "open", {"microwave_4"});
  open.positions = {microwave};
  auto put = cmd(2, "pick_and_place", {"kiwi_7", "microwave_4"});
  put.positions = {kiwi, microwave};
  auto far = cmd(3, "pick_and_place", {"kiwi_7", "table"});
  far.positions = {sgflow::msg::Vector3{kiwi.x + 0.5, kiwi.y, kiwi.z}, sgflow::msg::Vector3{}};
  h.feed("actions", open);
  h.feed("actions", put);
  h.feed("actions", far);
  ASSERT_EQ(h.run().outcome, sgflow::RunResult::Outcome::kCompleted) << h.result().error;
  const auto results = h.values<sgflow::msg::ActionResult>("results");
  ASSERT_EQ(results.size(), 3u);
  EXPECT_EQ(results[0].resolved, (std::vector<std::string>{"microwave_1"}));
  EXPECT_TRUE(results[1].success) << results[1].error;
  EXPECT_EQ(results[1].arguments, (std::vector<std::string>{"kiwi_7", "microwave_4"}));
  EXPECT_EQ(results[1].resolved, (std::vector<std::string>{"kiwi_1", "microwave_1"}));
  // Nothing of its class within reach of where it was seen: refused, and nothing resolved.
  EXPECT_EQ(results[2].outcome, "refused");
  EXPECT_EQ(results[2].arguments, (std::vector<std::string>{"kiwi_7", "table"}));
  EXPECT_TRUE(results[2].resolved.empty());
}

TEST(TabletopStage, BadSceneIsAnErrorNamingTheFile) {
  sgflow::testing::StageHarness h("type: sim.tabletop\nparams: {scene: /nonexistent/scene.yaml}\n");
  const auto& r = h.run();
  EXPECT_EQ(r.outcome, sgflow::RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("/nonexistent/scene.yaml: cannot open the scene file"), std::string::npos) << r.error;
}

// Issue 26: no yaml-cpp exception escapes the scene reader. Each shipped scene with every node replaced by
// a mapping, a list, a null or a stray scalar, and every key removed: it loads, or SceneError names
// FILE:LINE:COL for each problem.
TEST(SceneFile, MutatedScenesGiveOnlyPositionedErrors) {
  std::size_t tried = 0, refused = 0;
  for (const char* name : {"task1_stack.yaml", "task3_microwave.yaml", "crowded.yaml"}) {
    std::ifstream in(kScenes + name);
    std::stringstream text;
    text << in.rdbuf();
    for (const auto& m : sgflow::testing::yaml_mutations(text.str(), 400)) {
      ++tried;
      try {
        parse_scene(m.text, name);
      } catch (const SceneError& e) {
        ++refused;
        for (const auto& p : e.problems()) EXPECT_TRUE(std::regex_search(p, std::regex(std::string("^") + name + ":[0-9]+:[0-9]+: "))) << m.what << ": " << p;
      } catch (const std::exception& e) {
        ADD_FAILURE() << name << " " << m.what << ": escaped " << e.what();
      }
    }
  }
  EXPECT_GT(tried, 300u);
  EXPECT_GT(refused, tried / 2);
}

TEST(SceneFile, WrongKindsAreNamed) {
  EXPECT_NE(problems_of("objects: {class: apple}\n").find("the scene has no `objects:` list"), std::string::npos);
  EXPECT_NE(problems_of("table: [1, 2]\nobjects:\n  - {class: apple, at: [0.5, 0]}\n").find("table must be a mapping"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: [apple], at: [0.5, 0]}\n").find("object class must be a single value, not a list"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: apple, at: [0.5, 0], name: {a: 1}}\n").find("name must be a single value, not a mapping"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: apple, at: [0.5, 0]}\ntask: {instructions: [~], goal: [[apple_1, on, apple_1]]}\n").find("an instruction must be a single value, not empty"),
            std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: apple, at: [0.5, 0]}\nrandomize: {fixed: apple_1}\n").find("randomize.fixed must be a list"), std::string::npos);
  EXPECT_NE(problems_of("objects:\n  - {class: apple, at: [0.5, 0]}\nsingle_view: {occluders: {class: box}}\n").find("single_view.occluders must be a list"), std::string::npos);
}

// ---- concurrent views (issue 21) ---------------------------------------------------------------------
//
// sim.tabletop is reentrant: with several workers its firings overlap and views render concurrently. What
// it emits must not change: every message, in order, with the same sequence numbers, episodes and
// payload bytes (the wire form, with the simulated stamps) as a --deterministic one-worker run. The
// header's stamp_ns of a source's message is the wall clock at emission and differs between any two runs;
// it is not compared.

namespace {

struct Emitted {
  std::string type;
  std::uint64_t sequence = 0, episode = 0;
  std::uint32_t origin = 0;
  std::vector<char> bytes;  // the payload, CDR as on the wire
  std::string json;         // small payloads: what a failure shows
};

std::vector<char> wire_bytes(const sgflow::Packet& p) {
  std::vector<char> buffer(p.type->wire_size(p.payload.get()) + 16, 0);
  eprosima::fastcdr::FastBuffer fb(buffer.data(), buffer.size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
  p.type->wire_write(p.payload.get(), cdr);
  buffer.resize(cdr.getSerializedDataLength());
  return buffer;
}

std::vector<Emitted> emitted(const std::vector<sgflow::Packet>& packets) {
  std::vector<Emitted> out;
  for (const auto& p : packets) {
    auto bytes = wire_bytes(p);
    std::string json = bytes.size() < 4096 ? p.to_json() : std::string();
    out.push_back({std::string(p.type_name()), p.header.sequence, p.header.episode, p.header.origin, std::move(bytes), std::move(json)});
  }
  return out;
}

// A run with `threads` workers (0: one worker, --deterministic) of `yaml`; what each collector got.
std::map<std::string, std::vector<Emitted>> run_collected(const std::string& yaml, const std::string& file, const std::vector<std::string>& keys,
                                                          int threads, const std::vector<std::string>& overrides = {}) {
  auto registry = sgflow::PluginRegistry::with_defaults();
  sgflow::testing::Collector collect;
  collect.install(*registry, "test.collect");
  sgflow::LoadOptions lo;
  lo.overrides = overrides;
  auto p = sgflow::Pipeline::from_string(yaml, file, registry, lo, std::filesystem::path(file).parent_path().string());
  sgflow::RunOptions o;
  o.threads = threads == 0 ? 1 : threads;
  o.deterministic = threads == 0;
  o.quiet = true;
  const sgflow::RunResult r = p->run(o);
  EXPECT_EQ(r.outcome, sgflow::RunResult::Outcome::kCompleted) << threads << " workers: " << r.error;
  std::map<std::string, std::vector<Emitted>> out;
  for (const auto& k : keys) out[k] = emitted(collect.packets(k));
  return out;
}

void expect_same(const std::map<std::string, std::vector<Emitted>>& want, const std::map<std::string, std::vector<Emitted>>& got, int threads) {
  for (const auto& [key, messages] : want) {
    const auto& g = got.at(key);
    ASSERT_EQ(g.size(), messages.size()) << key << " with " << threads << " workers";
    for (std::size_t i = 0; i < messages.size(); ++i) {
      EXPECT_EQ(g[i].type, messages[i].type) << key << " #" << i << " with " << threads << " workers";
      EXPECT_EQ(g[i].sequence, messages[i].sequence) << key << " #" << i << " with " << threads << " workers";
      EXPECT_EQ(g[i].episode, messages[i].episode) << key << " #" << i << " with " << threads << " workers";
      EXPECT_EQ(g[i].origin, messages[i].origin) << key << " #" << i << " with " << threads << " workers";
      EXPECT_TRUE(g[i].bytes == messages[i].bytes) << key << " #" << i << " (sequence " << messages[i].sequence << ") differs with " << threads
                                                   << " workers:\n  " << messages[i].json << "\n  " << g[i].json;
    }
  }
}

}  // namespace

TEST(TabletopStage, ViewsRenderedConcurrentlyAreTheOneWorkerRunsByteForByte) {
  // The realistic profile: sensor noise and camera pose error, seeded per (seed, step, view).
  const std::string yaml = "stages:\n"
                           "  world: {type: sim.tabletop, params: {scene: " + kScenes + "task3_microwave.yaml, views: 16, width: 160, height: 120, "
                           "profile: realistic, episode: 3}}\n"
                           "  frames: {type: test.collect, params: {key: frames}, inputs: {in: world.frames}}\n"
                           "  truth: {type: test.collect, params: {key: truth}, inputs: {in: world.truth}}\n"
                           "  instruction: {type: test.collect, params: {key: instruction}, inputs: {in: world.instruction}}\n";
  const std::vector<std::string> keys = {"frames", "truth", "instruction"};
  const auto want = run_collected(yaml, kScenes + "test.yaml", keys, 0);
  ASSERT_EQ(want.at("frames").size(), 16u);
  ASSERT_EQ(want.at("truth").size(), 1u);
  for (const int threads : {1, 2, 4}) expect_same(want, run_collected(yaml, kScenes + "test.yaml", keys, threads), threads);
}

TEST(TabletopStage, ActionsFedForwardGiveTheSameOutputsWithSeveralWorkers) {
  // Each firing executes an action and renders its sweep; with several workers the next action's firing
  // overlaps the rendering of this one's sweep, which shows the state after this action.
  auto run = [](int threads) {
    sgflow::testing::StageHarness h("type: sim.tabletop\nparams: {scene: " + kScenes +
                                    "task3_microwave.yaml, views: 3, width: 64, height: 48, profile: realistic, p_misplace: 0.5}\n");
    h.feed("actions", cmd(1, "open", {"microwave_1"}));
    h.feed("actions", cmd(2, "pick_and_place", {"kiwi_1", "microwave_1"}));
    h.feed("actions", cmd(3, "close", {"microwave_1"}));
    h.feed("actions", cmd(4, "open", {"microwave_1"}));
    h.feed("actions", cmd(5, "pick_and_place", {"kiwi_1", "table"}));
    sgflow::RunOptions o = sgflow::testing::StageHarness::deterministic_options();
    if (threads > 0) {
      o.deterministic = false;
      o.threads = threads;
    }
    EXPECT_EQ(h.run(o).outcome, sgflow::RunResult::Outcome::kCompleted) << h.result().error;
    std::map<std::string, std::vector<Emitted>> out;
    for (const char* port : {"frames", "results", "truth", "instruction"}) out[port] = emitted(h.outputs(port));
    return out;
  };
  const auto want = run(0);
  ASSERT_EQ(want.at("results").size(), 5u);
  ASSERT_GT(want.at("frames").size(), 3u * 2u);  // the first sweep and those after executed actions
  for (const int threads : {2, 4}) expect_same(want, run(threads), threads);
}

TEST(TabletopStage, TheMainJobsClosedLoopGivesTheSameWorldOutputsWithSeveralWorkers) {
  // graphs/tabletop_replan.yaml as it is (the world fed back by the sequencer), without its file outputs.
  const std::string file = std::string(SGFLOW_SOURCE_DIR) + "/graphs/tabletop_replan.yaml";
  YAML::Node g = YAML::LoadFile(file);
  for (const char* id : {"log", "reports", "draw", "graphs"}) ASSERT_TRUE(g["stages"].remove(id)) << id;
  for (const char* port : {"frames", "results", "truth", "instruction"}) {
    YAML::Node c;
    c["type"] = "test.collect";
    c["params"]["key"] = port;
    c["inputs"]["in"] = std::string("world.") + port;
    g["stages"][std::string("collect_") + port] = c;
  }
  YAML::Emitter e;
  e << g;
  // The world's results are the loop's course (the sequencer's log is not compared: it gives the planner's
  // time in milliseconds).
  const std::vector<std::string> keys = {"frames", "results", "truth", "instruction"};
  const auto want = run_collected(e.c_str(), file, keys, 0);
  ASSERT_GT(want.at("results").size(), 1u);
  for (const int threads : {2, 4}) expect_same(want, run_collected(e.c_str(), file, keys, threads), threads);
}

// Issue 18, item 5: no second microwave in any G* of the main job's run, as the README runs it (its graph
// and seed). Before, the open door became microwave_2 after the first step; now its state reaches G* as
// the microwave's attribute. (A lemon seen as a yellow block in one view still becomes yellow_block_1:
// printed, not asserted.)
TEST(TabletopStage, TheMainJobsSceneGraphsHoldOneMicrowaveWithItsDoorStateAndNoPhantom) {
  const std::string file = std::string(SGFLOW_SOURCE_DIR) + "/graphs/tabletop_replan.yaml";
  YAML::Node g = YAML::LoadFile(file);
  for (const char* id : {"log", "reports", "draw", "graphs"}) ASSERT_TRUE(g["stages"].remove(id)) << id;
  YAML::Node c;
  c["type"] = "test.collect";
  c["params"]["key"] = "gstar";
  c["inputs"]["in"] = "unify.unified";
  g["stages"]["collect_gstar"] = c;
  YAML::Emitter e;
  e << g;
  auto registry = sgflow::PluginRegistry::with_defaults();
  sgflow::testing::Collector collect;
  collect.install(*registry, "test.collect");
  auto p = sgflow::Pipeline::from_string(e.c_str(), file, registry, sgflow::LoadOptions{}, std::filesystem::path(file).parent_path().string());
  sgflow::RunOptions o;
  o.deterministic = true;
  o.quiet = true;
  const sgflow::RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, sgflow::RunResult::Outcome::kCompleted) << r.error;
  std::map<std::string, int> in_world;
  const TabletopWorld world(load_scene(kScenes + "task3_microwave.yaml"), WorldOptions{});
  for (const auto& obj : world.objects()) {
    ++in_world[obj.name.substr(0, obj.name.rfind('_'))];
  }
  const auto graphs = collect.values<sgflow::msg::UnifiedSceneGraph>("gstar");
  ASSERT_GE(graphs.size(), 3u);
  bool open_seen = false;
  for (std::size_t k = 0; k < graphs.size(); ++k) {
    std::map<std::string, int> in_graph;
    for (const auto& n : graphs[k].nodes) {
      ++in_graph[n.class_name];
      open_seen = open_seen || (n.class_name == "microwave" && n.attributes == std::vector<std::string>{"open"});
    }
    EXPECT_LE(in_graph["microwave"], in_world["microwave"]) << "G* #" << k << ": the open door made a second microwave";
    // No phantom instance (issue 18): no class has more nodes than the world has objects of it. With
    // the catalogue palette the lemon, seen as a yellow block in one view, was also yellow_block_1 in
    // every G*; the calibrated palette the main job uses gives it the lemon's measured colours.
    for (const auto& [cls, n] : in_graph) {
      EXPECT_LE(n, in_world[cls]) << "G* #" << k << ": " << n << " nodes of class " << cls << ", " << in_world[cls] << " in the world";
    }
    // And none missing before the first action, when every object stands in view of the sweep (later
    // ones may hide the kiwi inside the microwave).
    if (k == 0) {
      for (const auto& [cls, n] : in_world) EXPECT_EQ(in_graph[cls], n) << "the first G* has " << in_graph[cls] << " nodes of class " << cls;
    }
  }
  EXPECT_TRUE(open_seen) << "no G* knew the microwave's door was open";
}
