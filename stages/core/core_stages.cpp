// The core plugin: generators, arithmetic, flow control and a JSONL writer. These are what the engine's
// own tests, benchmarks and first example graphs are made of; see stages/core/README.md.
#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>
#include <type_traits>

namespace sgflow::core {

using msg::Blob;
using msg::Int;
using msg::Real;

namespace {
std::chrono::nanoseconds period_of(double rate_hz) {
  return rate_hz > 0 ? std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / rate_hz)) : std::chrono::nanoseconds(-1);
}
}  // namespace

/// core.counter: emits start, start+step, ... `count` times (0 = until stopped).
class Counter : public Stage {
 public:
  static constexpr Output<Int> kOut{"out"};
  struct Settings {
    std::int64_t count = 10;
    std::int64_t start = 0;
    std::int64_t step = 1;
    double rate_hz = 0.0;
    std::int64_t episode = 0;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("count", &Settings::count, "how many to emit (0: unbounded)").at_least(0);
    b.param("start", &Settings::start, "first value");
    b.param("step", &Settings::step, "increment");
    b.param("rate_hz", &Settings::rate_hz, "emission rate (0: as fast as downstream accepts)").range(0, 1e6);
    b.param("episode", &Settings::episode, "episode id written into every header").at_least(0);
  }
  static Contract contract() {
    Contract c("Emits integers start, start+step, ... ; count 0 runs until stopped (SIGINT).");
    c.output(kOut, "the integers");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    count_ = s.count;
    value_ = s.start;
    step_ = s.step;
    period_ = period_of(s.rate_hz);
    episode_ = static_cast<std::uint64_t>(s.episode);
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (count_ > 0 && emitted_ >= count_) return Status::stop();
    Header h = ctx.default_header();
    h.episode = episode_;
    ctx.emit_packet(kOut.name, make_packet(Int{value_}, h));
    value_ += step_;
    ++emitted_;
    if (period_.count() >= 0) ctx.fire_again_after(period_);
    return (count_ > 0 && emitted_ >= count_) ? Status::stop() : Status::ok();
  }

 private:
  std::int64_t count_ = 0, value_ = 0, step_ = 1, emitted_ = 0;
  std::uint64_t episode_ = 0;
  std::chrono::nanoseconds period_{-1};
};

/// core.payload: emits one immutable byte buffer of `bytes` bytes `count` times (benchmarks).
class Payload : public Stage {
 public:
  static constexpr Output<Blob> kOut{"out"};
  struct Settings {
    std::int64_t count = 10;
    std::int64_t bytes = 8;
    double rate_hz = 0.0;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("count", &Settings::count, "how many to emit (0: unbounded)").at_least(0);
    b.param("bytes", &Settings::bytes, "payload size in bytes").range(0, 1LL << 32);
    b.param("rate_hz", &Settings::rate_hz, "emission rate (0: as fast as downstream accepts)").range(0, 1e6);
  }
  static Contract contract() {
    Contract c("Emits a byte buffer of a given size; the same immutable buffer is shared by every message.");
    c.output(kOut, "the buffers");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    count_ = s.count;
    period_ = period_of(s.rate_hz);
    auto blob = std::make_shared<Blob>();
    blob->bytes.assign(static_cast<std::size_t>(s.bytes), std::uint8_t{0xA5});
    blob_ = std::move(blob);
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (count_ > 0 && emitted_ >= count_) return Status::stop();
    ctx.emit(kOut, blob_);
    ++emitted_;
    if (period_.count() >= 0) ctx.fire_again_after(period_);
    return (count_ > 0 && emitted_ >= count_) ? Status::stop() : Status::ok();
  }

 private:
  std::int64_t count_ = 0, emitted_ = 0;
  std::chrono::nanoseconds period_{-1};
  std::shared_ptr<const Blob> blob_;
};

