// Loader and validation: every class of error, with its message and its FILE:LINE:COL position, and all
// of a file's problems reported together.
#include "test_support.hpp"

#include <sgflow/testing.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace sgflow;

namespace {

std::vector<Diagnostic> problems(const std::string& yaml, const LoadOptions& options = {}) {
  try {
    Pipeline::from_string(yaml, "g.yaml", test::test_registry(), options);
  } catch (const ValidationError& e) {
    return e.diagnostics();
  }
  return {};
}

// The one problem of `yaml`, which must be at line:col and contain `text`.
void expect_problem(const std::string& yaml, int line, int col, const std::string& text) {
  const auto d = problems(yaml);
  ASSERT_EQ(d.size(), 1u) << (d.empty() ? "no problem reported" : ValidationError(d).what());
  EXPECT_EQ(d[0].file, "g.yaml");
  EXPECT_EQ(d[0].line, line) << d[0].str();
  EXPECT_EQ(d[0].column, col) << d[0].str();
  EXPECT_NE(d[0].message.find(text), std::string::npos) << d[0].str();
}

const char* kGood = R"(name: good
stages:
  n:
    type: core.counter
    params: {count: 5}
  w:
    type: test.collect
    inputs:
      in: n.out
)";

}  // namespace

TEST(GraphLoader, AValidGraphLoads) {
  auto p = Pipeline::from_string(kGood, "g.yaml", test::test_registry());
  EXPECT_EQ(p->name(), "good");
  EXPECT_EQ(p->stage_ids(), (std::vector<std::string>{"n", "w"}));
}

TEST(GraphLoader, MalformedYamlIsReportedWithItsPosition) {
  const auto d = problems("stages:\n  n: {type: core.counter\n  w: x\n");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NE(d[0].message.find("malformed YAML"), std::string::npos);
  EXPECT_GE(d[0].line, 2);
  EXPECT_EQ(d[0].str().rfind("g.yaml:", 0), 0u);
}

TEST(GraphLoader, AnEmptyOrNonMappingFileIsRefused) {
  EXPECT_NE(problems("").at(0).message.find("a graph file is a mapping"), std::string::npos);
  EXPECT_NE(problems("- a\n- b\n").at(0).message.find("a graph file is a mapping"), std::string::npos);
  expect_problem("name: x\nstages: {}\n", 2, 9, "the graph has no stages");
}

TEST(GraphLoader, UnknownTopLevelKeyGetsDidYouMean) {
  expect_problem(std::string(kGood) + "stagse: {}\n", 10, 1, "unknown key 'stagse'; did you mean 'stages'?");
}

TEST(GraphLoader, UnknownStageKeyGetsDidYouMean) {
  expect_problem("stages:\n  n:\n    type: core.counter\n    parms: {count: 1}\n", 4, 5, "stage 'n': unknown key 'parms'; did you mean 'params'?");
}

TEST(GraphLoader, UnknownStageTypeListsClosestTypesAndTheSearchPath) {
  const auto d = problems("stages:\n  n:\n    type: core.countr\n");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].line, 3);
  EXPECT_EQ(d[0].column, 11);
  EXPECT_NE(d[0].message.find("unknown stage type 'core.countr'"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("closest known types: core.counter"), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find("searched: "), std::string::npos) << d[0].str();
  EXPECT_NE(d[0].message.find(PluginRegistry::default_plugin_dir()), std::string::npos) << d[0].str();
}

TEST(GraphLoader, MissingTypeIsReported) { expect_problem("stages:\n  n:\n    params: {}\n", 2, 3, "stage 'n' has no 'type'"); }

TEST(GraphLoader, UnknownInputPortGetsDidYouMean) {
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      inn: n.out\n", 6, 12,
                 "stage 'w' (test.collect) has no input 'inn'; did you mean 'in'?");
}

TEST(GraphLoader, UnknownOutputPortIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: n.output\n", 6, 11,
                 "stage 'n' (core.counter) has no output 'output'");
}

TEST(GraphLoader, UnknownProducerStageGetsDidYouMean) {
  expect_problem("stages:\n  numbers: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: numbrs.out\n", 6, 11,
                 "unknown stage 'numbrs'; did you mean 'numbers'?");
}

TEST(GraphLoader, MalformedSourceReferenceIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: n\n", 6, 11,
                 "'n' is not of the form stage.port");
}

