// Replay (issue 19 items 2 and 3): core.replay emits recorded messages with their recorded headers;
// `run --replay FILE --from STAGES` replaces the stages upstream of the cut by the recording; `replay
// --check` compares what the cut emits again with what was recorded; bad files and bad cuts are clear
// errors (exit 1).
#include "test_support.hpp"

#include "mcap.hpp"
#include "recorder.hpp"
#include "replay.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <thread>
#include <tuple>

#include <sys/wait.h>
#include <unistd.h>

using namespace sgflow;
using sgflow::test::Collector;

namespace {

const std::filesystem::path kTmp = sgflow::test::temp_dir("replay");

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void spit(const std::filesystem::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

struct Cli {
  int code = -1;
  std::string out, err;
};

Cli sgflow_cli(const std::string& args) {
  static int n = 0;
  const auto out = kTmp / ("out" + std::to_string(++n));
  const auto err = kTmp / ("err" + std::to_string(n));
  const std::string command = "cd '" + kTmp.string() + "' && '" SGFLOW_BINARY "' " + args + " >'" + out.string() + "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(command.c_str());
  return Cli{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

// n --> x --> c (collects under `key`)
std::string chain(const std::string& key, const std::string& counter = "count: 120, episode: 7") {
  return "name: replay_test\nstages:\n"
         "  n: {type: core.counter, params: {" + counter + "}}\n"
         "  x: {type: core.affine, params: {scale: 3, offset: 1}, inputs: {in: n.out}}\n"
         "  c: {type: test.collect, params: {key: " + key + "}, inputs: {in: x.out}}\n";
}

std::filesystem::path record_chain(const std::string& name, const std::string& counter = "count: 120, episode: 7") {
  const auto path = kTmp / (name + ".mcap");
  auto p = Pipeline::from_string(chain(name + "_live", counter), "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.record_path = path.string();
  const RunResult r = p->run(o);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  return path;
}

void expect_same_packets(const std::vector<Packet>& a, const std::vector<Packet>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].header.sequence, b[i].header.sequence) << i;
    EXPECT_EQ(a[i].header.stamp_ns, b[i].header.stamp_ns) << i;
    EXPECT_EQ(a[i].header.episode, b[i].header.episode) << i;
    EXPECT_EQ(a[i].header.origin, b[i].header.origin) << i;
    EXPECT_EQ(a[i].as<msg::Int>()->value, b[i].as<msg::Int>()->value) << i;
  }
}

// What the sgflow command installs from its generated table; here the one type these tests replay
// into ports of type "any".
const TypeInfo* int_only(std::string_view name) { return name == "sgflow.msg.Int" ? &type_info<msg::Int>() : nullptr; }

}  // namespace

TEST(CoreReplay, EmitsTheRecordedMessagesWithTheirHeaders) {
  Collector::instance().clear();
  detail::set_message_type_lookup(&int_only);
  const auto path = record_chain("headers");
  const std::string graph = "stages:\n"
                            "  r: {type: core.replay, params: {path: '" + path.string() + "', channels: [x.out, counted=n.out], rate: max}}\n"
                            "  c: {type: test.collect, params: {key: headers_x}, inputs: {in: r.x_out}}\n"
                            "  d: {type: test.collect, params: {key: headers_n}, inputs: {in: r.counted}}\n";
  auto p = Pipeline::from_string(graph, "<test>", test::test_registry());
  const RunResult r = p->run(test::options_with(3));
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  const auto live = Collector::instance().get("headers_live");
  ASSERT_EQ(live.size(), 120u);
  expect_same_packets(live, Collector::instance().get("headers_x"));
  const auto counted = Collector::instance().get("headers_n");
  ASSERT_EQ(counted.size(), 120u);
  for (std::size_t i = 0; i < counted.size(); ++i) {
    EXPECT_EQ(counted[i].as<msg::Int>()->value, static_cast<std::int64_t>(i));
    EXPECT_EQ(counted[i].header.episode, 7u);
    EXPECT_EQ(counted[i].header.origin, 0u) << "origin: n, stage 0 of the recorded graph";
    EXPECT_EQ(counted[i].header.stamp_ns, live[i].header.stamp_ns) << "x takes n's stamp";
  }
  EXPECT_EQ(r.stage("r")->counters.at("replayed"), 240);
}

TEST(CoreReplay, WindowLoopAndRate) {
  Collector::instance().clear();
  detail::set_message_type_lookup(&int_only);
  // 40 messages at 400 Hz: about 0.1 s of log time.
  const auto path = record_chain("paced", "count: 40, rate_hz: 400");
  const auto live = Collector::instance().get("paced_live");
  ASSERT_EQ(live.size(), 40u);
  const double span = static_cast<double>(live.back().header.stamp_ns - live.front().header.stamp_ns) * 1e-9;
  auto replay = [&](const std::string& key, const std::string& params, RunOptions o = test::options_with(2)) {
    const std::string graph = "stages:\n  r: {type: core.replay, params: {path: '" + path.string() + "', channels: [in=x.out], " + params +
                              "}}\n  c: {type: test.collect, params: {key: " + key + "}, inputs: {in: r.in}}\n";
    auto p = Pipeline::from_string(graph, "<test>", test::test_registry());
    const auto t0 = std::chrono::steady_clock::now();
    const RunResult r = p->run(o);
    EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  const double recorded = replay("paced_recorded", "rate: recorded");
  EXPECT_GE(recorded, 0.8 * span) << "rate: recorded keeps the recorded gaps";
  expect_same_packets(live, Collector::instance().get("paced_recorded"));
  const double quarter = replay("paced_quarter", "rate: 0.25");
  EXPECT_GE(quarter, 3.2 * span) << "rate 0.25: four times the recorded pace's time";
  // The window: log time 40% .. 60% of the way through (the first message is at 0).
  const double first = static_cast<double>(live.front().header.stamp_ns) * 1e-9;
  replay("paced_window", "rate: max, start: " + std::to_string(0.4 * span) + ", end: " + std::to_string(0.6 * span));
  const auto window = Collector::instance().get("paced_window");
  ASSERT_FALSE(window.empty());
  std::size_t expected = 0;
  for (const auto& m : live) {
    const double t = static_cast<double>(m.header.stamp_ns) * 1e-9 - first;
    if (t >= 0.4 * span - 1e-6 && t <= 0.6 * span + 1e-6) ++expected;
  }
  EXPECT_NEAR(static_cast<double>(window.size()), static_cast<double>(expected), 1.0);
  EXPECT_LT(window.size(), 30u);
  for (const auto& m : window) EXPECT_GE(static_cast<double>(m.header.stamp_ns) * 1e-9 - first, 0.4 * span - 1e-3);

  // loop: runs until stopped; pass k shifts sequences by k * 40 and stamps by k * (stamp span + 1 ns).
  const std::string graph = "stages:\n  r: {type: core.replay, params: {path: '" + path.string() +
                            "', channels: [in=x.out], rate: max, loop: true}}\n  c: {type: test.collect, params: {key: paced_loop}, inputs: {in: r.in}}\n";
  auto p = Pipeline::from_string(graph, "<test>", test::test_registry());
  std::thread stopper([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);  // a broken loop fails, not hangs
    while (Collector::instance().get("paced_loop").size() < 130 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    p->request_stop();
  });
  const RunResult r = p->run(test::options_with(2));
  stopper.join();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kInterrupted) << r.error;
  const auto looped = Collector::instance().get("paced_loop");
  ASSERT_GE(looped.size(), 130u);
  const std::int64_t stamp_span = live.back().header.stamp_ns - live.front().header.stamp_ns + 1;
  for (std::size_t i = 0; i < 120; ++i) {
    const std::size_t k = i / 40;
    EXPECT_EQ(looped[i].header.sequence, live[i % 40].header.sequence + 40 * k) << i;
    EXPECT_EQ(looped[i].header.stamp_ns, live[i % 40].header.stamp_ns + static_cast<std::int64_t>(k) * stamp_span) << i;
    EXPECT_EQ(looped[i].as<msg::Int>()->value, live[i % 40].as<msg::Int>()->value) << i;
  }
}

TEST(RunReplay, TheCutRunsOnTheRecordedMessages) {
  Collector::instance().clear();
  const auto path = record_chain("cut");
  for (const std::vector<std::string>& from : {std::vector<std::string>{"x"}, std::vector<std::string>{}}) {
    Collector::instance().clear();
    auto p = Pipeline::from_string(chain("cut_replayed"), "<test>", test::test_registry());
    RunOptions o = test::options_with(3);
    o.replay_path = path.string();
    o.replay_from = from;
    const RunResult r = p->run(o);
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    EXPECT_EQ(r.stage("n"), nullptr) << "n is upstream of the cut: not run";
    ASSERT_NE(r.stage("x"), nullptr);
    EXPECT_EQ(r.stage("x")->messages_in, 120u);
    ASSERT_NE(r.stage("replay"), nullptr);
    EXPECT_EQ(r.stage("replay")->type, "core.replay");
    const auto got = Collector::instance().get("cut_replayed");
    ASSERT_EQ(got.size(), 120u);
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].as<msg::Int>()->value, 3 * static_cast<std::int64_t>(i) + 1);
      EXPECT_EQ(got[i].header.sequence, i);
      EXPECT_EQ(got[i].header.episode, 7u);
    }
  }
  // The command line: an unknown stage, a cut the recording does not cover.
  std::ofstream(kTmp / "chain.yaml") << "stages:\n  n: {type: core.counter, params: {count: 50}}\n"
                                        "  x: {type: core.affine, params: {scale: 2}, inputs: {in: n.out}}\n"
                                        "  w: {type: core.jsonl_writer, params: {path: chain.jsonl}, inputs: {in: x.out}}\n";
  ASSERT_EQ(sgflow_cli("run chain.yaml -q --no-stats --record only_x.mcap --record-edges x.out").code, 0);
  Cli c = sgflow_cli("run chain.yaml -q --no-stats --replay only_x.mcap --from x");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("edge 'n.out -> x.in' enters the replayed stages and only_x.mcap did not record 'n.out'"), std::string::npos) << c.err;
  c = sgflow_cli("run chain.yaml -q --no-stats --replay only_x.mcap --from y");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("--from: the graph has no stage 'y'"), std::string::npos) << c.err;
  c = sgflow_cli("run chain.yaml -q --no-stats --replay only_x.mcap --from w");
  EXPECT_EQ(c.code, 0) << c.err;
  const std::string lines = slurp(kTmp / "chain.jsonl");
  EXPECT_EQ(std::count(lines.begin(), lines.end(), '\n'), 50);
}

