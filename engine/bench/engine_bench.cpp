// Engine benchmarks (Google Benchmark), run as `sgflow bench`. Each sgflow figure has a baseline beside
// it in the same run: hand-written std::thread + mutex/condition-variable queues doing the same work.
//
//   hop latency:  ping --> relay x (N-2) --> pong --ack (feedback)--> ping     one message in flight
//   throughput:   count --> drain                                           as fast as it goes
//   validation:   a generated 200-stage graph, parsed and validated (baseline: yaml-cpp parse alone)
//   Python hop:   ping --> relay --> pong with the relay a C++ stage, a Python pass-through, or a Python
//                 stage that reads the payload as a numpy array (8 B and 4 MiB: a copy would show as a
//                 latency growing with the payload)
//   Python image: 4 MiB images through a C++ relay or a Python stage that samples them as a numpy view,
//                 images per second
#include <sgflow/engine.hpp>
#include <sgflow/messages.hpp>

#include <benchmark/benchmark.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include <unistd.h>

namespace {

using sgflow::Contract;
using sgflow::Input;
using sgflow::Output;
using sgflow::Status;
using sgflow::msg::Blob;
using sgflow::msg::Int;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

// Shared between the benchmark body and its stages (one benchmark runs at a time).
struct BenchState {
  std::int64_t messages = 0;
  std::size_t bytes = 8;
  std::vector<std::int64_t> latencies_ns;
};
BenchState g_state;

class Ping : public sgflow::Stage {
 public:
  static constexpr Input<Int> kAck{"ack"};
  static constexpr Output<Blob> kOut{"out"};
  static Contract contract() {
    Contract c("benchmark: emits one message, then waits for its acknowledgement");
    c.optional_input(kAck, "acknowledgements (feedback: absent at the first firing)");
    c.output(kOut, "payloads");
    return c;
  }
  Status open(const sgflow::Params&) override {
    auto b = std::make_shared<Blob>();
    b->bytes.assign(g_state.bytes, 1);
    blob_ = std::move(b);
    return Status::ok();
  }
  Status process(sgflow::Context& ctx) override {
    if (sent_ >= g_state.messages) return Status::stop();
    ctx.emit(kOut, blob_);  // default_header() stamps it now
    ++sent_;
    return Status::wait();
  }

 private:
  std::shared_ptr<const Blob> blob_;
  std::int64_t sent_ = 0;
};

class Relay : public sgflow::Stage {
 public:
  static constexpr Input<Blob> kIn{"in"};
  static constexpr Output<Blob> kOut{"out"};
  static Contract contract() {
    Contract c("benchmark: forwards");
    c.input(kIn, "payloads");
    c.output(kOut, "payloads");
    return c;
  }
  Status process(sgflow::Context& ctx) override {
    ctx.emit_packet(kOut.name, *ctx.packet(kIn.name));
    return Status::ok();
  }
};

class Pong : public sgflow::Stage {
 public:
  static constexpr Input<Blob> kIn{"in"};
  static constexpr Output<Int> kAck{"ack"};
  static Contract contract() {
    Contract c("benchmark: records latency, acknowledges");
    c.input(kIn, "payloads");
    c.output(kAck, "acknowledgements");
    return c;
  }
  Status process(sgflow::Context& ctx) override {
    g_state.latencies_ns.push_back(now_ns() - ctx.packet(kIn.name)->header.stamp_ns);
    ctx.emit(kAck, Int{1});
    return Status::ok();
  }
};

class Count : public sgflow::Stage {
 public:
  static constexpr Output<Int> kOut{"out"};
  static Contract contract() {
    Contract c("benchmark: emits integers as fast as allowed");
    c.output(kOut, "integers");
    return c;
  }
  Status process(sgflow::Context& ctx) override {
    ctx.emit(kOut, Int{i_});
    return ++i_ >= g_state.messages ? Status::stop() : Status::ok();
  }

