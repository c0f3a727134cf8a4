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

#include "corePubSubTypes.h"
#include "dds_qos.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace dds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

constexpr int kRoundTrips = 1000;
// Round trips before the measured ones, on both sides (--sgflow_dds_warmup). Fast DDS grows each
// endpoint's payload pool one payload at a time, when its history holds more unacknowledged samples
// than ever before, and on this VM the first touch of a new 1 MiB payload costs about 3 ms (page faults).
// A VOLATILE writer (both sides here) removes a sample once it is acknowledged, so its pool grows
// whenever acknowledgements fall further behind than before, late in a run too; the warm-up leaves
// most of that growth out of the measured round trips on both sides (README, "Over DDS").
int g_warmup = 300;
// Workers of each sgflow partition (--sgflow_dds_workers). One by default, as the raw peers use one
// application thread; with more, an idle worker polls the run queue before it parks (README, "Over DDS").
int g_workers = 1;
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
  const pid_t child = spawn({self_exe(), "run", graph, "--partition", remote, "--run-id", run_id, "--quiet", "--no-stats", "--threads", std::to_string(g_workers),
                             "--dds-domain", std::to_string(domain)});
  auto pipeline = sgflow::Pipeline::from_file(graph, sgflow::PluginRegistry::with_defaults());
  sgflow::RunOptions o;
  o.quiet = true;
  o.threads = g_workers;  // one worker per partition by default, as the raw peers use one application thread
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

// One run of a figure: its p50 and p99 (us) or frames per second, or why it failed.
struct Figure {
  double p50_us = 0, p99_us = 0, frames_per_s = 0;
  std::string error;  // empty when it ran
};

// Runs both partitions of `graph` (then removes the file): the result, or nothing with f.error set.
std::optional<sgflow::RunResult> run_figure(const std::string& graph, Figure& f) {
  auto r = run_split(graph, "local", "remote");
  std::filesystem::remove(graph);
  if (r.outcome != sgflow::RunResult::Outcome::kCompleted) {
    f.error = r.error.empty() ? "the run failed" : r.error;
    return std::nullopt;
  }
  return r;
}

Figure sgflow_pingpong(std::int64_t bytes) {
  const std::string graph = write_graph(
      "name: dds_pingpong\ndds: {max_message_bytes: " + std::to_string(kMaxMessage) + "}\nstages:\n"
      "  ping: {type: core.ping, partition: local, params: {count: " + std::to_string(kRoundTrips) + ", bytes: " + std::to_string(bytes) +
      ", warmup: " + std::to_string(g_warmup) + "}, inputs: {echo: {from: echo.out, feedback: true}}}\n"
      "  echo: {type: core.tee, partition: remote, inputs: {in: ping.out}}\n");
  Figure f;
  const auto r = run_figure(graph, f);
  if (!r) return f;
  const auto& c = r->stage("ping")->counters;
  f.p50_us = static_cast<double>(c.at("rtt_p50_ns")) / 1000.0;
  f.p99_us = static_cast<double>(c.at("rtt_p99_ns")) / 1000.0;
  return f;
}

void BM_SgflowDds_PingPong(benchmark::State& state) {
  for (auto _ : state) {
    const Figure f = sgflow_pingpong(state.range(0));
    if (!f.error.empty()) {
      state.SkipWithError(f.error.c_str());
      break;
    }
    state.counters["rtt_p50_us"] = f.p50_us;
    state.counters["rtt_p99_us"] = f.p99_us;
  }
}

Figure sgflow_stream() {
  const std::string graph = write_graph(
      "name: dds_stream\ndds: {max_message_bytes: " + std::to_string(kMaxMessage) + "}\nstages:\n"
      "  frames: {type: core.payload, partition: local, params: {count: " + std::to_string(kFrames) + ", bytes: 1048576}}\n"
      "  sink: {type: core.tee, partition: remote, inputs: {in: frames.out}}\n");
  Figure f;
  const auto r = run_figure(graph, f);
  if (!r) return f;
  // The local run ends when the last frame and the end-of-stream were acknowledged.
  f.frames_per_s = kFrames / r->wall_seconds;
  return f;
}

