// Split pipelines over Fast DDS, on shared memory (and loopback UDP where a test asks for it): the same
// results in 1, 2 and 3 processes, backpressure and lossy edges across the boundary, schema mismatches,
// peers that never come or die, corrupt samples and sequence gaps, and what the participants announce.
#include "../engine/test_support.hpp"
#include "dds_transport.hpp"

#include <gtest/gtest.h>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <csignal>
#include <fstream>
#include <future>
#include <random>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

using namespace sgflow;

namespace {

const std::filesystem::path kTmp = test::temp_dir("dds");

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string unique_run_id() {
  static std::mt19937_64 rng(std::random_device{}());
  return "t" + std::to_string(rng() % 1000000000ull);
}

// A domain of its own for each test, so concurrent test runs on one host never meet.
int unique_domain() {
  static std::mt19937 rng(std::random_device{}());
  return 100 + static_cast<int>(rng() % 133);
}

struct Proc {
  int code = -1;
  std::string err;
};

Proc sgflow_cli(const std::string& args) {
  static int n = 0;
  const auto err = kTmp / ("err" + std::to_string(++n));
  const std::string command = "cd '" + kTmp.string() + "' && timeout 60 '" SGFLOW_BINARY "' " + args + " 2>'" + err.string() + "' </dev/null >/dev/null";
  const int status = std::system(command.c_str());
  return Proc{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(err)};
}

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto p = kTmp / name;
  std::ofstream(p) << text;
  return p;
}

// The loop of x -> (3x + 1) mod 1000003 -> x - 7, plus a join by sequence, with the partitions given.
std::string loop_graph(const std::string& a, const std::string& b, const std::string& c, const std::string& out) {
  return "name: loop\nstages:\n"
         "  iterate: {type: core.iterate, partition: " + a + ", params: {start: 5, count: 60}, inputs: {feedback: {from: minus.out, feedback: true}}}\n"
         "  triple: {type: core.affine, partition: " + b + ", params: {scale: 3, offset: 1, modulo: 1000003}, inputs: {in: iterate.out}}\n"
         "  minus: {type: core.affine, partition: " + c + ", params: {offset: -7}, inputs: {in: triple.out}}\n"
         "  join: {type: core.sum, partition: " + a + ", sync: all, inputs: {a: iterate.out, b: triple.out}}\n"
         "  write: {type: core.jsonl_writer, partition: " + a + ", params: {path: " + out + "}, inputs: {in: join.out}}\n"
         "  write_loop: {type: core.jsonl_writer, partition: " + c + ", params: {path: " + out + ".loop}, inputs: {in: minus.out}}\n";
}

// Runs every partition of `yaml` in this process, one thread (and one DDS participant) each.
std::map<std::string, RunResult> run_partitions(const std::string& yaml, std::shared_ptr<PluginRegistry> registry = nullptr,
                                                std::map<std::string, std::shared_ptr<PluginRegistry>> per_partition = {}) {
  auto probe = Pipeline::from_string(yaml, "g.yaml", registry ? registry : test::test_registry());
  const std::string run_id = unique_run_id();
  const int domain = unique_domain();
  std::map<std::string, std::future<RunResult>> futures;
  for (const auto& partition : probe->partitions()) {
    auto r = per_partition.count(partition) ? per_partition[partition] : (registry ? registry : test::test_registry());
    futures[partition] = std::async(std::launch::async, [yaml, r, partition, run_id, domain] {
      auto p = Pipeline::from_string(yaml, "g.yaml", r);
      RunOptions o = test::options_with(2);
      o.partition = partition;
      o.run_id = run_id;
      o.dds_domain = domain;
      return p->run(o);
    });
  }
  std::map<std::string, RunResult> results;
  for (auto& [partition, f] : futures) results[partition] = f.get();
  return results;
}

}  // namespace

TEST(Dds, ALoopGivesTheSameOutputsInOneTwoAndThreeProcesses) {
  auto one = write_file("loop1.yaml", loop_graph("robot", "robot", "robot", "one.jsonl"));
  auto two = write_file("loop2.yaml", loop_graph("robot", "server", "robot", "two.jsonl"));
  auto three = write_file("loop3.yaml", loop_graph("robot", "server", "planner", "three.jsonl"));
  ASSERT_EQ(sgflow_cli("run " + one.string() + " --quiet").code, 0);
  auto r2 = sgflow_cli("run " + two.string() + " --all-partitions --quiet");
  ASSERT_EQ(r2.code, 0) << r2.err;
  auto r3 = sgflow_cli("run " + three.string() + " --all-partitions --quiet");
  ASSERT_EQ(r3.code, 0) << r3.err;
  const std::string reference = slurp(kTmp / "one.jsonl");
  EXPECT_EQ(std::count(reference.begin(), reference.end(), '\n'), 60);
  EXPECT_EQ(slurp(kTmp / "two.jsonl"), reference);
  EXPECT_EQ(slurp(kTmp / "three.jsonl"), reference);
  EXPECT_EQ(slurp(kTmp / "two.jsonl.loop"), slurp(kTmp / "one.jsonl.loop"));
  EXPECT_EQ(slurp(kTmp / "three.jsonl.loop"), slurp(kTmp / "one.jsonl.loop"));
}

