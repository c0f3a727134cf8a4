// Internal: the executor. A pool of workers fires stages whose sync policy is satisfied; edges are
// bounded queues owned by the consuming stage. Nothing blocks inside a firing: a `block` edge exerts
// backpressure by not firing its producer while the edge is full, so backpressure reaches the sources
// and a pool of any size cannot deadlock. A worker that makes a consumer ready runs it next itself
// (no hand-off, no wake-up), which is what keeps a hop under a microsecond; only when the producer can
// fire again at once (a free-running source) does the worker keep the producer and hand the consumer to
// the pool, so a busy pipeline spreads over the workers instead of bouncing between them.
#pragma once

#include "graph_model.hpp"
#include "recorder.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <queue>
#include <string>
#include <thread>
#include <vector>

namespace sgflow::detail {

using Clock = std::chrono::steady_clock;

/// Guards a stage's queues and state. Its critical sections are a few dozen nanoseconds, so waiting
/// spins briefly (then yields) instead of sleeping in the kernel as a contended std::mutex does: that
/// futex round trip, paid per message, was what limited two workers to a fifth of one worker's
/// throughput.
class SpinLock {
 public:
  void lock() noexcept {
    for (int spins = 0;;) {
      if (!locked_.exchange(true, std::memory_order_acquire)) return;
      while (locked_.load(std::memory_order_relaxed)) {
        if (++spins < 128) pause();
        else std::this_thread::yield();
      }
    }
  }
  bool try_lock() noexcept { return !locked_.load(std::memory_order_relaxed) && !locked_.exchange(true, std::memory_order_acquire); }
  void unlock() noexcept { locked_.store(false, std::memory_order_release); }

 private:
  static void pause() noexcept {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#else
    std::this_thread::yield();
#endif
  }
  std::atomic<bool> locked_{false};
};

/// Log-linear histogram of durations in nanoseconds (about 3 % resolution, fixed memory).
class Histogram {
 public:
  void record(std::uint64_t ns);
  double percentile(double q) const;  // ns
  std::uint64_t count() const { return count_; }

 private:
  static constexpr int kSub = 32;
  static constexpr int kBuckets = 64 * kSub;
  static int bucket_of(std::uint64_t ns);
  static double value_of(int bucket);
  std::array<std::uint64_t, kBuckets> counts_{};
  std::uint64_t count_ = 0;
};

struct Queued {
  Packet packet;
  std::uint64_t arrival = 0;
  std::uint64_t flow = 0;  // --trace: the flow event linking the emitting firing to the consuming one (0: none)
};

struct InputState {
  bool connected = false;
  bool feedback = false;
  QueuePolicy policy = QueuePolicy::kBlock;
  std::size_t depth = kDefaultDepth;
  std::size_t producer = 0;
  std::deque<Queued> queue;
  std::atomic<std::size_t> size{0};  // mirrors queue.size(): the producer reads it without our lock
  bool eos = false;
  bool has_last = false;  // sync: latest keeps the last message of each input
  Packet last;
  std::uint64_t dropped = 0;
  std::uint64_t high_water = 0;
};

struct OutEdge {
  std::size_t consumer = 0;
  std::size_t input = 0;
  bool backpressure = false;  // block policy on a forward edge
  std::size_t depth = 0;
};

struct Node;
class Scheduler;

/// What a waker points at; cleared when the run ends so a late call does nothing.
struct WakeState {
  std::mutex mutex;
  Scheduler* scheduler = nullptr;
  Node* node = nullptr;
};

struct Node {
  std::size_t index = 0;
  const StageModel* model = nullptr;
  std::unique_ptr<Stage> stage;
  bool opened = false;
  bool reentrant = false;
  bool source = false;  // no connected forward inputs: fires on its own

  SpinLock mutex;
  std::vector<std::unique_ptr<InputState>> inputs;  // one per contract input
  std::vector<std::vector<OutEdge>> outputs;        // one list per contract output