 private:
  std::int64_t i_ = 0;
};

std::atomic<std::int64_t> g_drained{0};
class Drain : public sgflow::Stage {
 public:
  static constexpr Input<Int> kIn{"in"};
  static Contract contract() {
    Contract c("benchmark: counts");
    c.input(kIn, "integers");
    return c;
  }
  Status process(sgflow::Context& ctx) override {
    benchmark::DoNotOptimize(ctx.get(kIn)->value);
    g_drained.fetch_add(1, std::memory_order_relaxed);
    return Status::ok();
  }
};

std::shared_ptr<sgflow::PluginRegistry> bench_registry() {
  static auto registry = [] {
    auto r = sgflow::PluginRegistry::with_defaults();
    r->add_stage(sgflow::stage_type<Ping>("bench.ping"));
    r->add_stage(sgflow::stage_type<Relay>("bench.relay"));
    r->add_stage(sgflow::stage_type<Pong>("bench.pong"));
    r->add_stage(sgflow::stage_type<Count>("bench.count"));
    r->add_stage(sgflow::stage_type<Drain>("bench.drain"));
    return r;
  }();
  return registry;
}

std::string chain_yaml(int stages, const std::string& relay = "bench.relay") {
  std::string y = "name: ping_chain\nstages:\n  s0:\n    type: bench.ping\n    inputs:\n      ack: {from: s" + std::to_string(stages - 1) +
                  ".ack, feedback: true}\n";
  for (int i = 1; i < stages - 1; ++i) {
    y += "  s" + std::to_string(i) + ":\n    type: " + relay + "\n    inputs: {in: s" + std::to_string(i - 1) + ".out}\n";
  }
  y += "  s" + std::to_string(stages - 1) + ":\n    type: bench.pong\n    inputs: {in: s" + std::to_string(stages - 2) + ".out}\n";
  return y;
}

void report_latency(benchmark::State& state, std::vector<std::int64_t>& lat, int hops) {
  if (lat.empty()) {
    state.SkipWithError("no latency samples");
    return;
  }
  std::sort(lat.begin(), lat.end());
  const double p50 = static_cast<double>(lat[lat.size() / 2]) / 1000.0;
  const double p99 = static_cast<double>(lat[std::min(lat.size() - 1, lat.size() * 99 / 100)]) / 1000.0;
  state.counters["p50_us"] = p50;
  state.counters["p99_us"] = p99;
  state.counters["hop_p50_us"] = p50 / hops;
  state.counters["hop_p99_us"] = p99 / hops;
  state.counters["samples"] = static_cast<double>(lat.size());
}

constexpr std::int64_t kLatencyMessages = 20000;

std::string bench_record_file(const char* name) {
  const char* dir = std::getenv("TMPDIR");
  return (std::filesystem::path(dir != nullptr && *dir != '\0' ? dir : "/tmp") /
          (std::string("sgflow-bench-") + std::to_string(::getpid()) + name))
      .string();
}

// Runs a ping chain once per benchmark iteration on 2 workers and reports its latency per hop;
// `record`: every edge recorded (uncompressed) to a file.
void run_ping_chain(benchmark::State& state, sgflow::Pipeline& pipeline, int hops, bool record = false) {
  std::vector<std::int64_t> all;
  for (auto _ : state) {
    g_state.latencies_ns.clear();
    g_state.latencies_ns.reserve(kLatencyMessages);
    sgflow::RunOptions o;
    o.threads = 2;
    o.quiet = true;
    if (record) {
      o.record_path = bench_record_file(".hop.mcap");
      o.record_compression = "none";
    }
    auto r = pipeline.run(o);
    if (record) std::filesystem::remove(o.record_path);
    if (r.outcome != sgflow::RunResult::Outcome::kCompleted) state.SkipWithError(r.error.c_str());
    all.insert(all.end(), g_state.latencies_ns.begin(), g_state.latencies_ns.end());
  }
  report_latency(state, all, hops);
}

// args: stages, payload bytes
void BM_Sgflow_HopLatency(benchmark::State& state) {
  const int stages = static_cast<int>(state.range(0));
  g_state.bytes = static_cast<std::size_t>(state.range(1));
  g_state.messages = kLatencyMessages;
  run_ping_chain(state, *sgflow::Pipeline::from_string(chain_yaml(stages), "<bench>", bench_registry()), stages - 1);
}

// The same chain with every edge recorded (issue 19: hop latency with recording on against off).
void BM_Sgflow_HopLatencyRecorded(benchmark::State& state) {
  const int stages = static_cast<int>(state.range(0));
  g_state.bytes = static_cast<std::size_t>(state.range(1));
  g_state.messages = kLatencyMessages;
  run_ping_chain(state, *sgflow::Pipeline::from_string(chain_yaml(stages), "<bench>", bench_registry()), stages - 1, true);
}

// The baseline: one thread per stage, std::mutex + std::condition_variable queues, same ping-pong.
template <class T>
class BlockingQueue {
 public:
  explicit BlockingQueue(std::size_t depth) : depth_(depth) {}
  void push(T v) {
    std::unique_lock lock(m_);
    not_full_.wait(lock, [&] { return q_.size() < depth_; });
    q_.push_back(std::move(v));
    not_empty_.notify_one();
  }
  T pop() {
    std::unique_lock lock(m_);
    not_empty_.wait(lock, [&] { return !q_.empty(); });
    T v = std::move(q_.front());
    q_.pop_front();
    not_full_.notify_one();
    return v;
  }