TEST(Dds, ABlockEdgeIsLosslessUnderBackpressureAcrossProcesses) {
  test::Collector::instance().clear();
  auto results = run_partitions(R"(
stages:
  n: {type: core.counter, partition: a, params: {count: 3000}}
  slow: {type: core.delay, partition: b, params: {sleep_us: 20}, inputs: {in: {from: n.out, depth: 4}}}
  c: {type: test.collect, partition: b, params: {key: bp}, inputs: {in: slow.out}}
)");
  for (auto& [p, r] : results) ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << p << ": " << r.error;
  const auto v = test::Collector::instance().ints("bp");
  ASSERT_EQ(v.size(), 3000u);
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<std::int64_t>(i));
  // The reader proxy never ran ahead of the slow consumer by more than the edge's depth.
  EXPECT_LE(results["b"].stage("slow")->queue_high_water, 4u);
  test::Collector::instance().clear();
}

// A ping-pong: every message reaches an idle reader proxy. Each proxy passes its message on and then
// waits for the listener's wake-up, instead of firing once more to take nothing before the consumer
// runs (that empty firing came in every round trip: fired was about twice the messages).
TEST(Dds, AnIdleReaderProxyFiresOncePerMessageAndLosesNone) {
  auto results = run_partitions(R"(
stages:
  ping: {type: core.ping, partition: a, params: {count: 200, bytes: 64, warmup: 0}, inputs: {echo: {from: echo.out, feedback: true}}}
  echo: {type: core.tee, partition: b, inputs: {in: ping.out}}
)");
  for (auto& [p, r] : results) ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << p << ": " << r.error;
  EXPECT_EQ(results["a"].stage("ping")->messages_in, 200u);
  for (const auto& [partition, id] : {std::pair<std::string, std::string>{"b", "dds_reader[ping.out -> echo.in]"}, {"a", "dds_reader[echo.out -> ping.echo]"}}) {
    const StageStats* reader = results[partition].stage(id);
    ASSERT_NE(reader, nullptr) << id;
    EXPECT_EQ(reader->messages_out, 200u) << id;
    // One firing per message, one for the end of stream, and some where a wake-up that came during a
    // firing found nothing (a handful on a quiet machine; the old empty firing made it 402).
    EXPECT_LE(reader->fired, 250u) << id;
  }
}

TEST(Dds, ALatestEdgeDropsButDeliversTheNewest) {
  test::Collector::instance().clear();
  auto results = run_partitions(R"(
stages:
  n: {type: core.counter, partition: a, params: {count: 500}}
  slow: {type: core.delay, partition: b, params: {sleep_us: 300}, inputs: {in: {from: n.out, policy: latest}}}
  c: {type: test.collect, partition: b, params: {key: lossy}, inputs: {in: slow.out}}
)");
  for (auto& [p, r] : results) ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << p << ": " << r.error;
  const auto v = test::Collector::instance().ints("lossy");
  ASSERT_FALSE(v.empty());
  EXPECT_LT(v.size(), 500u);
  EXPECT_EQ(v.back(), 499);
  test::Collector::instance().clear();
}

TEST(Dds, ABestEffortEdgeDeliversInOrderAndEndsCleanly) {
  test::Collector::instance().clear();
  auto results = run_partitions(R"(
stages:
  n: {type: core.counter, partition: a, params: {count: 400}}
  slow: {type: core.delay, partition: b, params: {sleep_us: 100}, inputs: {in: {from: n.out, policy: drop_oldest, depth: 8, reliability: best_effort}}}
  c: {type: test.collect, partition: b, params: {key: be}, inputs: {in: slow.out}}
)");
  // The end of stream crossed (both sides completed) although nothing acknowledges a sample.
  for (auto& [p, r] : results) ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << p << ": " << r.error;
  const auto v = test::Collector::instance().ints("be");
  ASSERT_FALSE(v.empty());
  for (std::size_t i = 1; i < v.size(); ++i) ASSERT_LT(v[i - 1], v[i]) << "out of order or duplicated at " << i;
  test::Collector::instance().clear();
}

TEST(Dds, AMessageLargerThanItsEdgeAllowsIsDeliveredWithAWarning) {
  const auto out = kTmp / "big.jsonl";
  auto graph = write_file("big.yaml", "name: big\nstages:\n"
                                      "  p: {type: core.payload, partition: a, params: {count: 3, bytes: 4096}}\n"
                                      "  w: {type: core.jsonl_writer, partition: b, params: {path: " + out.string() +
                                          "}, inputs: {in: {from: p.out, max_message_bytes: 1024}}}\n");
  auto r = sgflow_cli("run " + graph.string() + " --all-partitions");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("edge 'p.out -> w.in': a message of 4"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("exceeds its max_message_bytes (1024)"), std::string::npos) << r.err;
  const std::string lines = slurp(out);
  EXPECT_EQ(std::count(lines.begin(), lines.end(), '\n'), 3);
}

TEST(Dds, DefaultParticipantsAnnounceSharedMemoryOnly) {
  test::Collector::instance().clear();
  auto results = run_partitions("stages:\n  n: {type: core.counter, partition: a, params: {count: 5}}\n"
                                "  c: {type: test.collect, partition: b, inputs: {in: n.out}}\n");
  for (auto& [p, r] : results) {
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    ASSERT_FALSE(r.peer_locators.empty()) << p;
    for (const auto& l : r.peer_locators) EXPECT_EQ(l.rfind("SHM:", 0), 0u) << p << " announced " << l;
  }
  test::Collector::instance().clear();
}

