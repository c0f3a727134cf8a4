// Paper 003's own dataset (DT-Alita): the importer on the two-scene fixture in its layout
// (testdata/dt_alita, written for these tests), the protocol, the judge (which must fail wrong plans), and
// malformed files refused with FILE:LINE.
#include "dt_alita.hpp"
#include "dt_alita_judge.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace sgflow::atomic;
using namespace sgflow::atomic::dt_alita;

namespace sgflow::atomic {
// Failures print "<operation, object>" instead of the bytes.
void PrintTo(const Action& a, std::ostream* os) { *os << text(a); }
}  // namespace sgflow::atomic

namespace {

const std::string kFixture = std::string(SGFLOW_SOURCE_DIR) + "/stages/atomic/testdata/dt_alita";
const std::string kGoals = std::string(SGFLOW_SOURCE_DIR) + "/stages/atomic/judge/data/dt_alita_goals.json";

bool has(const std::vector<Triplet>& ts, const Triplet& t) { return std::find(ts.begin(), ts.end(), t) != ts.end(); }

std::vector<Action> seq(std::initializer_list<std::pair<const char*, const char*>> steps) {
  std::vector<Action> out;
  for (const auto& [op, obj] : steps) out.push_back({op, obj});
  return out;
}

struct TempScene {
  std::filesystem::path dir;
  explicit TempScene(const std::string& raw, const std::string& actions = "clean up the desktop\n0 0\n1 1\n", const std::string& stem = "3") {
    dir = std::filesystem::temp_directory_path() / ("sgflow_dt_alita_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
                                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir / "raw_data");
    std::filesystem::create_directories(dir / "task_action");
    std::ofstream(dir / "raw_data" / (stem + ".txt")) << raw;
    if (!actions.empty()) std::ofstream(dir / "task_action" / (stem + ".txt")) << actions;
  }
  ~TempScene() { std::filesystem::remove_all(dir); }
  [[nodiscard]] std::string error() const {
    try {
      (void)read_dataset(dir.string());
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
};

}  // namespace

TEST(DtAlita, TheImporterDecodesObjectsRelationsAndAnnotationsWithThePublishedVocabulary) {
  const auto scenes = read_dataset(kFixture);
  ASSERT_EQ(scenes.size(), 2u);
  const SceneRecord& a = scenes[0];
  EXPECT_EQ(a.id, "4");
  EXPECT_EQ(a.number, 4);
  EXPECT_EQ(a.task, "1_clean_up_desktop_annotations");
  ASSERT_EQ(a.objects.size(), 6u);
  EXPECT_EQ(a.objects[1].name, "apple");
  EXPECT_DOUBLE_EQ(a.objects[1].position[0], 0.1);
  EXPECT_DOUBLE_EQ(a.objects[3].box[3], 470.0);
  // Codes 1, 11, 5, 7, 6 of the fixture: above, hold, left, on, right.
  EXPECT_TRUE(has(a.relations, {"manipulator", "hold", "banana"}));
  EXPECT_TRUE(has(a.relations, {"apple", "left", "banana"}));
  EXPECT_TRUE(has(a.relations, {"apple", "on", "plate"}));
  EXPECT_TRUE(has(a.relations, {"bowl", "right", "cup"}));
  EXPECT_EQ(a.relations.size(), 8u);
  EXPECT_EQ(a.instruction, "clean up the desktop");
  EXPECT_EQ(a.annotation, seq({{"start", "start"}, {"movetogether", "banana"}, {"approach", "bowl"}, {"place", "banana"}, {"grasp", "apple"}, {"approach", "bowl"},
                               {"place", "apple"}, {"grasp", "cup"}, {"approach", "plate"}, {"place", "cup"}, {"stop", "stop"}}));
  // The semantic network: the manipulator is the gripper; classes, categories, positions.
  EXPECT_TRUE(has(a.network.relations, {"gripper", "holding", "banana"}));
  EXPECT_TRUE(has(a.network.relations, {"gripper", "above", "apple"}));
  EXPECT_EQ(a.network.attribute("apple", "category"), "fruit");
  EXPECT_EQ(a.network.attribute("bowl", "category"), "container");
  EXPECT_EQ(a.network.attribute("plate", "category"), "surface");
  EXPECT_EQ(a.network.attribute("banana", "x"), "-0.05");
  // Scene 7: the sponge's "-1 1 1" is no position; "hold" written in the sponge's row; "with" kept as written.
  const SceneRecord& b = scenes[1];
  EXPECT_FALSE(b.objects[0].has_position);
  EXPECT_EQ(b.network.attribute("sponge", "x"), "");
  EXPECT_TRUE(has(b.network.relations, {"gripper", "holding", "sponge"}));
  EXPECT_TRUE(has(b.network.relations, {"bowl", "with", "orange"}));
}

TEST(DtAlita, TheProtocolPlansTheFixturesAndTheJudgeAcceptsThem) {
  const auto scenes = read_dataset(kFixture);
  const GoalSet goals = load_goals(kGoals);
  const AtomicPlan p4 = plan_protocol(scenes[0].network, scenes[0].instruction);
  ASSERT_TRUE(p4.ok) << p4.status;
  EXPECT_EQ(p4.actions, scenes[0].annotation) << text(p4.actions);
  const Verdict v4 = judge(scenes[0], p4.actions, goals);
  EXPECT_TRUE(v4.goal) << v4.why << (v4.unmet.empty() ? "" : v4.unmet.front());
  // Scene 7: the held sponge has no goal and is put down in place; the orange is already in the bowl.
  const AtomicPlan p7 = plan_protocol(scenes[1].network, scenes[1].instruction);
  EXPECT_EQ(p7.actions, seq({{"start", "start"}, {"movetogether", "sponge"}, {"place", "sponge"}, {"stop", "stop"}}));
  EXPECT_NE(p7.actions, scenes[1].annotation);  // the fixture's annotation puts it down without moving
  EXPECT_TRUE(judge(scenes[1], p7.actions, goals).goal);
  EXPECT_TRUE(judge(scenes[1], scenes[1].annotation, goals).goal);
}

TEST(DtAlita, TheJudgeFailsWrongPlans) {
  const auto scenes = read_dataset(kFixture);
  const GoalSet goals = load_goals(kGoals);
  std::vector<Action> good = plan_protocol(scenes[0].network, scenes[0].instruction).actions;
  ASSERT_TRUE(judge(scenes[0], good, goals).goal);
  // A swapped step: the banana is placed before the bowl is approached, so it lands on the table.
  std::vector<Action> swapped = good;
  std::swap(swapped[2], swapped[3]);
  const Verdict vs = judge(scenes[0], swapped, goals);
  EXPECT_TRUE(vs.feasible);
  EXPECT_FALSE(vs.goal);
  ASSERT_FALSE(vs.unmet.empty());
  EXPECT_EQ(vs.unmet.front(), "banana is not in the bowl (table)");
  // The opposite action: grasping instead of placing leaves the hand full for the next grasp.
  std::vector<Action> opposite = good;
  opposite[3] = {"grasp", "banana"};
  const Verdict vo = judge(scenes[0], opposite, goals);
  EXPECT_FALSE(vo.feasible);
  EXPECT_EQ(vo.failed_step, 3);
  EXPECT_EQ(vo.why, "<grasp, banana> (step 4): the hand already holds banana");
  // A step left out: the cup never reaches the plate.
  std::vector<Action> short_plan = good;
  short_plan.erase(short_plan.begin() + 7, short_plan.begin() + 10);
  const Verdict vm = judge(scenes[0], short_plan, goals);
  EXPECT_TRUE(vm.feasible);
  EXPECT_FALSE(vm.goal);
  EXPECT_EQ(vm.unmet, std::vector<std::string>{"cup is not on the plate (table)"});
  // Neither start nor stop.
  std::vector<Action> bare(good.begin() + 1, good.end() - 1);
  EXPECT_FALSE(judge(scenes[0], bare, goals).feasible);
}

TEST(DtAlita, TheProtocolReadsParaphrasesAndRefusesWhatItCannotReadNamingTheWords) {
  const auto scenes = read_dataset(kFixture);
  for (const char* ok : {"Clean up the desktop.", "tidy up the desk", "please clear the table", "organise my desktop"}) {
    const AtomicPlan p = plan_protocol(scenes[0].network, ok);
    EXPECT_TRUE(p.ok) << ok << ": " << p.status;
    EXPECT_EQ(p.actions, scenes[0].annotation) << ok;
  }
  const AtomicPlan wash = plan_protocol(scenes[0].network, "wash the bowl");
  EXPECT_FALSE(wash.ok);
  EXPECT_TRUE(wash.bad_input);
  EXPECT_EQ(wash.status.rfind("cannot read 'wash', 'bowl' in 'wash the bowl'", 0), 0u) << wash.status;
  const AtomicPlan dirty = plan_protocol(scenes[0].network, "do not clean up the desktop");
  EXPECT_FALSE(dirty.ok);
  EXPECT_NE(dirty.status.find("'do', 'not'"), std::string::npos) << dirty.status;
  const AtomicPlan empty = plan_protocol(scenes[0].network, "the desktop");
  EXPECT_FALSE(empty.ok);
  EXPECT_NE(empty.status.find("names no task"), std::string::npos) << empty.status;
}

TEST(DtAlita, MalformedFilesAreRefusedWithFileAndLine) {
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 0\nspoon 1 2 3 4 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:2: unknown object 'spoon'"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:2: cup: 9 fields, expected 8 + 2"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 12\ncup 1 2 3 4 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:1: relation code '12' is not a code of the vocabulary (0-11)"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 3 0\ncup 1 2 3 4 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:1: manipulator is related to itself"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 x 4 0 0 0 0 0\ncup 1 2 3 4 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:1: box number 'x' is not a number"), std::string::npos) << t.error();
  }
  {
    TempScene t("cup 1 2 3 4 0 0 0 0 0\ncup 1 2 3 4 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:2: a second cup (line 1)"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0 0\n", "clean up the desktop\n0 0\n3 99\n1 1\n");
    EXPECT_NE(t.error().find("task_action/3.txt:3: object code '99' is not a code of the vocabulary (0-10)"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0 0\n", "clean up the desktop\n0 0 0\n");
    EXPECT_NE(t.error().find("task_action/3.txt:2: expected two codes"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0 0\n", "");
    EXPECT_NE(t.error().find("task_action/3.txt: cannot be read (the task_action file of"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 0xb\ncup 1 2 3 4 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:1: relation code '0xb' is not a code"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11 11\ncup 1 2 3 4 0 0 0 0 0 0\napple 1 2 3 4 0 0 0 0 0 0\n");
    EXPECT_NE(t.error().find("raw_data/3.txt:1: a second object held by the manipulator (the first on line 1)"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0 0\n", "clean up the desktop\n0 0\n1 1\n", "a12");
    EXPECT_NE(t.error().find("raw_data/a12.txt: a scene file is named by its number"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0 0\n", "0 0\n1 1\n");
    EXPECT_NE(t.error().find("task_action/3.txt:1: the first line is the instruction, not codes ('0 0')"), std::string::npos) << t.error();
  }
  {
    TempScene t("manipulator 1 2 3 4 0 0 0 0 11\ncup 1 2 3 4 0 0 0 0 0\n", "clean up the desktop\n");
    EXPECT_NE(t.error().find("task_action/3.txt: the annotated actions must open with 0 0 (start start) and close with 1 1"), std::string::npos) << t.error();
  }
  EXPECT_THROW((void)read_dataset("/nonexistent/dt_alita"), std::runtime_error);
}

TEST(DtAlita, TheJudgeRefusesGraspingWhatCarriesAnotherAndApproachingWhatIsInTheHand) {
  // Scene 4 of the fixture: the apple stands on the plate; the banana is held.
  const auto scenes = read_dataset(kFixture);
  const GoalSet goals = load_goals(kGoals);
  const auto plate = judge(scenes[0], seq({{"start", "start"}, {"movetogether", "banana"}, {"approach", "bowl"}, {"place", "banana"}, {"grasp", "plate"}, {"stop", "stop"}}), goals);
  EXPECT_FALSE(plate.feasible);
  EXPECT_EQ(plate.why, "<grasp, plate> (step 5): apple is on plate: an object that holds or carries another is not grasped");
  const auto loop = judge(scenes[0], seq({{"start", "start"}, {"movetogether", "banana"}, {"approach", "bowl"}, {"place", "banana"}, {"grasp", "bowl"}, {"approach", "banana"}, {"stop", "stop"}}), goals);
  EXPECT_FALSE(loop.feasible);
  EXPECT_NE(loop.why.find("banana is in bowl"), std::string::npos) << loop.why;
}

TEST(DtAlita, AGoalFileWithAnUnknownRelationIsRefusedWithItsPath) {
  const auto file = std::filesystem::temp_directory_path() / "sgflow_dt_alita_goals_bad.json";
  std::ofstream(file) << R"({"tasks": [{"instructions": ["clean up the desktop"], "goals": [{"every": "fruit", "is": "beside", "of": "bowl"}]}]})";
  try {
    (void)load_goals(file.string());
    ADD_FAILURE() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("tasks[0].goals[0].is: 'beside': the relations are in and on"), std::string::npos) << e.what();
  }
  std::filesystem::remove(file);
}