 private:
  std::size_t depth_;
  std::mutex m_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> q_;
};

struct Stamped {
  std::int64_t stamp_ns = 0;
  std::shared_ptr<const Blob> blob;  // null: end of stream
};

void BM_Baseline_HopLatency(benchmark::State& state) {
  const int stages = static_cast<int>(state.range(0));
  const auto bytes = static_cast<std::size_t>(state.range(1));
  std::vector<std::int64_t> all;
  for (auto _ : state) {
    auto blob = std::make_shared<Blob>();
    blob->bytes.assign(bytes, 1);
    std::vector<std::unique_ptr<BlockingQueue<Stamped>>> q;
    for (int i = 0; i < stages - 1; ++i) q.push_back(std::make_unique<BlockingQueue<Stamped>>(16));
    BlockingQueue<int> ack(16);
    std::vector<std::int64_t> lat;
    lat.reserve(kLatencyMessages);
    std::vector<std::thread> threads;
    for (int i = 1; i < stages - 1; ++i) {
      threads.emplace_back([&, i] {
        for (;;) {
          Stamped s = q[static_cast<std::size_t>(i - 1)]->pop();
          const bool end = s.blob == nullptr;
          q[static_cast<std::size_t>(i)]->push(std::move(s));
          if (end) return;
        }
      });
    }
    threads.emplace_back([&] {
      for (;;) {
        Stamped s = q.back()->pop();
        if (!s.blob) return;
        lat.push_back(now_ns() - s.stamp_ns);
        ack.push(1);
      }
    });
    for (std::int64_t m = 0; m < kLatencyMessages; ++m) {
      q.front()->push(Stamped{now_ns(), blob});
      ack.pop();
    }
    q.front()->push(Stamped{});
    for (auto& t : threads) t.join();
    all.insert(all.end(), lat.begin(), lat.end());
  }
  report_latency(state, all, stages - 1);
}

// The Python relays of BM_Python_HopLatency, written to a scratch file and loaded as a py: entry.
constexpr const char* kPythonRelays = R"(import sgflow
from sgflow import msg

class Relay(sgflow.Stage):
    type = "bench.py_relay"
    inputs = {"in": sgflow.Input(sgflow.ANY)}
    outputs = {"out": sgflow.Output(sgflow.ANY, like="in")}

    def process(self, ctx):
        ctx.emit("out", ctx.get("in"))

class Brightness(sgflow.Stage):
    type = "bench.py_image"
    inputs = {"in": sgflow.Input(msg.Blob)}
    outputs = {"out": sgflow.Output(msg.Blob)}

    def process(self, ctx):
        m = ctx.get("in")
        a = m.bytes.reshape(-1, 4096)  # a 4 MiB image as 1024 rows, a view
        if int(a[::64, ::64].sum()) != a[::64, ::64].size:  # samples every 64th pixel of every 64th row
            raise ValueError("payload")
        ctx.emit("out", m)

class Touch(sgflow.Stage):
    type = "bench.py_numpy"
    inputs = {"in": sgflow.Input(sgflow.ANY)}
    outputs = {"out": sgflow.Output(sgflow.ANY, like="in")}

    def process(self, ctx):
        m = ctx.get("in")
        a = m.bytes  # a numpy view of the payload
        if int(a[-1]) + int(a[0]) != 2:
            raise ValueError("payload")
        ctx.emit("out", m)
)";

// The image stream of BM_Python_ImageThroughput: one 4 MiB payload emitted g_state.messages times as
// fast as the relay takes it, and a sink that counts.
class ImageSource : public sgflow::Stage {
 public:
  static constexpr Output<Blob> kOut{"out"};
  static Contract contract() {
    Contract c("benchmark: emits one payload of g_state.bytes, g_state.messages times");
    c.output(kOut, "payloads");
    return c;
  }
  Status open(const sgflow::Params&) override {
    auto b = std::make_shared<Blob>();
    b->bytes.assign(g_state.bytes, 1);
    blob_ = std::move(b);
    return Status::ok();
  }
  Status process(sgflow::Context& ctx) override {
    ctx.emit(kOut, blob_);
    return ++sent_ >= g_state.messages ? Status::stop() : Status::ok();
  }

 private:
  std::shared_ptr<const Blob> blob_;
  std::int64_t sent_ = 0;
};