TEST(Dds, UdpIsConfinedToLoopbackByDefault) {
  test::Collector::instance().clear();
  auto results = run_partitions("dds: {transport: udp}\nstages:\n  n: {type: core.counter, partition: a, params: {count: 5}}\n"
                                "  c: {type: test.collect, partition: b, params: {key: udp}, inputs: {in: n.out}}\n");
  for (auto& [p, r] : results) {
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    ASSERT_FALSE(r.peer_locators.empty()) << p;
    for (const auto& l : r.peer_locators) {
      const bool loopback = l.find("[127.") != std::string::npos;
      const bool multicast = l.find("[239.") != std::string::npos;  // sent out of the loopback interface only
      EXPECT_TRUE(loopback || multicast) << p << " announced " << l;
    }
  }
  EXPECT_EQ(test::Collector::instance().size("udp"), 5u);
  test::Collector::instance().clear();
}

TEST(Dds, SigintDrainsASplitRunAcrossItsProcesses) {
  const auto g = write_file("forever_split.yaml",
                            "stages:\n  n: {type: core.counter, partition: robot, params: {count: 0, rate_hz: 500}}\n"
                            "  x: {type: core.affine, partition: server, params: {scale: 2}, inputs: {in: n.out}}\n"
                            "  w: {type: core.jsonl_writer, partition: robot, params: {path: forever_split.jsonl, flush_every: 1}, inputs: {in: x.out}}\n");
  const auto err = kTmp / "forever_split.err";
  const pid_t launcher = fork();
  ASSERT_GE(launcher, 0);
  if (launcher == 0) {
    if (chdir(kTmp.c_str()) != 0) _exit(99);
    if (!std::freopen(err.c_str(), "w", stderr)) _exit(99);
    execl(SGFLOW_BINARY, "sgflow", "run", g.c_str(), "--all-partitions", static_cast<char*>(nullptr));
    _exit(98);
  }
  for (int i = 0; i < 1000 && slurp(kTmp / "forever_split.jsonl").size() < 1000; ++i) usleep(10'000);
  ASSERT_EQ(kill(launcher, SIGINT), 0);
  const auto code = test::wait_for_exit(launcher, 20);
  ASSERT_TRUE(code.has_value()) << "the split run did not stop within 20 s of SIGINT: " << slurp(err);
  EXPECT_EQ(*code, 130) << slurp(err);
  const std::string text = slurp(err);
  EXPECT_NE(text.find("[robot] sgflow: interrupted; the graph drained and stopped"), std::string::npos) << text;
  // Drained across the boundary: every number the robot emitted came back doubled.
  const std::string lines = slurp(kTmp / "forever_split.jsonl");
  const auto count = static_cast<std::size_t>(std::count(lines.begin(), lines.end(), '\n'));
  ASSERT_GT(count, 0u);
  EXPECT_NE(lines.find("\"seq\":" + std::to_string(count - 1) + ","), std::string::npos);
  EXPECT_NE(text.find("[robot] interrupted in"), std::string::npos) << text;
  EXPECT_NE(text.find("[server] interrupted in"), std::string::npos) << text;
  EXPECT_NE(text.find("sgflow: interrupted: every partition drained and stopped"), std::string::npos) << text;
}

TEST(Dds, AFastDdsXmlProfileReplacesTheBuiltInSettings) {
  // A profile that keeps shared memory only, as a user would write one for a Discovery Server or TCP.
  const auto xml = write_file("shm_profile.xml", R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sgflow_test_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="sgflow">
      <rtps>
        <userTransports><transport_id>sgflow_test_shm</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
)");
  test::Collector::instance().clear();
  auto results = run_partitions("dds: {profile: " + xml.string() + "}\nstages:\n  n: {type: core.counter, partition: a, params: {count: 7}}\n"
                                "  c: {type: test.collect, partition: b, params: {key: xml}, inputs: {in: n.out}}\n");
  for (auto& [p, r] : results) {
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << p << ": " << r.error;
    for (const auto& l : r.peer_locators) EXPECT_EQ(l.rfind("SHM:", 0), 0u) << p << " announced " << l;
  }
  EXPECT_EQ(test::Collector::instance().size("xml"), 7u);
  test::Collector::instance().clear();
}

TEST(Dds, AMissingProfileFileIsAValidationError) {
  try {
    Pipeline::from_string("dds: {profile: /nonexistent/profile.xml}\nstages:\n  n: {type: core.counter}\n", "g.yaml", test::test_registry());
    FAIL() << "no error";
  } catch (const ValidationError& e) {
    EXPECT_NE(std::string(e.what()).find("g.yaml:1:16: dds: profile file '/nonexistent/profile.xml' not found"), std::string::npos) << e.what();
  }
}

namespace {
// A type named sgflow.msg.Int, built from "another schema": same name, different definition hash.
struct OtherInt {
  std::int64_t value = 0;
  std::int32_t extra = 0;
};
}  // namespace
template <>
struct sgflow::MessageTraits<OtherInt> {
  static constexpr std::string_view name = "sgflow.msg.Int";
  static constexpr std::uint64_t hash = 0x00000000deadbeefull;
  static std::size_t wire_size(const OtherInt&) { return 16; }
  static void wire_write(const OtherInt& m, eprosima::fastcdr::Cdr& cdr) { cdr << m.value << m.extra; }
  static void wire_read(OtherInt& m, eprosima::fastcdr::Cdr& cdr) { cdr >> m.value >> m.extra; }
};
namespace {
class OtherCounter : public Stage {
 public:
  static constexpr Output<OtherInt> kOut{"out"};
  static Contract contract() {
    Contract c("test: counts with the other schema's Int");
    c.output(kOut, "ints");
    c.param<std::int64_t>("count", 10, "how many");
    c.param<std::int64_t>("start", 0, "unused");
    c.param<std::int64_t>("step", 1, "unused");
    c.param<double>("rate_hz", 0.0, "unused");
    c.param<std::int64_t>("episode", 0, "unused");
    return c;
  }
  Status process(Context& ctx) override {
    ctx.emit(kOut, OtherInt{n_++, 0});
    return n_ >= 10 ? Status::stop() : Status::ok();
  }

 private:
  std::int64_t n_ = 0;
};
}  // namespace

TEST(Dds, AProcessBuiltFromAnotherSchemaIsRefusedNamingBothHashes) {
  // Partition a's "core.counter" emits the other schema's sgflow.msg.Int.
  auto other = test::test_registry();
  other->add_stage(stage_type<OtherCounter>("core.counter"));  // a builtin comes before every plugin
  const std::string yaml = "dds: {peer_timeout_s: 5}\nstages:\n  n: {type: core.counter, partition: a, params: {count: 10}}\n"
                           "  c: {type: test.collect, partition: b, inputs: {in: n.out}}\n";
  auto results = run_partitions(yaml, nullptr, {{"a", other}});
  const std::string ours = [] {
    char b[17];
    std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(MessageTraits<msg::Int>::hash));
    return std::string(b);
  }();
  for (auto& [p, r] : results) {
    EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed) << p;
    EXPECT_NE(r.error.find("edge 'n.out -> c.in'"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("sgflow.msg.Int has definition hash"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find("00000000deadbeef"), std::string::npos) << r.error;
    EXPECT_NE(r.error.find(ours), std::string::npos) << r.error;
  }
}

TEST(Dds, APeerThatNeverAppearsTimesOutNamingTheEdgeAndPartition) {
  const auto g = write_file("lonely.yaml", "dds: {peer_timeout_s: 1}\nstages:\n  n: {type: core.counter, partition: a}\n"
                                           "  w: {type: core.jsonl_writer, partition: b, params: {path: lonely.jsonl}, inputs: {in: n.out}}\n");
  auto r = sgflow_cli("run " + g.string() + " --partition a --run-id " + unique_run_id() + " --dds-domain " + std::to_string(unique_domain()));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("partition 'a': no peer appeared within 1 s (dds.peer_timeout_s) for: edge 'n.out -> w.in' (reader in partition 'b')"),
            std::string::npos)
      << r.err;
}

