// Plugin loading: refusals (ABI mismatch, not a plugin, not a shared object, missing), the search order,
// swapping a stage by its type, and the graph's plugins: list.
#include "test_support.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>

using namespace sgflow;

namespace {
const std::string kBad = SGFLOW_TEST_PLUGIN_DIR "/bad";
const std::string kAlt = SGFLOW_TEST_PLUGIN_DIR "/alt";

std::vector<std::int64_t> run_affine(const std::string& type, std::shared_ptr<PluginRegistry> registry) {
  test::Collector::instance().clear();
  auto p = Pipeline::from_string("stages:\n  n: {type: core.counter, params: {count: 3, start: 1}}\n  x: {type: " + type +
                                     ", params: {scale: 2}, inputs: {in: n.out}}\n  c: {type: test.collect, params: {key: p}, inputs: {in: x.out}}\n",
                                 "g.yaml", registry);
  auto r = p->run(test::options_with(2));
  EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  auto values = test::Collector::instance().ints("p");
  test::Collector::instance().clear();  // the messages were made by plugin code: gone before it unloads
  return values;
}
}  // namespace

TEST(Plugins, AbiMismatchIsRefusedWithPathAndBothVersions) {
  PluginRegistry r;
  const std::string path = kBad + "/libsgflow_test_bad_abi.so";
  const std::string why = r.load_plugin(path);
  EXPECT_NE(why.find(path), std::string::npos) << why;
  EXPECT_NE(why.find("plugin ABI version 999 does not match this sgflow's ABI version " + std::to_string(SGFLOW_ABI_VERSION)), std::string::npos) << why;
  EXPECT_NE(why.find("rebuild the plugin"), std::string::npos) << why;
}

TEST(Plugins, ASharedObjectWithoutTheEntryPointIsRefused) {
  PluginRegistry r;
  const std::string path = kBad + "/libsgflow_test_not_a_plugin.so";
  const std::string why = r.load_plugin(path);
  EXPECT_NE(why.find(path + ": not an sgflow plugin (it exports no 'sgflow_plugin_entry' entry point)"), std::string::npos) << why;
}

TEST(Plugins, AFileThatIsNotASharedObjectIsRefused) {
  const auto dir = test::temp_dir("garbage");
  const std::string path = (dir / "libgarbage.so").string();
  std::ofstream(path) << "this is not an ELF file\n";
  PluginRegistry r;
  const std::string why = r.load_plugin(path);
  EXPECT_NE(why.find(path + ": cannot be loaded as a shared object"), std::string::npos) << why;
  std::filesystem::remove_all(dir);
}

TEST(Plugins, AMissingPluginFileIsRefused) {
  PluginRegistry r;
  EXPECT_EQ(r.load_plugin("/nonexistent/libx.so"), "/nonexistent/libx.so: plugin file not found");
}

TEST(Plugins, RefusedPluginsAreNamedWhenATypeIsMissing) {
  auto registry = test::test_registry({kBad});
  try {
    Pipeline::from_string("stages:\n  n: {type: nowhere.stage}\n", "g.yaml", registry);
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown stage type 'nowhere.stage'"), std::string::npos) << what;
    EXPECT_NE(what.find("searched: " + kBad), std::string::npos) << what;
    EXPECT_NE(what.find("refused " + kBad + "/libsgflow_test_bad_abi.so"), std::string::npos) << what;
  }
}

TEST(Plugins, TheCommandLinePathComesBeforeTheDefaultDirectory) {
  // Without the alternative plugin: the core plugin's affine (2x).
  EXPECT_EQ(run_affine("core.affine", test::test_registry()), (std::vector<std::int64_t>{2, 4, 6}));
  // With it first on the path, its core.affine (100x) shadows the default one.
  EXPECT_EQ(run_affine("core.affine", test::test_registry({kAlt})), (std::vector<std::int64_t>{100, 200, 300}));
}

TEST(Plugins, SwappingAStageIsChangingItsType) {
  EXPECT_EQ(run_affine("alt.affine", test::test_registry({kAlt})), (std::vector<std::int64_t>{10, 20, 30}));
}