TEST(GraphLoader, TypeMismatchNamesBothTypes) {
  expect_problem("stages:\n  p: {type: core.payload}\n  x:\n    type: core.affine\n    inputs:\n      in: p.out\n", 6, 11,
                 "stage 'x': input 'in' expects sgflow.msg.Int but 'p.out' carries sgflow.msg.Blob");
}

TEST(GraphLoader, TypesFlowThroughGenericStages) {
  // throttle's output has the type of its input, so the mismatch two hops later is still caught.
  expect_problem(
      "stages:\n  p: {type: core.payload}\n  t: {type: core.throttle, inputs: {in: p.out}}\n  x:\n    type: core.affine\n    inputs:\n      in: t.out\n",
      7, 11, "input 'in' expects sgflow.msg.Int but 't.out' carries sgflow.msg.Blob");
}

TEST(GraphLoader, UnconnectedRequiredInputIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  x: {type: core.affine}\n", 3, 3,
                 "stage 'x' (core.affine): required input 'in' (sgflow.msg.Int) is not connected");
}

TEST(GraphLoader, OptionalInputsMayStayUnconnected) {
  EXPECT_TRUE(problems("stages:\n  n: {type: core.counter}\n  s: {type: core.sum, inputs: {a: n.out}}\n").empty());
}

TEST(GraphLoader, ParameterOfTheWrongTypeIsReported) {
  expect_problem("stages:\n  n:\n    type: core.counter\n    params:\n      count: many\n", 5, 14,
                 "stage 'n' has invalid 'count': must be of type int, got 'many'");
  expect_problem("stages:\n  n:\n    type: core.counter\n    params:\n      count: 2.5\n", 5, 14, "must be of type int, got '2.5'");
  expect_problem("stages:\n  n:\n    type: core.counter\n    params:\n      rate_hz: [1, 2]\n", 5, 16, "must be of type real, got a list");
}

TEST(GraphLoader, ParameterOutOfRangeShowsTheRange) {
  expect_problem("stages:\n  n:\n    type: core.counter\n    params:\n      rate_hz: -1\n", 5, 16,
                 "stage 'n' has invalid 'rate_hz': -1 (must be in [0, 1000000])");
  expect_problem("stages:\n  n:\n    type: core.counter\n    params:\n      count: -3\n", 5, 14, "-3 (must be at least 0)");
}

TEST(GraphLoader, StringParameterOutsideItsChoicesIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  f:\n    type: core.fail\n    params: {mode: explode}\n    inputs: {in: n.out}\n", 5, 20,
                 "\"explode\" (must be one of error, throw)");
}

TEST(GraphLoader, UnknownParameterGetsDidYouMean) {
  expect_problem("stages:\n  n:\n    type: core.counter\n    params:\n      cuont: 3\n", 5, 14,
                 "stage 'n' (core.counter) has no parameter 'cuont'; did you mean 'count'?");
}

TEST(GraphLoader, MissingRequiredParameterIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: core.jsonl_writer\n    inputs: {in: n.out}\n", 3, 3,
                 "stage 'w' (core.jsonl_writer) is missing required parameter 'path'");
}

TEST(GraphLoader, CycleWithoutFeedbackIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  s:\n    type: core.sum\n    inputs:\n      a: n.out\n      b: s.out\n", 7, 10,
                 "cycle s -> s has no feedback edge; mark one of its inputs with 'feedback: true'");
  const auto d = problems(R"(stages:
  n: {type: core.counter}
  a: {type: core.sum, inputs: {a: n.out, b: c.out}}
  b: {type: core.affine, inputs: {in: a.out}}
  c: {type: core.affine, inputs: {in: b.out}}
)");
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NE(d[0].message.find("cycle a -> b -> c -> a has no feedback edge"), std::string::npos) << d[0].str();
}

TEST(GraphLoader, CycleWithAFeedbackEdgeIsAccepted) {
  EXPECT_TRUE(problems("stages:\n  n: {type: core.counter}\n  s:\n    type: core.sum\n    inputs:\n      a: n.out\n      b: {from: s.out, feedback: true}\n").empty());
}

