// Teach and repeat (paper 004): the pose graph, ORB alignment, teach and the hierarchical scene graph
// against the simulator's truth, grounding of every linguistic category and its refusals, the forward
// search, repeat, and the stages through the harness (the LLM backend against a loopback server).
#include "convert.hpp"
#include "ground.hpp"
#include "instruction_set.hpp"
#include "repeat.hpp"

#include "testing/canned_llm_server.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cctype>
#include <fstream>
#include <set>
#include <random>
#include <regex>
#include <sstream>

using namespace sgflow;
using namespace sgflow::vtr;

namespace {

const Map& two_row_map() {
  static const Farm farm;
  static const Map map = [] {
    TeachOptions o;
    o.route.rows = {0, 1};
    return teach(farm, o);
  }();
  return map;
}

const Farm& default_farm() {
  static const Farm farm;
  return farm;
}

int keyframe_of(const Map& map, int line, int plant) { return map.plants[map.line(line)->plants[plant]].keyframe; }

// Every sentence these tests ground, in one list (issue 17 item 6): the evaluation set
// (examples/vtr/instructions.yaml) shares none of them, which Ground.TheEvaluationSetSharesNoSentenceWithTheTests
// asserts. A test grounds only through S(), which fails a sentence missing from the list.
const std::vector<std::string> kTestSentences = {
    "drive over to the third plant in line 1",
    "examine plant 1 in line 1 and plant 5 in line 3",
    "inspect plant 1 in line 1 and plant 1 in line 2",
    "examine the last plant in line 1",
    "check the middle plant of line two",
    "examine line 1",
    "bring the berries to the first plant in line 1",
    "go to the 2nd plant of the third line",
    "visit plants 2 and 4 in line 3",
    "drive row 0 and the 1 rows following it",
    "jump into the lake",
    "inspect plant 40 in line 2",
    "inspect line 9",
    "inspect row 4",
    "examine plant 3",
    "inspect plant 3 in row 1",
    "inspect the first plant in line 2",
    "inspect plant 98 in line 1",
    "Move to Plant 0 in line 1 and then keyframe 40",
    "x",
    "jump into the ocean",
    "examine lines 1 and 3",
    "examine plant 5 in both line 2 and line 3",
    "examine plants 2 to 5 of line 3",
    "examine every other plant of line 2",
    "examine all of line 1 except plant 3",
    "examine plants 2 to 5",
    "examine plants 2 to 90 of line 1",
};

std::string S(const std::string& sentence) {
  if (std::find(kTestSentences.begin(), kTestSentences.end(), sentence) == kTestSentences.end()) {
    ADD_FAILURE() << "'" << sentence << "' is not in kTestSentences";
  }
  return sentence;
}

// Lower case, letters and digits only, single spaces: "Inspect line 1." and "inspect line 1" are one sentence.
std::string normalized(const std::string& s) {
  std::string out;
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
    else if (!out.empty() && out.back() != ' ') out += ' ';
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

}  // namespace

TEST(PoseGraph, LoopClosureRemovesOdometryDrift) {
  // A 10 x 10 m square driven with a heading bias, closed by one loop constraint.
  std::vector<Pose2> truth, odometry;
  std::vector<Constraint> constraints;
  Pose2 t{0, 0, 0}, o{0, 0, 0};
  for (int i = 0; i < 40; ++i) {
    truth.push_back(t);
    odometry.push_back(o);
    const Pose2 step{1.0, 0, (i % 10 == 9) ? M_PI / 2 : 0};
    const Pose2 noisy{1.0, 0, step.theta + 0.01};
    if (i + 1 < 40) constraints.push_back(Constraint{i, i + 1, noisy, 100, 400, false});
    t = compose(t, step);
    o = compose(o, noisy);
  }
  constraints.push_back(Constraint{0, 39, between(truth[0], truth[39]), 1000, 4000, true});
  auto rms = [&](const std::vector<Pose2>& p) {
    double s = 0;
    for (std::size_t i = 0; i < p.size(); ++i) s += std::pow(p[i].x - truth[i].x, 2) + std::pow(p[i].y - truth[i].y, 2);
    return std::sqrt(s / static_cast<double>(p.size()));
  };
  std::vector<Pose2> poses = odometry;
  const double before = rms(poses);
  const OptimizeReport r = optimize(poses, constraints);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_GT(before, 1.0);
  EXPECT_LT(rms(poses), 0.3 * before);
  EXPECT_LT(r.final_error, r.initial_error);
}

TEST(PoseGraph, AConstraintNamingNoPoseIsRefused) {
  std::vector<Pose2> poses(3);
  const OptimizeReport r = optimize(poses, {Constraint{0, 7, Pose2{1, 0, 0}}});
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "constraint 0 -> 7 names no pair of poses");
}