TEST(RunReplay, AJoinFedByTwoReplayedEdgesPairsThemAsLive) {
  // n feeds a and b, which feed s (sync: all), which feeds c: the replay carries a.out and b.out interleaved in one file; a join
  // holds a's message while it waits for b's, so the replayed edges into it must not be one deep.
  const std::string graph = "name: join_test\nstages:\n"
                            "  n: {type: core.counter, params: {count: 60, episode: 3}}\n"
                            "  a: {type: core.affine, params: {scale: 2}, inputs: {in: n.out}}\n"
                            "  b: {type: core.affine, params: {offset: 1000}, inputs: {in: n.out}}\n"
                            "  s: {type: core.sum, inputs: {a: a.out, b: b.out}}\n"
                            "  c: {type: test.collect, params: {key: KEY}, inputs: {in: s.out}}\n";
  auto with_key = [&](const std::string& key) { return std::string(graph).replace(graph.find("KEY"), 3, key); };
  Collector::instance().clear();
  const auto path = kTmp / "join.mcap";
  {
    auto p = Pipeline::from_string(with_key("join_live"), "<test>", test::test_registry());
    RunOptions o = test::options_with(2);
    o.record_path = path.string();
    const RunResult r = p->run(o);
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  }
  auto p = Pipeline::from_string(with_key("join_replayed"), "<test>", test::test_registry());
  RunOptions o = test::options_with(2);
  o.replay_path = path.string();
  o.replay_from = {"s"};
  const RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  ASSERT_NE(r.stage("replay"), nullptr);
  EXPECT_EQ(r.stage("replay")->counters.at("replayed"), 120);
  expect_same_packets(Collector::instance().get("join_live"), Collector::instance().get("join_replayed"));
  EXPECT_EQ(Collector::instance().get("join_replayed").size(), 60u);
}