// Issue 26, found by mutating graphs/demo.yaml under `sgflow run`: a feedback edge that closes no cycle made
// core.tee a source (its one input was a feedback edge) that fired with nothing on it, and the run crashed.
TEST(GraphLoader, AFeedbackEdgeThatClosesNoCycleIsReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  s:\n    type: core.sum\n    inputs:\n      a: n.out\n      b: {from: n.out, feedback: true}\n", 7, 17,
                 "stage 's' input 'b' is marked 'feedback: true', but nothing leads from 's' back to 'n', so it closes no cycle");
  expect_problem("stages:\n  n: {type: core.counter}\n  t:\n    type: core.tee\n    inputs: {in: {from: n.out, feedback: true}}\n", 5, 25,
                 "stage 't' input 'in' is marked 'feedback: true', but nothing leads from 't' back to 'n'");
  // Through a longer loop, and through a second loop nested in the first, it closes one: accepted.
  EXPECT_TRUE(problems(R"(stages:
  n: {type: core.counter}
  a: {type: core.sum, inputs: {a: n.out, b: {from: c.out, feedback: true}}}
  b: {type: core.sum, inputs: {a: a.out, b: {from: b.out, feedback: true}}}
  c: {type: core.affine, inputs: {in: b.out}}
)").empty());
}

TEST(GraphLoader, AStageFedOnlyByFeedbackNeedsOptionalInputs) {
  expect_problem("stages:\n  t: {type: core.tee, inputs: {in: {from: u.out, feedback: true}}}\n  u: {type: core.tee, inputs: {in: t.out}}\n", 2, 43,
                 "stage 't' (core.tee): every input is a feedback edge, so it fires on its own, as a source, with nothing yet on its "
                 "required input 'in'");
  // A source made for loops (its feedback input is optional) is fine.
  EXPECT_TRUE(problems("stages:\n  it: {type: core.iterate, params: {count: 3}, inputs: {feedback: {from: f.out, feedback: true}}}\n"
                       "  f: {type: core.affine, inputs: {in: it.out}}\n")
                  .empty());
}

TEST(GraphLoader, DuplicateStageIdsAreReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  n: {type: core.counter}\n", 3, 3, "duplicate stage id 'n' (first defined at line 2)");
}

TEST(GraphLoader, InvalidStageIdsAreReported) {
  expect_problem("stages:\n  a.b: {type: core.counter}\n", 2, 3, "stage id 'a.b' may contain only letters");
}

TEST(GraphLoader, InvalidQueueSettingsAreReported) {
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: {from: n.out, policy: drop_newest}\n", 6, 33,
                 "invalid 'policy': 'drop_newest' (must be block, drop_oldest or latest); did you mean 'drop_oldest'?");
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: {from: n.out, depth: 0}\n", 6, 32,
                 "invalid 'depth': '0' (must be an integer in [1, 1000000])");
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: {from: n.out, feedbak: true}\n", 6, 25,
                 "unknown key 'feedbak'; did you mean 'feedback'?");
}

TEST(GraphLoader, DdsEdgeSettingsAreChecked) {
  // Best effort may lose messages; a block edge promises not to.
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: {from: n.out, reliability: best_effort}\n", 6, 38,
                 "'reliability: best_effort' may lose messages, but policy 'block' is lossless: use policy drop_oldest or latest with it");
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: {from: n.out, policy: latest, reliability: sometimes}\n", 6, 54,
                 "invalid 'reliability': 'sometimes' (must be reliable or best_effort)");
  expect_problem("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n      in: {from: n.out, max_message_bytes: 12}\n", 6, 44,
                 "invalid 'max_message_bytes': '12' (must be an integer in [1024, 2147483648])");
  EXPECT_TRUE(problems("stages:\n  n: {type: core.counter}\n  w:\n    type: test.collect\n    inputs:\n"
                       "      in: {from: n.out, policy: drop_oldest, depth: 4, reliability: best_effort, max_message_bytes: 2097152}\n")
                  .empty());
}

TEST(GraphLoader, InvalidSyncAndOnErrorAreReported) {
  expect_problem("stages:\n  n: {type: core.counter, sync: every}\n", 2, 33, "invalid 'sync': 'every' (must be all, latest or any)");
  expect_problem("stages:\n  n: {type: core.counter, on_error: ignore}\n", 2, 37, "invalid 'on_error': 'ignore' (must be stop or skip)");
}

