// The atomic planner's language front end (language.cpp) and its instruction sets: opposite
// instructions end the world in opposite states and the judge agrees; unreadable instructions are
// refused naming the words; the judge fails wrong plans of an instruction set's item; the sets' readers
// refuse bad files naming file, line and column; every item of the shipped sets is well formed.
#include "atomic.hpp"
#include "eval_instructions.hpp"
#include "judge_glue.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

using namespace sgflow::atomic;

namespace {

const std::string kDir = std::string(SGFLOW_SOURCE_DIR) + "/stages/atomic/tasks/";

const std::map<std::string, Scene>& scenes() {
  static const std::map<std::string, Scene> s = load_scenes(kDir + "scenes.yaml");
  return s;
}

// The plan for `instruction` from `s`, executed: the final state.
Scene executed(const Scene& s, const std::string& instruction, AtomicPlan* out = nullptr) {
  const AtomicPlan p = plan(network_of(s), instruction);
  EXPECT_TRUE(p.ok) << instruction << ": " << p.status;
  Scene end = s;
  for (const auto& a : p.actions) EXPECT_EQ(apply(end, a), "") << instruction << ": " << text(a);
  if (out) *out = p;
  return end;
}

InstructionItem item(const std::string& text, const std::vector<std::string>& goal) {
  InstructionItem it;
  it.text = text;
  for (const auto& g : goal) it.goal.push_back(generated_judge::parse_predicate(g));
  it.goal.push_back(generated_judge::parse_predicate("hand empty"));
  return it;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(AtomicLanguage, OppositeInstructionsEndInOppositeStatesAndTheJudgeAgrees) {
  // Scene a: the lime in the bowl, the cup empty, the kettle full; c: the cup and the kettle full.
  struct Case {
    std::string scene, ask, opposite;
    std::string goal, opposite_goal;
  };
  const std::vector<Case> cases = {
      {"a", "take the lime out of the bowl", "put the lime back in the bowl", "lime not on bowl", "lime on bowl"},
      {"a", "fill the cup", "empty the cup into the kettle", "cup content water", "cup content empty"},
      {"b", "put the lid on the kettle", "take the lid off the kettle", "lid on kettle", "lid not on kettle"},
      {"c", "the kettle should be empty", "the kettle should not be empty", "kettle content empty", "kettle content water"},
  };
  for (const auto& c : cases) {
    const Scene& start = scenes().at(c.scene);
    // From a scene where the first holds, the opposite changes the world; from its result, the first changes it back.
    const Scene s1 = executed(start, c.ask);
    const Scene s2 = executed(s1, c.opposite);
    const Scene s3 = executed(s2, c.ask);
    for (const auto& [state, goal, not_goal] : {std::tuple{&s1, c.goal, c.opposite_goal}, std::tuple{&s2, c.opposite_goal, c.goal}, std::tuple{&s3, c.goal, c.opposite_goal}}) {
      EXPECT_TRUE(generated_judge::unmet(item("", {goal}).goal, describe(start), describe(*state)).empty()) << c.ask << " / " << c.opposite << ": " << goal;
      EXPECT_FALSE(generated_judge::unmet(item("", {not_goal}).goal, describe(start), describe(*state)).empty()) << c.ask << " / " << c.opposite << ": " << not_goal;
    }
  }
  // Negation: "do not put the banana on the plate" leaves it where it was; the positive puts it there.
  const Scene& a = scenes().at("a");
  const Scene kept = executed(a, "do not put the banana on the plate");
  EXPECT_EQ(kept.support.at("banana"), "table");
  EXPECT_EQ(executed(a, "put the banana on the plate").support.at("banana"), "plate");
}

TEST(AtomicLanguage, SynonymsNegationsAndExclusionsReadAsTasks) {
  std::string error;
  auto one = [&](const std::string& s) {
    const auto t = read_instruction(s, error);
    EXPECT_TRUE(t) << s << ": " << error;
    return t ? *t : std::vector<Task>{};
  };
  EXPECT_EQ(one("set the mug on the dish"), one("put cup onto plate"));
  EXPECT_EQ(one("please rinse the lime"), one("wash the lime"));
  EXPECT_EQ(one("tidy up the desk").front().kind, TaskKind::kOrganize);
  const auto except = one("put every fruit except the lime and the pear on the plate");
  ASSERT_EQ(except.size(), 1U);
  EXPECT_EQ(except.front().kind, TaskKind::kOrganize);
  EXPECT_EQ(except.front().except, (std::set<std::string>{"lime", "pear"}));
  EXPECT_EQ(one("tidy the desk but leave the apple where it is").front().except, std::set<std::string>{"apple"});
  const auto negated = one("the lime shouldn't be in the bowl");
  ASSERT_EQ(negated.size(), 1U);
  EXPECT_EQ(negated.front().kind, TaskKind::kKeepOff);
  // Two clauses; "it" is the lime, and "not in the bowl" is implied by "on the plate".
  const auto two = one("take the lime out of the bowl and set it on the dish");
  ASSERT_EQ(two.size(), 1U);
  EXPECT_EQ(two[0].kind, TaskKind::kPut);
  EXPECT_EQ(two[0].object, "lime");
  EXPECT_EQ(two[0].target, "plate");
  const auto wash_then_fill = one("scrub the bowl, then fill it up");
  ASSERT_EQ(wash_then_fill.size(), 2U);
  EXPECT_EQ(wash_then_fill[1].target, "bowl");
  // The paper's eight task sentences read as before.
  for (const auto& [n, s] : task_instructions()) EXPECT_TRUE(read_instruction(s, error)) << s << ": " << error;
}

TEST(AtomicLanguage, UnreadableInstructionsAreRefusedNamingTheWords) {
  const Scene& a = scenes().at("a");
  for (const auto& [s, words] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"juggle the apples", {"juggle"}}, {"put the banana on the ceiling", {"ceiling"}}, {"fold the towel", {"fold", "towel"}}}) {
    const AtomicPlan p = plan(network_of(a), s);
    EXPECT_FALSE(p.ok);
    EXPECT_TRUE(p.bad_input) << s;
    EXPECT_TRUE(p.actions.empty());
    for (const auto& w : words) EXPECT_NE(p.status.find("'" + w + "'"), std::string::npos) << s << ": " << p.status;
  }
  // Known words in no readable order: the clause is named.
  const AtomicPlan p = plan(network_of(a), "plate the banana");
  EXPECT_TRUE(p.bad_input);
  EXPECT_NE(p.status.find("cannot make 'plate banana' into a task"), std::string::npos) << p.status;
  // Readable but impossible: refused, nothing done, not as bad input.
  const AtomicPlan q = plan(network_of(a), "pour water into the plate");
  EXPECT_FALSE(q.ok);
  EXPECT_FALSE(q.bad_input);
  EXPECT_TRUE(q.actions.empty());
  // Contradictions are refused.
  EXPECT_FALSE(plan(network_of(a), "don't wash the bowl and wash the bowl").ok);
}