TEST(Features, AlignmentRecoversTheRelativePoseAcrossLighting) {
  const Farm& farm = default_farm();
  const Pose2 a{0.75, 3.0, M_PI / 2}, b = compose(a, Pose2{0.12, -0.04, 0.03});
  const Features ref = extract(farm.render(a, Condition::kSunnyMidday, 1));
  // Overcast light still matches the sunny teach; the low afternoon sun's long shadows may not (that is
  // what experiences are for), but an alignment that is accepted is never far off.
  for (Condition c : kConditions) {
    const Alignment al = align_guided(ref, extract(farm.render(b, c, 2)), Pose2{}, 0.5, 20);
    if (c != Condition::kSunnyAfternoon) {
      ASSERT_TRUE(al.ok) << condition_name(c) << ": " << al.inliers << " inliers of " << al.matches;
    }
    if (!al.ok) continue;
    EXPECT_NEAR(al.relative.x, 0.12, 0.03) << condition_name(c);
    EXPECT_NEAR(al.relative.y, -0.04, 0.03) << condition_name(c);
    EXPECT_NEAR(al.relative.theta, 0.03, 0.015) << condition_name(c);
  }
  // Another row, 3 m away: no alignment.
  const Alignment other = align(ref, extract(farm.render(Pose2{3.75, 8.0, M_PI / 2}, Condition::kSunnyMidday, 3)), 25);
  EXPECT_FALSE(other.ok);
}

TEST(Teach, TheSceneGraphMatchesTheFarm) {
  const Map& map = two_row_map();
  const Farm& farm = default_farm();
  EXPECT_GT(map.loop_closures, 0);
  EXPECT_LT(map.drift_after_m, map.drift_before_m);
  EXPECT_LT(map.drift_after_m, 0.1);
  // Rows 0 and 1 lie between true lines 0, 1 and 2: Lines 1, 2, 3 with every plant, in place.
  ASSERT_EQ(map.lines.size(), 3u);
  ASSERT_EQ(map.rows.size(), 2u);
  EXPECT_EQ(map.sections, 1);
  for (int l = 0; l < 3; ++l) {
    int truth = 0;
    for (const auto& p : farm.plants()) truth += p.line == l;
    EXPECT_EQ(static_cast<int>(map.lines[l].plants.size()), truth) << "Line " << l + 1;
    EXPECT_NEAR(map.lines[l].x, farm.line_x()[l], 0.15);  // in the map frame, whose residual drift is a few cm
  }
  for (const auto& p : map.plants) {
    double best = 1e9;
    for (const auto& t : farm.plants()) best = std::min(best, (t.position.head<2>() - p.position.head<2>()).norm());
    EXPECT_LT(best, 0.2) << "Plant " << p.number << " of Line " << p.line;
  }
  // Addressing: plants by distance from the line origin (mean x, y = 0).
  for (const auto& l : map.lines) {
    for (std::size_t i = 1; i < l.plants.size(); ++i) EXPECT_LT(map.plants[l.plants[i - 1]].position.y(), map.plants[l.plants[i]].position.y());
  }
  // The robot layer: each keyframe keeps its view; spatial vertices merge the surface seen per voxel,
  // each joined to the first keyframe that saw it.
  for (int k = 0; k < map.privileged; ++k) {
    const cv::Mat view = cv::imdecode(map.keyframes[k].image, cv::IMREAD_COLOR);
    ASSERT_EQ(view.cols, 320) << "keyframe " << k;
    ASSERT_EQ(view.rows, 240) << "keyframe " << k;
  }
  ASSERT_GT(map.spatial.size(), 500u);
  for (const auto& v : map.spatial) {
    ASSERT_GE(v.keyframe, 0);
    ASSERT_LT(v.keyframe, map.privileged);
    EXPECT_GT(v.points, 0);
    EXPECT_GT(v.position.z(), -0.1);
    EXPECT_LT(v.position.z(), 0.8);  // the ground and the canopies
    const auto& kf = map.keyframes[v.keyframe].pose;
    // Within what its keyframe sees: depth under 5 m along the axis and up to 50 degrees to the side is
    // at most 5 / cos(50 deg) = 7.8 m from the camera, which is 0.3 m ahead; plus a voxel.
    EXPECT_LT(std::hypot(v.position.x() - kf.x, v.position.y() - kf.y), 7.8 + 0.3 + 0.25);
  }
  // The message round trip keeps every layer.
  const Map back = from_msg(to_msg(map, world_name(FarmOptions{})));
  EXPECT_EQ(back.keyframes.size(), map.keyframes.size());
  EXPECT_EQ(back.spatial.size(), map.spatial.size());
  EXPECT_EQ(back.plants.size(), map.plants.size());
  EXPECT_EQ(back.text, map.text);
  EXPECT_EQ(back.keyframes[5].image, map.keyframes[5].image);
  EXPECT_EQ(map.text.rfind("nodes: \"Section 0\": \"Row 0, Row 1\", \"Row 0\": \"Line 1, Line 2\", \"Row 1\": \"Line 2, Line 3\", \"Line 1\": \"Plant 0 Keyframe ", 0), 0u)
      << map.text.substr(0, 200);
}

