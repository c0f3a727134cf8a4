// Helpers shared by the engine tests: a registry with the core plugin and in-test stage types, and a
// collecting sink.
#pragma once

#include <sgflow/engine.hpp>
#include <sgflow/messages.hpp>
#include <sgflow/testing.hpp>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <optional>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

namespace sgflow::test {

/// Everything a `test.collect` stage of test_registry() received, by its `key` parameter: the SDK's
/// collector, with the shorthands these tests use.
class Collector : public sgflow::testing::Collector {
 public:
  static Collector& instance() {
    static Collector c;
    return c;
  }
  std::vector<Packet> get(const std::string& key) const { return packets(key); }
  std::vector<std::int64_t> ints(const std::string& key) const {
    std::vector<std::int64_t> out;
    for (const auto& v : values<msg::Int>(key)) out.push_back(v.value);
    return out;
  }
};

/// A source driven by its feedback input: emits, then waits for an acknowledgement. After `count`
/// messages it either stops or (stop: false) keeps waiting, so the engine must detect quiescence.
class PingStage : public Stage {
 public:
  static constexpr Input<msg::Int> kAck{"ack"};
  static constexpr Output<msg::Int> kOut{"out"};
  static Contract contract() {
    Contract c("test: emits one message per acknowledgement");
    c.optional_input(kAck, "acknowledgements (a feedback edge: absent at the first firing)");
    c.output(kOut, "counter");
    c.param<std::int64_t>("count", 10, "messages");
    c.param<bool>("stop", true, "return stop after count (else wait forever)");
    return c;
  }
  Status open(const Params& p) override {
    count_ = p.get<std::int64_t>("count");
    stop_ = p.get<bool>("stop");
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (sent_ > 0 && !ctx.has("ack")) return Status::error("fired without an acknowledgement");
    if (sent_ >= count_) return stop_ ? Status::stop() : Status::wait();
    ctx.emit(kOut, msg::Int{sent_++});
    return Status::wait();
  }

 private:
  std::int64_t count_ = 0, sent_ = 0;
  bool stop_ = true;
};

/// Sleeps `kSleepUs` per message and records how many of its firings (over all instances) overlap.
/// The reentrant variant may run several firings at once; the other relies on parallel branches.
template <bool kReentrant, int kSleepUs>
class OverlapStage : public Stage {
 public:
  static constexpr Input<msg::Int> kIn{"in"};
  static constexpr Output<msg::Int> kOut{"out"};
  static inline std::atomic<int> active{0};
  static inline std::atomic<int> max_active{0};
  static Contract contract() {
    Contract c("test: sleeps, counts overlapping firings");
    c.input(kIn, "in");
    c.output(kOut, "out");
    c.set_reentrant(kReentrant);
    return c;
  }
  Status process(Context& ctx) override {
    const int now = ++active;
    int prev = max_active.load();
    while (now > prev && !max_active.compare_exchange_weak(prev, now)) {
    }
    std::this_thread::sleep_for(std::chrono::microseconds(kSleepUs));
    --active;
    ctx.emit(kOut, *ctx.get(kIn));
    return Status::ok();
  }
};
using ReentrantStage = OverlapStage<true, 300>;
using BusyStage = OverlapStage<false, 500>;

/// test.jitter: reentrant; each firing sleeps a pseudo-random 0..max_us (fixed by the sequence and `seed`)
/// so firings end out of order, then forwards in * 10; with fail_every = k, every k-th message fails.
class JitterStage : public Stage {
 public:
  static constexpr Input<msg::Int> kIn{"in"};
  static constexpr Output<msg::Int> kOut{"out"};
  static Contract contract() {
    Contract c("test: reentrant, random delays, optional failures");
    c.input(kIn, "in");
    c.output(kOut, "in * 10");
    c.param<std::int64_t>("max_us", 400, "longest sleep");
    c.param<std::int64_t>("seed", 1, "delay seed");
    c.param<std::int64_t>("fail_every", 0, "fail every k-th message (0: never)");
    c.set_reentrant(true);
    return c;
  }
  Status open(const Params& p) override {
    max_us_ = p.get<std::int64_t>("max_us");
    seed_ = static_cast<std::uint64_t>(p.get<std::int64_t>("seed"));
    fail_every_ = p.get<std::int64_t>("fail_every");
    return Status::ok();
  }
  Status process(Context& ctx) override {
    std::uint64_t z = ctx.sequence() * 0x9E3779B97F4A7C15ull + seed_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    if (max_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(static_cast<std::int64_t>(z % static_cast<std::uint64_t>(max_us_ + 1))));
    const std::int64_t v = ctx.get(kIn)->value;
    if (fail_every_ > 0 && v % fail_every_ == fail_every_ - 1) return Status::error("failed on purpose at " + std::to_string(v));
    ctx.emit(kOut, msg::Int{v * 10});
    return Status::ok();
  }