void BM_SgflowDds_Throughput1MiB(benchmark::State& state) {
  for (auto _ : state) {
    const Figure f = sgflow_stream();
    if (!f.error.empty()) {
      state.SkipWithError(f.error.c_str());
      break;
    }
    state.counters["frames_per_s"] = f.frames_per_s;
    state.counters["MiB_per_s"] = f.frames_per_s;
  }
}

// ---------------------------------------------------------------------------------------------------
// Raw Fast DDS with sgflow's participant QoS (shared memory only, the segment sized as sgflow sizes it
// for one outgoing edge of kMaxMessage, the same lease) and the endpoint QoS of an sgflow block edge
// of depth 16

struct Raw {
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  dds::TypeSupport type{new fastddsgen_ref::msg::BlobPubSubType()};

  Raw() {
    // As sgflow sizes a partition's segment for one outgoing edge of kMaxMessage (shm_sizes): 1 MiB
    // for discovery plus two messages of the edge, each with 64 KiB of slack.
    const std::uint64_t message = kMaxMessage + (64u << 10);
    const dds::DomainParticipantQos q = sgflow::detail::participant_qos(sgflow::detail::DdsSettings{}, "raw", {(1u << 20) + 2 * message, message});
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
  // The QoS of an sgflow block edge of depth 16 (dds_qos.hpp): VOLATILE, KEEP_ALL of 17 samples.
  static sgflow::detail::EdgeModel edge() {
    sgflow::detail::EdgeModel e;
    e.policy = sgflow::detail::QueuePolicy::kBlock;
    e.depth = 16;
    return e;
  }
  dds::DataWriter* writer(dds::Topic* t) { return publisher->create_datawriter(t, sgflow::detail::edge_writer_qos(edge(), false)); }
  dds::DataReader* reader(dds::Topic* t, dds::DataReaderListener* l) {
    return subscriber->create_datareader(t, sgflow::detail::edge_reader_qos(edge(), false), l);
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
  bool wait_for(std::chrono::milliseconds timeout) {
    std::unique_lock lock(m);
    if (!cv.wait_for(lock, timeout, [&] { return pending > 0; })) return false;
    --pending;
    return true;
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
  // The echo answers until an empty ping (the ping side's end: it may have sent a first ping twice);
  // the sink counts frames.
  for (int got = 0; mode == "echo" || got < count;) {
    arrivals.wait();
    bool end = false;
    while (in->take_next_sample(&blob, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ++got;
      if (out && blob.bytes().empty()) end = true;
      else if (out) while (!out->write(&blob)) {}
    }
    if (end) break;
  }
  if (out) out->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let the last acknowledgements go out
  return 0;
}

Figure raw_pingpong(std::size_t bytes) {
  const std::string prefix = "rawbench/" + random_id();
  const int total = kRoundTrips + g_warmup;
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
    bool silent = false, resent = false;
    for (int i = 0; i < total && !silent; ++i) {
      if (i == g_warmup && resent) {
        // A ping sent twice may be answered twice: the extra answer goes before the measured round trips.
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        while (in->take_next_sample(&back, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {}
        std::lock_guard lock(arrivals.m);
        arrivals.pending = 0;
      }
      const auto t0 = Clock::now();
      while (!out->write(&blob)) {}
      for (bool got = false; !got;) {
        if (!arrivals.wait_for(std::chrono::seconds(1))) {
          // The echo's reader may have matched this writer only after a first ping went out (both
          // volatile: that ping is lost): during the warm-up, send again; later, give up.
          if (i >= g_warmup) {
            silent = true;
            break;
          }
          while (!out->write(&blob)) {}
          resent = true;
          continue;
        }
        while (in->take_next_sample(&back, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) got = got || info.valid_data;
      }
      if (i >= g_warmup && !silent) rtt.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count());
    }
    blob.bytes().clear();  // the end
    while (!out->write(&blob)) {}
    out->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  }
  Figure f;
  if (reap(child) != 0) f.error = "the raw echo failed";
  if (rtt.size() != static_cast<std::size_t>(kRoundTrips)) f.error = "the raw echo stopped answering";
  if (rtt.empty()) {
    f.error = "no round trip was measured";
    return f;
  }
  std::sort(rtt.begin(), rtt.end());
  f.p50_us = static_cast<double>(rtt[rtt.size() / 2]) / 1000.0;
  f.p99_us = static_cast<double>(rtt[rtt.size() * 99 / 100]) / 1000.0;
  return f;
}

void BM_RawDds_PingPong(benchmark::State& state) {
  for (auto _ : state) {
    const Figure f = raw_pingpong(static_cast<std::size_t>(state.range(0)));
    state.counters["rtt_p50_us"] = f.p50_us;
    state.counters["rtt_p99_us"] = f.p99_us;
  }
}

Figure raw_stream() {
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
  Figure f;
  if (reap(child) != 0) f.error = "the raw sink failed";
  f.frames_per_s = kFrames / seconds;
  return f;
}

void BM_RawDds_Throughput1MiB(benchmark::State& state) {
  for (auto _ : state) {
    const Figure f = raw_stream();
    state.counters["frames_per_s"] = f.frames_per_s;
    state.counters["MiB_per_s"] = f.frames_per_s;
  }
}

// ---------------------------------------------------------------------------------------------------
// Interleaved: sgflow, raw, sgflow, raw, ... for --sgflow_dds_rounds rounds (default 5), so both see the
// same machine; each round's figures and their distribution over the rounds go to stderr, the medians
// over the rounds (and their ratio sgflow / raw) are the counters.

int g_rounds = 5;

struct Spread {
  double median = 0, min = 0, max = 0;
};

Spread spread(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  if (v.empty()) return {};
  const std::size_t n = v.size();
  const double median = n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
  return {median, v.front(), v.back()};
}

std::string spread_text(const Spread& s, const char* unit) {
  char buffer[96];
  std::snprintf(buffer, sizeof buffer, "%9.1f %s [%.1f, %.1f]", s.median, unit, s.min, s.max);
  return buffer;
}

void BM_DdsInterleaved_PingPong(benchmark::State& state) {
  const auto bytes = state.range(0);
  for (auto _ : state) {
    std::vector<double> sg50, sg99, raw50, raw99, ratio50, ratio99;
    for (int round = 0; round < g_rounds; ++round) {
      const Figure s = sgflow_pingpong(bytes);
      if (!s.error.empty()) {
        state.SkipWithError(s.error.c_str());
        return;
      }
      const Figure r = raw_pingpong(static_cast<std::size_t>(bytes));
      if (!r.error.empty()) {
        state.SkipWithError(r.error.c_str());
        return;
      }
      sg50.push_back(s.p50_us);
      sg99.push_back(s.p99_us);
      raw50.push_back(r.p50_us);
      raw99.push_back(r.p99_us);
      ratio50.push_back(s.p50_us / r.p50_us);
      ratio99.push_back(s.p99_us / r.p99_us);
      std::fprintf(stderr, "[dds ping-pong %lld B, %d sgflow worker(s)] round %d/%d: sgflow p50 %.1f p99 %.1f us | raw p50 %.1f p99 %.1f us | ratio p50 %.2fx p99 %.2fx\n",
                   static_cast<long long>(bytes), g_workers, round + 1, g_rounds, s.p50_us, s.p99_us, r.p50_us, r.p99_us, ratio50.back(), ratio99.back());
    }
    const Spread s50 = spread(sg50), s99 = spread(sg99), r50 = spread(raw50), r99 = spread(raw99);
    const Spread q50 = spread(ratio50), q99 = spread(ratio99);
    std::fprintf(stderr,
                 "[dds ping-pong %lld B, %d sgflow worker(s)] over %d rounds, median [min, max]:\n"
                 "  p50: sgflow %s  raw %s  ratio of medians %.2fx, per-round ratio %.2fx [%.2f, %.2f]\n"
                 "  p99: sgflow %s  raw %s  ratio of medians %.2fx, per-round ratio %.2fx [%.2f, %.2f]\n",
                 static_cast<long long>(bytes), g_workers, g_rounds, spread_text(s50, "us").c_str(), spread_text(r50, "us").c_str(), s50.median / r50.median,
                 q50.median, q50.min, q50.max, spread_text(s99, "us").c_str(), spread_text(r99, "us").c_str(), s99.median / r99.median, q99.median,
                 q99.min, q99.max);
    state.counters["rounds"] = g_rounds;
    state.counters["workers"] = g_workers;
    state.counters["sgflow_p50_us"] = s50.median;
    state.counters["raw_p50_us"] = r50.median;
    state.counters["p50_ratio"] = s50.median / r50.median;
    state.counters["sgflow_p99_us"] = s99.median;
    state.counters["raw_p99_us"] = r99.median;
    state.counters["p99_ratio"] = s99.median / r99.median;
  }
}

void BM_DdsInterleaved_Throughput1MiB(benchmark::State& state) {
  for (auto _ : state) {
    std::vector<double> sg, raw, ratio;
    for (int round = 0; round < g_rounds; ++round) {
      const Figure s = sgflow_stream();
      if (!s.error.empty()) {
        state.SkipWithError(s.error.c_str());
        return;
      }
      const Figure r = raw_stream();
      if (!r.error.empty()) {
        state.SkipWithError(r.error.c_str());
        return;
      }
      sg.push_back(s.frames_per_s);
      raw.push_back(r.frames_per_s);
      ratio.push_back(s.frames_per_s / r.frames_per_s);
      std::fprintf(stderr, "[dds 1 MiB stream] round %d/%d: sgflow %.0f frames/s | raw %.0f frames/s | ratio %.2fx\n", round + 1, g_rounds,
                   s.frames_per_s, r.frames_per_s, ratio.back());
    }
    const Spread s = spread(sg), r = spread(raw), q = spread(ratio);
    std::fprintf(stderr, "[dds 1 MiB stream] over %d rounds, median [min, max]: sgflow %s  raw %s  ratio of medians %.2fx, per-round ratio %.2fx [%.2f, %.2f]\n",
                 g_rounds, spread_text(s, "frames/s").c_str(), spread_text(r, "frames/s").c_str(), s.median / r.median, q.median, q.min, q.max);
    state.counters["rounds"] = g_rounds;
    state.counters["sgflow_frames_per_s"] = s.median;
    state.counters["raw_frames_per_s"] = r.median;
    state.counters["ratio"] = s.median / r.median;
  }
}

}  // namespace

BENCHMARK(BM_SgflowDds_PingPong)->Arg(64)->Arg(64 << 10)->Arg(1 << 20)->Arg(4 << 20)->ArgName("bytes")->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RawDds_PingPong)->Arg(64)->Arg(64 << 10)->Arg(1 << 20)->Arg(4 << 20)->ArgName("bytes")->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SgflowDds_Throughput1MiB)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RawDds_Throughput1MiB)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DdsInterleaved_PingPong)->Arg(64)->Arg(64 << 10)->Arg(1 << 20)->Arg(4 << 20)->ArgName("bytes")->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DdsInterleaved_Throughput1MiB)->Iterations(1)->Unit(benchmark::kMillisecond);