TEST(Teach, ARouteThroughARowTheFarmDoesNotHaveIsRefused) {
  TeachOptions o;
  o.route.rows = {9};
  EXPECT_THROW(
      {
        try {
          teach(default_farm(), o);
        } catch (const std::invalid_argument& e) {
          EXPECT_STREQ(e.what(), "the route names row 9 but the farm has rows 0 to 4");
          throw;
        }
      },
      std::invalid_argument);
}

TEST(Ground, EveryLinguisticCategory) {
  const Map& map = two_row_map();
  const Line* l1 = map.line(1);
  auto keyframes = [&](const std::string& s) {
    const Grounding g = ground(S(s), map);
    EXPECT_TRUE(g.ok) << s << ": " << g.status;
    return g.keyframes;
  };
  using V = std::vector<int>;
  EXPECT_EQ(keyframes("drive over to the third plant in line 1"), (V{keyframe_of(map, 1, 2)}));                                        // direct
  EXPECT_EQ(keyframes("examine plant 1 in line 1 and plant 5 in line 3"), (V{keyframe_of(map, 1, 1), keyframe_of(map, 3, 5)}));  // combination
  EXPECT_EQ(keyframes("inspect plant 1 in line 1 and plant 1 in line 2"), (V{keyframe_of(map, 1, 1), keyframe_of(map, 2, 1)}));  // same number
  EXPECT_EQ(keyframes("examine the last plant in line 1"), (V{keyframe_of(map, 1, static_cast<int>(l1->plants.size()) - 1)}));   // co-reference
  EXPECT_EQ(keyframes("check the middle plant of line two"), (V{keyframe_of(map, 2, (static_cast<int>(map.line(2)->plants.size()) - 1) / 2)}));
  EXPECT_EQ(keyframes("examine line 1"), (V{keyframe_of(map, 1, 0), keyframe_of(map, 1, static_cast<int>(l1->plants.size()) - 1)}));  // spatial
  EXPECT_EQ(keyframes("bring the berries to the first plant in line 1"), (V{keyframe_of(map, 1, 0)}));                          // with context
  EXPECT_EQ(keyframes("go to the 2nd plant of the third line"), (V{keyframe_of(map, 3, 1)}));
  EXPECT_EQ(keyframes("visit plants 2 and 4 in line 3"), (V{keyframe_of(map, 3, 2), keyframe_of(map, 3, 4)}));
  EXPECT_EQ(keyframes("drive row 0 and the 1 rows following it"),
            (V{map.row(0)->keyframes.front(), map.row(0)->keyframes.back(), map.row(1)->keyframes.front(), map.row(1)->keyframes.back()}));
}