std::atomic<std::int64_t> g_images{0};
class ImageSink : public sgflow::Stage {
 public:
  static constexpr Input<Blob> kIn{"in"};
  static Contract contract() {
    Contract c("benchmark: counts payloads");
    c.input(kIn, "payloads");
    return c;
  }
  Status process(sgflow::Context& ctx) override {
    benchmark::DoNotOptimize(ctx.get(kIn)->bytes.size());
    g_images.fetch_add(1, std::memory_order_relaxed);
    return Status::ok();
  }
};

std::shared_ptr<sgflow::PluginRegistry> python_bench_registry(std::string& error) {
  static std::string why;
  static auto registry = [] {
    auto r = sgflow::PluginRegistry::with_defaults();
    r->add_stage(sgflow::stage_type<Ping>("bench.ping"));
    r->add_stage(sgflow::stage_type<Relay>("bench.relay"));
    r->add_stage(sgflow::stage_type<Pong>("bench.pong"));
    r->add_stage(sgflow::stage_type<ImageSource>("bench.images"));
    r->add_stage(sgflow::stage_type<ImageSink>("bench.image_sink"));
    const auto file = std::filesystem::temp_directory_path() / ("sgflow_bench_relays_" + std::to_string(::getpid()) + ".py");
    std::ofstream(file) << kPythonRelays;
    why = r->load_source("py:" + file.string());
    std::error_code ec;
    std::filesystem::remove(file, ec);
    return r;
  }();
  error = why;
  return registry;
}

// args: relay (0 C++, 1 Python pass-through, 2 Python numpy view), payload bytes
void BM_Python_HopLatency(benchmark::State& state) {
  static const char* kRelays[] = {"bench.relay", "bench.py_relay", "bench.py_numpy"};
  std::string error;
  auto registry = python_bench_registry(error);
  if (!error.empty()) {
    state.SkipWithError(("Python stages unavailable: " + error).c_str());
    return;
  }
  g_state.bytes = static_cast<std::size_t>(state.range(1));
  g_state.messages = kLatencyMessages;
  run_ping_chain(state, *sgflow::Pipeline::from_string(chain_yaml(3, kRelays[state.range(0)]), "<bench>", registry), 2);
  state.SetLabel(kRelays[state.range(0)]);
}

// args: relay (0 C++, 1 Python sampling the image through numpy). 4 MiB images, 2 workers.
void BM_Python_ImageThroughput(benchmark::State& state) {
  static const char* kRelays[] = {"bench.relay", "bench.py_image"};
  constexpr std::int64_t kImages = 5000;
  std::string error;
  auto registry = python_bench_registry(error);
  if (!error.empty()) {
    state.SkipWithError(("Python stages unavailable: " + error).c_str());
    return;
  }
  g_state.bytes = std::size_t{4} << 20;
  g_state.messages = kImages;
  auto pipeline = sgflow::Pipeline::from_string(std::string("name: images\nstages:\n  src: {type: bench.images}\n  relay: {type: ") +
                                                    kRelays[state.range(0)] + ", inputs: {in: src.out}}\n  sink: {type: bench.image_sink, inputs: {in: relay.out}}\n",
                                                "<bench>", registry);
  for (auto _ : state) {
    g_images = 0;
    sgflow::RunOptions o;
    o.threads = 2;
    o.quiet = true;
    const auto t0 = Clock::now();
    auto r = pipeline->run(o);
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - t0).count());
    if (r.outcome != sgflow::RunResult::Outcome::kCompleted) state.SkipWithError(r.error.c_str());
    if (g_images.load() != kImages) state.SkipWithError("images lost");
  }
  state.SetItemsProcessed(state.iterations() * kImages);
  state.SetBytesProcessed(state.iterations() * kImages * static_cast<std::int64_t>(g_state.bytes));
  state.SetLabel(kRelays[state.range(0)]);
}

constexpr std::int64_t kThroughputMessages = 2'000'000;