TEST(RunReplay, AFeedbackEdgeAcrossTheCutIsRefusedUnlessRecorded) {
  // p sends, x answers on a feedback edge: a cut at x leaves p's acknowledgements nowhere to go.
  std::ofstream(kTmp / "loop.yaml") << "stages:\n  p: {type: core.ping, params: {count: 20, bytes: 8}, inputs: {echo: {from: x.out, feedback: true}}}\n"
                                       "  x: {type: core.tee, inputs: {in: p.out}}\n";
  const Cli plugins = sgflow_cli("plugins core.ping");
  ASSERT_EQ(plugins.code, 0) << plugins.err;
  Cli c = sgflow_cli("run loop.yaml -q --no-stats --record ping_only.mcap --record-edges p.out");
  ASSERT_EQ(c.code, 0) << c.err;
  c = sgflow_cli("run loop.yaml -q --no-stats --replay ping_only.mcap --from x");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("the feedback edge 'x.out -> p.echo' crosses the cut"), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("did not record it"), std::string::npos) << c.err;
  c = sgflow_cli("run loop.yaml -q --no-stats --record both.mcap");
  ASSERT_EQ(c.code, 0) << c.err;
  c = sgflow_cli("run loop.yaml -q --no-stats --replay both.mcap --from x");
  EXPECT_EQ(c.code, 0) << c.err;
  // One message in flight on each replayed edge (and p.out message k waits for x's k-th answer, the
  // recorded x.out): x never has more than one message queued, as live.
  auto p = Pipeline::from_file((kTmp / "loop.yaml").string(), test::test_registry());
  RunOptions o = test::options_with(2);
  o.replay_path = (kTmp / "both.mcap").string();
  o.replay_from = {"x"};
  const RunResult r = p->run(o);
  ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(r.stage("x")->messages_in, 30u);
  EXPECT_EQ(r.stage("x")->queue_high_water, 1u);
  // ... and then the check can compare what x sends back with what it sent live.
  c = sgflow_cli("replay --check both.mcap loop.yaml --from x --deterministic");
  EXPECT_EQ(c.code, 0) << c.out << c.err;
  EXPECT_NE(c.out.find("same  x.out"), std::string::npos) << c.out;
}