// Issue 17 item 6: conjoined lines, a plant in several lines, ranges, steps and exclusions.
TEST(Ground, SetsOfLinesAndPlants) {
  const Map& map = two_row_map();
  auto keyframes = [&](const std::string& s) {
    const Grounding g = ground(S(s), map);
    EXPECT_TRUE(g.ok) << s << ": " << g.status;
    return g.keyframes;
  };
  using V = std::vector<int>;
  auto line = [&](int l) { return V{keyframe_of(map, l, 0), keyframe_of(map, l, static_cast<int>(map.line(l)->plants.size()) - 1)}; };
  V both_lines = line(1);
  for (int k : line(3)) both_lines.push_back(k);
  EXPECT_EQ(keyframes("examine lines 1 and 3"), both_lines);
  EXPECT_EQ(keyframes("examine plant 5 in both line 2 and line 3"), (V{keyframe_of(map, 2, 5), keyframe_of(map, 3, 5)}));
  EXPECT_EQ(keyframes("examine plants 2 to 5 of line 3"), (V{keyframe_of(map, 3, 2), keyframe_of(map, 3, 3), keyframe_of(map, 3, 4), keyframe_of(map, 3, 5)}));
  V every_other, all_but_3;
  for (int i = 0; i < static_cast<int>(map.line(2)->plants.size()); i += 2) every_other.push_back(keyframe_of(map, 2, i));
  EXPECT_EQ(keyframes("examine every other plant of line 2"), every_other);
  for (int i = 0; i < static_cast<int>(map.line(1)->plants.size()); ++i) {
    if (i != 3) all_but_3.push_back(keyframe_of(map, 1, i));
  }
  EXPECT_EQ(keyframes("examine all of line 1 except plant 3"), all_but_3);
  const Grounding no_line = ground(S("examine plants 2 to 5"), map);
  EXPECT_FALSE(no_line.ok);
  EXPECT_EQ(no_line.status, "which line? the instruction names a plant but no planting line");
  const Grounding too_far = ground(S("examine plants 2 to 90 of line 1"), map);
  EXPECT_FALSE(too_far.ok);
  EXPECT_EQ(too_far.status, "Line 1 has no Plant 90 (its plants are 0 to " + std::to_string(map.line(1)->plants.size() - 1) + ")");
}

TEST(Ground, RefusalsSayWhy) {
  const Map& map = two_row_map();
  auto status = [&](const std::string& s) {
    const Grounding g = ground(S(s), map);
    EXPECT_FALSE(g.ok) << s;
    EXPECT_TRUE(g.keyframes.empty()) << s;
    return g.status;
  };
  EXPECT_EQ(status("jump into the lake"), "the instruction names no plant, planting line or row of the farm");
  EXPECT_EQ(status("inspect plant 40 in line 2"), "Line 2 has no Plant 40 (its plants are 0 to " + std::to_string(map.line(2)->plants.size() - 1) + ")");
  EXPECT_EQ(status("inspect line 9"), "there is no Line 9 (the farm's lines are 1 to 3)");
  EXPECT_EQ(status("inspect row 4"), "there is no Row 4 (the farm's rows are 0 to 1)");
  EXPECT_EQ(status("examine plant 3"), "which line? the instruction names a plant but no planting line");
  EXPECT_EQ(status("inspect plant 3 in row 1"), "a row has two planting lines: say which line the plant is in");
}

TEST(Repeat, ATargetBehindTheRobotHasNoForwardPath) {
  TeachOptions o;
  o.route.rows = {0};  // one row, no loop
  const Map one = teach(default_farm(), o);
  const ForwardRoute ahead = forward_route(one, 0, {10, 20});
  ASSERT_TRUE(ahead.found) << ahead.status;
  EXPECT_EQ(ahead.keyframes, [] {
    std::vector<int> v;
    for (int i = 0; i <= 20; ++i) v.push_back(i);
    return v;
  }());
  const ForwardRoute behind = forward_route(one, 20, {15});
  EXPECT_FALSE(behind.found);
  EXPECT_EQ(behind.status, "no forward path from Keyframe 20 to Keyframe 15: it lies behind the robot on the taught route, and the robot only drives "
                           "forward where it was taught");
  // On the two-row route the robot came back into row 0, and loop closures join the two passes: the
  // start of row 0 is ahead of a robot in row 1.
  const Map& map = two_row_map();
  const ForwardRoute around = forward_route(map, 40, {3});
  ASSERT_TRUE(around.found) << around.status;
  EXPECT_EQ(around.keyframes.back(), 3);
  EXPECT_GT(around.keyframes.size(), 20u);
}

TEST(Repeat, DrivesToThePlantCloseToTheTaughtPathInAnotherLight) {
  const Map& map = two_row_map();
  const int target = keyframe_of(map, 2, 8);
  const ForwardRoute route = forward_route(map, 0, {target});
  RepeatOptions o;
  o.condition = Condition::kCloudyAfternoon;
  const RepeatRun run = repeat(default_farm(), map, route, {target}, o);
  ASSERT_TRUE(run.success) << run.status;
  EXPECT_LT(run.rmse, 0.10);
  EXPECT_LT(run.final_error, 0.3);
  EXPECT_EQ(run.targets_reached, (std::vector<int>{target}));
}