/// core.affine (integers) and core.affine_real (reals): value * scale + offset. One class for both:
/// integers compute in 128 bits and may take a modulo, reals must stay finite.
template <class M>
class AffineOf : public Stage {
 public:
  static constexpr bool kInt = std::is_same_v<M, Int>;
  using Value = decltype(M::value);
  static constexpr Input<M> kIn{"in"};
  static constexpr Output<M> kOut{"out"};
  struct Settings {
    Value scale = 1;
    Value offset = 0;
    std::int64_t modulo = 0;  // integers only
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("scale", &Settings::scale, "multiplier");
    b.param("offset", &Settings::offset, "added after scaling");
    if constexpr (kInt) b.param("modulo", &Settings::modulo, "if positive, the result is taken modulo this (in [0, modulo))").at_least(0);
  }
  static Contract contract() {
    Contract c(kInt ? "Maps every integer v to v * scale + offset."
                    : "Maps every real v to v * scale + offset (core.affine for sgflow.msg.Real); a result that is not finite is an error.");
    c.input(kIn, kInt ? "integers" : "reals");
    c.output(kOut, kInt ? "mapped integers" : "mapped reals");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    s_ = read_params(p, &bind);
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const Value v = ctx.get(kIn)->value;
    const auto what = [&](const char* problem) {
      return Status::error(std::to_string(v) + " * " + std::to_string(s_.scale) + " + " + std::to_string(s_.offset) + " " + problem);
    };
    if constexpr (kInt) {
      __extension__ typedef __int128 Wide;
      Wide r = static_cast<Wide>(v) * s_.scale + s_.offset;
      if (s_.modulo > 0) {
        r %= s_.modulo;
        if (r < 0) r += s_.modulo;
      }
      if (r > INT64_MAX || r < INT64_MIN) return what("overflows a 64-bit integer");
      ctx.emit(kOut, Int{static_cast<std::int64_t>(r)});
    } else {
      const double r = v * s_.scale + s_.offset;
      if (!std::isfinite(r) && std::isfinite(v)) return what("is not finite");
      ctx.emit(kOut, Real{r});
    }
    return Status::ok();
  }

 private:
  Settings s_;
};
using Affine = AffineOf<Int>;
using AffineReal = AffineOf<Real>;

/// core.to_real: an integer as a real.
class ToReal : public Stage {
 public:
  static constexpr Input<Int> kIn{"in"};
  static constexpr Output<Real> kOut{"out"};
  static Contract contract() {
    Contract c("Converts every integer to a real (sgflow.msg.Real), for the stages that compute on reals.");
    c.input(kIn, "integers");
    c.output(kOut, "the same values as reals");
    return c;
  }
  Status process(Context& ctx) override {
    ctx.emit(kOut, Real{static_cast<double>(ctx.get(kIn)->value)});
    return Status::ok();
  }
};

/// core.sum: a + b. With `b` on a feedback edge from its own output, a running sum.
class Sum : public Stage {
 public:
  static constexpr Input<Int> kA{"a"};
  static constexpr Input<Int> kB{"b"};
  static constexpr Output<Int> kOut{"out"};
  static Contract contract() {
    Contract c("Adds its two inputs; a missing b (optional, or a feedback edge with nothing yet) counts as 0.");
    c.input(kA, "first addend");
    c.optional_input(kB, "second addend");
    c.output(kOut, "a + b");
    return c;
  }
  Status process(Context& ctx) override {
    auto a = ctx.get(kA);
    auto b = ctx.get(kB);
    ctx.emit(kOut, Int{(a ? a->value : 0) + (b ? b->value : 0)});
    return Status::ok();
  }
};