TEST(ReplayFiles, BadFilesAreClearErrorsNamingTheOffsetOrChannel) {
  std::ofstream(kTmp / "bad.yaml") << "stages:\n  n: {type: core.counter, params: {count: 200}}\n"
                                      "  x: {type: core.affine, params: {scale: 2}, inputs: {in: n.out}}\n"
                                      "  w: {type: core.jsonl_writer, params: {path: bad.jsonl}, inputs: {in: x.out}}\n";
  ASSERT_EQ(sgflow_cli("run bad.yaml -q --no-stats --record plain.mcap --record-compression none --record-chunk-bytes 600").code, 0);
  const std::string bytes = slurp(kTmp / "plain.mcap");
  auto replay = [&](const std::string& file) { return sgflow_cli("run bad.yaml -q --no-stats --replay " + file + " --from x"); };
  ASSERT_EQ(replay("plain.mcap").code, 0);
  // Truncated: the offset where it ends.
  spit(kTmp / "truncated.mcap", std::string_view(bytes).substr(0, bytes.size() / 2));
  Cli c = replay("truncated.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("truncated.mcap: the recording is truncated ("), std::string::npos) << c.err;
  EXPECT_NE(c.err.find("at byte "), std::string::npos) << c.err;
  // A flipped byte in the first chunk: its CRC, at the chunk's offset.
  std::size_t chunk = 8;
  while (chunk < bytes.size() && bytes[chunk] != 0x06) {
    std::uint64_t len = 0;
    std::memcpy(&len, bytes.data() + chunk + 1, 8);
    chunk += 9 + len;
  }
  ASSERT_LT(chunk, bytes.size());
  std::uint64_t chunk_len = 0;
  std::memcpy(&chunk_len, bytes.data() + chunk + 1, 8);
  std::string corrupt = bytes;
  corrupt[chunk + 9 + chunk_len - 3] ^= 0x20;
  spit(kTmp / "crc.mcap", corrupt);
  c = replay("crc.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("the chunk at byte " + std::to_string(chunk) + ": CRC-32 of its records is"), std::string::npos) << c.err;
  // Channels that are not this build's: schema encoding, IDL hash, type.
  auto write = [](const std::filesystem::path& path, const std::string& encoding, const std::string& type, const std::string& hash) {
    detail::McapWriter w;
    w.open(path.string(), "sgflow", "test", detail::McapWriter::Compression::kNone, 1 << 20);
    const auto s = w.add_schema("sgflow::edge::msg", encoding, "struct X {};");
    const auto ch = w.add_channel(s, "n.out", "cdr", {{"sgflow.type", type}, {"sgflow.idl_hash", hash}});
    std::vector<char> buffer;
    const Packet packet = type == "sgflow.msg.Real" ? make_packet(msg::Real{1.5}) : make_packet(msg::Int{3});
    const std::size_t size = detail::serialize_recorded(packet, 0, buffer);
    w.add_message(ch, 0, 1, 1, buffer.data(), size);
    w.close();
  };
  const std::string int_hash = detail::hex64(type_info<msg::Int>().hash);
  write(kTmp / "encoding.mcap", "ros2msg", "sgflow.msg.Int", int_hash);
  c = replay("encoding.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("channel 'n.out' (id 1): unknown schema encoding 'ros2msg' (sgflow reads omgidl)"), std::string::npos) << c.err;
  write(kTmp / "hash.mcap", "omgidl", "sgflow.msg.Int", "0123456789abcdef");
  c = replay("hash.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("channel 'n.out' (id 1): IDL hash 0123456789abcdef of sgflow.msg.Int differs from this build's " + int_hash),
            std::string::npos)
      << c.err;
  write(kTmp / "real.mcap", "omgidl", "sgflow.msg.Real", detail::hex64(type_info<msg::Real>().hash));
  c = replay("real.mcap");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("channel 'n.out' (id 1) carries sgflow.msg.Real but is mapped to edge 'n.out -> x.in', which carries sgflow.msg.Int"),
            std::string::npos)
      << c.err;
  // core.replay in a graph file: the same checks when the graph is loaded, naming the stage and port.
  std::ofstream(kTmp / "replay_real.yaml") << "stages:\n  r: {type: core.replay, params: {path: real.mcap, channels: [v=n.out]}}\n"
                                              "  x: {type: core.affine, inputs: {in: r.v}}\n";
  c = sgflow_cli("validate replay_real.yaml");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("stage 'x': input 'in' expects sgflow.msg.Int but core.replay stage 'r' maps its port 'v' to a recorded channel n.out"),
            std::string::npos)
      << c.err;
  EXPECT_NE(c.err.find("that carries sgflow.msg.Real"), std::string::npos) << c.err;
  std::ofstream(kTmp / "replay_hash.yaml") << "stages:\n  r: {type: core.replay, params: {path: hash.mcap, channels: [v=n.out]}}\n"
                                              "  x: {type: core.affine, inputs: {in: r.v}}\n";
  c = sgflow_cli("run replay_hash.yaml -q");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("stage 'r' (core.replay): channel 'n.out' (id 1): IDL hash 0123456789abcdef"), std::string::npos) << c.err;
  std::ofstream(kTmp / "replay_missing.yaml") << "stages:\n  r: {type: core.replay, params: {path: plain.mcap, channels: [v=q.out]}}\n"
                                                 "  x: {type: core.affine, inputs: {in: r.v}}\n";
  c = sgflow_cli("run replay_missing.yaml -q");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("has no channel 'q.out' (its channels: n.out, x.out)"), std::string::npos) << c.err;
  std::ofstream(kTmp / "replay_cut.yaml") << "stages:\n  r: {type: core.replay, params: {path: truncated.mcap, channels: [v=n.out]}}\n"
                                             "  x: {type: core.affine, inputs: {in: r.v}}\n";
  c = sgflow_cli("run replay_cut.yaml -q");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.err.find("the recording is truncated"), std::string::npos) << c.err;
  // Every truncation is an error, never a crash.
  for (std::size_t at = 0; at < bytes.size(); at += bytes.size() / 23 + 1) {
    spit(kTmp / "prefix.mcap", std::string_view(bytes).substr(0, at));
    EXPECT_EQ(replay("prefix.mcap").code, 1) << at;
  }
}