 private:
  std::int64_t max_us_ = 400, fail_every_ = 0;
  std::uint64_t seed_ = 1;
};

/// test.turns: a reentrant source that keeps state, as sim.tabletop does. Each call takes its turn
/// (Context::firing()) and claims the next value in it; it then sleeps a pseudo-random 0..max_us outside
/// its lock, so calls end out of order, and emits the value. With `ping` it emits bursts of `burst`
/// values, one per call, the last of each also on `last`, and then waits for that one to come back on its
/// feedback input `ack` (as sim.tabletop emits a sweep and waits for the next action); a call that finds
/// nothing to do waits.
class TurnSource : public Stage {
 public:
  static constexpr Input<msg::Int> kAck{"ack"};
  static constexpr Output<msg::Int> kOut{"out"};
  static constexpr Output<msg::Int> kLast{"last"};
  static inline std::atomic<int> active{0};
  static inline std::atomic<int> max_active{0};
  static Contract contract() {
    Contract c("test: a reentrant source whose calls take turns");
    c.optional_input(kAck, "the last value of each burst, back (feedback), with ping");
    c.output(kOut, "0, 1, 2, ...");
    c.output(kLast, "with ping: the last value of each burst");
    c.param<std::int64_t>("count", 100, "values");
    c.param<std::int64_t>("max_us", 300, "longest sleep");
    c.param<bool>("ping", false, "bursts, each after the last one's last value came back");
    c.param<std::int64_t>("burst", 4, "values per burst");
    c.set_reentrant(true);
    return c;
  }
  Status open(const Params& p) override {
    count_ = p.get<std::int64_t>("count");
    max_us_ = p.get<std::int64_t>("max_us");
    ping_ = p.get<bool>("ping");
    burst_ = ping_ ? p.get<std::int64_t>("burst") : count_;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    std::int64_t value = -1;
    Status status = Status::ok();
    {
      std::unique_lock lock(mutex_);
      turns_.wait(lock, [&] { return turn_ == ctx.firing(); });
      if (ctx.has(kAck.name)) ++acks_;
      const auto allowed = [&] { return next_ < count_ && (!ping_ || next_ < (acks_ + 1) * burst_); };
      if (allowed()) value = next_++;
      // After the last value: stop. Else go on while this burst has more, and wait for the feedback after it.
      status = next_ >= count_ ? Status::stop() : value >= 0 && allowed() ? Status::ok() : Status::wait();
      ++turn_;
    }
    turns_.notify_all();
    if (value < 0) return status;
    const int now = ++active;
    int prev = max_active.load();
    while (now > prev && !max_active.compare_exchange_weak(prev, now)) {
    }
    std::uint64_t z = static_cast<std::uint64_t>(value) * 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z ^= z >> 31;
    if (max_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(static_cast<std::int64_t>(z % static_cast<std::uint64_t>(max_us_ + 1))));
    --active;
    ctx.emit(kOut, msg::Int{value});
    if (ping_ && (value + 1) % burst_ == 0) ctx.emit(kLast, msg::Int{value});
    return status;
  }