/// core.throttle: forwards every n-th message and at most max_rate_hz per second.
class Throttle : public Stage {
 public:
  static constexpr Input<AnyMessage> kIn{"in"};
  static constexpr Output<AnyMessage> kOut{"out"};
  struct Settings {
    std::int64_t keep_every = 1;
    double max_rate_hz = 0.0;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("keep_every", &Settings::keep_every, "forward one message in this many").range(1, 1e9);
    b.param("max_rate_hz", &Settings::max_rate_hz, "upper bound on the forwarded rate (0: none)").range(0, 1e9);
  }
  static Contract contract() {
    Contract c("Forwards every keep_every-th message, and no more than max_rate_hz per second; counts what it holds back.");
    c.input(kIn, "messages of any type");
    c.output_like(kOut, "in", "the messages let through, unchanged");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    keep_every_ = s.keep_every;
    period_ = period_of(s.max_rate_hz);
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const auto now = std::chrono::steady_clock::now();
    const bool by_count = (seen_++ % keep_every_) == 0;
    const bool by_rate = period_.count() < 0 || !last_ || now - *last_ >= period_;
    if (by_count && by_rate) {
      last_ = now;
      ctx.emit_packet(kOut.name, *ctx.packet(kIn.name));
    } else {
      ctx.count("held_back");
    }
    return Status::ok();
  }

 private:
  std::int64_t keep_every_ = 1, seen_ = 0;
  std::chrono::nanoseconds period_{-1};
  std::optional<std::chrono::steady_clock::time_point> last_;
};

/// core.tee: forwards everything unchanged, optionally printing each message as JSON.
class Tee : public Stage {
 public:
  static constexpr Input<AnyMessage> kIn{"in"};
  static constexpr Output<AnyMessage> kOut{"out"};
  struct Settings {
    bool print = false;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("print", &Settings::print, "log each message as JSON");
  }
  static Contract contract() {
    Contract c("Forwards every message unchanged (connect 'out' to several inputs to fan out); print: true logs each one.");
    c.input(kIn, "messages of any type");
    c.output_like(kOut, "in", "the same messages");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    print_ = s.print;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const Packet& p = *ctx.packet(kIn.name);
    if (print_) ctx.log_info("#" + std::to_string(p.header.sequence) + " " + std::string(p.type_name()) + " " + p.to_json());
    ctx.emit_packet(kOut.name, p);
    return Status::ok();
  }

 private:
  bool print_ = false;
};

/// core.delay: holds each message for a fixed time before forwarding it (a slow consumer for tests).
class Delay : public Stage {
 public:
  static constexpr Input<AnyMessage> kIn{"in"};
  static constexpr Output<AnyMessage> kOut{"out"};
  struct Settings {
    std::int64_t sleep_us = 1000;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("sleep_us", &Settings::sleep_us, "time spent per message").range(0, 60e6);
  }
  static Contract contract() {
    Contract c("Sleeps sleep_us per message, then forwards it: a stand-in for a slow stage.");
    c.input(kIn, "messages of any type");
    c.output_like(kOut, "in", "the same messages");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    sleep_ = std::chrono::microseconds(s.sleep_us);
    return Status::ok();
  }
  Status process(Context& ctx) override {
    std::this_thread::sleep_for(sleep_);
    ctx.emit_packet(kOut.name, *ctx.packet(kIn.name));
    return Status::ok();
  }

 private:
  std::chrono::microseconds sleep_{1000};
};

/// core.fail: forwards messages and fails on purpose (error-handling tests and demos).
class Fail : public Stage {
 public:
  static constexpr Input<AnyMessage> kIn{"in"};
  static constexpr Output<AnyMessage> kOut{"out"};
  struct Settings {
    std::int64_t fail_at = -1;
    std::string mode = "error";
    bool fail_in_open = false;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("fail_at", &Settings::fail_at, "sequence number to fail on (-1: never)").at_least(-1);
    b.param("mode", &Settings::mode, "how to fail").one_of({"error", "throw"});
    b.param("fail_in_open", &Settings::fail_in_open, "fail in open() instead");
  }
  static Contract contract() {
    Contract c("Forwards messages, failing at sequence fail_at (status error, or a thrown exception), or in open().");
    c.input(kIn, "messages of any type");
    c.output_like(kOut, "in", "the same messages, up to the failure");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    fail_at_ = s.fail_at;
    throw_ = s.mode == "throw";
    if (s.fail_in_open) {
      if (throw_) throw std::runtime_error("core.fail: told to throw in open()");
      return Status::error("core.fail: told to fail in open()");
    }
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const Packet& p = *ctx.packet(kIn.name);
    if (static_cast<std::int64_t>(p.header.sequence) == fail_at_) {
      if (throw_) throw std::runtime_error("core.fail: thrown on purpose");
      return Status::error("core.fail: failed on purpose");
    }
    ctx.emit_packet(kOut.name, p);
    return Status::ok();
  }