TEST(ReplayCheck, PassesOnItsOwnRecordingAndNamesTheFirstDifference) {
  std::ofstream(kTmp / "check.yaml") << "stages:\n  n: {type: core.counter, params: {count: 60, episode: 2}}\n"
                                        "  x: {type: core.affine, params: {scale: 3, offset: 1}, inputs: {in: n.out}}\n"
                                        "  y: {type: core.affine, params: {scale: 1, offset: 0}, inputs: {in: x.out}}\n"
                                        "  w: {type: core.jsonl_writer, params: {path: check.jsonl}, inputs: {in: y.out}}\n";
  ASSERT_EQ(sgflow_cli("run check.yaml -q --no-stats --deterministic --record check.mcap --record-compression none").code, 0);
  Cli c = sgflow_cli("replay --check check.mcap check.yaml --from x --deterministic");
  EXPECT_EQ(c.code, 0) << c.out << c.err;
  EXPECT_NE(c.out.find("same  x.out"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("same  y.out"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("not compared (upstream of the cut): n.out"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("replay --check: 2 edges, 120 messages: identical to check.mcap (byte for byte)"), std::string::npos) << c.out;
  c = sgflow_cli("replay --check check.mcap check.yaml -j 4");  // default cut: every consumer of a recorded edge
  EXPECT_EQ(c.code, 0) << c.out << c.err;
  // A changed stage: the first message that differs, by edge, sequence and field.
  c = sgflow_cli("replay --check check.mcap check.yaml --from x --deterministic --set x.scale=4");
  EXPECT_EQ(c.code, 1) << c.out << c.err;
  EXPECT_NE(c.out.find("DIFF  edge x.out, message 1 (sequence 1): field value: recorded 4, replayed 5 (first differing payload byte 0"),
            std::string::npos)
      << c.out;
  EXPECT_NE(c.out.find("replay --check: 2 of 2 edges differ"), std::string::npos) << c.out;
  c = sgflow_cli("replay --check check.mcap check.yaml --from x --set x.scale=4");
  EXPECT_EQ(c.code, 1) << c.out << c.err;
  EXPECT_NE(c.out.find("DIFF  edge x.out, message 1 (sequence 1): field value: recorded 4, replayed 5"), std::string::npos) << c.out;
  // A recording altered after the fact: one stamp of y.out. Byte for byte, the header field is named.
  const std::string bytes = slurp(kTmp / "check.mcap");
  std::vector<std::tuple<std::uint16_t, std::uint32_t, std::uint64_t, std::string>> messages;
  std::map<std::uint16_t, detail::McapChannelInfo> channels;
  std::map<std::uint16_t, detail::McapSchemaInfo> schemas;
  detail::scan_mcap(
      (kTmp / "check.mcap").string(),
      [&](const detail::McapChannelInfo& ch, const detail::McapSchemaInfo* s) {
        channels[ch.id] = ch;
        schemas[s->id] = *s;
      },
      [&](const detail::McapMessageView& m) {
        messages.emplace_back(m.channel->id, m.sequence, m.log_time, std::string(m.data));
        return true;
      });
  detail::McapWriter w;
  w.open((kTmp / "altered.mcap").string(), "sgflow", "test", detail::McapWriter::Compression::kZstd, 1 << 20);
  for (const auto& [id, s] : schemas) w.add_schema(s.name, s.encoding, s.data);
  for (const auto& [id, ch] : channels) w.add_channel(ch.schema_id, ch.topic, ch.message_encoding, ch.metadata);
  int seen = 0;
  for (auto& [id, seq, t, data] : messages) {
    if (channels.at(id).topic == "y.out" && seen++ == 7) data[4 + 16] ^= 0x01;  // the stamp: after edge sequence and sequence
    w.add_message(id, seq, t, t, data.data(), data.size());
  }
  w.close();
  c = sgflow_cli("replay --check altered.mcap check.yaml --from x --deterministic");
  EXPECT_EQ(c.code, 1) << c.out << c.err;
  EXPECT_NE(c.out.find("same  x.out"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("DIFF  edge y.out, message 7 (sequence 7): header.stamp_ns: recorded "), std::string::npos) << c.out;
  // ... matched by value, the stamp is not compared.
  c = sgflow_cli("replay --check altered.mcap check.yaml --from x");
  EXPECT_EQ(c.code, 0) << c.out << c.err;
  // A cut below every recorded edge: nothing to compare is a failure, not a pass.
  ASSERT_EQ(sgflow_cli("run check.yaml -q --no-stats --record x_only.mcap --record-edges x.out").code, 0);
  c = sgflow_cli("replay --check x_only.mcap check.yaml");
  EXPECT_EQ(c.code, 1) << c.out << c.err;
  EXPECT_NE(c.err.find("recorded no edge downstream of the cut: nothing to compare"), std::string::npos) << c.err;
}

namespace {

struct Stamped {
  std::uint64_t sequence;
  std::int64_t stamp_ns;
  std::int64_t value;
};

// A recording of channel n.out (sgflow.msg.Int) with exactly these headers, log time as the recorder
// sets it (the stamp, 0 for a negative one).
std::filesystem::path write_ints(const std::string& name, const std::vector<Stamped>& messages) {
  const auto path = kTmp / (name + ".mcap");
  detail::McapWriter w;
  w.open(path.string(), "sgflow", "test", detail::McapWriter::Compression::kNone, 1 << 20);
  const auto s = w.add_schema("sgflow::edge::msg_Int", "omgidl", "struct X {};");
  const auto ch = w.add_channel(s, "n.out", "cdr", {{"sgflow.type", "sgflow.msg.Int"}, {"sgflow.idl_hash", detail::hex64(type_info<msg::Int>().hash)}});
  std::vector<char> buffer;
  for (std::size_t i = 0; i < messages.size(); ++i) {
    Header h;
    h.sequence = messages[i].sequence;
    h.stamp_ns = messages[i].stamp_ns;
    h.episode = 3;
    const std::size_t size = detail::serialize_recorded(make_packet(msg::Int{messages[i].value}, h), i, buffer);
    const auto log_time = static_cast<std::uint64_t>(std::max<std::int64_t>(h.stamp_ns, 0));
    w.add_message(ch, static_cast<std::uint32_t>(h.sequence), log_time, log_time, buffer.data(), size);
  }
  w.close();
  return path;
}

// Runs `r: core.replay` of `path` (channel n.out as port in) into `c: test.collect` under `key`; a run
// that is still going once more than `stop_after` messages arrived (or after 30 s) is stopped.
RunResult replay_into(const std::filesystem::path& path, const std::string& key, const std::string& params, std::size_t stop_after,
                      RunOptions options = test::options_with(2)) {
  const std::string graph = "stages:\n  r: {type: core.replay, params: {path: '" + path.string() + "', channels: [in=n.out], " + params +
                            "}}\n  c: {type: test.collect, params: {key: " + key + "}, inputs: {in: r.in}}\n";
  auto p = Pipeline::from_string(graph, "<test>", test::test_registry());
  std::atomic<bool> done{false};
  std::thread stopper([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!done.load() && Collector::instance().get(key).size() <= stop_after && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!done.load()) p->request_stop();
  });
  RunResult r = p->run(options);
  done.store(true);
  stopper.join();
  return r;
}

}  // namespace

TEST(CoreReplay, ExtremeStampsReplayExactlyAndALoopThatWouldOverflowThemFails) {
  Collector::instance().clear();
  detail::set_message_type_lookup(&int_only);
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min(), kMax = std::numeric_limits<std::int64_t>::max();
  const auto wide = write_ints("extreme_wide", {{0, kMin, 10}, {1, 0, 11}, {2, kMax, 12}});
  // Played once, every header exactly as recorded (also at a factor of the recorded pace: a gap of
  // 2^63 ns, slept under --deterministic as no time).
  RunOptions deterministic = test::options_with(1);
  deterministic.deterministic = true;
  for (const std::string rate : {"max", "0.5"}) {
    const std::string key = "extreme_once_" + std::string(rate == "max" ? "max" : "half");
    const RunResult r = replay_into(wide, key, "rate: " + rate, 3, deterministic);
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    const auto got = Collector::instance().get(key);
    ASSERT_EQ(got.size(), 3u);
    EXPECT_EQ(got[0].header.stamp_ns, kMin);
    EXPECT_EQ(got[1].header.stamp_ns, 0);
    EXPECT_EQ(got[2].header.stamp_ns, kMax);
    for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(got[i].header.sequence, i);
  }
  // loop: pass k adds k x (stamp span) to every stamp. From INT64_MIN to INT64_MAX the span is 2^64 ns:
  // no second pass can be stamped, so the first pass plays and the run fails, saying why.
  RunResult r = replay_into(wide, "extreme_loop_wide", "rate: max, loop: true", 3);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed) << r.error;
  EXPECT_NE(r.error.find("stage 'r' (core.replay) at firing 3: loop: pass 1 would take the header stamps past INT64_MAX (recorded stamps " +
                         std::to_string(kMin) + " to " + std::to_string(kMax) + ", 2^64 ns a pass)"),
            std::string::npos)
      << r.error;
  // (What the failed run still had queued is abandoned: the collector holds at most the first pass.)
  EXPECT_LE(Collector::instance().get("extreme_loop_wide").size(), 3u);
  // Near INT64_MAX a narrow span (21 ns) leaves no room for a second pass either.
  const auto near = write_ints("extreme_near", {{5, kMax - 20, 1}, {6, kMax - 10, 2}, {7, kMax, 3}});
  r = replay_into(near, "extreme_loop_near", "rate: max, loop: true", 3);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed) << r.error;
  EXPECT_NE(r.error.find("loop: pass 1 would take the header stamps past INT64_MAX (recorded stamps " + std::to_string(kMax - 20) + " to " +
                         std::to_string(kMax) + ", 21 ns a pass)"),
            std::string::npos)
      << r.error;
  EXPECT_LE(Collector::instance().get("extreme_loop_near").size(), 3u);
  // ... and sequences near UINT64_MAX the same: they would wrap around instead of increasing.
  constexpr std::uint64_t kSeqMax = std::numeric_limits<std::uint64_t>::max();
  const auto sequences = write_ints("extreme_sequences", {{kSeqMax - 1, 100, 1}, {kSeqMax, 200, 2}});
  r = replay_into(sequences, "extreme_loop_sequences", "rate: max, loop: true", 2);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed) << r.error;
  EXPECT_NE(r.error.find("loop: pass 1 would take the header sequences past UINT64_MAX"), std::string::npos) << r.error;
  EXPECT_LE(Collector::instance().get("extreme_loop_sequences").size(), 2u);
  // A span that fits loops as before: pass k adds k x 21 ns.
  const auto fits = write_ints("extreme_fits", {{5, kMax - 100, 1}, {6, kMax - 90, 2}, {7, kMax - 80, 3}});
  r = replay_into(fits, "extreme_loop_fits", "rate: max, loop: true", 100);
  const auto looped = Collector::instance().get("extreme_loop_fits");
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed) << r.error;  // pass 4 would be past INT64_MAX - 80 + 4 x 21
  EXPECT_NE(r.error.find("loop: pass 4 would take"), std::string::npos) << r.error;
  EXPECT_LE(looped.size(), 12u);
  for (std::size_t i = 0; i < looped.size(); ++i) {
    EXPECT_EQ(looped[i].header.stamp_ns, kMax - 100 + static_cast<std::int64_t>(i % 3) * 10 + static_cast<std::int64_t>(i / 3) * 21) << i;
    EXPECT_EQ(looped[i].header.sequence, 5 + i % 3 + (i / 3) * 3) << i;
  }
}