TEST(Plugins, TheGraphPluginsListLoadsFilesRelativeToTheGraph) {
  const auto dir = test::temp_dir("graph-plugins");
  std::filesystem::copy_file(kAlt + "/libsgflow_test_alt.so", dir / "libalt.so", std::filesystem::copy_options::overwrite_existing);
  {
    std::ofstream out(dir / "g.yaml");
    out << "plugins: [./libalt.so]\nstages:\n  n: {type: core.counter, params: {count: 2, start: 1}}\n"
           "  x: {type: alt.affine, inputs: {in: n.out}}\n  c: {type: test.collect, params: {key: g}, inputs: {in: x.out}}\n";
  }
  test::Collector::instance().clear();
  auto registry = test::test_registry();
  auto p = Pipeline::from_file((dir / "g.yaml").string(), registry);
  ASSERT_EQ(p->run(test::options_with(1)).outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(test::Collector::instance().ints("g"), (std::vector<std::int64_t>{10, 20}));
  test::Collector::instance().clear();
  // The graph's plugin comes after the command line but before the default directory.
  const auto path = registry->search_path();
  ASSERT_GE(path.size(), 2u);
  EXPECT_EQ(path.back(), PluginRegistry::default_plugin_dir());
  EXPECT_EQ(path[path.size() - 2], (dir / "libalt.so").string());
  std::filesystem::remove_all(dir);
}

TEST(Plugins, AMissingOrBrokenGraphPluginIsADiagnosticWithItsPosition) {
  try {
    Pipeline::from_string("plugins:\n  - ./nothing_here.so\n  - no_such_plugin\n  - " + kBad +
                              "/libsgflow_test_not_a_plugin.so\nstages:\n  n: {type: core.counter}\n",
                          "g.yaml", test::test_registry());
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    ASSERT_EQ(e.diagnostics().size(), 3u) << e.what();
    EXPECT_EQ(e.diagnostics()[0].line, 2);
    EXPECT_NE(e.diagnostics()[0].message.find("plugin './nothing_here.so' not found"), std::string::npos) << e.what();
    EXPECT_EQ(e.diagnostics()[1].line, 3);
    EXPECT_NE(e.diagnostics()[1].message.find("plugin 'no_such_plugin' not found; looked for"), std::string::npos) << e.what();
    EXPECT_NE(e.diagnostics()[1].message.find("libno_such_plugin.so"), std::string::npos) << e.what();
    EXPECT_EQ(e.diagnostics()[2].line, 4);
    EXPECT_NE(e.diagnostics()[2].message.find("not an sgflow plugin"), std::string::npos) << e.what();
  }
}

// A directory is searched plugin by plugin: a lookup loads only the files whose type list (kept in the
// file by SGFLOW_PLUGIN) names the type, or that have none, and the provider is the one a full scan picks
// (the first file in name order).
TEST(Plugins, ALookupLoadsOnlyThePluginsThatMayProvideTheType) {
  const auto dir = test::temp_dir("lazy-dir");
  const std::string core = PluginRegistry::default_plugin_dir() + "/libsgflow_core.so";
  namespace fs = std::filesystem;
  fs::copy_file(core, dir / "libb_core.so", fs::copy_options::overwrite_existing);
  fs::copy_file(kAlt + "/libsgflow_test_alt.so", dir / "libc_alt.so", fs::copy_options::overwrite_existing);
  fs::copy_file(kBad + "/libsgflow_test_bad_abi.so", dir / "libd_bad.so", fs::copy_options::overwrite_existing);
  auto names = [](const std::vector<std::string>& paths) {
    std::vector<std::string> out;
    for (const auto& p : paths) out.push_back(fs::path(p).filename().string());
    return out;
  };
  {
    PluginRegistry r;
    r.add_search_path(dir.string(), PluginRegistry::Tier::kCommandLine);
    ASSERT_NE(r.find("alt.affine"), nullptr);
    EXPECT_EQ(names(r.loaded_plugins()), (std::vector<std::string>{"libc_alt.so"}));
    // Both list core.affine: the first in name order provides it, before and after everything is loaded.
    ASSERT_NE(r.find("core.affine"), nullptr);
    EXPECT_EQ(names(r.loaded_plugins()), (std::vector<std::string>{"libc_alt.so", "libb_core.so"}));
    EXPECT_EQ(fs::path(r.describe("core.affine")->origin).filename(), "libb_core.so");
    EXPECT_TRUE(r.load_errors().empty());
    // A type nobody lists: the file without a list (built without SGFLOW_PLUGIN) is loaded, and refused.
    EXPECT_EQ(r.find("nowhere.stage"), nullptr);
    EXPECT_EQ(names(r.loaded_plugins()), (std::vector<std::string>{"libc_alt.so", "libb_core.so"}));
    ASSERT_EQ(r.load_errors().size(), 1u);
    EXPECT_NE(r.load_errors()[0].find("libd_bad.so: plugin ABI version 999"), std::string::npos) << r.load_errors()[0];
  }
  {
    // The alternative first in name order: its core.affine wins, as in a full scan, whatever is loaded later.
    fs::rename(dir / "libc_alt.so", dir / "liba_alt.so");
    PluginRegistry r;
    r.add_search_path(dir.string(), PluginRegistry::Tier::kCommandLine);
    ASSERT_NE(r.find("core.counter"), nullptr);
    EXPECT_EQ(names(r.loaded_plugins()), (std::vector<std::string>{"libb_core.so"}));
    ASSERT_NE(r.find("core.affine"), nullptr);
    EXPECT_EQ(fs::path(r.describe("core.affine")->origin).filename(), "liba_alt.so");
    r.list_all();
    EXPECT_EQ(fs::path(r.describe("core.affine")->origin).filename(), "liba_alt.so");
    EXPECT_EQ(fs::path(r.describe("core.counter")->origin).filename(), "libb_core.so");
  }
  fs::remove_all(dir);
}

TEST(Plugins, ListAllDescribesEveryType) {
  auto registry = test::test_registry();
  const auto all = registry->list_all();
  auto counter = std::find_if(all.begin(), all.end(), [](const StageTypeInfo& t) { return t.type == "core.counter"; });
  ASSERT_NE(counter, all.end());
  EXPECT_EQ(counter->plugin, "sgflow_core");
  EXPECT_NE(counter->origin.find("libsgflow_core.so"), std::string::npos);
  ASSERT_NE(counter->contract.find_param("rate_hz"), nullptr);
  EXPECT_EQ(std::get<double>(*counter->contract.find_param("rate_hz")->default_value), 0.0);
  EXPECT_EQ(counter->contract.outputs.at(0).type, "sgflow.msg.Int");
}

TEST(Plugins, MessagesMayOutliveTheirPipelineAndRegistry) {
  // Messages made by plugin code stay valid after the pipeline and the registry that loaded it are gone.
  std::vector<Packet> kept;
  {
    auto registry = test::test_registry({kAlt});
    auto p = Pipeline::from_string("stages:\n  n: {type: core.counter, params: {count: 3, start: 1}}\n  x: {type: alt.affine, inputs: {in: n.out}}\n"
                                   "  c: {type: test.collect, params: {key: keep}, inputs: {in: x.out}}\n",
                                   "g.yaml", registry);
    test::Collector::instance().clear();
    ASSERT_EQ(p->run(test::options_with(2)).outcome, RunResult::Outcome::kCompleted);
    kept = test::Collector::instance().get("keep");
    test::Collector::instance().clear();
  }
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[2].as<msg::Int>()->value, 30);
  EXPECT_EQ(kept[2].to_json(), "{\"value\":30}");
  kept.clear();
}