TEST(AtomicLanguage, TheJudgeFailsWrongPlansOfAnInstructionSetItem) {
  const Scene& a = scenes().at("a");
  const InstructionItem it = item("take the lime out of the bowl and set it on the dish", {"lime on plate"});
  AtomicPlan p;
  executed(a, it.text, &p);
  EXPECT_EQ(judge_instruction(it, a, p), "");
  // The opposite destination.
  AtomicPlan wrong = p;
  for (auto& s : wrong.actions)
    if (s.operation == "move_together" && s.object == "plate") s.object = "bowl";
  EXPECT_NE(judge_instruction(it, a, wrong), "");
  // A swapped pair of steps and a missing last step.
  AtomicPlan swapped = p;
  std::swap(swapped.actions[0], swapped.actions[1]);
  EXPECT_NE(judge_instruction(it, a, swapped), "");
  AtomicPlan cut = p;
  cut.actions.pop_back();
  EXPECT_NE(judge_instruction(it, a, cut), "");
  // A refusal where a plan was asked, and a plan where a refusal was.
  AtomicPlan refused;
  refused.status = "refused";
  refused.bad_input = true;
  EXPECT_NE(judge_instruction(it, a, refused), "");
  InstructionItem refuse;
  refuse.refuse = "unreadable";
  refuse.words = {"juggle"};
  EXPECT_NE(judge_instruction(refuse, a, p), "");
  refused.status = "cannot read 'juggle'";
  EXPECT_EQ(judge_instruction(refuse, a, refused), "");
  refused.status = "cannot read 'ball'";
  EXPECT_NE(judge_instruction(refuse, a, refused), "");
  // "unchanged" compares with the start.
  EXPECT_EQ(generated_judge::unmet({generated_judge::parse_predicate("lime unchanged")}, describe(a), describe(a)).size(), 0U);
  Scene moved = a;
  moved.support["lime"] = "table";
  EXPECT_EQ(generated_judge::unmet({generated_judge::parse_predicate("lime unchanged")}, describe(a), describe(moved)).size(), 1U);
}

