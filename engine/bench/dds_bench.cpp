// DDS benchmarks, side by side in one run: a ping-pong over an sgflow DDS edge (core.ping in this
// process, core.tee in a child `sgflow run --partition`) against raw Fast DDS pub/sub with the same QoS
// (fastddsgen's Blob type, a raw echo in a child process), at 64 B, 64 KiB, 1 MiB and 4 MiB; and a
// stream of 1 MiB frames both ways. Both sides use the shared-memory transport with the same segments.
#include <sgflow/engine.hpp>
#include <sgflow/messages.hpp>

#include <benchmark/benchmark.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include "corePubSubTypes.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace dds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

constexpr int kRoundTrips = 1000;
constexpr int kFrames = 300;
constexpr std::uint64_t kMaxMessage = 8u << 20;

std::string random_id() {
  std::random_device rd;
  return "b" + std::to_string(rd() % 1000000000u);
}

std::string self_exe() { return std::filesystem::read_symlink("/proc/self/exe").string(); }

pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (!std::freopen("/dev/null", "w", stdout)) _exit(97);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(98);
  }
  return pid;
}

int reap(pid_t pid) {
  int status = 0;
  for (int i = 0; i < 3000; ++i) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

// ---------------------------------------------------------------------------------------------------
// sgflow over DDS

std::string write_graph(const std::string& yaml) {
  const auto path = std::filesystem::temp_directory_path() / ("sgflow-bench-" + random_id() + ".yaml");
  std::ofstream(path) << yaml;
  return path.string();
}

sgflow::RunResult run_split(const std::string& graph, const std::string& local, const std::string& remote) {
  const std::string run_id = random_id();
  const int domain = 100 + static_cast<int>(std::random_device{}() % 133);
  const pid_t child = spawn({self_exe(), "run", graph, "--partition", remote, "--run-id", run_id, "--quiet", "--no-stats", "--threads", "1",
                             "--dds-domain", std::to_string(domain)});
  auto pipeline = sgflow::Pipeline::from_file(graph, sgflow::PluginRegistry::with_defaults());
  sgflow::RunOptions o;
  o.quiet = true;
  o.threads = 1;  // one worker per partition, as the raw peers use one application thread
  o.partition = local;
  o.run_id = run_id;
  o.dds_domain = domain;
  sgflow::RunResult r = pipeline->run(o);
  if (reap(child) != 0 && r.outcome == sgflow::RunResult::Outcome::kCompleted) {
    r.outcome = sgflow::RunResult::Outcome::kFailed;
    r.error = "the remote partition failed";
  }
  return r;
}

void BM_SgflowDds_PingPong(benchmark::State& state) {
  const auto bytes = state.range(0);
  const std::string graph = write_graph(
      "name: dds_pingpong\ndds: {max_message_bytes: " + std::to_string(kMaxMessage) + "}\nstages:\n"
      "  ping: {type: core.ping, partition: local, params: {count: " + std::to_string(kRoundTrips) + ", bytes: " + std::to_string(bytes) +
      ", warmup: 20}, inputs: {echo: {from: echo.out, feedback: true}}}\n"
      "  echo: {type: core.tee, partition: remote, inputs: {in: ping.out}}\n");
  for (auto _ : state) {
    auto r = run_split(graph, "local", "remote");
    if (r.outcome != sgflow::RunResult::Outcome::kCompleted) {
      state.SkipWithError(r.error.c_str());
      break;
    }
    const auto& c = r.stage("ping")->counters;
    state.counters["rtt_p50_us"] = static_cast<double>(c.at("rtt_p50_ns")) / 1000.0;
    state.counters["rtt_p99_us"] = static_cast<double>(c.at("rtt_p99_ns")) / 1000.0;
  }
  std::filesystem::remove(graph);
}

void BM_SgflowDds_Throughput1MiB(benchmark::State& state) {
  const std::string graph = write_graph(
      "name: dds_stream\ndds: {max_message_bytes: " + std::to_string(kMaxMessage) + "}\nstages:\n"
      "  frames: {type: core.payload, partition: local, params: {count: " + std::to_string(kFrames) + ", bytes: 1048576}}\n"
      "  sink: {type: core.tee, partition: remote, inputs: {in: frames.out}}\n");
  for (auto _ : state) {
    auto r = run_split(graph, "local", "remote");
    if (r.outcome != sgflow::RunResult::Outcome::kCompleted) {
      state.SkipWithError(r.error.c_str());
      break;
    }
    // The local run ends when the last frame and the end-of-stream were acknowledged.
    state.counters["frames_per_s"] = kFrames / r.wall_seconds;
    state.counters["MiB_per_s"] = kFrames / r.wall_seconds;
  }
  std::filesystem::remove(graph);
}

// ---------------------------------------------------------------------------------------------------
// Raw Fast DDS with the same transport and QoS as an sgflow block edge of depth 16

struct Raw {
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  dds::TypeSupport type{new fastddsgen_ref::msg::BlobPubSubType()};

  Raw() {
    dds::DomainParticipantQos q = dds::PARTICIPANT_QOS_DEFAULT;
    q.transport().use_builtin_transports = false;
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    shm->segment_size(static_cast<std::uint32_t>(2 * kMaxMessage + (1u << 20)));
    shm->max_message_size(static_cast<std::uint32_t>(kMaxMessage + (64u << 10)));
    q.transport().user_transports.push_back(shm);
    participant = dds::DomainParticipantFactory::get_instance()->create_participant(0, q);
    type.register_type(participant);
    publisher = participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    subscriber = participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~Raw() {
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }
  dds::Topic* topic(const std::string& name) { return participant->create_topic(name, type.get_type_name(), dds::TOPIC_QOS_DEFAULT); }
  static void common(auto& q) {
    q.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    q.history().kind = dds::KEEP_ALL_HISTORY_QOS;
    q.resource_limits().max_samples = 17;
    q.resource_limits().max_instances = 1;
    q.resource_limits().max_samples_per_instance = 17;
    q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    q.data_sharing().off();
  }
  dds::DataWriter* writer(dds::Topic* t) {
    dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
    common(q);
    q.reliability().max_blocking_time = eprosima::fastrtps::Duration_t(0, 100'000'000);
    q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 20'000'000);
    q.reliable_writer_qos().times.nackResponseDelay = eprosima::fastrtps::Duration_t(0, 0);
    return publisher->create_datawriter(t, q);
  }
  dds::DataReader* reader(dds::Topic* t, dds::DataReaderListener* l) {
    dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
    common(q);
    q.reliable_reader_qos().times.heartbeatResponseDelay = eprosima::fastrtps::Duration_t(0, 0);
    return subscriber->create_datareader(t, q, l);
  }
};

// Wakes a waiting thread when data arrives (what the sgflow reader proxy's waker does).
struct Arrivals : dds::DataReaderListener {
  std::mutex m;
  std::condition_variable cv;
  int pending = 0;
  void on_data_available(dds::DataReader*) override {
    std::lock_guard lock(m);
    ++pending;
    cv.notify_one();
  }
  void wait() {
    std::unique_lock lock(m);
    cv.wait(lock, [&] { return pending > 0; });
    --pending;
  }
};

template <class Endpoint, class Status>
void wait_matched(Endpoint* e) {
  Status s;
  for (int i = 0; i < 2000; ++i) {
    if constexpr (std::is_same_v<Status, dds::PublicationMatchedStatus>) e->get_publication_matched_status(s);
    else e->get_subscription_matched_status(s);
    if (s.current_count > 0) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// The raw peer process: echo (ping -> pong) or sink (count frames, then exit once acknowledged).
int raw_peer(const std::string& mode, const std::string& prefix, int count) {
  Raw raw;
  Arrivals arrivals;
  auto* in = raw.reader(raw.topic(prefix + "/ping"), &arrivals);
  dds::DataWriter* out = mode == "echo" ? raw.writer(raw.topic(prefix + "/pong")) : nullptr;
  fastddsgen_ref::msg::Blob blob;
  dds::SampleInfo info;
  for (int got = 0; got < count;) {
    arrivals.wait();
    while (in->take_next_sample(&blob, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++got;
      if (out) while (!out->write(&blob)) {}
    }
  }
  if (out) out->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the last acknowledgements go out
  return 0;
}

void BM_RawDds_PingPong(benchmark::State& state) {
  const auto bytes = static_cast<std::size_t>(state.range(0));
  for (auto _ : state) {
    const std::string prefix = "rawbench/" + random_id();
    const int total = kRoundTrips + 20;
    const pid_t child = spawn({self_exe(), "bench", "--sgflow_raw_peer=echo:" + prefix + ":" + std::to_string(total)});
    std::vector<std::int64_t> rtt;
    {
      Raw raw;
      Arrivals arrivals;
      auto* out = raw.writer(raw.topic(prefix + "/ping"));
      auto* in = raw.reader(raw.topic(prefix + "/pong"), &arrivals);
      wait_matched<dds::DataWriter, dds::PublicationMatchedStatus>(out);
      wait_matched<dds::DataReader, dds::SubscriptionMatchedStatus>(in);
      fastddsgen_ref::msg::Blob blob, back;
      blob.bytes().assign(bytes, 0x5A);
      dds::SampleInfo info;
      for (int i = 0; i < total; ++i) {
        const auto t0 = Clock::now();
        while (!out->write(&blob)) {}
        for (bool got = false; !got;) {
          arrivals.wait();
          while (in->take_next_sample(&back, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) got = got || info.valid_data;
        }
        if (i >= 20) rtt.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count());
      }
    }
    reap(child);
    std::sort(rtt.begin(), rtt.end());
    state.counters["rtt_p50_us"] = static_cast<double>(rtt[rtt.size() / 2]) / 1000.0;
    state.counters["rtt_p99_us"] = static_cast<double>(rtt[rtt.size() * 99 / 100]) / 1000.0;
  }
}

void BM_RawDds_Throughput1MiB(benchmark::State& state) {
  for (auto _ : state) {
    const std::string prefix = "rawbench/" + random_id();
    const pid_t child = spawn({self_exe(), "bench", "--sgflow_raw_peer=sink:" + prefix + ":" + std::to_string(kFrames)});
    double seconds = 0;
    {
      Raw raw;
      auto* out = raw.writer(raw.topic(prefix + "/ping"));
      wait_matched<dds::DataWriter, dds::PublicationMatchedStatus>(out);
      fastddsgen_ref::msg::Blob blob;
      blob.bytes().assign(1u << 20, 0x5A);
      const auto t0 = Clock::now();
      for (int i = 0; i < kFrames; ++i) while (!out->write(&blob)) {}
      out->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0));
      seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    }
    reap(child);
    state.counters["frames_per_s"] = kFrames / seconds;
    state.counters["MiB_per_s"] = kFrames / seconds;
  }
}

}  // namespace

BENCHMARK(BM_SgflowDds_PingPong)->Arg(64)->Arg(64 << 10)->Arg(1 << 20)->Arg(4 << 20)->ArgName("bytes")->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RawDds_PingPong)->Arg(64)->Arg(64 << 10)->Arg(1 << 20)->Arg(4 << 20)->ArgName("bytes")->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SgflowDds_Throughput1MiB)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RawDds_Throughput1MiB)->Iterations(1)->Unit(benchmark::kMillisecond);

/// `sgflow bench --sgflow_raw_peer=MODE:PREFIX:COUNT` runs the raw peer process (for the benchmarks above).
int maybe_run_raw_peer(int argc, char** argv, bool& handled) {
  handled = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const std::string flag = "--sgflow_raw_peer=";
    if (arg.rfind(flag, 0) != 0) continue;
    handled = true;
    const std::string spec = arg.substr(flag.size());
    const auto a = spec.find(':'), b = spec.rfind(':');
    if (a == std::string::npos || a == b) return 2;
    return raw_peer(spec.substr(0, a), spec.substr(a + 1, b - a - 1), std::stoi(spec.substr(b + 1)));
  }
  return 0;
}