  // Scheduling state, guarded by `mutex`.
  bool queued = false;  // in a run queue or a worker's next slot
  int inflight = 0;
  bool finishing = false;
  bool finished = false;
  bool self_stop = false;
  bool quiesce_stop = false;
  bool waiting = false;
  bool timer_armed = false;
  Clock::time_point not_before{};
  std::uint64_t next_sequence = 0;
  std::uint64_t next_call = 0;  // Context::firing() of the next call
  std::uint64_t arrivals = 0;
  std::shared_ptr<WakeState> wake_state;  // set once the stage asked for a waker
  bool external = false;                  // waits on events from outside the graph
  bool wake_pending = false;              // a waker call arrived during or since the last firing

  // Reentrant stages: outputs leave in the order the firings took their inputs, whatever order the
  // firings end in (a reorder buffer, at most one entry per firing in flight). Guarded by `mutex`.
  std::uint64_t next_ticket = 0;   // the next firing's place in that order
  std::uint64_t next_release = 0;  // the firing whose outputs leave next
  bool releasing = false;          // a worker is delivering released outputs; others only add theirs
  struct Held {
    std::vector<std::pair<std::size_t, Packet>> emitted;
    std::int64_t trace_ts = 0;   // --trace: where the firing's flow arrows start (its slice and worker)
    std::uint32_t worker = 0;
  };
  std::map<std::uint64_t, Held> held;  // by ticket: firings that finished before an earlier one

  // Statistics, guarded by `mutex`.
  std::uint64_t fired = 0;
  std::uint64_t messages_in = 0;
  std::uint64_t messages_out = 0;
  std::uint64_t errors = 0;
  Histogram process_time;
  std::uint64_t mean_ns = 0;         // recent mean firing time
  std::atomic<bool> heavy{false};    // mean_ns above the hand-off threshold (read without the lock)
  std::map<std::string, std::int64_t, std::less<>> counters;
};

// --trace records, kept per worker while the graph runs and written when it ends.
struct TraceEvent {  // one firing (a slice)
  std::uint32_t node;
  std::uint32_t worker;
  std::int64_t start_ns;
  std::int64_t duration_ns;
  std::uint64_t sequence;
  std::uint64_t episode;
};
struct TraceFlow {  // one end of a message's arrow: where it was emitted (out) or consumed
  std::uint64_t id;
  std::int64_t ts_ns;  // inside the firing's slice
  std::uint32_t worker;
  std::uint32_t node;   // out: the consumer the message was queued for
  std::uint32_t input;  // out: the consumer's input
  bool out;
};
struct TraceCounter {  // an edge's queue depth after a push or a pop
  std::uint32_t node;
  std::uint32_t input;
  std::int64_t ts_ns;
  std::uint64_t depth;
};
struct TracePhase {  // a lifecycle slice: open or close of one stage, the open and run phases
  std::string name;
  const char* category;
  std::int64_t tid;  // a worker, or kLifecycleTid
  std::int64_t start_ns;
  std::int64_t duration_ns;
};

class Scheduler {
 public:
  Scheduler(const GraphModel& model, RunOptions options);
  ~Scheduler();
  RunResult run();
  RunResult run_graph();  // run() without the recorder's set-up and close
  void request_stop();

  /// From any thread: fire `node` again (see Context::waker).
  void wake(Node& node);
  std::function<void()> waker_for(Node& node);

  // Used by the firing context.
  void log(const Node& node, std::string_view level, std::string_view text);
  const std::string& stage_name(std::uint32_t index) const;
  bool stop_requested() const { return stop_sources_.load() || abort_.load(); }
  bool deterministic() const { return options_.deterministic; }

  struct Worker;

 private:
  enum class Action { kNone, kFire, kFinish };
  struct Firing;