TEST(AtomicLanguage, TheShippedSetsAreWellFormedAndHeldApart) {
  const auto own = load_instruction_set(kDir + "instructions.yaml", scenes());
  const auto independent = load_instruction_set(kDir + "independent.yaml", scenes());
  EXPECT_GE(own.size(), 100U);
  std::set<std::string> texts;
  int varied = 0;
  for (const auto& it : own) {
    texts.insert(it.text);
    varied += it.kind == "negation" || it.kind == "opposite" || it.kind == "paraphrase" || it.kind == "synonym";
  }
  EXPECT_EQ(texts.size(), own.size()) << "a sentence twice";
  EXPECT_GE(3 * varied, static_cast<int>(own.size())) << "a third negations, opposites and paraphrases";
  // No sentence of either set is a sentence of this file's tests.
  for (const char* s : {"take the lime out of the bowl and set it on the dish", "scrub the bowl, then fill it up", "put every fruit except the lime and the pear on the plate", "plate the banana"})
    for (const auto& set : {own, independent})
      for (const auto& it : set) EXPECT_NE(it.text, s);
}

TEST(AtomicLanguage, BadSetFilesNameFileLineAndColumn) {
  const std::string scenes_path = write("sgflow_atomic_scenes_bad.yaml", "scenes:\n  a:\n    things:\n      - {id: unicorn, x: 0, color: white}\n");
  try {
    load_scenes(scenes_path);
    FAIL() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(scenes_path + ":4:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'unicorn' is not a catalogue object"), std::string::npos) << e.what();
  }
  for (const auto& [body, message] : std::vector<std::pair<std::string, std::string>>{
           {"tasks:\n  - {text: \"x\", kind: plain}\n", "either a goal or 'refuse'"},
           {"tasks:\n  - {text: \"x\", goal: [\"banana under plate\"], kind: plain}\n", "goal 'banana under plate'"},
           {"tasks:\n  - {text: \"x\", goal: [\"banana on plate\"], kind: plain, scenes: [z]}\n", "no scene 'z'"},
           {"tasks:\n  - {text: \"x\", goal: [\"banana on plate\"], knd: plain}\n", "unknown key 'knd'"},
           {"tasks: [\n", "malformed YAML"}}) {
    const std::string path = write("sgflow_atomic_set_bad.yaml", body);
    try {
      load_instruction_set(path, scenes());
      FAIL() << body;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(path + ":"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
  // The judges' goal files: a number no double holds is an error naming the file, not an escaped exception.
  const std::string goals = write("sgflow_atomic_goals_bad.json", "{\"tasks\": {\"1\": [{\"subject\": \"cup\", \"property\": \"on\", \"value\": \"plate\", \"x\": 1e400}]}}");
  EXPECT_THROW(generated_judge::load(goals), std::runtime_error);
  for (const char* bad : {"", "banana", "banana on", "every", "banana content milk", "banana on plate except lime", "hand full"})
    EXPECT_THROW(generated_judge::parse_predicate(bad), std::invalid_argument) << bad;
}

TEST(AtomicPlanner, PushesAsideAChainOfObstacles) {
  // The cup stands in front of the kettle, the kettle in front of the sponge: washing the bowl pushes the
  // cup, then the kettle, then takes the sponge (a generated sample the planner once failed).
  Scene s = scenes().at("a");
  s.in_front.insert({"kettle", "sponge"});
  AtomicPlan p;
  const Scene end = executed(s, "wash the bowl", &p);
  EXPECT_TRUE(end.thing("bowl")->clean);
  auto at = [&](const Action& a) { return std::find(p.actions.begin(), p.actions.end(), a) - p.actions.begin(); };
  const auto n = static_cast<std::ptrdiff_t>(p.actions.size());
  ASSERT_LT(at({"grasp", "sponge"}), n) << text(p.actions);
  EXPECT_LT(at({"push", "cup"}), at({"push", "kettle"})) << text(p.actions);
  EXPECT_LT(at({"push", "kettle"}), at({"grasp", "sponge"})) << text(p.actions);
  // A cycle is refused, not looped.
  s.in_front.insert({"sponge", "cup"});
  const AtomicPlan q = plan(network_of(s), "wash the bowl");
  EXPECT_FALSE(q.ok);
  EXPECT_NE(q.status.find("block each other"), std::string::npos) << q.status;
}

TEST(AtomicLanguage, WordsThatChangeTheMeaningAreNotDroppedAndWhatIsLeftAloneIsNotUsed) {
  // Cases a reviewer found acting wrongly: "next to" was read as "on", "one fruit" as every fruit, the
  // colour of a named fruit was dropped, the kettle to be left alone was poured from, "empty the bowl"
  // left the lime in it, "is to" was read as a description.
  const Scene& a = scenes().at("a");  // the kettle holds the only water; the lime is in the bowl
  const Scene& b = scenes().at("b");  // the apple is red
  for (const auto& [s, word] : std::vector<std::pair<std::string, std::string>>{{"put the cup next to the kettle", "next"}, {"put one fruit on the plate", "one"}, {"put the other fruit on the plate", "other"}}) {
    const AtomicPlan p = plan(network_of(a), s);
    EXPECT_TRUE(p.bad_input) << s;
    EXPECT_NE(p.status.find("'" + word + "'"), std::string::npos) << s << ": " << p.status;
  }
  const AtomicPlan green = plan(network_of(b), "put the green apple on the plate");
  EXPECT_FALSE(green.ok);
  EXPECT_NE(green.status.find("the apple is red, not green"), std::string::npos) << green.status;
  EXPECT_TRUE(plan(network_of(scenes().at("c")), "put the green apple on the plate").ok);
  const AtomicPlan alone = plan(network_of(a), "leave the kettle alone and fill the cup");
  EXPECT_FALSE(alone.ok);
  EXPECT_TRUE(alone.actions.empty());
  const Scene emptied = executed(a, "empty the bowl");
  EXPECT_TRUE(emptied.inside("bowl").empty());
  EXPECT_EQ(executed(a, "the banana is to go in the bowl").support.at("banana"), "bowl");
  EXPECT_FALSE(plan(network_of(a), "put the red fruit in the bowl").ok);  // scene a has no red fruit
  // A goal over nothing is not met.
  EXPECT_FALSE(generated_judge::unmet({generated_judge::parse_predicate("every grene fruit clean")}, describe(a), describe(a)).empty());
}