TEST(Repeat, ALostLocalizationStopsTheRobot) {
  const Map& map = two_row_map();
  const ForwardRoute route = forward_route(map, 0, {30});
  RepeatOptions o;
  o.min_inliers = 5000;  // no view can match that many
  const RepeatRun run = repeat(default_farm(), map, route, {30}, o);
  EXPECT_FALSE(run.success);
  EXPECT_EQ(run.status, "lost: no localization against Keyframe 0 at the start; the robot did not move");
  EXPECT_TRUE(run.truth.empty());
}

TEST(VtrStages, TeachGroundThroughTheHarness) {
  sgflow::testing::StageHarness teach_stage("type: vtr.teach\nparams: {rows: [0]}\n");
  teach_stage.run();
  const auto graphs = teach_stage.values<msg::FarmSceneGraph>("graph");
  ASSERT_EQ(graphs.size(), 1u);
  EXPECT_EQ(graphs[0].world, "farm seed=1 lines=4,3 spacing=1.5 length=12");
  EXPECT_EQ(graphs[0].lines.size(), 2u);

  sgflow::testing::StageHarness ground_stage("type: vtr.ground\nsync: any\n");
  ground_stage.feed("instruction", msg::Text{S("inspect the first plant in line 2")});
  ground_stage.feed("instruction", msg::Text{S("inspect plant 98 in line 1")});
  ground_stage.feed("graph", graphs[0]);
  ground_stage.run();
  const auto routes = ground_stage.values<msg::Route>("route");
  ASSERT_EQ(routes.size(), 2u);
  EXPECT_TRUE(routes[0].found) << routes[0].status;
  EXPECT_EQ(routes[0].targets.size(), 1u);
  EXPECT_EQ(routes[0].keyframes.front(), 0u);
  EXPECT_EQ(routes[0].keyframes.back(), routes[0].targets[0]);
  EXPECT_FALSE(routes[1].found);
  EXPECT_NE(routes[1].status.find("Line 1 has no Plant 98"), std::string::npos) << routes[1].status;
}

TEST(VtrStages, RepeatRefusesAGraphTaughtInAnotherFarm) {
  const Map& map = two_row_map();
  sgflow::testing::StageHarness repeat_stage("type: vtr.repeat\nsync: any\nparams: {farm_seed: 2}\n");
  repeat_stage.feed("graph", to_msg(map, world_name(FarmOptions{})));
  const auto& r = repeat_stage.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("the scene graph was taught in 'farm seed=1 lines=4,3 spacing=1.5 length=12' but this stage drives 'farm seed=2"), std::string::npos)
      << r.error;
}

TEST(VtrStages, AnInconsistentSceneGraphIsAnError) {
  msg::FarmSceneGraph g = to_msg(two_row_map(), world_name(FarmOptions{}));
  g.plants[0].keyframe = 100000;
  sgflow::testing::StageHarness ground_stage("type: vtr.ground\nsync: any\n");
  ground_stage.feed("graph", g);
  const auto& r = ground_stage.run();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("the scene graph is inconsistent: Plant 0 of Line 1 names keyframe 100000, which is not there"), std::string::npos) << r.error;
}

TEST(Ground, TheLlmBackendSendsThePromptAndChecksTheAnswer) {
  const Map& map = two_row_map();
  const int k = keyframe_of(map, 1, 0);
  sgflow::testing::CannedServer server({{200, "Keyframe " + std::to_string(k) + ",40", "", 0}, {200, "Keyframe 9999", "", 0}, {200, "FAIL: there is no sea", "", 0}});
  LlmEndpoint e;
  e.url = server.url();
  const Grounding g = ground_llm(S("Move to Plant 0 in line 1 and then keyframe 40"), map, e);
  ASSERT_TRUE(g.ok) << g.status;
  EXPECT_EQ(g.keyframes, (std::vector<int>{k, 40}));
  const auto requests = server.requests();
  ASSERT_EQ(requests.size(), 1u);
  EXPECT_NE(requests[0].find("You are a robot with spatial reasoning within a farm"), std::string::npos);
  EXPECT_NE(requests[0].find("Scene Graph: nodes: \\\"Section 0\\\""), std::string::npos) << requests[0].substr(0, 400);
  const Grounding bad = ground_llm(S("x"), map, e);
  EXPECT_FALSE(bad.ok);
  EXPECT_NE(bad.status.find("names Keyframe 9999, which the map does not have"), std::string::npos) << bad.status;
  const Grounding refused = ground_llm(S("jump into the ocean"), map, e);
  EXPECT_FALSE(refused.ok);
  EXPECT_EQ(refused.status, "the model refused: FAIL: there is no sea");
  LlmEndpoint closed;
  closed.url = "http://127.0.0.1:1/v1/chat/completions";
  closed.timeout_s = 2;
  closed.backoff_s = 0.01;  // a refused connection is retried: keep the test short
  const Grounding down = ground_llm(S("examine line 1"), map, closed);
  EXPECT_FALSE(down.ok);
  EXPECT_EQ(down.status.rfind("the LLM endpoint failed: ", 0), 0u) << down.status;
}