TEST(GraphLoader, EveryProblemIsReportedAtOnceInFileOrder) {
  const auto d = problems(R"(name: many
stages:
  n:
    type: core.counter
    params: {count: -1, bogus: 2}
  x:
    type: core.affine
  w:
    type: core.nothing
  w2:
    type: test.collect
    inputs: {in: n.out}
    colour: red
)");
  ASSERT_EQ(d.size(), 5u) << ValidationError(d).what();
  for (std::size_t i = 1; i < d.size(); ++i) EXPECT_LE(d[i - 1].line, d[i].line);
  const std::string all = ValidationError(d).what();
  EXPECT_NE(all.find("g.yaml:5:21: stage 'n' has invalid 'count'"), std::string::npos) << all;
  EXPECT_NE(all.find("g.yaml:5:32: stage 'n' (core.counter) has no parameter 'bogus'"), std::string::npos) << all;
  EXPECT_NE(all.find("g.yaml:6:3: stage 'x' (core.affine): required input 'in'"), std::string::npos) << all;
  EXPECT_NE(all.find("g.yaml:9:11: stage 'w': unknown stage type 'core.nothing'"), std::string::npos) << all;
  EXPECT_NE(all.find("g.yaml:13:5: stage 'w2': unknown key 'colour'"), std::string::npos) << all;
}

TEST(GraphLoader, SetOverridesParameters) {
  LoadOptions o;
  o.overrides = {"n.count=3", "n.start=10"};
  test::Collector::instance().clear();
  auto p = Pipeline::from_string(std::string(kGood) + "    params: {key: set}\n", "g.yaml", test::test_registry(), o);
  auto r = p->run(test::options_with(2));
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(test::Collector::instance().ints("set"), (std::vector<std::int64_t>{10, 11, 12}));
}

TEST(GraphLoader, BadSetOverridesAreReported) {
  LoadOptions o;
  o.overrides = {"nn.count=3", "n.count=lots", "n.cont=1", "justtext"};
  const auto d = problems(kGood, o);
  const std::string all = ValidationError(d).what();
  ASSERT_EQ(d.size(), 4u) << all;
  EXPECT_NE(all.find("--set nn.count=3: unknown stage 'nn'; did you mean 'n'?"), std::string::npos) << all;
  EXPECT_NE(all.find("--set n.count: stage 'n' has invalid 'count': must be of type int, got 'lots'"), std::string::npos) << all;
  EXPECT_NE(all.find("no parameter 'cont'; did you mean 'count'?"), std::string::npos) << all;
  EXPECT_NE(all.find("--set justtext: expected stage.param=value"), std::string::npos) << all;
  // Printed once, not "--set: --set ..." (issue 20).
  for (const auto& problem : d) EXPECT_EQ(problem.str().rfind("--set ", 0), 0u) << problem.str();
  EXPECT_EQ(all.find("--set: "), std::string::npos) << all;
}

TEST(GraphLoader, PartitionsAreValidated) {
  auto p = Pipeline::from_string("stages:\n  n: {type: core.counter, partition: sensors}\n  w: {type: test.collect, partition: planning, inputs: {in: n.out}}\n",
                                 "g.yaml", test::test_registry());
  EXPECT_EQ(p->partitions(), (std::vector<std::string>{"planning", "sensors"}));
  expect_problem("stages:\n  n: {type: core.counter, partition: 'a b'}\n", 2, 38, "invalid 'partition'");
}

TEST(GraphLoader, DotShowsStagesTypedEdgesAndFeedback) {
  auto p = Pipeline::from_string("stages:\n  n: {type: core.counter}\n  s:\n    type: core.sum\n    inputs:\n      a: n.out\n      b: {from: s.out, feedback: true}\n",
                                 "g.yaml", test::test_registry());
  const std::string dot = p->to_dot();
  EXPECT_NE(dot.find("digraph"), std::string::npos);
  EXPECT_NE(dot.find("\"n\" -> \"s\" [label=\"out -> a\\nsgflow.msg.Int\"]"), std::string::npos) << dot;
  EXPECT_NE(dot.find("style=dashed"), std::string::npos) << dot;
}

TEST(GraphLoader, MissingGraphFileIsAClearError) {
  try {
    Pipeline::from_file("/nonexistent/graph.yaml", test::test_registry());
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/graph.yaml: cannot read the graph file (no such file)"), std::string::npos) << e.what();
  }
}