// A source -> sink of msg::Int; args: threads, record (1: its edge recorded, uncompressed: small
// messages recorded per second through the whole recorder: queue, its thread, serialization, chunks;
// every message must reach the file).
void BM_Sgflow_Throughput(benchmark::State& state) {
  g_state.messages = kThroughputMessages;
  const bool record = state.range(1) != 0;
  auto pipeline = sgflow::Pipeline::from_string("name: tp\nstages:\n  count: {type: bench.count}\n  drain: {type: bench.drain, inputs: {in: count.out}}\n",
                                                "<bench>", bench_registry());
  double seconds = 0;
  for (auto _ : state) {
    g_drained = 0;
    sgflow::RunOptions o;
    o.threads = static_cast<int>(state.range(0));
    o.quiet = true;
    if (record) {
      o.record_path = bench_record_file(".tp.mcap");
      o.record_compression = "none";
    }
    const auto t0 = Clock::now();
    auto r = pipeline->run(o);
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    seconds += s;
    if (record) std::filesystem::remove(o.record_path);
    if (g_drained.load() != kThroughputMessages) state.SkipWithError("messages lost");
    if (record && r.record_messages != static_cast<std::uint64_t>(kThroughputMessages)) state.SkipWithError("messages not recorded");
    state.SetIterationTime(s);
  }
  state.SetItemsProcessed(state.iterations() * kThroughputMessages);
  state.counters["msgs_per_s"] = static_cast<double>(state.iterations() * kThroughputMessages) / seconds;
}

void BM_Baseline_Throughput(benchmark::State& state) {
  double seconds = 0;
  for (auto _ : state) {
    BlockingQueue<std::shared_ptr<const Int>> q(16);
    const auto t0 = Clock::now();
    std::int64_t drained = 0;
    std::thread consumer([&] {
      for (;;) {
        auto v = q.pop();
        if (!v) return;
        benchmark::DoNotOptimize(v->value);
        ++drained;
      }
    });
    for (std::int64_t i = 0; i < kThroughputMessages; ++i) q.push(std::make_shared<const Int>(Int{i}));
    q.push(nullptr);
    consumer.join();
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(std::chrono::duration<double>(Clock::now() - t0).count());
    if (drained != kThroughputMessages) state.SkipWithError("messages lost");
  }
  state.SetItemsProcessed(state.iterations() * kThroughputMessages);
  state.counters["msgs_per_s"] = static_cast<double>(state.iterations() * kThroughputMessages) / seconds;
}

std::string generated_graph(int stages) {
  std::string y = "name: generated\nstages:\n  s0:\n    type: core.counter\n    params: {count: 10, rate_hz: 0}\n";
  for (int i = 1; i < stages - 1; ++i) {
    y += "  s" + std::to_string(i) + ":\n    type: core.affine\n    params: {scale: 2, offset: 1}\n    inputs:\n      in: {from: s" +
         std::to_string(i - 1) + ".out, policy: block, depth: 8}\n";
  }
  y += "  s" + std::to_string(stages - 1) + ":\n    type: core.jsonl_writer\n    params: {path: /dev/null}\n    inputs: {in: s" +
       std::to_string(stages - 2) + ".out}\n";
  return y;
}

void BM_Sgflow_LoadValidate200(benchmark::State& state) {
  const std::string text = generated_graph(200);
  auto registry = bench_registry();
  // Plugins are loaded once, as in one `sgflow run`; this measures parsing + validation.
  sgflow::Pipeline::from_string(text, "<bench>", registry);
  for (auto _ : state) benchmark::DoNotOptimize(sgflow::Pipeline::from_string(text, "<bench>", registry));
  state.counters["stages"] = 200;
}

void BM_Baseline_YamlParse200(benchmark::State& state) {
  const std::string text = generated_graph(200);
  for (auto _ : state) benchmark::DoNotOptimize(YAML::Load(text));
  state.counters["stages"] = 200;
}


}  // namespace

BENCHMARK(BM_Sgflow_HopLatency)->ArgsProduct({{2, 10}, {8, 4 << 20}})->ArgNames({"stages", "bytes"})->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sgflow_HopLatencyRecorded)->ArgsProduct({{2, 10}, {8}})->ArgNames({"stages", "bytes"})->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Baseline_HopLatency)->ArgsProduct({{2, 10}, {8, 4 << 20}})->ArgNames({"stages", "bytes"})->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Python_HopLatency)->ArgsProduct({{0, 1, 2}, {8, 4 << 20}})->ArgNames({"relay", "bytes"})->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Python_ImageThroughput)->Arg(0)->Arg(1)->ArgName("relay")->Iterations(3)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sgflow_Throughput)->ArgsProduct({{1, 2}, {0, 1}})->ArgNames({"threads", "record"})->Iterations(3)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Baseline_Throughput)->Iterations(3)->UseManualTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sgflow_LoadValidate200)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Baseline_YamlParse200)->Unit(benchmark::kMillisecond);

int maybe_run_raw_peer(int& argc, char** argv, bool& handled);  // dds_bench.cpp

int run_engine_benchmarks(int argc, char** argv) {
  bool raw_peer = false;
  const int rc = maybe_run_raw_peer(argc, argv, raw_peer);
  if (raw_peer) return rc;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
