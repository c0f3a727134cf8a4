// Python stages inside a C++ process (plugins/python, README "Writing a stage in Python"): the registry
// loads the embedding library for the first py: entry; graphs with a Python stage load, run and unload
// several times in one process, with several workers. The ASan stage of CI runs them all; those without
// numpy with leak detection too (tests/CMakeLists.txt says why the numpy ones run without it).
#include <sgflow/engine.hpp>
#include <sgflow/testing.hpp>
#include <sgflow/messages.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;

fs::path scratch() {
  const auto dir = fs::temp_directory_path() / ("sgflow_python_embed_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
                                                std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

const char* kStages = R"(import numpy as np
import sgflow
from sgflow import msg

class Scale(sgflow.Stage):
    """Scales every value; builds a numpy array each time so the run allocates in Python."""
    type = "embed.scale"
    inputs = {"in": sgflow.Input(msg.Int, "values")}
    outputs = {"out": sgflow.Output(msg.Real, "scaled"), "blob": sgflow.Output(msg.Blob, "bytes")}
    params = {"gain": sgflow.Param(2.0, "factor")}

    def open(self, params):
        self.gain = params["gain"]

    def process(self, ctx):
        v = ctx.get("in").value
        ctx.emit("out", msg.Real(value=v * self.gain))
        ctx.emit("blob", msg.Blob(bytes=np.full(1024, v % 256, dtype=np.uint8)))
)";

std::string graph_text(const fs::path& dir) {
  return "name: embed\n"
         "plugins: [sgflow_core, py:stages.py]\n"
         "stages:\n"
         "  numbers: {type: core.counter, params: {count: 200}}\n"
         "  scale: {type: embed.scale, params: {gain: 0.5}, inputs: {in: numbers.out}}\n"
         "  log: {type: core.jsonl_writer, params: {path: " + (dir / "out.jsonl").string() + "}, inputs: {in: scale.out}}\n";
}

TEST(PythonEmbed, GraphsWithANumpyStageLoadRunAndUnloadRepeatedly) {
  const auto dir = scratch();
  std::ofstream(dir / "stages.py") << kStages;
  std::ofstream(dir / "graph.yaml") << graph_text(dir);
  for (int round = 0; round < 3; ++round) {
    auto registry = sgflow::PluginRegistry::with_defaults();
    std::unique_ptr<sgflow::Pipeline> pipeline;
    try {
      pipeline = sgflow::Pipeline::from_file((dir / "graph.yaml").string(), registry);
    } catch (const sgflow::ValidationError& e) {
      FAIL() << e.what() << "\n" << (e.diagnostics().empty() ? "" : e.diagnostics()[0].str());
    }
    for (int threads : {1, 4}) {
      sgflow::RunOptions o;
      o.threads = threads;
      o.quiet = true;
      const auto r = pipeline->run(o);
      ASSERT_EQ(r.outcome, sgflow::RunResult::Outcome::kCompleted) << r.error;
      ASSERT_NE(r.stage("scale"), nullptr);
      EXPECT_EQ(r.stage("scale")->fired, 200u);
    }
  }
  fs::remove_all(dir);
}

// The same without numpy: under ASan it runs with leak detection and no suppression.
TEST(PythonEmbed, APurePythonStageRunsRepeatedly) {
  const auto dir = scratch();
  std::ofstream(dir / "plain.py") << "import sgflow\nfrom sgflow import msg\n\n"
                                     "class Add(sgflow.Stage):\n"
                                     "    type = \"embed.add\"\n"
                                     "    inputs = {\"in\": sgflow.Input(msg.Int)}\n"
                                     "    outputs = {\"out\": sgflow.Output(msg.Int)}\n\n"
                                     "    def process(self, ctx):\n"
                                     "        ctx.emit(\"out\", msg.Int(value=ctx.get(\"in\").value + 1))\n";
  std::ofstream(dir / "graph.yaml") << "name: plain\nplugins: [sgflow_core, py:plain.py]\nstages:\n"
                                       "  numbers: {type: core.counter, params: {count: 100}}\n"
                                       "  add: {type: embed.add, inputs: {in: numbers.out}}\n";
  for (int round = 0; round < 3; ++round) {
    auto pipeline = sgflow::Pipeline::from_file((dir / "graph.yaml").string(), sgflow::PluginRegistry::with_defaults());
    sgflow::RunOptions o;
    o.threads = 2;
    o.quiet = true;
    const auto r = pipeline->run(o);
    ASSERT_EQ(r.outcome, sgflow::RunResult::Outcome::kCompleted) << r.error;
    EXPECT_EQ(r.stage("add")->messages_out, 100u);
  }
  fs::remove_all(dir);
}

TEST(PythonEmbed, TheNumpyStageRunsInTheCppHarness) {
  const auto dir = scratch();
  std::ofstream(dir / "stages.py") << kStages;
  auto registry = sgflow::PluginRegistry::with_defaults();
  ASSERT_EQ(registry->load_source("py:" + (dir / "stages.py").string()), "");
  sgflow::testing::StageHarness h("type: embed.scale\nparams: {gain: 3}\n", registry);
  for (int v : {1, 2, 300}) h.feed("in", sgflow::msg::Int{v});
  h.run();
  const auto out = h.values<sgflow::msg::Real>("out");
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2].value, 900.0);
  const auto blobs = h.values<sgflow::msg::Blob>("blob");
  ASSERT_EQ(blobs.size(), 3u);
  EXPECT_EQ(blobs[2].bytes.size(), 1024u);
  EXPECT_EQ(blobs[2].bytes[0], 300 % 256);
  fs::remove_all(dir);
}

TEST(PythonEmbed, ALoadErrorNamesThePythonFileAndLine) {
  const auto dir = scratch();
  std::ofstream(dir / "broken.py") << "import sgflow\n\nclass A(sgflow.Stage:\n    pass\n";
  auto registry = sgflow::PluginRegistry::with_defaults();
  const std::string why = registry->load_source("py:" + (dir / "broken.py").string());
  EXPECT_NE(why.find("broken.py:3:"), std::string::npos) << why;
  EXPECT_NE(why.find("SyntaxError"), std::string::npos) << why;
  fs::remove_all(dir);
}

}  // namespace