  void build();
  bool open_all(std::string& error);
  void worker_main(std::size_t index);
  std::size_t worker_count() const;  // the workers a run starts (options threads, deterministic)
  Node* next_job(Worker& worker);
  void run_job(Node& node);
  void fire(Node& node, std::unique_lock<SpinLock>& lock, std::vector<std::size_t>& pokes, std::vector<Node*>& ready);
  // The steps of fire().
  static constexpr std::size_t kMaxBatch = 32;  // messages one firing takes from a single-input queue
  struct CallTally {
    std::array<std::int64_t, kMaxBatch> durations{};
    std::size_t calls = 0, emitted = 0, skipped = 0;
    bool failed = false;  // the last call
    Status status = Status::ok();
  };
  void take_input(Node& node, Firing& f, std::size_t input, bool fresh, std::vector<std::size_t>& pokes);
  void take_inputs(Node& node, Firing& f, std::vector<std::size_t>& pokes);
  void take_batch(Node& node, Firing& f, std::vector<std::size_t>& pokes);
  CallTally call_stage(Node& node, Firing& f, std::vector<Node*>& ready);
  void trace_call(const Node& node, Firing& f, std::int64_t start, std::int64_t duration);
  bool report_failure(const Node& node, const Firing& f, const Status& status, const std::string& thrown);
  void account(Node& node, const Firing& f, const CallTally& tally);
  void finish(Node& node);

  Action evaluate(Node& node, std::vector<std::size_t>& pokes);
  bool backpressured(const Node& node) const;
  bool schedule_locked(Node& node, std::vector<std::size_t>& pokes);  // caller holds node.mutex
  void try_schedule(Node& node);
  void dispatch(Node& node);
  void poke(const std::vector<std::size_t>& producers);
  Packet pop_input(Node& node, std::size_t input, std::vector<std::size_t>& pokes, std::uint64_t* flow = nullptr);
  static constexpr std::uint32_t kThisWorker = static_cast<std::uint32_t>(-1);
  // `trace_worker`: the worker whose firing emitted the packet, for its --trace flow arrow (default: this one).
  void deliver(Node& node, std::size_t port, const Packet& packet, std::vector<Node*>& ready, std::int64_t trace_ts,
               std::uint32_t trace_worker = kThisWorker);
  void release_in_order(Node& node, std::uint64_t ticket, std::vector<std::pair<std::size_t, Packet>> emitted,
                        std::vector<Node*>& ready, std::int64_t trace_ts);
  void trace_queue(const Node& node, std::size_t input, std::size_t depth);
  void trace_phase(std::string name, const char* category, std::int64_t start_ns);
  void push_global(Node& node);
  Worker* take_idle_locked();
  void arm_timer(Node& node);
  void job_done();
  void on_idle();
  void record_error(const std::string& message);
  void write_trace();
  RunResult collect(RunResult::Outcome outcome, double seconds);

  const GraphModel& model_;
  RunOptions options_;
  std::vector<std::unique_ptr<Node>> nodes_;

  std::mutex queue_mutex_;
  std::condition_variable done_cv_;
  std::deque<Node*> run_queue_;
  std::atomic<std::size_t> queue_length_{0};
  using Timer = std::pair<Clock::time_point, Node*>;
  std::priority_queue<Timer, std::vector<Timer>, std::greater<Timer>> timers_;
  // Parked workers, the most recently parked last: work from outside goes to the last one (below).
  std::vector<Worker*> idle_;
  bool shutdown_ = false;
  bool done_ = false;

  std::atomic<std::int64_t> pending_{0};
  std::atomic<std::size_t> finished_count_{0};
  std::atomic<bool> stop_sources_{false};
  std::atomic<bool> abort_{false};
  std::atomic<bool> running_{false};
  std::mutex error_mutex_;
  std::string error_;
  std::mutex log_mutex_;

  std::vector<std::unique_ptr<Worker>> workers_;
  Clock::time_point start_{};

  bool tracing_ = false;                      // --trace given
  std::atomic<std::uint64_t> next_flow_{0};
  std::mutex trace_mutex_;                    // records made outside the workers
  std::vector<TraceCounter> shared_counters_;
  std::vector<TracePhase> shared_phases_;

  std::unique_ptr<Recorder> recorder_;  // --record
};

}  // namespace sgflow::detail