/// `sgflow bench --sgflow_raw_peer=MODE:PREFIX:COUNT` runs the raw peer process (for the benchmarks above).
/// `--sgflow_dds_rounds=N` and `--sgflow_dds_warmup=N` (taken out of argv) set the interleaved benchmarks'
/// rounds and every ping-pong's warm-up, `--sgflow_dds_workers=N` the workers of each sgflow partition; returns 2 when N is not a number in the flag's range.
int maybe_run_raw_peer(int& argc, char** argv, bool& handled) {
  handled = false;
  struct Flag {
    const char* name;
    int* value;
    int min, max;
  };
  const Flag flags[] = {{"--sgflow_dds_rounds=", &g_rounds, 1, 1000}, {"--sgflow_dds_warmup=", &g_warmup, 1, 10000},
                        {"--sgflow_dds_workers=", &g_workers, 1, 16}};
  for (int i = 1; i < argc;) {
    const std::string arg = argv[i];
    const Flag* flag = nullptr;
    for (const Flag& f : flags)
      if (arg.rfind(f.name, 0) == 0) flag = &f;
    if (flag == nullptr) {
      ++i;
      continue;
    }
    const std::string name(flag->name), value = arg.substr(name.size());
    if (value.empty() || value.size() > 5 || value.find_first_not_of("0123456789") != std::string::npos || std::stoi(value) < flag->min ||
        std::stoi(value) > flag->max) {
      std::fprintf(stderr, "sgflow bench: %s wants a number from %d to %d, not '%s'\n", name.substr(0, name.size() - 1).c_str(), flag->min,
                   flag->max, value.c_str());
      handled = true;
      return 2;
    }
    *flag->value = std::stoi(value);
    for (int j = i; j + 1 < argc; ++j) argv[j] = argv[j + 1];
    --argc;
  }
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