TEST(Dds, AnUnknownPartitionIsAClearError) {
  const auto g = write_file("parts.yaml", "stages:\n  n: {type: core.counter, partition: a}\n"
                                          "  w: {type: core.jsonl_writer, partition: b, params: {path: p.jsonl}, inputs: {in: n.out}}\n");
  auto r = sgflow_cli("run " + g.string() + " --partition robto");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("the graph has no partition 'robto' (its partitions: a, b)"), std::string::npos) << r.err;
}

TEST(Dds, AKilledPeerIsReportedByEdgeAndTheSurvivorFails) {
  const auto g = write_file("victim.yaml",
                            "dds: {peer_timeout_s: 10}\nstages:\n  n: {type: core.counter, partition: a, params: {count: 0, rate_hz: 200}}\n"
                            "  w: {type: core.jsonl_writer, partition: b, params: {path: victim.jsonl, flush_every: 1}, inputs: {in: n.out}}\n");
  const std::string run_id = unique_run_id();
  const std::string domain = std::to_string(unique_domain());
  const pid_t producer = fork();
  ASSERT_GE(producer, 0);
  if (producer == 0) {
    if (chdir(kTmp.c_str()) != 0) _exit(99);
    if (!std::freopen("/dev/null", "w", stderr)) _exit(99);
    execl(SGFLOW_BINARY, "sgflow", "run", g.c_str(), "--partition", "a", "--run-id", run_id.c_str(), "--dds-domain", domain.c_str(),
          static_cast<char*>(nullptr));
    _exit(98);
  }
  auto survivor = std::async(std::launch::async,
                             [&] { return sgflow_cli("run " + g.string() + " --partition b --run-id " + run_id + " --dds-domain " + domain); });
  for (int i = 0; i < 1000 && slurp(kTmp / "victim.jsonl").size() < 500; ++i) usleep(10'000);
  kill(producer, SIGKILL);
  waitpid(producer, nullptr, 0);
  const Proc r = survivor.get();
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_NE(r.err.find("edge 'n.out -> w.in': the writer in partition 'a' went away before end of stream"), std::string::npos) << r.err;
}

TEST(Dds, WithOnPeerLostWaitTheSurvivorWaitsUntilStopped) {
  const auto g = write_file("patient.yaml",
                            "dds: {peer_timeout_s: 10, on_peer_lost: wait}\nstages:\n  n: {type: core.counter, partition: a, params: {count: 0, rate_hz: 200}}\n"
                            "  w: {type: core.jsonl_writer, partition: b, params: {path: patient.jsonl, flush_every: 1}, inputs: {in: n.out}}\n");
  const std::string run_id = unique_run_id();
  const std::string domain = std::to_string(unique_domain());
  auto start = [&](const char* partition, const char* err) {
    const pid_t pid = fork();
    if (pid == 0) {
      if (chdir(kTmp.c_str()) != 0) _exit(99);
      if (!std::freopen(err, "w", stderr)) _exit(99);
      execl(SGFLOW_BINARY, "sgflow", "run", g.c_str(), "--partition", partition, "--run-id", run_id.c_str(), "--dds-domain",
            domain.c_str(), static_cast<char*>(nullptr));
      _exit(98);
    }
    return pid;
  };
  const pid_t producer = start("a", "/dev/null");
  const auto err = kTmp / "patient.err";
  const pid_t survivor = start("b", err.c_str());
  for (int i = 0; i < 1000 && slurp(kTmp / "patient.jsonl").size() < 500; ++i) usleep(10'000);
  kill(producer, SIGKILL);
  waitpid(producer, nullptr, 0);
  sleep(4);  // twice the participant lease: the loss has been noticed
  int status = 0;
  EXPECT_EQ(waitpid(survivor, &status, WNOHANG), 0) << "the survivor ended by itself: " << slurp(err);
  kill(survivor, SIGINT);
  const auto code = test::wait_for_exit(survivor, 5);
  ASSERT_TRUE(code.has_value()) << "the survivor did not stop on SIGINT";
  EXPECT_EQ(*code, 130) << slurp(err);
}

namespace {
// The values a core.jsonl_writer wrote, in order.
std::vector<std::int64_t> written_values(const std::filesystem::path& p) {
  std::vector<std::int64_t> values;
  std::istringstream in(slurp(p));
  for (std::string line; std::getline(in, line);) {
    const auto at = line.find("\"value\":");
    if (at != std::string::npos) values.push_back(std::stoll(line.substr(at + 8)));
  }
  return values;
}

// `sgflow run` of one partition in `dir`, stderr to `err`.
pid_t start_partition(const std::filesystem::path& graph, const char* partition, const std::string& run_id, const std::string& domain,
                      const std::filesystem::path& dir, const std::filesystem::path& err) {
  std::filesystem::create_directories(dir);
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(dir.c_str()) != 0) _exit(99);
    if (!std::freopen(err.c_str(), "w", stderr)) _exit(99);
    execl(SGFLOW_BINARY, "sgflow", "run", graph.c_str(), "--partition", partition, "--run-id", run_id.c_str(), "--dds-domain", domain.c_str(),
          static_cast<char*>(nullptr));
    _exit(98);
  }
  return pid;
}

// n (partition a, 300 values at 200 Hz) -> w (partition b); on_peer_lost: wait.
std::filesystem::path restart_graph() {
  return write_file("restart.yaml",
                    "dds: {peer_timeout_s: 10, on_peer_lost: wait, transport: udp}\nstages:\n"
                    "  n: {type: core.counter, partition: a, params: {count: 300, start: 1, rate_hz: 200}}\n"
                    "  w: {type: core.jsonl_writer, partition: b, params: {path: restart.jsonl, flush_every: 1}, inputs: {in: n.out}}\n");
}
}  // namespace

