// Recording benchmark (`sgflow bench --benchmark_filter=Frames`): 64 distinct 1 MiB frames (msg::Blob
// of pseudo-random bytes) serialized as a recording stores them and written with the MCAP writer,
// beside plain write(2) of the same frames to a file in the same directory ($TMPDIR or /tmp).
// Both close the file (no fsync): page-cache throughput, what a recording costs the pipeline.
//
// Replay (`--benchmark_filter=Replay`): a recording of 20000 small messages (msg::Int) replayed by
// core.replay at rate: max into a stage that drops them, beside the same graph fed by an in-memory
// source emitting the same messages: what reading, decoding and restoring headers costs per message.
#include <sgflow/engine.hpp>
#include <sgflow/messages.hpp>
#include <sgflow/stage.hpp>

#include "mcap.hpp"
#include "recorder.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>

#include <fcntl.h>
#include <unistd.h>

namespace {

constexpr std::size_t kFrameBytes = std::size_t{1} << 20;
constexpr int kFrames = 64;

std::string bench_file(const char* name) {
  const char* dir = std::getenv("TMPDIR");
  return (std::filesystem::path(dir != nullptr && *dir != '\0' ? dir : "/tmp") / (std::string("sgflow-bench-") + std::to_string(::getpid()) + name)).string();
}

// 64 distinct frames (64 MiB: not in the cache, as the frames of a run are not), for the recording
// and for the plain writes alike.
const std::vector<sgflow::Packet>& frames() {
  static const std::vector<sgflow::Packet> all = [] {
    std::vector<sgflow::Packet> out;
    std::mt19937_64 rng(7);
    for (int f = 0; f < kFrames; ++f) {
      sgflow::msg::Blob blob;
      blob.bytes.resize(kFrameBytes);
      for (std::size_t i = 0; i < kFrameBytes; i += 8) {
        const std::uint64_t v = rng();
        std::memcpy(blob.bytes.data() + i, &v, 8);
      }
      out.push_back(sgflow::make_packet(std::move(blob)));
    }
    return out;
  }();
  return all;
}

void write_frames_plainly(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot create " + path);
  for (const sgflow::Packet& p : frames()) {
    const auto& bytes = p.as<sgflow::msg::Blob>()->bytes;
    for (std::size_t done = 0; done < bytes.size();) {
      const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) throw std::runtime_error("write failed");
      done += static_cast<std::size_t>(n);
    }
  }
  ::close(fd);
}

void record_frames(const std::string& path, sgflow::detail::McapWriter::Compression compression, bool background) {
  sgflow::detail::McapWriter w;
  w.open(path, "sgflow", "bench", compression, std::size_t{4} << 20, background);
  const auto channel = w.add_channel(w.add_schema("sgflow::edge::msg_Blob", "omgidl", ""), "p.out", "cdr", {});
  for (int i = 0; i < kFrames; ++i) sgflow::detail::write_recorded(w, channel, frames()[static_cast<std::size_t>(i)], static_cast<std::uint64_t>(i));
  w.close();
}

void BM_Record_Frames(benchmark::State& state) {
  const auto compression = state.range(0) == 0 ? sgflow::detail::McapWriter::Compression::kNone : sgflow::detail::McapWriter::Compression::kZstd;
  const std::string path = bench_file(".mcap");
  frames();
  for (auto _ : state) record_frames(path, compression, state.range(1) != 0);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * kFrames * static_cast<std::int64_t>(kFrameBytes));
  std::filesystem::remove(path);
}

// Recording against write(2) interleaved (record, write, record, write, ...), so both see the same
// machine: per round the 64 frames recorded (no compression, chunks written in the background, as the
// recorder does with background 1), then the same frames written plainly; the counters are the medians
// and their ratio.
void BM_Record_VsWrite_Interleaved(benchmark::State& state) {
  const std::string mcap = bench_file(".i.mcap"), raw = bench_file(".i.raw");
  const bool background = state.range(0) != 0;
  frames();
  std::vector<double> record_s, write_s;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    record_frames(mcap, sgflow::detail::McapWriter::Compression::kNone, background);
    const auto t1 = std::chrono::steady_clock::now();
    write_frames_plainly(raw);
    const auto t2 = std::chrono::steady_clock::now();
    record_s.push_back(std::chrono::duration<double>(t1 - t0).count());
    write_s.push_back(std::chrono::duration<double>(t2 - t1).count());
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const double gb = static_cast<double>(kFrames) * static_cast<double>(kFrameBytes) / 1e9;
  state.counters["record_GBps"] = gb / median(record_s);
  state.counters["write_GBps"] = gb / median(write_s);
  state.counters["record_vs_write"] = median(write_s) / median(record_s);
  std::filesystem::remove(mcap);
  std::filesystem::remove(raw);
}