 private:
  std::int64_t fail_at_ = -1;
  bool throw_ = false;
};

/// core.iterate: a loop in lockstep. Emits `start`, then each value that comes back on `feedback`, until
/// `count` values were emitted: x_{k+1} = g(x_k) where g is whatever the loop computes.
class Iterate : public Stage {
 public:
  static constexpr Input<Int> kFeedback{"feedback"};
  static constexpr Output<Int> kOut{"out"};
  struct Settings {
    std::int64_t start = 1;
    std::int64_t count = 10;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("start", &Settings::start, "first value");
    b.param("count", &Settings::count, "values to emit").range(1, 1e12);
  }
  static Contract contract() {
    Contract c("Emits start, then every value returned on its feedback input, one at a time, count values in all: "
               "the loop's result is deterministic however its stages are scheduled or distributed.");
    c.optional_input(kFeedback, "the loop's result for the last value (connect with feedback: true; absent at the first firing, and without "
                                "it the stage emits start alone)");
    c.output(kOut, "x_0 = start, x_k+1 = what came back for x_k");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    next_ = s.start;
    count_ = s.count;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (auto back = ctx.get(kFeedback)) next_ = back->value;
    else if (emitted_ > 0) return Status::wait();  // woken without the answer yet
    if (emitted_ == count_) return Status::stop();
    ctx.emit(kOut, Int{next_});
    ++emitted_;
    return Status::wait();
  }

 private:
  std::int64_t next_ = 1, count_ = 10, emitted_ = 0;
};

/// core.ping: round-trip probe. Emits a payload, waits for it (or anything) to come back, records the
/// round-trip time, repeats; reports rtt_p50_ns, rtt_p99_ns and rtt_max_ns.
class Ping : public Stage {
 public:
  static constexpr Input<AnyMessage> kEcho{"echo"};
  static constexpr Output<Blob> kOut{"out"};
  struct Settings {
    std::int64_t count = 1000;
    std::int64_t bytes = 64;
    std::int64_t warmup = 10;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("count", &Settings::count, "round trips").range(1, 1e9);
    b.param("bytes", &Settings::bytes, "payload size").range(0, 1LL << 31);
    b.param("warmup", &Settings::warmup, "first round trips left out of the statistics").at_least(0);
  }
  static Contract contract() {
    Contract c("Round-trip probe: sends a payload of `bytes` bytes, waits for the echo (feedback), `count` times; "
               "reports the round-trip percentiles as counters rtt_p50_ns, rtt_p99_ns, rtt_max_ns.");
    c.optional_input(kEcho, "what came back (connect with feedback: true; absent at the first firing)");
    c.output(kOut, "the payloads");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    count_ = s.count;
    warmup_ = s.warmup;
    auto blob = std::make_shared<Blob>();
    blob->bytes.assign(static_cast<std::size_t>(s.bytes), std::uint8_t{0x5A});
    blob_ = std::move(blob);
    rtt_.reserve(static_cast<std::size_t>(count_));
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const auto now = std::chrono::steady_clock::now();
    if (ctx.has(kEcho.name)) {
      if (received_++ >= warmup_) rtt_.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(now - sent_at_).count());
    } else if (sent_ > 0) {
      return Status::wait();
    }
    if (sent_ == count_ + warmup_) {
      report(ctx);
      return Status::stop();
    }
    sent_at_ = std::chrono::steady_clock::now();
    ctx.emit(kOut, blob_);
    ++sent_;
    return Status::wait();
  }

 private:
  void report(Context& ctx) {
    if (rtt_.empty()) return;
    std::sort(rtt_.begin(), rtt_.end());
    ctx.count("rtt_p50_ns", rtt_[rtt_.size() / 2]);
    ctx.count("rtt_p99_ns", rtt_[std::min(rtt_.size() - 1, rtt_.size() * 99 / 100)]);
    ctx.count("rtt_max_ns", rtt_.back());
  }
  std::int64_t count_ = 0, warmup_ = 0, sent_ = 0, received_ = 0;
  std::shared_ptr<const Blob> blob_;
  std::chrono::steady_clock::time_point sent_at_;
  std::vector<std::int64_t> rtt_;
};