// Issue 23 item 3: the reading partition is killed (SIGKILL) and started again with the same run id.
// The writer never gets more than depth + 1 messages ahead of what the reader reported taking, and its
// history (TRANSIENT_LOCAL, KEEP_ALL of 2 * (depth + 1)) also keeps the depth + 1 before that, which it
// resends to the new reader: the second run's output continues the first's with nothing missing; it
// repeats up to about depth + 1 of what the first had written (the new reader cannot know what its
// predecessor processed).
TEST(Dds, ARestartedReaderRejoinsWithOnPeerLostWaitAndNothingIsLost) {
  const auto g = restart_graph();
  const std::string run_id = unique_run_id();
  const std::string domain = std::to_string(unique_domain());
  const auto first = kTmp / "restart_b1", second = kTmp / "restart_b2";
  std::filesystem::remove_all(first);
  std::filesystem::remove_all(second);
  const pid_t writer = start_partition(g, "a", run_id, domain, kTmp / "restart_a", kTmp / "restart_a.err");
  const pid_t reader1 = start_partition(g, "b", run_id, domain, first, kTmp / "restart_b1.err");
  for (int i = 0; i < 1000 && written_values(first / "restart.jsonl").size() < 60; ++i) usleep(10'000);
  kill(reader1, SIGKILL);
  waitpid(reader1, nullptr, 0);
  sleep(3);  // longer than the participant lease: the writer has noticed, and waits
  const pid_t reader2 = start_partition(g, "b", run_id, domain, second, kTmp / "restart_b2.err");
  const auto reader_code = test::wait_for_exit(reader2, 30);
  const auto writer_code = test::wait_for_exit(writer, 10);
  if (!reader_code) kill(reader2, SIGKILL), waitpid(reader2, nullptr, 0);
  if (!writer_code) kill(writer, SIGKILL), waitpid(writer, nullptr, 0);
  ASSERT_TRUE(reader_code.has_value()) << "the restarted reader did not finish: " << slurp(kTmp / "restart_b2.err");
  ASSERT_TRUE(writer_code.has_value()) << "the writer did not finish: " << slurp(kTmp / "restart_a.err");
  EXPECT_EQ(*reader_code, 0) << slurp(kTmp / "restart_b2.err");
  EXPECT_EQ(*writer_code, 0) << slurp(kTmp / "restart_a.err");
  const auto before = written_values(first / "restart.jsonl"), after = written_values(second / "restart.jsonl");
  ASSERT_FALSE(before.empty());
  ASSERT_FALSE(after.empty());
  for (std::size_t i = 0; i < before.size(); ++i) ASSERT_EQ(before[i], static_cast<std::int64_t>(i + 1));
  for (std::size_t i = 1; i < after.size(); ++i) ASSERT_EQ(after[i], after[i - 1] + 1) << "a gap in the restarted reader's output";
  EXPECT_EQ(after.back(), 300);
  EXPECT_LE(after.front(), before.back() + 1) << "messages " << before.back() + 1 << " to " << after.front() - 1 << " were lost";
  EXPECT_NE(slurp(kTmp / "restart_b2.err").find("edge 'n.out -> w.in': joined at message "), std::string::npos);
  std::printf("restarted reader: the first run wrote 1..%lld, the second %lld..%lld (%lld written twice, none lost)\n",
              static_cast<long long>(before.back()), static_cast<long long>(after.front()), static_cast<long long>(after.back()),
              static_cast<long long>(before.back() + 1 - after.front()));
}

// The writing partition is killed and started again: its stream starts again from its first message,
// and the reader, which sees another writer on the edge, takes it whole; the run completes.
TEST(Dds, ARestartedWriterRejoinsWithOnPeerLostWait) {
  const auto g = restart_graph();
  const std::string run_id = unique_run_id();
  const std::string domain = std::to_string(unique_domain());
  const auto dir = kTmp / "restart_w";
  std::filesystem::remove_all(dir);
  const pid_t writer1 = start_partition(g, "a", run_id, domain, kTmp / "restart_w_a1", kTmp / "restart_w_a1.err");
  const pid_t reader = start_partition(g, "b", run_id, domain, dir, kTmp / "restart_w_b.err");
  for (int i = 0; i < 1000 && written_values(dir / "restart.jsonl").size() < 60; ++i) usleep(10'000);
  kill(writer1, SIGKILL);
  waitpid(writer1, nullptr, 0);
  sleep(3);
  const pid_t writer2 = start_partition(g, "a", run_id, domain, kTmp / "restart_w_a2", kTmp / "restart_w_a2.err");
  const auto reader_code = test::wait_for_exit(reader, 30);
  const auto writer_code = test::wait_for_exit(writer2, 10);
  if (!reader_code) kill(reader, SIGKILL), waitpid(reader, nullptr, 0);
  if (!writer_code) kill(writer2, SIGKILL), waitpid(writer2, nullptr, 0);
  ASSERT_TRUE(reader_code.has_value()) << "the reader did not finish: " << slurp(kTmp / "restart_w_b.err");
  ASSERT_TRUE(writer_code.has_value()) << "the restarted writer did not finish: " << slurp(kTmp / "restart_w_a2.err");
  EXPECT_EQ(*reader_code, 0) << slurp(kTmp / "restart_w_b.err");
  EXPECT_EQ(*writer_code, 0) << slurp(kTmp / "restart_w_a2.err");
  const auto values = written_values(dir / "restart.jsonl");
  ASSERT_GT(values.size(), 300u);
  const std::size_t k = values.size() - 300;  // what the first writer delivered
  for (std::size_t i = 0; i < k; ++i) ASSERT_EQ(values[i], static_cast<std::int64_t>(i + 1));
  for (std::size_t i = 0; i < 300; ++i) ASSERT_EQ(values[k + i], static_cast<std::int64_t>(i + 1));
  EXPECT_NE(slurp(kTmp / "restart_w_b.err").find("a restarted writer in partition 'a' rejoined at message 0"), std::string::npos);
  std::printf("restarted writer: the reader wrote 1..%zu from the first run, then 1..300 from the second\n", k);
}

namespace {
// A raw DDS writer on an edge's topic, writing hand-made envelopes: for corrupt samples and gaps.
class RawBytes : public eprosima::fastdds::dds::TopicDataType {
 public:
  explicit RawBytes(const std::string& name) {
    setName(name.c_str());
    m_typeSize = 256;
    m_isGetKeyDefined = false;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const auto* bytes = static_cast<const std::vector<char>*>(data);
    std::memcpy(payload->data, bytes->data(), bytes->size());
    payload->length = static_cast<std::uint32_t>(bytes->size());
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto n = static_cast<const std::vector<char>*>(data)->size();
    return [n] { return static_cast<std::uint32_t>(n); };
  }
  void* createData() override { return new std::vector<char>(); }
  void deleteData(void* d) override { delete static_cast<std::vector<char>*>(d); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

// The control topic's text messages, as a partition with best-effort edges exchanges them.
class RawText : public eprosima::fastdds::dds::TopicDataType {
 public:
  RawText() {
    setName("sgflow:control");
    m_typeSize = 1024;
    m_isGetKeyDefined = false;
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(payload->data), payload->max_size);
    eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.serialize_encapsulation();
    cdr << *static_cast<const std::string*>(data);
    payload->length = static_cast<std::uint32_t>(cdr.getSerializedDataLength());
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    eprosima::fastcdr::FastBuffer fb(reinterpret_cast<char*>(payload->data), payload->length);
    eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    cdr >> *static_cast<std::string*>(data);
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    const auto n = static_cast<const std::string*>(data)->size();
    return [n] { return static_cast<std::uint32_t>(4 + 4 + n + 1); };
  }
  void* createData() override { return new std::string(); }
  void deleteData(void* d) override { delete static_cast<std::string*>(d); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

std::vector<char> envelope(std::uint64_t edge_sequence, std::int64_t value, bool truncate, bool end_of_stream = false) {
  std::vector<char> buffer(256);
  eprosima::fastcdr::FastBuffer fb(buffer.data(), buffer.size());
  eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS, eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  cdr << edge_sequence << edge_sequence << std::int64_t{0} << std::uint64_t{0} << std::uint32_t{0} << std::uint32_t{end_of_stream ? 1u : 0u};
  if (!end_of_stream) cdr << value;
  buffer.resize(cdr.getSerializedDataLength() - (truncate ? 5 : 0));
  return buffer;
}

// Runs partition b of "n (a) -> c (b)" against a raw writer standing in for partition a.
// With `best_effort_writer`, the raw writer also speaks the control topic: it waits for partition b's
// "ready" before its first sample and announces the end with the last sequence.
RunResult run_against_raw_writer(const std::vector<std::vector<char>>& samples, const std::string& input = "n.out", bool best_effort_writer = false,
                                 std::uint64_t last_sequence = 0) {
  namespace dds = eprosima::fastdds::dds;
  const std::string run_id = unique_run_id();
  const int domain = unique_domain();
  const std::string yaml = "name: raw\ndds: {peer_timeout_s: 5}\nstages:\n  n: {type: core.counter, partition: a}\n"
                           "  c: {type: test.collect, partition: b, params: {key: raw}, inputs: {in: " + input + "}}\n";
  auto consumer = std::async(std::launch::async, [&] {
    auto p = Pipeline::from_string(yaml, "g.yaml", test::test_registry());
    RunOptions o = test::options_with(2);
    o.partition = "b";
    o.run_id = run_id;
    o.dds_domain = domain;
    return p->run(o);
  });
  dds::DomainParticipantQos q = dds::PARTICIPANT_QOS_DEFAULT;
  q.transport().use_builtin_transports = false;
  q.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());
  auto* participant = dds::DomainParticipantFactory::get_instance()->create_participant(domain, q);
  char hash[17];
  std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(MessageTraits<msg::Int>::hash));
  const std::string type_name = std::string("sgflow:sgflow.msg.Int#") + hash;
  dds::TypeSupport ts(new RawBytes(type_name));
  ts.register_type(participant);
  auto* topic = participant->create_topic("sgflow/raw/" + run_id + "/n.out->c.in", type_name, dds::TOPIC_QOS_DEFAULT);
  auto* publisher = participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  dds::DataWriterQos wq = dds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = best_effort_writer ? dds::BEST_EFFORT_RELIABILITY_QOS : dds::RELIABLE_RELIABILITY_QOS;
  wq.history().kind = dds::KEEP_ALL_HISTORY_QOS;
  wq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;  // as a block edge's writer offers
  auto* writer = publisher->create_datawriter(topic, wq);
  dds::PublicationMatchedStatus status;
  for (int i = 0; i < 500 && (writer->get_publication_matched_status(status), status.current_count == 0); ++i) usleep(10'000);
  dds::DataWriter* control_writer = nullptr;
  const bool speaks_control = input.find("best_effort") != std::string::npos;
  if (speaks_control) {
    dds::TypeSupport text(new RawText());
    text.register_type(participant);
    auto* control = participant->create_topic("sgflow/raw/" + run_id + "/_control", "sgflow:control", dds::TOPIC_QOS_DEFAULT);
    dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
    rq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    rq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
    rq.history().kind = dds::KEEP_ALL_HISTORY_QOS;
    auto* reader = participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT)->create_datareader(control, rq);
    dds::DataWriterQos cq = dds::DATAWRITER_QOS_DEFAULT;
    cq.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    cq.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
    cq.history().kind = dds::KEEP_ALL_HISTORY_QOS;
    cq.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 20'000'000);
    control_writer = publisher->create_datawriter(control, cq);
    bool ready = false;
    for (int i = 0; i < 1000 && !ready; ++i) {
      std::string m;
      dds::SampleInfo info;
      while (reader->take_next_sample(&m, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) ready = ready || m == "ready b";
      if (!ready) usleep(10'000);
    }
  }
  for (auto s : samples) writer->write(&s);
  if (control_writer != nullptr) {
    std::string eos = "eos sgflow/raw/" + run_id + "/n.out->c.in " + std::to_string(last_sequence);
    control_writer->write(&eos);
  }
  writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  // Never wait for ever: a consumer still running after 20 s sees this participant leave and fails.
  consumer.wait_for(std::chrono::seconds(20));
  if (control_writer != nullptr) control_writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  participant->delete_contained_entities();
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  return consumer.get();
}
}  // namespace

TEST(Dds, ACorruptOrTruncatedSampleIsReported) {
  test::Collector::instance().clear();
  RunResult r = run_against_raw_writer({envelope(0, 41, false), envelope(1, 42, true)});
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("edge 'n.out -> c.in': a sample from partition 'a' could not be decoded"), std::string::npos) << r.error;
  // The run aborts at the corrupt sample: the valid one before it may or may not have been written.
  EXPECT_LE(test::Collector::instance().size("raw"), 1u);
  test::Collector::instance().clear();
}

// A reader decodes into a payload of its pool only once no packet shares it, overwriting all of it.
TEST(Dds, AReaderReusesAReceivePayloadOnlyOnceNoPacketSharesIt) {
  using detail::DdsPayloadPool;
  using detail::DdsSample;
  DdsPayloadPool pool;
  auto decode = [&](std::size_t bytes, std::uint8_t fill) {
    msg::Blob blob;
    blob.bytes.assign(bytes, fill);
    std::vector<char> buffer(bytes + 256);
    eprosima::fastcdr::FastBuffer fb(buffer.data(), buffer.size());
    eprosima::fastcdr::Cdr cdr(fb, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.serialize_encapsulation();
    cdr << std::uint64_t{0} << std::uint64_t{0} << std::int64_t{0} << std::uint64_t{0} << std::uint32_t{0} << std::uint32_t{0};
    type_info<msg::Blob>().wire_write(&blob, cdr);
    DdsSample sample;
    sample.pool = &pool;
    detail::decode_dds_sample(type_info<msg::Blob>(), buffer.data(), cdr.getSerializedDataLength(), sample);
    return sample.packet;
  };
  Packet first = decode(1000, 1);
  const void* first_at = first.payload.get();
  Packet second = decode(10, 2);  // the first is still held: a new payload
  EXPECT_NE(second.payload.get(), first_at);
  EXPECT_EQ(first.as<msg::Blob>()->bytes, std::vector<std::uint8_t>(1000, 1));
  first = Packet{};  // let go: its payload is decoded into again, all of it
  Packet third = decode(20, 3);
  EXPECT_EQ(third.payload.get(), first_at);
  EXPECT_EQ(third.as<msg::Blob>()->bytes, std::vector<std::uint8_t>(20, 3));
  EXPECT_EQ(second.as<msg::Blob>()->bytes, std::vector<std::uint8_t>(10, 2));
  Packet fourth = decode(30, 4);  // both kept payloads are held: a new one, not kept
  EXPECT_NE(fourth.payload.get(), second.payload.get());
  EXPECT_NE(fourth.payload.get(), third.payload.get());
  EXPECT_EQ(pool.kept.size(), DdsPayloadPool::kKept);
  EXPECT_EQ(fourth.as<msg::Blob>()->bytes, std::vector<std::uint8_t>(30, 4));
}

TEST(Dds, ASequenceGapOnAReliableEdgeIsReported) {
  test::Collector::instance().clear();
  RunResult r = run_against_raw_writer({envelope(0, 1, false), envelope(1, 2, false), envelope(5, 6, false)});
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("messages 2 to 5 from partition 'a' were lost on a reliable edge"), std::string::npos) << r.error;
  test::Collector::instance().clear();
}

TEST(Dds, ABestEffortEdgeCountsGapsInsteadOfFailing) {
  test::Collector::instance().clear();
  // Messages 2..4 lost; the end of stream comes as a sample and on the control topic, or (second
  // run) on the control topic only, as when its sample is lost too.
  for (const bool eos_sample : {true, false}) {
    std::vector<std::vector<char>> samples{envelope(0, 1, false), envelope(1, 2, false), envelope(5, 6, false)};
    if (eos_sample) samples.push_back(envelope(6, 0, false, true));
    RunResult r = run_against_raw_writer(samples, "{from: n.out, policy: drop_oldest, reliability: best_effort}", true, 6);
    ASSERT_EQ(r.outcome, RunResult::Outcome::kCompleted) << r.error;
    EXPECT_EQ(test::Collector::instance().ints("raw"), (std::vector<std::int64_t>{1, 2, 6}));
    const StageStats* reader = r.stage("dds_reader[n.out -> c.in]");
    ASSERT_NE(reader, nullptr);
    EXPECT_EQ(reader->counters.at("dds_dropped"), 3);
    test::Collector::instance().clear();
  }
}

TEST(Dds, AReliableEdgeDoesNotMatchABestEffortWriter) {
  // The edge's QoS is what the participant offers: a reliable reader refuses a best-effort writer.
  test::Collector::instance().clear();
  RunResult r = run_against_raw_writer({envelope(0, 1, false)}, "n.out", true);
  EXPECT_EQ(r.outcome, RunResult::Outcome::kFailed);
  EXPECT_NE(r.error.find("no peer appeared within 5 s (dds.peer_timeout_s) for: edge 'n.out -> c.in' (writer in partition 'a')"),
            std::string::npos)
      << r.error;
  test::Collector::instance().clear();
}