TEST(CoreReplay, TheWindowIsMeasuredFromAFirstStampOf0) {
  Collector::instance().clear();
  detail::set_message_type_lookup(&int_only);
  // Stamps 0, 10 ms, ..., 390 ms: the window's origin is the first message, at log time 0.
  std::vector<Stamped> messages;
  for (std::int64_t i = 0; i < 40; ++i) messages.push_back({static_cast<std::uint64_t>(i), i * 10'000'000, i});
  const auto path = write_ints("window_zero", messages);
  auto values = [](const std::string& key) { return Collector::instance().ints(key); };
  auto window = [&](const std::string& key, const std::string& params) {
    const RunResult r = replay_into(path, key, "rate: max, " + params, 40);
    EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    return values(key);
  };
  std::vector<std::int64_t> expected = {0, 1, 2, 3, 4, 5};
  EXPECT_EQ(window("window_zero_head", "start: 0, end: 0.05"), expected) << "the message at stamp 0 is in the window";
  expected = {0};
  EXPECT_EQ(window("window_zero_first", "start: 0, end: 0"), expected) << "end: 0 is the first message's instant, not 'unset'";
  expected = {10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20};
  EXPECT_EQ(window("window_zero_middle", "start: 0.1, end: 0.2"), expected);
  expected = {35, 36, 37, 38, 39};
  EXPECT_EQ(window("window_zero_tail", "start: 0.35"), expected);
  EXPECT_EQ(window("window_zero_all", "start: 0, end: 1e12").size(), 40u) << "an end past INT64_MAX ns: to the end";
  EXPECT_TRUE(window("window_zero_none", "start: 1e12").empty()) << "a start past INT64_MAX ns: nothing";
  // Log times near the top of the range: the bounds saturate instead of wrapping around.
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  const auto top = write_ints("window_top", {{0, kMax - 2'000'000'000, 1}, {1, kMax - 1'000'000'000, 2}, {2, kMax, 3}});
  const RunResult r = replay_into(top, "window_top", "rate: max, start: 0.5, end: 1e12", 3);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  expected = {2, 3};
  EXPECT_EQ(values("window_top"), expected);
}