/// core.jsonl_writer: one JSON object per message: header fields, type and payload.
class JsonlWriter : public Stage {
 public:
  static constexpr Input<AnyMessage> kIn{"in"};
  struct Settings {
    std::string path;
    bool stamp = false;
    std::int64_t flush_every = 0;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required("path", &Settings::path, "output file ('-' for stdout); parent directories are created");
    b.param("stamp", &Settings::stamp, "also write stamp_ns");
    b.param("flush_every", &Settings::flush_every, "flush after this many lines (0: at close only)").at_least(0);
  }
  static Contract contract() {
    Contract c("Writes one JSON line per message: {\"seq\", \"episode\", \"origin\", \"type\", \"data\"}; the stamp is left out "
               "unless stamp: true, so deterministic runs write identical files.");
    c.input(kIn, "messages of any type");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    path_ = s.path;
    stamp_ = s.stamp;
    flush_every_ = s.flush_every;
    if (path_ != "-") {
      const auto parent = std::filesystem::path(path_).parent_path();
      std::error_code ec;
      if (!parent.empty()) std::filesystem::create_directories(parent, ec);
      file_.open(path_, std::ios::out | std::ios::trunc);
      if (!file_) return Status::error("cannot open '" + path_ + "' for writing");
    }
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const Packet& p = *ctx.packet(kIn.name);
    line_.clear();
    line_ += "{\"seq\":" + std::to_string(p.header.sequence) + ",\"episode\":" + std::to_string(p.header.episode) + ",\"origin\":";
    detail::append_json_string(line_, ctx.stage_name(p.header.origin));
    if (stamp_) line_ += ",\"stamp_ns\":" + std::to_string(p.header.stamp_ns);
    line_ += ",\"type\":";
    detail::append_json_string(line_, p.type_name());
    line_ += ",\"data\":" + p.to_json() + "}\n";
    if (path_ == "-") {
      std::fwrite(line_.data(), 1, line_.size(), stdout);
    } else {
      file_ << line_;
      if (!file_) return Status::error("write to '" + path_ + "' failed");
    }
    if (flush_every_ > 0 && ++lines_ % flush_every_ == 0) {
      if (path_ == "-") std::fflush(stdout);
      else file_.flush();
    }
    return Status::ok();
  }
  void close() override {
    if (path_ == "-") std::fflush(stdout);
    else file_.close();
  }

 private:
  std::string path_;
  bool stamp_ = false;
  std::int64_t flush_every_ = 0, lines_ = 0;
  std::ofstream file_;
  std::string line_;
};

}  // namespace sgflow::core

SGFLOW_PLUGIN("sgflow_core",
              sgflow::stage_type<sgflow::core::Counter>("core.counter"),
              sgflow::stage_type<sgflow::core::Payload>("core.payload"),
              sgflow::stage_type<sgflow::core::Affine>("core.affine"),
              sgflow::stage_type<sgflow::core::AffineReal>("core.affine_real"),
              sgflow::stage_type<sgflow::core::ToReal>("core.to_real"),
              sgflow::stage_type<sgflow::core::Sum>("core.sum"),
              sgflow::stage_type<sgflow::core::Throttle>("core.throttle"),
              sgflow::stage_type<sgflow::core::Tee>("core.tee"),
              sgflow::stage_type<sgflow::core::Delay>("core.delay"),
              sgflow::stage_type<sgflow::core::Fail>("core.fail"),
              sgflow::stage_type<sgflow::core::Iterate>("core.iterate"),
              sgflow::stage_type<sgflow::core::Ping>("core.ping"),
              sgflow::stage_type<sgflow::core::JsonlWriter>("core.jsonl_writer"))