 private:
  std::int64_t count_ = 0, max_us_ = 0, next_ = 0, acks_ = 0, burst_ = 1;
  bool ping_ = false;
  std::mutex mutex_;
  std::condition_variable turns_;
  std::uint64_t turn_ = 0;
};

/// test.countdown: in - 1 while in > 0 (a loop that ends by itself).
class CountdownStage : public Stage {
 public:
  static constexpr Input<msg::Int> kIn{"in"};
  static constexpr Output<msg::Int> kOut{"out"};
  static Contract contract() {
    Contract c("test: emits in - 1 while in > 0");
    c.input(kIn, "in");
    c.output(kOut, "out");
    return c;
  }
  Status process(Context& ctx) override {
    const auto v = ctx.get(kIn)->value;
    if (v > 0) ctx.emit(kOut, msg::Int{v - 1});
    return Status::ok();
  }
};

/// test.merge: forwards whichever input is fresh in this firing (a, then b).
class MergeStage : public Stage {
 public:
  static constexpr Input<msg::Int> kA{"a"};
  static constexpr Input<msg::Int> kB{"b"};
  static constexpr Output<msg::Int> kOut{"out"};
  static Contract contract() {
    Contract c("test: forwards the fresh inputs");
    c.input(kA, "a");
    c.optional_input(kB, "b");
    c.output(kOut, "out");
    return c;
  }
  Status process(Context& ctx) override {
    if (ctx.has(kA.name) && ctx.fresh(kA.name)) ctx.emit(kOut, *ctx.get(kA));
    if (ctx.has(kB.name) && ctx.fresh(kB.name)) ctx.emit(kOut, *ctx.get(kB));
    return Status::ok();
  }
};

/// test.gated_open: forwards its input; open() announces itself and then waits (up to 30 s) until the
/// test opens the gate, so a test can act while a run is opening its stages, without timing.
class GatedOpenStage : public Stage {
 public:
  static constexpr Input<msg::Int> kIn{"in"};
  static constexpr Output<msg::Int> kOut{"out"};
  static inline std::atomic<bool> opening{false};
  static inline std::atomic<bool> gate_open{false};
  static Contract contract() {
    Contract c("test: open() waits for the test's gate");
    c.input(kIn, "in");
    c.output(kOut, "out");
    return c;
  }
  Status open(const Params&) override {
    opening = true;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!gate_open.load() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return Status::ok();
  }
  Status process(Context& ctx) override {
    ctx.emit(kOut, *ctx.get(kIn));
    return Status::ok();
  }
};

/// test.where: records which thread ran each firing (by message value: thread_of[value]), spins
/// `spin_us` (a stage above the scheduler's 5 us counts as heavy) and forwards its input.
class WhereStage : public Stage {
 public:
  static constexpr Input<msg::Int> kIn{"in"};
  static constexpr Output<msg::Int> kOut{"out"};
  static inline std::mutex mutex;
  static inline std::map<std::string, std::map<std::int64_t, std::thread::id>> thread_of;  // by key, then value
  static void forget() {
    std::lock_guard lock(mutex);
    thread_of.clear();
  }
  static Contract contract() {
    Contract c("test: records the thread of each firing");
    c.input(kIn, "in");
    c.output(kOut, "out");
    c.param<std::string>("key", "where", "which record");
    c.param<std::int64_t>("spin_us", 0, "busy time per firing");
    return c;
  }
  Status open(const Params& p) override {
    key_ = p.get<std::string>("key");
    spin_us_ = p.get<std::int64_t>("spin_us");
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const auto in = ctx.get(kIn);
    {
      std::lock_guard lock(mutex);
      thread_of[key_][in->value] = std::this_thread::get_id();
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(spin_us_);
    while (std::chrono::steady_clock::now() < until) {
    }
    ctx.emit(kOut, *in);
    return Status::ok();
  }

 private:
  std::string key_;
  std::int64_t spin_us_ = 0;
};

/// test.outside: a source fed by a thread of its own, as a DDS reader is by Fast DDS's listener. The
/// thread hands over `count` values one at a time through the stage's waker, waiting for each to be
/// emitted and then `gap_us` (so that every worker has parked) before the next.
class OutsideSource : public Stage {
 public:
  static constexpr Output<msg::Int> kOut{"out"};
  static Contract contract() {
    Contract c("test: values handed over by an outside thread");
    c.output(kOut, "out");
    c.param<std::int64_t>("count", 100, "values");
    c.param<std::int64_t>("gap_us", 300, "pause after each value is emitted");
    return c;
  }
  Status open(const Params& p) override {
    count_ = p.get<std::int64_t>("count");
    gap_us_ = p.get<std::int64_t>("gap_us");
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (!feeder_.joinable()) {
      feeder_ = std::thread([this, wake = ctx.waker()] {
        for (std::int64_t v = 0; v < count_; ++v) {
          {
            std::lock_guard lock(mutex_);
            value_ = v;
          }
          wake();  // then wait for the emit: the stage takes the value under the lock
          {
            // A value never taken (a lost wake-up, a run ended early) ends the feed, so the test fails
            // on the missing values instead of hanging.
            std::unique_lock lock(mutex_);
            if (!cv_.wait_for(lock, std::chrono::seconds(10), [&] { return taken_ > v; })) break;
          }
          std::this_thread::sleep_for(std::chrono::microseconds(gap_us_));
        }
        {
          std::lock_guard lock(mutex_);
          ended_ = true;
        }
        wake();
      });
    }
    std::lock_guard lock(mutex_);
    if (value_) {
      ctx.emit(kOut, msg::Int{*value_});
      value_.reset();
      ++taken_;
      cv_.notify_all();
    }
    return ended_ ? Status::stop() : Status::wait();
  }
  void close() override {
    if (feeder_.joinable()) feeder_.join();
  }
  ~OutsideSource() override {
    if (feeder_.joinable()) feeder_.join();
  }