TEST(CoreReplay, WindowsAndThePaceUseNegativeStampsAsRecorded) {
  // MCAP log times are unsigned, so the file logs a negative stamp at 0; the envelope keeps the stamp,
  // and the window and the recorded pace are measured on it: stamps -300 ms, -200 ms, ..., 90 ms.
  Collector::instance().clear();
  detail::set_message_type_lookup(&int_only);
  std::vector<Stamped> messages;
  for (std::int64_t i = 0; i < 40; ++i) messages.push_back({static_cast<std::uint64_t>(i), (i - 30) * 10'000'000, i});
  const auto path = write_ints("window_negative", messages);
  auto window = [&](const std::string& key, const std::string& params) {
    const RunResult r = replay_into(path, key, "rate: max, " + params, 40);
    EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    return Collector::instance().ints(key);
  };
  std::vector<std::int64_t> expected = {0, 1, 2, 3, 4, 5};
  EXPECT_EQ(window("window_negative_head", "start: 0, end: 0.05"), expected) << "from the first stamp (-300 ms), not from log time 0";
  expected = {10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20};
  EXPECT_EQ(window("window_negative_middle", "start: 0.1, end: 0.2"), expected) << "stamps -200 ms to -100 ms, all logged at 0";
  expected = {35, 36, 37, 38, 39};
  EXPECT_EQ(window("window_negative_tail", "start: 0.35"), expected);
  const auto got = Collector::instance().get("window_negative_middle");
  ASSERT_EQ(got.size(), 11u);
  EXPECT_EQ(got.front().header.stamp_ns, -200'000'000) << "the header keeps its negative stamp";
  // The recorded pace: 10 messages 10 ms apart among negative stamps take about 90 ms, not 0 (the log
  // times of all of them are 0).
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = replay_into(path, "window_negative_paced", "rate: recorded, start: 0, end: 0.09", 40);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
  EXPECT_EQ(Collector::instance().ints("window_negative_paced").size(), 10u);
  EXPECT_GE(ms, 80.0) << "the gaps between negative stamps are slept";
}