// Small messages (msg::Int) serialized and written by the MCAP writer as the recorder does (in place,
// uncompressed, chunks of 1 MiB written in the background): messages per second, the writer's share
// of recording a fast edge (BM_Sgflow_ThroughputRecorded measures the whole recorder in a graph).
void BM_Record_SmallMessages(benchmark::State& state) {
  constexpr int kMessages = 1'000'000;
  const sgflow::Packet packet = sgflow::make_packet(sgflow::msg::Int{42});
  const std::string path = bench_file(".small.mcap");
  for (auto _ : state) {
    sgflow::detail::McapWriter w;
    w.open(path, "sgflow", "bench", sgflow::detail::McapWriter::Compression::kNone, std::size_t{1} << 20, true);
    const auto channel = w.add_channel(w.add_schema("sgflow::edge::msg_Int", "omgidl", ""), "p.out", "cdr", {});
    for (int i = 0; i < kMessages; ++i) sgflow::detail::write_recorded(w, channel, packet, static_cast<std::uint64_t>(i));
    w.close();
  }
  state.SetItemsProcessed(state.iterations() * kMessages);
  std::filesystem::remove(path);
}

void BM_Baseline_WriteFrames(benchmark::State& state) {
  const std::string path = bench_file(".raw");
  frames();
  for (auto _ : state) write_frames_plainly(path);
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * kFrames * static_cast<std::int64_t>(kFrameBytes));
  std::filesystem::remove(path);
}

constexpr std::int64_t kReplayMessages = 20000;

class MemorySource : public sgflow::Stage {
 public:
  static constexpr sgflow::Output<sgflow::msg::Int> kOut{"out"};
  static sgflow::Contract contract() {
    sgflow::Contract c("bench: emits 0, 1, ... kReplayMessages - 1");
    c.output(kOut, "integers");
    return c;
  }
  sgflow::Status process(sgflow::Context& ctx) override {
    if (next_ == kReplayMessages) return sgflow::Status::stop();
    ctx.emit(kOut, sgflow::msg::Int{next_++});
    return sgflow::Status::ok();
  }

 private:
  std::int64_t next_ = 0;
};

class Drop : public sgflow::Stage {
 public:
  static constexpr sgflow::Input<sgflow::AnyMessage> kIn{"in"};
  static sgflow::Contract contract() {
    sgflow::Contract c("bench: takes every message, does nothing");
    c.input(kIn, "anything");
    return c;
  }
  sgflow::Status process(sgflow::Context&) override { return sgflow::Status::ok(); }
};

std::shared_ptr<sgflow::PluginRegistry> replay_registry() {
  auto r = sgflow::PluginRegistry::with_defaults();
  r->add_stage(sgflow::stage_type<MemorySource>("bench.memory_source"));
  r->add_stage(sgflow::stage_type<Drop>("bench.drop"));
  return r;
}

const char* kMemoryGraph = "name: replay_bench\nstages:\n  src: {type: bench.memory_source}\n  d: {type: bench.drop, inputs: {in: src.out}}\n";

void run_or_throw(sgflow::Pipeline& p, const sgflow::RunOptions& o) {
  const sgflow::RunResult r = p.run(o);
  if (r.outcome != sgflow::RunResult::Outcome::kCompleted) throw std::runtime_error("bench run failed: " + r.error);
}

sgflow::RunOptions bench_options() {
  sgflow::RunOptions o;
  o.threads = 2;
  o.quiet = true;
  return o;
}

void BM_Replay_Max(benchmark::State& state) {
  const std::string path = bench_file("-replay.mcap");
  {
    auto live = sgflow::Pipeline::from_string(kMemoryGraph, "<bench>", replay_registry());
    sgflow::RunOptions o = bench_options();
    o.record_path = path;
    run_or_throw(*live, o);
  }
  auto replay = sgflow::Pipeline::from_string("name: replay_bench\nstages:\n  r: {type: core.replay, params: {path: '" + path +
                                                  "', channels: [out=src.out], rate: max}}\n  d: {type: bench.drop, inputs: {in: r.out}}\n",
                                              "<bench>", replay_registry());
  for (auto _ : state) run_or_throw(*replay, bench_options());
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kReplayMessages);
  std::filesystem::remove(path);
}

void BM_Baseline_MemorySource(benchmark::State& state) {
  auto p = sgflow::Pipeline::from_string(kMemoryGraph, "<bench>", replay_registry());
  for (auto _ : state) run_or_throw(*p, bench_options());
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * kReplayMessages);
}

}  // namespace

BENCHMARK(BM_Replay_Max)->Iterations(5)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Baseline_MemorySource)->Iterations(5)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Record_Frames)->ArgsProduct({{0, 1}, {0, 1}})->ArgNames({"zstd", "background"})->Iterations(5)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Baseline_WriteFrames)->Iterations(5)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Record_SmallMessages)->Iterations(3)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Record_VsWrite_Interleaved)->Arg(0)->Arg(1)->ArgName("background")->Iterations(21)->UseRealTime()->Unit(benchmark::kMillisecond);
