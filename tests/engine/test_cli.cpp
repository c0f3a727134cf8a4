// The sgflow command as a user runs it: --help everywhere, exit codes, diagnostics on stderr, DOT/SVG,
// plugins --json, --set, --trace, --deterministic, and SIGINT mid-run.
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <csignal>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

namespace {

struct Result {
  int code = -1;
  std::string out;
  std::string err;
};

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const std::filesystem::path kTmp = sgflow::test::temp_dir("cli");

Result sgflow_cli(const std::string& args) {
  static int n = 0;
  const auto out = kTmp / ("out" + std::to_string(++n));
  const auto err = kTmp / ("err" + std::to_string(n));
  const std::string command = "cd '" + kTmp.string() + "' && '" SGFLOW_BINARY "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::string graph(const std::string& name) { return std::string(SGFLOW_SOURCE_DIR) + "/graphs/" + name; }

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto p = kTmp / name;
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST(Cli, HelpExplainsEveryCommand) {
  auto top = sgflow_cli("--help");
  EXPECT_EQ(top.code, 0);
  for (const char* command : {"run", "validate", "graph", "plugins", "bench"}) EXPECT_NE(top.out.find(command), std::string::npos) << top.out;
  for (const char* command : {"run", "validate", "graph", "plugins"}) {
    auto r = sgflow_cli(std::string(command) + " --help");
    EXPECT_EQ(r.code, 0) << command;
    EXPECT_NE(r.out.find("--plugin-path"), std::string::npos) << command << ": " << r.out;
  }
  auto bench = sgflow_cli("bench --help");
  EXPECT_EQ(bench.code, 0);
  EXPECT_NE(bench.out.find("hop latency"), std::string::npos) << bench.out;
  EXPECT_NE(sgflow_cli("").code, 0);
  EXPECT_NE(sgflow_cli("frobnicate").code, 0);
}

TEST(Cli, ValidateExitsZeroForEveryShippedGraph) {
  for (const auto& entry : std::filesystem::directory_iterator(std::string(SGFLOW_SOURCE_DIR) + "/graphs")) {
    if (entry.path().extension() != ".yaml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    if (!sgflow::test::python_graph_skip(text.str()).empty()) continue;
    auto r = sgflow_cli("validate '" + entry.path().string() + "'");
    EXPECT_EQ(r.code, 0) << entry.path() << "\n" << r.err;
    EXPECT_NE(r.out.find("valid"), std::string::npos);
  }
}

TEST(Cli, ValidateListsEveryProblemWithPositionsOnStderr) {
  const auto bad = write_file("bad.yaml", "stages:\n  n:\n    type: core.counter\n    params: {count: x}\n  w:\n    type: core.affine\n");
  auto r = sgflow_cli("validate " + bad.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(bad.string() + ":4:21: stage 'n' has invalid 'count'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(bad.string() + ":5:3: stage 'w' (core.affine): required input 'in'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 problems found"), std::string::npos) << r.err;
  // run refuses it the same way, before anything runs.
  auto run = sgflow_cli("run " + bad.string());
  EXPECT_EQ(run.code, 1);
  EXPECT_NE(run.err.find(":4:21:"), std::string::npos) << run.err;
}

TEST(Cli, MissingFilesAreClearErrors) {
  auto r = sgflow_cli("run /nonexistent.yaml");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("/nonexistent.yaml"), std::string::npos) << r.err;
  auto v = sgflow_cli("validate /nonexistent.yaml");
  EXPECT_EQ(v.code, 1);
  EXPECT_NE(v.err.find("no such file"), std::string::npos) << v.err;
}

TEST(Cli, RunPrintsTheStatisticsTable) {
  auto r = sgflow_cli("run " + graph("counter_chain.yaml") + " --set write.path=chain.jsonl");
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* column : {"stage", "fired", "drops", "p50 us", "p99 us", "queue hwm", "completed in"}) {
    EXPECT_NE(r.err.find(column), std::string::npos) << r.err;
  }
  EXPECT_EQ(slurp(kTmp / "chain.jsonl").find("{\"seq\":0,"), 0u);
}

TEST(Cli, RepeatedOptionsMayComeBeforeTheFile) {
  auto r = sgflow_cli("run --set numbers.count=3 --set write.path=before.jsonl --plugin-path /nonexistent " + graph("counter_chain.yaml") +
                      " --no-stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(slurp(kTmp / "before.jsonl"), "{\"seq\":0,\"episode\":0,\"origin\":\"double\",\"type\":\"sgflow.msg.Int\",\"data\":{\"value\":2}}\n");
  EXPECT_EQ(r.err.find("stage "), std::string::npos) << "--no-stats printed the table: " << r.err;
}

TEST(Cli, AFailingStageExitsOneNamingTheStage) {
  const auto g = write_file("fail.yaml",
                            "stages:\n  n: {type: core.counter, params: {count: 50}}\n  boom: {type: core.fail, params: {fail_at: 7}, inputs: {in: n.out}}\n"
                            "  w: {type: core.jsonl_writer, params: {path: fail.jsonl}, inputs: {in: boom.out}}\n");
  auto r = sgflow_cli("run " + g.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("sgflow: error: stage 'boom' (core.fail) on input 'in' message sequence 7: core.fail: failed on purpose"), std::string::npos) << r.err;
  auto open = sgflow_cli("run " + g.string() + " --set boom.fail_in_open=true --set boom.mode=throw");
  EXPECT_EQ(open.code, 1);
  EXPECT_NE(open.err.find("stage 'boom' (core.fail): open threw: core.fail: told to throw in open()"), std::string::npos) << open.err;
}

TEST(Cli, GraphPrintsDotAndSvg) {
  auto dot = sgflow_cli("graph " + graph("running_sum.yaml"));
  ASSERT_EQ(dot.code, 0) << dot.err;
  EXPECT_EQ(dot.out.rfind("digraph \"running_sum\"", 0), 0u) << dot.out;
  if (std::system("command -v dot >/dev/null 2>&1") == 0) {
    auto svg = sgflow_cli("graph " + graph("running_sum.yaml") + " --format svg -o g.svg");
    ASSERT_EQ(svg.code, 0) << svg.err;
    EXPECT_NE(slurp(kTmp / "g.svg").find("<svg"), std::string::npos);
  } else {
    GTEST_LOG_(INFO) << "Graphviz not installed: SVG output not checked";
  }
  EXPECT_NE(sgflow_cli("graph " + graph("running_sum.yaml") + " --format png").code, 0);
}

TEST(Cli, PluginsJsonDescribesPortsParamsDefaultsAndDocs) {
  auto r = sgflow_cli("plugins --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  bool found = false;
  for (const auto& t : j["stage_types"]) {
    if (t["type"] != "core.counter") continue;
    found = true;
    EXPECT_EQ(t["plugin"], "sgflow_core");
    EXPECT_EQ(t["outputs"][0]["type"], "sgflow.msg.Int");
    bool rate = false;
    for (const auto& p : t["params"]) {
      if (p["name"] == "rate_hz") {
        rate = true;
        EXPECT_EQ(p["type"], "real");
        EXPECT_EQ(p["default"], 0.0);
        EXPECT_EQ(p["max"], 1e6);
        EXPECT_FALSE(p["doc"].get<std::string>().empty());
      }
    }
    EXPECT_TRUE(rate);
  }
  EXPECT_TRUE(found);
  auto text = sgflow_cli("plugins");
  EXPECT_NE(text.out.find("core.jsonl_writer"), std::string::npos);
  EXPECT_NE(text.out.find("param rate_hz"), std::string::npos) << text.out;
}

TEST(Cli, DeterministicRunsWriteIdenticalFiles) {
  for (const char* name : {"a", "b"}) {
    auto r = sgflow_cli("run " + graph("demo.yaml") + " --deterministic --quiet --no-stats --set write.path=det_" + name +
                        ".jsonl --set write_slow.path=det_slow_" + name + ".jsonl");
    ASSERT_EQ(r.code, 0) << r.err;
  }
  EXPECT_EQ(slurp(kTmp / "det_a.jsonl"), slurp(kTmp / "det_b.jsonl"));
  EXPECT_EQ(slurp(kTmp / "det_slow_a.jsonl"), slurp(kTmp / "det_slow_b.jsonl"));
  EXPECT_FALSE(slurp(kTmp / "det_a.jsonl").empty());
}

TEST(Cli, TraceWritesChromeTraceEvents) {
  auto r = sgflow_cli("run " + graph("running_sum.yaml") + " --quiet --set write.path=t.jsonl --trace t.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(kTmp / "t.json"));
  ASSERT_TRUE(j.contains("traceEvents"));
  std::size_t complete = 0;
  for (const auto& e : j["traceEvents"]) {
    if (e["ph"] == "X" && e["cat"] == "stage") {
      ++complete;
      EXPECT_TRUE(e.contains("ts") && e.contains("dur") && e.contains("tid"));
    }
  }
  EXPECT_EQ(complete, 300u);  // 100 firings of each of the three stages
}

TEST(Cli, SigintStopsTheSourcesDrainsAndPrintsStatistics) {
  const auto g = write_file("forever.yaml",
                            "stages:\n  n: {type: core.counter, params: {count: 0, rate_hz: 2000}}\n"
                            "  w: {type: core.jsonl_writer, params: {path: forever.jsonl, flush_every: 1}, inputs: {in: n.out}}\n");
  const auto err = kTmp / "sigint.err";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (chdir(kTmp.c_str()) != 0) _exit(99);
    FILE* e = std::freopen(err.c_str(), "w", stderr);
    (void)e;
    execl(SGFLOW_BINARY, "sgflow", "run", g.c_str(), static_cast<char*>(nullptr));
    _exit(98);
  }
  // Wait until it is producing, then interrupt it.
  for (int i = 0; i < 500 && slurp(kTmp / "forever.jsonl").size() < 2000; ++i) usleep(10'000);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  const auto code = sgflow::test::wait_for_exit(pid, 10);
  ASSERT_TRUE(code.has_value()) << "sgflow did not stop within 10 s of SIGINT";
  EXPECT_EQ(*code, 130);
  const std::string text = slurp(err);
  EXPECT_NE(text.find("SIGINT received"), std::string::npos) << text;
  EXPECT_NE(text.find("interrupted in"), std::string::npos) << text;
  EXPECT_NE(text.find("core.jsonl_writer"), std::string::npos) << text;
  // Drained: every line the writer got is complete.
  const std::string lines = slurp(kTmp / "forever.jsonl");
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back(), '\n');
}

namespace {

// Starts `sgflow ARGS...` in kTmp with stderr into `err`; returns its pid.
pid_t start_sgflow(const std::vector<std::string>& args, const std::filesystem::path& err) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(kTmp.c_str()) != 0) _exit(99);
    FILE* e = std::freopen(err.c_str(), "w", stderr);
    (void)e;
    std::vector<char*> argv{const_cast<char*>("sgflow")};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(SGFLOW_BINARY, argv.data());
    _exit(98);
  }
  return pid;
}

// Waits (bounded) until `predicate` holds; false when it never did.
template <class F>
bool eventually(F predicate, double seconds = 30) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!predicate()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    usleep(10'000);
  }
  return true;
}

}  // namespace

// The perception graph loads plugins linking OpenBLAS, whose thread pool starts when the library
// loads, before the run blocks SIGINT: the kernel delivers the signal to one of those threads, and
// until the handler passed it on to the watcher it was lost (the run went on to its end).
TEST(Cli, SigintStopsARunWhoseLibrariesStartedThreadsOfTheirOwn) {
  const auto err = kTmp / "sigint_threads.err";
  const pid_t pid = start_sgflow({"run", std::string(SGFLOW_SOURCE_DIR) + "/graphs/tabletop_perception.yaml", "--set", "world.views=360",
                                  "--progress", "0.1"},
                                 err);
  ASSERT_GE(pid, 0);
  // Running once a progress line is out (the plugins, OpenBLAS among them, are loaded).
  ASSERT_TRUE(eventually([&] { return slurp(err).find(" firings, ") != std::string::npos; })) << slurp(err);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  const auto code = sgflow::test::wait_for_exit(pid, 60);
  ASSERT_TRUE(code.has_value()) << "sgflow did not stop within 60 s of SIGINT";
  const std::string text = slurp(err);
  EXPECT_EQ(*code, 130) << text;
  EXPECT_NE(text.find("SIGINT received"), std::string::npos) << text;
}


// Issue 20: SIGINT while the stages are being opened (about 0.3 s into tabletop_replan.yaml) printed
// "stopping the sources and draining", then ran the whole graph and exited 0.
TEST(Cli, SigintWhileOpeningStopsBeforeAnythingRuns) {
  const auto marker = kTmp / "opening.marker";
  std::filesystem::remove(marker);
  const auto g = write_file("slow_open.yaml",
                            "stages:\n  n: {type: core.counter, params: {count: 0}}\n"
                            "  slow: {type: alt.slow_open, params: {open_ms: 1500, marker: '" + marker.string() + "'}, inputs: {in: n.out}}\n"
                            "  w: {type: core.jsonl_writer, params: {path: slow_open.jsonl}, inputs: {in: slow.out}}\n");
  const auto err = kTmp / "sigint_open.err";
  const pid_t pid = start_sgflow({"run", g.string(), "--plugin-path", SGFLOW_TEST_PLUGIN_DIR "/alt"}, err);
  ASSERT_GE(pid, 0);
  ASSERT_TRUE(eventually([&] { return std::filesystem::exists(marker); })) << slurp(err);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  const auto code = sgflow::test::wait_for_exit(pid, 30);
  ASSERT_TRUE(code.has_value()) << "sgflow ran on after SIGINT during open: " << slurp(err);
  EXPECT_EQ(*code, 130);
  const std::string text = slurp(err);
  EXPECT_NE(text.find("SIGINT received"), std::string::npos) << text;
  EXPECT_NE(text.find("sgflow: interrupted before any stage fired"), std::string::npos) << text;
  EXPECT_NE(text.find("interrupted in"), std::string::npos) << text;  // the table still comes
}

// Issue 20: a second SIGINT abandons the queued messages; the last line must not claim a drain.
TEST(Cli, SecondSigintSaysTheQueuedMessagesWereAbandoned) {
  const auto g = write_file("slow_drain.yaml",
                            "stages:\n  n: {type: core.counter, params: {count: 0}}\n"
                            "  d: {type: core.delay, params: {sleep_us: 300000}, inputs: {in: {from: n.out, depth: 16}}}\n"
                            "  w: {type: core.jsonl_writer, params: {path: slow_drain.jsonl, flush_every: 1}, inputs: {in: d.out}}\n");
  const auto err = kTmp / "sigint_twice.err";
  std::filesystem::remove(kTmp / "slow_drain.jsonl");
  const pid_t pid = start_sgflow({"run", g.string()}, err);
  ASSERT_GE(pid, 0);
  // Running, with the delay's queue full (the counter is far faster): draining would take ~5 s.
  ASSERT_TRUE(eventually([&] { return !slurp(kTmp / "slow_drain.jsonl").empty(); })) << slurp(err);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  ASSERT_TRUE(eventually([&] { return slurp(err).find("SIGINT received") != std::string::npos; })) << slurp(err);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  const auto code = sgflow::test::wait_for_exit(pid, 30);
  ASSERT_TRUE(code.has_value()) << slurp(err);
  EXPECT_EQ(*code, 130);
  const std::string text = slurp(err);
  EXPECT_NE(text.find("abandoning queued messages"), std::string::npos) << text;
  EXPECT_NE(text.find("sgflow: interrupted; queued messages were abandoned, not drained"), std::string::npos) << text;
  EXPECT_EQ(text.find("drained and stopped"), std::string::npos) << text;
}

// A command started with SIGINT ignored (a background job of a script) can still be interrupted.
TEST(Cli, SigintWorksWhenStartedWithSigintIgnored) {
  const auto g = write_file("ignored.yaml",
                            "stages:\n  n: {type: core.counter, params: {count: 0, rate_hz: 2000}}\n"
                            "  w: {type: core.jsonl_writer, params: {path: ignored.jsonl, flush_every: 1}, inputs: {in: n.out}}\n");
  std::filesystem::remove(kTmp / "ignored.jsonl");
  const auto err = kTmp / "ignored.err";
  std::signal(SIGINT, SIG_IGN);  // inherited across fork and exec
  const pid_t pid = start_sgflow({"run", g.string()}, err);
  std::signal(SIGINT, SIG_DFL);
  ASSERT_GE(pid, 0);
  ASSERT_TRUE(eventually([&] { return slurp(kTmp / "ignored.jsonl").size() > 100; })) << slurp(err);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  const auto code = sgflow::test::wait_for_exit(pid, 30);
  ASSERT_TRUE(code.has_value()) << "SIGINT was ignored: " << slurp(err);
  EXPECT_EQ(*code, 130);
}

// Issue 20: `--partition bogus` printed "waiting for its peers" and an empty table before the error.
TEST(Cli, AnUnknownPartitionFailsBeforeWaiting) {
  auto r = sgflow_cli("run " + graph("split_robot_server.yaml") + " --partition bogus");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("has no partition 'bogus' (its partitions: robot, server)"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("waiting"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("queue hwm"), std::string::npos) << r.err;
}

TEST(Cli, AnUnknownCommandNamesTheClosestOnes) {
  auto r = sgflow_cli("frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("sgflow: unknown command 'frobnicate'; closest: "), std::string::npos) << r.err;
  auto typo = sgflow_cli("valdate x.yaml");
  EXPECT_EQ(typo.code, 2);
  EXPECT_NE(typo.err.find("unknown command 'valdate'; closest: validate"), std::string::npos) << typo.err;
  EXPECT_EQ(sgflow_cli("").code, 2);
  EXPECT_EQ(sgflow_cli("run").code, 2);               // a missing argument
  EXPECT_EQ(sgflow_cli("run --frobnicate x").code, 2);  // an unknown option
  EXPECT_EQ(sgflow_cli("run /nonexistent.yaml").code, 1);  // invalid input, as validate
  auto help = sgflow_cli("run --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("Exit status: 0 success, 1 invalid input or failed run, 2 usage error"), std::string::npos) << help.out;
  EXPECT_EQ(help.out.find(SGFLOW_BINARY), std::string::npos) << "the usage line shows the build path: " << help.out;
}

TEST(Cli, PluginsTypeShowsOneContract) {
  auto r = sgflow_cli("plugins core.counter");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("core.counter  (plugin sgflow_core, ", 0), 0u) << r.out;
  EXPECT_NE(r.out.find("param rate_hz"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("core.affine"), std::string::npos) << "another type was listed: " << r.out;
  auto j = sgflow_cli("plugins core.counter --json");
  ASSERT_EQ(j.code, 0) << j.err;
  const auto contract = nlohmann::json::parse(j.out);
  EXPECT_EQ(contract["type"], "core.counter");
  EXPECT_EQ(contract["outputs"][0]["type"], "sgflow.msg.Int");
  EXPECT_FALSE(contract.contains("stage_types"));
  auto unknown = sgflow_cli("plugins core.countr");
  EXPECT_EQ(unknown.code, 1);
  EXPECT_NE(unknown.err.find("unknown stage type 'core.countr'; closest known types: core.counter"), std::string::npos) << unknown.err;
}

// Issue 20: the loader's limits, each with a clear message.
TEST(Cli, TheLoaderRefusesEmptyHugeDeepFilesAndDirectories) {
  const auto empty = write_file("empty.yaml", "");
  auto e = sgflow_cli("validate " + empty.string());
  EXPECT_EQ(e.code, 1);
  EXPECT_NE(e.err.find(empty.string() + ": empty file"), std::string::npos) << e.err;
  auto dir = sgflow_cli("run " + kTmp.string());
  EXPECT_EQ(dir.code, 1);
  EXPECT_NE(dir.err.find(kTmp.string() + ": is a directory"), std::string::npos) << dir.err;
  {
    std::ofstream big(kTmp / "big.yaml");
    big << "stages:\n";
    const std::string line = "  # " + std::string(1000, 'x') + "\n";
    for (std::size_t n = 0; n * line.size() < sgflow::Pipeline::kMaxFileBytes + 1000; ++n) big << line;
  }
  auto b = sgflow_cli("validate " + (kTmp / "big.yaml").string());
  EXPECT_EQ(b.code, 1);
  EXPECT_NE(b.err.find("big.yaml: is 4.0 MiB; a graph file may be at most 4 MiB"), std::string::npos) << b.err;
  std::filesystem::remove(kTmp / "big.yaml");
  for (int depth : {100, 200000}) {
    const auto deep = write_file("deep.yaml", "stages: " + std::string(static_cast<std::size_t>(depth), '[') + std::string(static_cast<std::size_t>(depth), ']') + "\n");
    auto d = sgflow_cli("validate " + deep.string());
    EXPECT_EQ(d.code, 1);
    EXPECT_NE(d.err.find("nested deeper than 64 levels (the limit of a graph file)"), std::string::npos) << depth << ": " << d.err;
    EXPECT_EQ(d.err.find("bad file"), std::string::npos) << d.err;
  }
}

// Issue 20: --trace links every message from the firing that emitted it to the firing that consumed it;
// follow one message through the whole chain.
TEST(Cli, TraceFollowsOneMessageFromSourceToSink) {
  auto r = sgflow_cli("run " + graph("counter_chain.yaml") + " --quiet -j 2 --set write.path=flow.jsonl --trace flow.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(kTmp / "flow.json"));
  struct Slice {
    std::string name;
    long long tid;
    double ts, dur;
    std::uint64_t seq;
  };
  std::vector<Slice> slices;
  std::map<std::uint64_t, nlohmann::json> starts, ends;
  std::set<std::string> counters, lifecycle;
  for (const auto& e : j["traceEvents"]) {
    const std::string ph = e["ph"];
    if (ph == "X" && e["cat"] == "stage") {
      ASSERT_TRUE(e["args"].contains("seq") && e["args"].contains("episode")) << e.dump();
      slices.push_back({e["name"], e["tid"], e["ts"], e["dur"], e["args"]["seq"]});
    } else if (ph == "X") {
      lifecycle.insert(e["name"].get<std::string>());
    } else if (ph == "s") {
      starts[e["id"]] = e;
    } else if (ph == "f") {
      EXPECT_EQ(e["bp"], "e");
      ends[e["id"]] = e;
    } else if (ph == "C") {
      counters.insert(e["name"].get<std::string>());
    }
  }
  // The slice of `tid` enclosing `ts`.
  auto enclosing = [&](long long tid, double ts) -> const Slice* {
    for (const auto& s : slices) {
      if (s.tid == tid && s.ts <= ts && ts <= s.ts + s.dur) return &s;
    }
    return nullptr;
  };
  // The firing that consumed what `from` emitted: the end of a flow that starts inside it.
  auto next_hop = [&](const Slice& from) -> const Slice* {
    for (const auto& [id, s] : starts) {
      if (enclosing(s["tid"], s["ts"]) != &from) continue;
      const auto end = ends.find(id);
      if (end == ends.end()) continue;
      return enclosing(end->second["tid"], end->second["ts"]);
    }
    return nullptr;
  };
  auto firing = [&](const std::string& name, std::uint64_t seq) -> const Slice* {
    for (const auto& s : slices) {
      if (s.name == name && s.seq == seq) return &s;
    }
    return nullptr;
  };
  // numbers -> double -> every_third -> write: message 6 passes the throttle (one in three, from 0).
  const Slice* at = firing("numbers", 6);
  ASSERT_NE(at, nullptr) << "no firing of 'numbers' with seq 6";
  for (const char* stage : {"double", "every_third", "write"}) {
    const Slice* next = next_hop(*at);
    ASSERT_NE(next, nullptr) << "no arrow out of " << at->name << " #6";
    EXPECT_EQ(next->name, stage);
    EXPECT_EQ(next->seq, 6u);
    at = next;
  }
  EXPECT_EQ(next_hop(*at), nullptr) << "the sink emits nothing";
  // Message 7 is held back by the throttle: its way ends there.
  const Slice* held = firing("every_third", 7);
  ASSERT_NE(held, nullptr);
  EXPECT_EQ(next_hop(*held), nullptr);
  // Every consumed message has its arrow: one per message on each of the two edges.
  EXPECT_EQ(starts.size(), ends.size());
  std::size_t firings_in = 0;
  for (const auto& s : slices) firings_in += s.name != "numbers";
  EXPECT_EQ(ends.size(), firings_in);
  EXPECT_TRUE(counters.count("queue double.in") && counters.count("queue every_third.in") && counters.count("queue write.in"))
      << j.dump().substr(0, 2000);
  for (const char* phase : {"open", "run", "open numbers", "open write", "close numbers", "close write"}) {
    EXPECT_TRUE(lifecycle.count(phase)) << phase;
  }
}