 private:
  std::int64_t count_ = 0, gap_us_ = 0;
  std::thread feeder_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<std::int64_t> value_;
  std::int64_t taken_ = 0;
  bool ended_ = false;
};

inline std::shared_ptr<PluginRegistry> test_registry(const std::vector<std::string>& extra = {}) {
  auto r = PluginRegistry::with_defaults(extra);
  Collector::instance().install(*r, "test.collect");
  r->add_stage(stage_type<PingStage>("test.ping"));
  r->add_stage(stage_type<ReentrantStage>("test.overlap"));
  r->add_stage(stage_type<BusyStage>("test.busy"));
  r->add_stage(stage_type<CountdownStage>("test.countdown"));
  r->add_stage(stage_type<JitterStage>("test.jitter"));
  r->add_stage(stage_type<TurnSource>("test.turns"));
  r->add_stage(stage_type<MergeStage>("test.merge"));
  r->add_stage(stage_type<GatedOpenStage>("test.gated_open"));
  r->add_stage(stage_type<WhereStage>("test.where"));
  r->add_stage(stage_type<OutsideSource>("test.outside"));
  return r;
}

/// Why a test that loads every shipped graph leaves out one with Python stages (`py:` entries), or ""
/// to keep it: a build without the Python plugin cannot load it, and under AddressSanitizer its
/// example detector's `import numpy` leaves objects the never-finalised interpreter holds
/// (test_python_embed covers Python stages under ASan; README "Reliability").
inline std::string python_graph_skip(const std::string& graph_text) {
  if (graph_text.find("py:") == std::string::npos) return {};
#if defined(__SANITIZE_ADDRESS__)
  return "a graph with Python stages, in an AddressSanitizer build (numpy's import)";
#else
  const auto embed = std::filesystem::path(PluginRegistry::default_plugin_dir()).parent_path() / "python" / "libsgflow_python.so";
  return std::filesystem::exists(embed) ? std::string() : "a graph with Python stages, in a build without the Python plugin";
#endif
}

inline RunOptions options_with(int threads) {
  RunOptions o;
  o.threads = threads;
  o.quiet = true;
  return o;
}

/// Waits up to `seconds` for child `pid` to exit; kills it and returns nullopt if it does not. Else its
/// exit code (-1 when a signal ended it).
inline std::optional<int> wait_for_exit(pid_t pid, double seconds) {
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return std::nullopt;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The SDK's scratch folder (removed when the test process exits).
inline std::filesystem::path temp_dir(const std::string& name) { return sgflow::testing::scratch_dir(name); }

}  // namespace sgflow::test
