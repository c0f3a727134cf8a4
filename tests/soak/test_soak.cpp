// Bounded soaks (issue 23 item 4): a graph run again and again in one process must leave memory and open
// files flat, and every run must account for the same messages. The main job's graph (the closed loop of
// paper 000, every stage family in it) in deterministic mode, so each run's counters must be identical;
// and the split graph with both partitions in this process, so each run creates and tears down two Fast
// DDS participants over shared memory. Figures are printed; the bounds are generous (allocator and
// library caches settle over the first runs), the check is growth after the warm-up.
#include <sgflow/engine.hpp>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;

double rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      double kb = 0;
      in >> kb;
      return kb / 1024.0;
    }
    std::string rest;
    std::getline(in, rest);
  }
  return 0;
}

std::size_t open_fds() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

// What a run must repeat exactly: every stage's message counts (not its firings: a DDS reader's proxy
// fires once per wake-up, and how many samples one wake-up finds depends on timing).
std::vector<std::uint64_t> counts(const sgflow::RunResult& r) {
  std::vector<std::uint64_t> out;
  for (const auto& s : r.stages) out.insert(out.end(), {s.messages_in, s.messages_out, s.dropped, s.errors});
  return out;
}

class Soak : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sgflow-soak-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    previous_ = fs::current_path();
    fs::current_path(dir_);  // the graphs write under out/
  }
  void TearDown() override {
    fs::current_path(previous_);
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_, previous_;
};

struct Series {
  std::vector<double> rss;
  std::vector<std::size_t> fds;
  void sample() {
    rss.push_back(rss_mib());
    fds.push_back(open_fds());
  }
  void report(const char* what) const {
    std::printf("%s: RSS after run 1 %.1f MiB, after run 3 %.1f MiB, after run %zu %.1f MiB; open files %zu, %zu, %zu\n", what, rss[0], rss[2],
                rss.size(), rss.back(), fds[0], fds[2], fds.back());
  }
};

TEST_F(Soak, TheMainJobsGraphRunAgainAndAgainKeepsMemoryFilesAndCountsFlat) {
  const std::string graph = std::string(SGFLOW_SOURCE_DIR) + "/graphs/tabletop_replan.yaml";
  auto registry = sgflow::PluginRegistry::with_defaults();
  constexpr int kRuns = 10;
  Series s;
  std::vector<std::uint64_t> first;
  const auto t0 = std::chrono::steady_clock::now();
  for (int run = 0; run < kRuns; ++run) {
    auto p = sgflow::Pipeline::from_file(graph, registry);
    sgflow::RunOptions o;
    o.deterministic = true;
    o.quiet = true;
    const sgflow::RunResult r = p->run(o);
    ASSERT_EQ(r.outcome, sgflow::RunResult::Outcome::kCompleted) << "run " << run + 1 << ": " << r.error;
    if (run == 0) first = counts(r);
    else EXPECT_EQ(counts(r), first) << "run " << run + 1 << " accounted for other messages than run 1";
    p.reset();
    s.sample();
  }
  s.report("main job x10 (deterministic)");
  std::printf("  %.1f s in all\n", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  EXPECT_LT(s.rss.back() - s.rss[2], 24.0) << "memory grows run after run";
  EXPECT_EQ(s.fds.back(), s.fds[2]) << "open files grow run after run";
}

TEST_F(Soak, TheSplitGraphsPartitionsInOneProcessOverDdsKeepMemoryAndFilesFlat) {
  const std::string graph = std::string(SGFLOW_SOURCE_DIR) + "/graphs/split_robot_server.yaml";
  auto registry = sgflow::PluginRegistry::with_defaults();
  constexpr int kRuns = 8;
  Series s;
  std::vector<std::uint64_t> first_robot, first_server;
  for (int run = 0; run < kRuns; ++run) {
    const std::string run_id = "soak" + std::to_string(::getpid()) + "-" + std::to_string(run);
    auto go = [&](const std::string& partition) {
      auto p = sgflow::Pipeline::from_file(graph, registry);
      sgflow::RunOptions o;
      o.quiet = true;
      o.partition = partition;
      o.run_id = run_id;
      o.threads = 1;
      return p->run(o);
    };
    auto robot = std::async(std::launch::async, go, "robot");
    auto server = std::async(std::launch::async, go, "server");
    const sgflow::RunResult rr = robot.get(), rs = server.get();
    ASSERT_EQ(rr.outcome, sgflow::RunResult::Outcome::kCompleted) << "run " << run + 1 << " robot: " << rr.error;
    ASSERT_EQ(rs.outcome, sgflow::RunResult::Outcome::kCompleted) << "run " << run + 1 << " server: " << rs.error;
    // Every block edge is lossless: each run delivers the same messages.
    if (run == 0) {
      first_robot = counts(rr);
      first_server = counts(rs);
    } else {
      EXPECT_EQ(counts(rr), first_robot) << "run " << run + 1;
      EXPECT_EQ(counts(rs), first_server) << "run " << run + 1;
    }
    s.sample();
  }
  s.report("split graph x8 (two partitions, Fast DDS over shared memory)");
  EXPECT_LT(s.rss.back() - s.rss[2], 24.0) << "memory grows run after run";
  EXPECT_EQ(s.fds.back(), s.fds[2]) << "open files grow run after run";
}

}  // namespace