// A stage test's scratch folder: empty at first, the same folder (files kept, or made again if removed)
// when asked again, gone
// once the process that made it exits, and never removed by a forked process that did not make it.
TEST(Sdk, AScratchFolderIsFreshThenKeptAndGoneWhenItsProcessExits) {
  namespace fs = std::filesystem;
  static int run = 0;  // a name of its own per run (--gtest_repeat): the folder is fresh only at a name's first use
  const std::string name = "mine" + std::to_string(run++);
  const fs::path mine = sgflow::testing::scratch_dir(name);
  EXPECT_TRUE(fs::is_directory(mine));
  EXPECT_TRUE(fs::is_empty(mine));
  std::ofstream(mine / "kept") << "x";
  EXPECT_EQ(fs::path(sgflow::testing::scratch_dir(name)), mine);
  EXPECT_TRUE(fs::exists(mine / "kept"));

  // Removed by the test, it is made again.
  std::filesystem::remove_all(mine);
  EXPECT_TRUE(fs::is_directory(sgflow::testing::scratch_dir(name)));
  std::ofstream(mine / "kept") << "x";

  // A child process makes its own folder, writes where it is, and exits: its folder goes, ours stays.
  std::fflush(nullptr);  // nothing buffered is written twice
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const std::string made = sgflow::testing::scratch_dir("child");
    std::ofstream(made + "/file") << "y";
    std::ofstream(mine / "child_path") << made;
    std::exit(fs::exists(made + "/file") ? 0 : 3);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  std::string made;
  std::ifstream(mine / "child_path") >> made;
  ASSERT_FALSE(made.empty());
  EXPECT_NE(fs::path(made), mine);
  EXPECT_FALSE(fs::exists(made)) << made << " outlived the process that made it";
  EXPECT_TRUE(fs::exists(mine / "kept"));
}