// Issue 26: the grounding evaluation set is read whole before any teach; no yaml-cpp exception escapes.
TEST(InstructionSet, TheShippedSetReadsAndMutantsGiveOnlyPositionedErrors) {
  const std::string file = std::string(SGFLOW_SOURCE_DIR) + "/examples/vtr/instructions.yaml";
  const auto set = sgflow::vtr::load_instruction_set(file);
  std::size_t items = 0;
  for (const auto& c : set) items += c.items.size();
  EXPECT_EQ(items, 172u);
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  std::size_t tried = 0, refused = 0;
  for (const auto& m : sgflow::testing::yaml_mutations(text.str(), 800)) {
    ++tried;
    try {
      sgflow::vtr::parse_instruction_set(m.text, "i.yaml");
    } catch (const std::invalid_argument& e) {
      ++refused;
      EXPECT_TRUE(std::regex_search(e.what(), std::regex("^i\\.yaml:[0-9]+:[0-9]+: "))) << m.what << ": " << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << m.what << ": escaped " << e.what();
    }
  }
  EXPECT_GT(tried, 500u);
  EXPECT_GT(refused, tried / 2);
  auto message = [](const std::string& yaml) {
    try {
      sgflow::vtr::parse_instruction_set(yaml, "i.yaml");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message("categories:\n  A:\n    - {text: go, expect: [{plant: 1}]}\n"), "i.yaml:3:35: plant: takes [line, n] (n a number, or first, middle or last)");
  EXPECT_EQ(message("categories:\n  A:\n    - {text: [go], expect: fail}\n"), "i.yaml:3:14: text must be a sentence");
  EXPECT_EQ(message("categories:\n  A: {text: go}\n"), "i.yaml:2:6: category 'A' must be a list of {text, expect}");
  EXPECT_EQ(message("categories:\n  A:\n    - {text: go}\n"), "i.yaml:3:7: an instruction is {text: \"...\", expect: [targets] or fail}");
  EXPECT_EQ(message("categories:\n  A:\n    - {text: go, expect: [{line: x}]}\n"), "i.yaml:3:34: line must be a whole number");
  EXPECT_EQ(message("categories: ~\n"), "i.yaml:1:13: expected a 'categories' mapping of category name to instruction list");
}

// Issue 17 item 6: no sentence of these tests is in the evaluation set, so the set measures phrasings the
// grammar was not written against; and the split rule is the fixed one (position in the category).
TEST(Ground, TheEvaluationSetSharesNoSentenceWithTheTests) {
  const auto set = sgflow::vtr::load_instruction_set(std::string(SGFLOW_SOURCE_DIR) + "/examples/vtr/instructions.yaml");
  std::set<std::string> tests;
  for (const auto& t : kTestSentences) tests.insert(normalized(t));
  std::size_t items = 0, dev = 0;
  for (const auto& c : set) {
    for (std::size_t i = 0; i < c.items.size(); ++i) {
      ++items;
      dev += c.items[i].split == Split::kDev;
      EXPECT_EQ(c.items[i].split, split_of(i)) << c.items[i].where;
      EXPECT_EQ(tests.count(normalized(c.items[i].text)), 0u) << c.items[i].where << ": '" << c.items[i].text << "' is a test sentence";
    }
  }
  EXPECT_GE(items, 170u);
  EXPECT_EQ(dev, items - dev);  // every category has an even count
  EXPECT_EQ(normalized("Inspect line 1."), "inspect line 1");
}