// Issue 26: an input written as a mapping without `from:` aborted the loader (a yaml-cpp exception).
TEST(GraphLoader, AnInputMappingWithoutFromIsADiagnostic) {
  const std::string typo = R"(stages:
  numbers:
    type: core.counter
  write:
    type: test.collect
    inputs:
      in: {form: numbers.out, policy: block, depth: 8}
)";
  const auto d = problems(typo);
  ASSERT_FALSE(d.empty());
  bool named = false;
  for (const auto& p : d) {
    if (p.message == "stage 'write': input 'in' has no 'from' (the producer, as stage.port); did you mean 'from' for 'form'?") {
      named = true;
      EXPECT_EQ(p.line, 7);
      EXPECT_EQ(p.column, 7);
    }
  }
  EXPECT_TRUE(named) << ValidationError(d).what();
  expect_problem("stages:\n  numbers:\n    type: core.counter\n  write:\n    type: test.collect\n    inputs:\n      in: {policy: block, depth: 8}\n",
                 7, 7, "input 'in' has no 'from' (the producer, as stage.port)");
}

TEST(GraphLoader, InputValuesOfEveryWrongKindAreDiagnostics) {
  for (const char* value : {"~", "[numbers.out]", "{from: [numbers.out]}", "{from: {a: 1}}", "{from: ~}", "{}", "{from: numbers.out, depth: [1]}",
                            "{from: numbers.out, policy: {a: b}}", "{? [a, b] : c}"}) {
    const std::string yaml = std::string("stages:\n  numbers:\n    type: core.counter\n  write:\n    type: test.collect\n    inputs:\n      in: ") +
                             value + "\n";
    const auto d = problems(yaml);
    ASSERT_FALSE(d.empty()) << value;
    for (const auto& p : d) EXPECT_GT(p.line, 0) << value << ": " << p.str();
  }
}

// Every node of every shipped graph replaced by a mapping, a sequence, a null or a stray scalar, and every
// key removed: each mutant loads or is refused with positioned diagnostics; nothing escapes.
TEST(GraphLoader, MutatedShippedGraphsNeverThrowAnythingButDiagnostics) {
  auto registry = test::test_registry();
  std::size_t tried = 0, refused = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(SGFLOW_SOURCE_DIR) + "/graphs")) {
    if (entry.path().extension() != ".yaml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    if (!sgflow::test::python_graph_skip(text.str()).empty()) continue;
    for (const auto& m : sgflow::testing::yaml_mutations(text.str(), 300)) {
      ++tried;
      try {
        Pipeline::from_string(m.text, entry.path().filename().string(), registry, {}, entry.path().parent_path().string());
      } catch (const ValidationError& e) {
        ++refused;
        ASSERT_FALSE(e.diagnostics().empty()) << m.what;
        for (const auto& p : e.diagnostics()) {
          if (p.file != "--set") {
            EXPECT_GT(p.line, 0) << entry.path().filename() << " " << m.what << ": " << p.str();
          }
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << entry.path().filename() << " " << m.what << ": escaped " << e.what();
      }
    }
  }
  EXPECT_GT(tried, 1000u);
  EXPECT_GT(refused, tried / 2);  // most mutants are wrong; a loader that accepts them all checks nothing
}

// Review finding: nested aliases share one node in yaml-cpp, so a few hundred bytes expand to 2^40 nodes
// for any walk. The loader refuses such a file at once instead of hanging on it.
TEST(GraphLoader, AnAliasBombIsRefusedQuickly) {
  std::string yaml = "a0: &a0 [x, x]\n";
  for (int k = 1; k <= 40; ++k) yaml += "a" + std::to_string(k) + ": &a" + std::to_string(k) + " [*a" + std::to_string(k - 1) + ", *a" + std::to_string(k - 1) + "]\n";
  yaml += "stages: {n: {type: core.counter}}\n";
  ASSERT_LT(yaml.size(), 2000u);
  const auto t0 = std::chrono::steady_clock::now();
  const auto d = problems(yaml);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 60.0);  // bounded, not a timing target
  ASSERT_EQ(d.size(), 1u) << ValidationError(d).what();
  EXPECT_NE(d[0].message.find("nodes through its aliases"), std::string::npos) << d[0].str();
}