TEST(Sdk, ACollectorKeepsMessagesByKeyAndTwoCollectorsNeverMix) {
  auto r1 = PluginRegistry::with_defaults();
  auto r2 = PluginRegistry::with_defaults();
  sgflow::testing::Collector a, b;
  a.install(*r1, "eval.collect");
  b.install(*r2, "eval.collect");
  const std::string graph =
      "stages:\n  n: {type: core.counter, params: {count: 4, start: 1}}\n"
      "  odd: {type: core.throttle, params: {keep_every: 2}, inputs: {in: n.out}}\n"
      "  all: {type: eval.collect, params: {key: all}, inputs: {in: n.out}}\n"
      "  some: {type: eval.collect, params: {key: some}, inputs: {in: odd.out}}\n";
  ASSERT_EQ(Pipeline::from_string(graph, "g.yaml", r1)->run(test::options_with(2)).outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(a.size("all"), 4u);
  EXPECT_EQ(a.size("some"), 2u);
  EXPECT_EQ(b.size("all"), 0u);  // the other registry's collector saw nothing
  const auto all = a.take<msg::Int>("all");
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(all.front().value, 1);
  EXPECT_EQ(all.back().value, 4);
  EXPECT_EQ(a.size("all"), 0u);  // taken
  EXPECT_TRUE(a.values<msg::Text>("some").empty());  // other types are left out, not misread
  a.clear();
  EXPECT_EQ(a.size("some"), 0u);
}

TEST(Sdk, AFeederEmitsWhatWasPushedInOrderNumberedPerPortOnce) {
  auto r = PluginRegistry::with_defaults();
  sgflow::testing::Feeder feed;
  feed.output<msg::Int>("numbers").install(*r, "eval.numbers");
  sgflow::testing::Collector sink;
  sink.install(*r, "eval.collect");
  EXPECT_THROW(feed.push("nope", msg::Int{1}), std::invalid_argument);
  for (std::int64_t v : {5, 6, 7}) feed.push("numbers", msg::Int{v});
  EXPECT_EQ(feed.pending(), 3u);
  const std::string graph =
      "stages:\n  f: {type: eval.numbers}\n"
      "  x: {type: core.affine, params: {scale: 10}, inputs: {in: f.numbers}}\n"
      "  c: {type: eval.collect, params: {key: out}, inputs: {in: x.out}}\n";
  ASSERT_EQ(Pipeline::from_string(graph, "g.yaml", r)->run(test::options_with(2)).outcome, RunResult::Outcome::kCompleted);
  const auto packets = sink.packets("out");
  ASSERT_EQ(packets.size(), 3u);
  for (std::size_t i = 0; i < packets.size(); ++i) {
    EXPECT_EQ(packets[i].as<msg::Int>()->value, 10 * (5 + static_cast<std::int64_t>(i)));
    EXPECT_EQ(packets[i].header.sequence, i);
  }
  EXPECT_EQ(feed.pending(), 0u);  // a run takes what was pushed: a second run emits nothing
  sink.clear();
  ASSERT_EQ(Pipeline::from_string(graph, "g.yaml", r)->run(test::options_with(2)).outcome, RunResult::Outcome::kCompleted);
  EXPECT_EQ(sink.size("out"), 0u);
}