TEST(ReplayCheck, ADifferenceDeepInALargeArrayIsNamedByItsIndex) {
  // 100000-byte blobs through two tees: the JSON of a message summarises its bytes as {"size": 100000}
  // (what record cat prints), which must not hide a difference inside them from the check.
  std::ofstream(kTmp / "blobs.yaml") << "stages:\n  p: {type: core.payload, params: {count: 5, bytes: 100000}}\n"
                                        "  t: {type: core.tee, inputs: {in: p.out}}\n"
                                        "  u: {type: core.tee, inputs: {in: t.out}}\n"
                                        "  w: {type: core.jsonl_writer, params: {path: blobs.jsonl}, inputs: {in: u.out}}\n";
  ASSERT_EQ(sgflow_cli("run blobs.yaml -q --no-stats --deterministic --record blobs.mcap").code, 0);
  Cli c = sgflow_cli("replay --check blobs.mcap blobs.yaml --from t --deterministic");
  ASSERT_EQ(c.code, 0) << c.out << c.err;
  // The recording altered after the fact: byte 70000 of the blob of u.out's message 3.
  std::vector<std::tuple<std::uint16_t, std::uint32_t, std::uint64_t, std::string>> messages;
  std::map<std::uint16_t, detail::McapChannelInfo> channels;
  std::map<std::uint16_t, detail::McapSchemaInfo> schemas;
  detail::scan_mcap(
      (kTmp / "blobs.mcap").string(),
      [&](const detail::McapChannelInfo& ch, const detail::McapSchemaInfo* s) {
        channels[ch.id] = ch;
        schemas[s->id] = *s;
      },
      [&](const detail::McapMessageView& m) {
        messages.emplace_back(m.channel->id, m.sequence, m.log_time, std::string(m.data));
        return true;
      });
  detail::McapWriter w;
  w.open((kTmp / "blobs_altered.mcap").string(), "sgflow", "test", detail::McapWriter::Compression::kZstd, 1 << 20);
  for (const auto& [id, s] : schemas) w.add_schema(s.name, s.encoding, s.data);
  for (const auto& [id, ch] : channels) w.add_channel(ch.schema_id, ch.topic, ch.message_encoding, ch.metadata);
  int seen = 0;
  for (auto& [id, seq, t, data] : messages) {
    if (channels.at(id).topic == "u.out" && seen++ == 3) {
      ASSERT_EQ(data.size(), 4u + 40u + 4u + 100000u);  // encapsulation, envelope, the sequence's length, its bytes
      ASSERT_EQ(static_cast<unsigned char>(data[48 + 70000]), 0xA5u);  // core.payload's filler
      data[48 + 70000] = static_cast<char>(0xA6);
    }
    w.add_message(id, seq, t, t, data.data(), data.size());
  }
  w.close();
  const std::string expected = "DIFF  edge u.out, message 3 (sequence 3): field bytes[70000]: recorded 166, replayed 165";
  c = sgflow_cli("replay --check blobs_altered.mcap blobs.yaml --from t --deterministic");
  EXPECT_EQ(c.code, 1) << c.out << c.err;
  EXPECT_NE(c.out.find("same  t.out"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find(expected + " (first differing payload byte 70004 (message byte 70048))"), std::string::npos) << c.out;
  // Matched by value (no --deterministic) too: the value differs.
  c = sgflow_cli("replay --check blobs_altered.mcap blobs.yaml --from t");
  EXPECT_EQ(c.code, 1) << c.out << c.err;
  EXPECT_NE(c.out.find(expected), std::string::npos) << c.out;
  // record cat still summarises the blob.
  c = sgflow_cli("record cat blobs_altered.mcap --channel u.out --limit 1");
  EXPECT_EQ(c.code, 0) << c.err;
  EXPECT_NE(c.out.find("\"bytes\":{\"size\":100000}"), std::string::npos) << c.out;
}

TEST(ReplayCheck, SigintStopsALongCheckWithExit130) {
  // 300 messages through a stage that the check slows to 50 ms each: about 15 s, interrupted early.
  std::ofstream(kTmp / "slow.yaml") << "stages:\n  n: {type: core.counter, params: {count: 300}}\n"
                                       "  d: {type: core.delay, params: {sleep_us: 0}, inputs: {in: n.out}}\n"
                                       "  y: {type: core.affine, inputs: {in: d.out}}\n";
  ASSERT_EQ(sgflow_cli("run slow.yaml -q --no-stats --record slow.mcap").code, 0);
  const auto tmp = kTmp / "sigint-tmp";
  std::filesystem::create_directories(tmp);
  const auto out = kTmp / "sigint.out", err = kTmp / "sigint.err";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // As from a terminal: SIGINT delivered, its default action in place.
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    std::signal(SIGINT, SIG_DFL);
    ::setenv("TMPDIR", tmp.c_str(), 1);
    if (::chdir(kTmp.c_str()) != 0) ::_exit(97);
    if (!std::freopen(out.c_str(), "w", stdout) || !std::freopen(err.c_str(), "w", stderr)) ::_exit(98);
    ::execl(SGFLOW_BINARY, SGFLOW_BINARY, "replay", "--check", "slow.mcap", "slow.yaml", "--from", "d", "--set", "d.sleep_us=50000", "-q",
            static_cast<char*>(nullptr));
    ::_exit(99);
  }
  // The check's own recording appears once the replay runs: then SIGINT.
  const auto own = tmp / ("sgflow-replay-check-" + std::to_string(pid) + ".mcap");
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!std::filesystem::exists(own) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_TRUE(std::filesystem::exists(own));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGINT);
  int status = 0;
  pid_t done = 0;
  deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((done = ::waitpid(pid, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (done == 0) {  // hung: fail, not hang the test
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    FAIL() << "replay --check did not stop within 10 s of SIGINT";
  }
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << "; stderr: " << slurp(err);
  EXPECT_EQ(WEXITSTATUS(status), 130) << slurp(err);
  const std::string text = slurp(err);
  EXPECT_NE(text.find("SIGINT received"), std::string::npos) << text;
  EXPECT_NE(text.find("sgflow: replay --check interrupted: nothing compared"), std::string::npos) << text;
  EXPECT_EQ(slurp(out).find("same "), std::string::npos) << "an interrupted check compares nothing: " << slurp(out);
  EXPECT_FALSE(std::filesystem::exists(own)) << "the check's own recording is removed";
}
