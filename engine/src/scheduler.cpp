#include "scheduler.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SGFLOW_PAUSE() _mm_pause()
#else
#define SGFLOW_PAUSE() std::this_thread::yield()
#endif

namespace sgflow::detail {

namespace {
constexpr std::size_t kNoInput = static_cast<std::size_t>(-1);
constexpr std::size_t kMaxTraceEvents = 4'000'000;  // of each kind, per worker
constexpr std::int64_t kLifecycleTid = 1000;          // the trace's track of the open and run phases
// An idle worker polls the run queue this many times (a pause each, about 18 ns on the 2-core VM, so
// some 4 us) before it parks, where another worker may hand it work: a hand-off across cores costs
// 1-3 us, a futex wake-up tens. A single worker has no sibling to hand it anything, only outside
// threads (DDS listeners, timers) that wake it anyway: it parks at once. 2000 polls (37 us) made a
// 64 B DDS round trip 1.5x raw Fast DDS's on 2 cores, the spinning worker taking the core its
// process's receive thread needed (README, "Over DDS").
constexpr int kSpinsBeforeParking = 200;
// Stages whose firings take longer than this on average are worth handing to another worker (a
// cross-core hand-off costs 1-3 us on the 2-core machines this was measured on).
constexpr std::uint64_t kHeavyNs = 5000;

std::int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }
}  // namespace

// ---------------------------------------------------------------------------------------------------
// Histogram

int Histogram::bucket_of(std::uint64_t ns) {
  if (ns < static_cast<std::uint64_t>(kSub)) return static_cast<int>(ns);
  const int msb = 63 - std::countl_zero(ns);  // >= 5
  const int shift = msb - 5;
  const int sub = static_cast<int>((ns >> shift) & (kSub - 1));
  return std::min(kBuckets - 1, kSub + (shift * kSub) + sub);
}

double Histogram::value_of(int bucket) {
  if (bucket < kSub) return bucket;
  const int shift = (bucket - kSub) / kSub;
  const int sub = (bucket - kSub) % kSub;
  // Middle of the bucket's range.
  return std::ldexp(static_cast<double>(kSub + sub) + 0.5, shift);
}

void Histogram::record(std::uint64_t ns) {
  ++counts_[static_cast<std::size_t>(bucket_of(ns))];
  ++count_;
}

double Histogram::percentile(double q) const {
  if (count_ == 0) return 0;
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  std::uint64_t seen = 0;
  for (int b = 0; b < kBuckets; ++b) {
    seen += counts_[static_cast<std::size_t>(b)];
    if (seen >= std::max<std::uint64_t>(rank, 1)) return value_of(b);
  }
  return value_of(kBuckets - 1);
}

// ---------------------------------------------------------------------------------------------------
// Workers and firings

struct Scheduler::Worker {
  std::size_t index = 0;
  Node* next = nullptr;      // continuation: a consumer this worker made ready
  std::deque<Node*> local;  // more cheap jobs this worker made ready, run before the shared queue
  std::vector<TraceEvent> trace;
  std::vector<TraceFlow> flows;
  std::vector<TraceCounter> counters;
  std::vector<TracePhase> phases;
  std::thread thread;
  std::condition_variable wake;  // a parked worker waits on its own, under queue_mutex_
  bool signaled = false;         // taken off idle_ to run what was queued (under queue_mutex_)
};

namespace {
thread_local Scheduler::Worker* t_worker = nullptr;
}

struct Scheduler::Firing final : Context {
  Scheduler* scheduler = nullptr;
  Node* node = nullptr;
  std::vector<Packet> slots;
  std::vector<char> present;
  std::vector<char> is_fresh;
  std::vector<std::pair<std::size_t, Packet>> emitted;
  Header header;
  std::size_t trigger = kNoInput;  // the input whose sequence this firing carries
  std::chrono::nanoseconds delay{-1};
  std::vector<Packet> batch;                 // messages queued behind the trigger's, fired back to back
  std::vector<std::uint64_t> flows_in;       // --trace: the messages the next call consumes
  std::vector<std::uint64_t> batch_flows;    // --trace: one per batched message
  std::uint64_t ticket = 0;                  // reentrant stages: this firing's place in the output order
  std::uint64_t call = 0;                    // the current call's Context::firing()

  // The firing carries the sequence, stamp and episode of the message that triggered it.
  void adopt_trigger_header() {
    if (trigger == kNoInput) return;
    const Header& h = slots[trigger].header;
    header.sequence = h.sequence;
    header.stamp_ns = h.stamp_ns;
    header.episode = h.episode;
  }

  std::size_t input_index(std::string_view port) const {
    const auto& inputs = node->model->contract.inputs;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      if (inputs[i].name == port) return i;
    }
    return kNoInput;
  }
  const Packet* packet(std::string_view port) const override {
    const std::size_t i = input_index(port);
    return (i != kNoInput && present[i]) ? &slots[i] : nullptr;
  }
  bool fresh(std::string_view port) const override {
    const std::size_t i = input_index(port);
    return i != kNoInput && present[i] && is_fresh[i];
  }
  void emit_packet(std::string_view port, Packet packet) override {
    const auto& outputs = node->model->contract.outputs;
    for (std::size_t o = 0; o < outputs.size(); ++o) {
      if (outputs[o].name == port) {
        if (packet.payload == nullptr) throw std::invalid_argument("emitted an empty message on output '" + std::string(port) + "'");
        const std::string& declared = node->model->output_types[o];
        if (declared != kAnyType && packet.type_name() != declared) {
          throw std::invalid_argument("emitted a " + std::string(packet.type_name()) + " on output '" + std::string(port) +
                                      "', which carries " + declared);
        }
        emitted.emplace_back(o, std::move(packet));
        return;
      }
    }
    throw std::invalid_argument("emitted on output '" + std::string(port) + "', which its contract does not declare");
  }
  Header default_header() const override {
    Header h = header;
    if (node->source) h.stamp_ns = now_ns();
    return h;
  }
  std::uint64_t sequence() const override { return header.sequence; }
  const std::string& stage_id() const override { return node->model->id; }
  const std::string& stage_name(std::uint32_t origin) const override { return scheduler->stage_name(origin); }
  void log_info(std::string_view text) override { scheduler->log(*node, "info", text); }
  void log_warn(std::string_view text) override { scheduler->log(*node, "warn", text); }
  void count(std::string_view counter, std::int64_t delta) override {
    std::lock_guard lock(node->mutex);
    auto it = node->counters.find(counter);
    if (it == node->counters.end()) node->counters.emplace(std::string(counter), delta);
    else it->second += delta;
  }
  bool stop_requested() const override { return scheduler->stop_requested(); }
  bool deterministic() const override { return scheduler->deterministic(); }
  std::uint64_t firing() const override { return call; }
  void fire_again_after(std::chrono::nanoseconds d) override { delay = d; }
  std::function<void()> waker() override { return scheduler->waker_for(*node); }
};

// ---------------------------------------------------------------------------------------------------
// Construction

Scheduler::Scheduler(const GraphModel& model, RunOptions options) : model_(model), options_(std::move(options)) {
  tracing_ = !options_.trace_path.empty();
  build();
}

Scheduler::~Scheduler() {
  // Queued packets first, then stage instances: both before the caller can close any plugin library.
  for (auto& n : nodes_) {
    for (auto& in : n->inputs) {
      in->queue.clear();
      in->last = {};
    }
  }
  for (auto& n : nodes_) n->stage.reset();
}

void Scheduler::build() {
  for (std::size_t i = 0; i < model_.stages.size(); ++i) {
    auto node = std::make_unique<Node>();
    node->index = i;
    node->model = &model_.stages[i];
    node->reentrant = node->model->contract.reentrant && !options_.deterministic;
    for (std::size_t p = 0; p < node->model->contract.inputs.size(); ++p) node->inputs.push_back(std::make_unique<InputState>());
    node->outputs.resize(node->model->contract.outputs.size());
    nodes_.push_back(std::move(node));
  }
  for (const auto& e : model_.edges) {
    InputState& in = *nodes_[e.to_stage]->inputs[e.to_port];
    in.connected = true;
    in.feedback = e.feedback;
    in.policy = e.policy;
    in.depth = e.depth;
    in.producer = e.from_stage;
    nodes_[e.from_stage]->outputs[e.from_port].push_back(
        OutEdge{e.to_stage, e.to_port, e.policy == QueuePolicy::kBlock && !e.feedback, e.depth});
  }
  for (auto& n : nodes_) {
    n->source = std::none_of(n->inputs.begin(), n->inputs.end(), [](const auto& in) { return in->connected && !in->feedback; });
  }
}

const std::string& Scheduler::stage_name(std::uint32_t index) const {
  static const std::string unknown = "<unknown>";
  return index < model_.graph_stage_ids.size() ? model_.graph_stage_ids[index] : unknown;
}

void Scheduler::log(const Node& node, std::string_view level, std::string_view text) {
  if (options_.quiet) return;
  std::string line = "[" + std::string(level) + "] " + node.model->id + ": " + std::string(text);
  std::lock_guard lock(log_mutex_);
  if (options_.log) options_.log(line);
  else std::fprintf(stderr, "%s\n", line.c_str());
}

// ---------------------------------------------------------------------------------------------------
// Readiness

bool Scheduler::backpressured(const Node& node) const {
  for (const auto& port : node.outputs) {
    for (const OutEdge& e : port) {
      if (e.backpressure && nodes_[e.consumer]->inputs[e.input]->size.load(std::memory_order_acquire) >= e.depth) return true;
    }
  }
  return false;
}

Packet Scheduler::pop_input(Node& node, std::size_t input, std::vector<std::size_t>& pokes, std::uint64_t* flow) {
  InputState& in = *node.inputs[input];
  Packet p = std::move(in.queue.front().packet);
  if (flow != nullptr) *flow = in.queue.front().flow;
  in.queue.pop_front();
  const std::size_t before = in.size.fetch_sub(1, std::memory_order_acq_rel);
  if (tracing_) trace_queue(node, input, before - 1);
  // A producer held back by this edge is woken when the queue drains to half its depth, not at the first
  // free slot: it then refills in a burst instead of trading places with its consumer on every message.
  if (in.policy == QueuePolicy::kBlock && !in.feedback && before == in.depth / 2 + 1) pokes.push_back(in.producer);
  return p;
}

Scheduler::Action Scheduler::evaluate(Node& n, std::vector<std::size_t>& pokes) {
  if (n.finished || n.finishing) return Action::kNone;
  if (n.inflight > 0 && !n.reentrant) return Action::kNone;
  const Action finish = n.inflight == 0 ? Action::kFinish : Action::kNone;
  if (abort_.load() || n.self_stop) return finish;

  if (n.source) {
    // A stop request ends the sources; one fed from outside the graph (a DDS reader) carries on until
    // its peer's end-of-stream arrives, so a split graph drains across processes too.
    if ((stop_sources_.load() && !n.external) || n.quiesce_stop) return finish;
    if (n.waiting) {
      const bool arrived = std::any_of(n.inputs.begin(), n.inputs.end(), [](const auto& in) { return in->feedback && !in->queue.empty(); });
      if (!arrived) return Action::kNone;
      n.waiting = false;
    }
    if (backpressured(n)) return Action::kNone;
    if (!options_.deterministic && n.not_before != Clock::time_point{} && Clock::now() < n.not_before) {
      arm_timer(n);
      return Action::kNone;
    }
    return Action::kFire;
  }

  if (n.model->sync == SyncPolicy::kAll) {
    // Fire on a set of messages with one sequence number; older heads can never be matched: drop them.
    for (;;) {
      bool all_have = true;
      std::uint64_t newest = 0;
      for (const auto& in : n.inputs) {
        if (!in->connected || in->feedback) continue;
        if (in->queue.empty()) {
          all_have = false;
          break;
        }
        newest = std::max(newest, in->queue.front().packet.header.sequence);
      }
      if (!all_have) break;
      bool aligned = true;
      for (std::size_t i = 0; i < n.inputs.size(); ++i) {
        InputState& in = *n.inputs[i];
        if (!in.connected || in.feedback) continue;
        while (!in.queue.empty() && in.queue.front().packet.header.sequence < newest) {
          pop_input(n, i, pokes);
          ++in.dropped;
          aligned = false;
        }
      }
      if (aligned) return backpressured(n) ? Action::kNone : Action::kFire;
    }
    const bool exhausted = std::any_of(n.inputs.begin(), n.inputs.end(), [](const auto& in) {
      return in->connected && !in->feedback && in->eos && in->queue.empty();
    });
    return exhausted ? finish : Action::kNone;
  }

  // sync: latest and any
  bool any_pending = false;
  bool all_have_value = true;
  bool never = false;
  bool all_done = true;
  bool feedback_pending = false;
  bool feedback_open = false;  // a feedback producer that may still send
  for (const auto& in : n.inputs) {
    if (!in->connected) continue;
    if (in->feedback) {
      feedback_pending = feedback_pending || !in->queue.empty();
      feedback_open = feedback_open || !in->eos;
      continue;
    }
    const bool pending = !in->queue.empty();
    any_pending = any_pending || pending;
    if (!pending && !in->has_last) {
      all_have_value = false;
      if (in->eos) never = true;
    }
    if (!(in->eos && in->queue.empty())) all_done = false;
  }
  if (n.model->sync == SyncPolicy::kAny) {
    // Event-driven stages (sequencers, planners): every message fires, feedback included, whether or
    // not the other inputs have had one yet.
    if (any_pending || feedback_pending) return backpressured(n) ? Action::kNone : Action::kFire;
    // With its forward inputs exhausted it still waits for its loop, until the loop's producers end or
    // the graph goes idle (nothing can send it anything).
    return all_done && (!feedback_open || n.quiesce_stop) ? finish : Action::kNone;
  }
  if (any_pending && all_have_value && !never) return backpressured(n) ? Action::kNone : Action::kFire;
  return (all_done || never) ? finish : Action::kNone;
}

bool Scheduler::schedule_locked(Node& n, std::vector<std::size_t>& pokes) {
  if (n.queued) return false;
  if (evaluate(n, pokes) == Action::kNone) return false;
  n.queued = true;
  pending_.fetch_add(1, std::memory_order_acq_rel);
  return true;
}

void Scheduler::try_schedule(Node& n) {
  std::vector<std::size_t> pokes;
  bool scheduled = false;
  {
    std::lock_guard lock(n.mutex);
    scheduled = schedule_locked(n, pokes);
  }
  poke(pokes);
  if (scheduled) dispatch(n);
}

void Scheduler::poke(const std::vector<std::size_t>& producers) {
  for (std::size_t p : producers) try_schedule(*nodes_[p]);
}

void Scheduler::dispatch(Node& n) {
  // Cheap work stays on the worker that made it ready: next, or this worker's own backlog. Expensive
  // work is offered to the pool, where it is worth a hand-off to another core, unless this worker has
  // nothing else to do: then it runs here next, where its input is still in this core's cache. Handing
  // a 4 MiB message that this worker had just decoded to the other core doubled the copy that
  // serializes it (a DDS writer firing of 1.4 ms against 0.7 ms) and made a 4 MiB ping-pong over DDS
  // with two workers per partition 1.8x raw Fast DDS's (README, "Over DDS"). Reentrant work always goes
  // to the pool, so that its firings can overlap.
  const bool idle_here = t_worker != nullptr && t_worker->next == nullptr && t_worker->local.empty();
  if (t_worker != nullptr && !n.reentrant && (!n.heavy.load(std::memory_order_relaxed) || idle_here)) {
    if (t_worker->next == nullptr) t_worker->next = &n;
    else t_worker->local.push_back(&n);
    return;
  }
  push_global(n);
}

void Scheduler::push_global(Node& n) {
  Worker* w = nullptr;
  {
    std::lock_guard lock(queue_mutex_);
    run_queue_.push_back(&n);
    queue_length_.fetch_add(1, std::memory_order_release);
    w = take_idle_locked();
  }
  // Notified after the unlock: a worker woken while the lock is still held goes straight back to
  // sleep on the mutex (a second futex round trip for every message an outside thread hands over).
  // No wake-up is lost: a parked worker re-checks run_queue_ under the lock before it waits again.
  if (w != nullptr) w->wake.notify_one();
}

Scheduler::Worker* Scheduler::take_idle_locked() {
  // The most recently parked worker: its core's caches still hold what it last touched (a DDS reader's
  // decoded payload, the writer's serialization buffers), and the others stay parked. Waking them in
  // turn, as one shared condition variable does, moved every 1 MiB message of a DDS ping-pong with two
  // workers per partition to the other core and back: its writer firing took 348 us against 170 us with
  // one worker, and the round trip was 1.5x raw Fast DDS's (README, "Over DDS").
  if (idle_.empty()) return nullptr;
  Worker* w = idle_.back();
  idle_.pop_back();
  w->signaled = true;
  return w;
}

void Scheduler::arm_timer(Node& n) {
  if (n.timer_armed) return;
  n.timer_armed = true;
  pending_.fetch_add(1, std::memory_order_acq_rel);
  Worker* w = nullptr;
  {
    std::lock_guard lock(queue_mutex_);
    timers_.emplace(n.not_before, &n);
    // A parked worker waits for the earliest timer it saw; this one may be earlier. With none parked,
    // a worker looks at the timers before it parks.
    w = take_idle_locked();
  }
  if (w != nullptr) w->wake.notify_one();
}

// ---------------------------------------------------------------------------------------------------
// Running a job

void Scheduler::run_job(Node& n) {
  std::vector<std::size_t> pokes;
  std::vector<Node*> ready;  // consumers this firing made ready (already marked queued)
  std::unique_lock lock(n.mutex);
  n.queued = false;
  const Action action = evaluate(n, pokes);
  if (action == Action::kFinish) n.finishing = true;
  bool again = false;
  if (action == Action::kFire) {
    fire(n, lock, pokes, ready);  // returns with the lock held again
    again = !n.queued && evaluate(n, pokes) != Action::kNone;
    if (again) {
      n.queued = true;
      pending_.fetch_add(1, std::memory_order_acq_rel);
    }
  }
  lock.unlock();
  poke(pokes);
  // A producer that can fire again right away goes first (it refills in a burst); then its consumers.
  if (again) dispatch(n);
  for (Node* c : ready) dispatch(*c);
  if (action == Action::kFinish) finish(n);
  job_done();
}

// fire() in steps: take the inputs (and a batch behind them) under the node's lock, call the stage
// without it, then account for the calls under the lock again.

void Scheduler::take_input(Node& n, Firing& f, std::size_t i, bool fresh, std::vector<std::size_t>& pokes) {
  std::uint64_t flow = 0;
  f.slots[i] = pop_input(n, i, pokes, &flow);
  if (flow != 0) f.flows_in.push_back(flow);
  f.present[i] = 1;
  f.is_fresh[i] = fresh ? 1 : 0;
  ++n.messages_in;
}

void Scheduler::take_inputs(Node& n, Firing& f, std::vector<std::size_t>& pokes) {
  if (n.source) {
    f.header.sequence = n.next_sequence++;
  } else if (n.model->sync == SyncPolicy::kAll) {
    for (std::size_t i = 0; i < n.inputs.size(); ++i) {
      if (n.inputs[i]->connected && !n.inputs[i]->feedback) {
        take_input(n, f, i, true, pokes);
        if (f.trigger == kNoInput) f.trigger = i;
      }
    }
  } else {
    std::size_t chosen = kNoInput;
    for (std::size_t i = 0; i < n.inputs.size(); ++i) {
      const InputState& in = *n.inputs[i];
      if (!in.connected || in.feedback || in.queue.empty()) continue;
      if (chosen == kNoInput || in.queue.front().arrival < n.inputs[chosen]->queue.front().arrival) chosen = i;
    }
    for (std::size_t i = 0; i < n.inputs.size(); ++i) {
      InputState& in = *n.inputs[i];
      if (!in.connected || in.feedback) continue;
      if (i == chosen || (!in.has_last && !in.queue.empty())) {
        // The chosen (oldest) message, and the first message of an input that has had none yet.
        take_input(n, f, i, true, pokes);
        in.last = f.slots[i];
        in.has_last = true;
      } else if (in.has_last) {
        f.slots[i] = in.last;
        f.present[i] = 1;
      }
    }
    f.trigger = chosen;
  }
  for (std::size_t i = 0; i < n.inputs.size(); ++i) {
    if (n.inputs[i]->feedback && !n.inputs[i]->queue.empty()) take_input(n, f, i, true, pokes);
  }
  f.adopt_trigger_header();
}

// A node with one forward input (sync all, no feedback, not reentrant) takes the messages queued
// behind this one now, under this one lock hold, and fires on them back to back: the hand-off cost
// between a producer's worker and this one is paid once per batch instead of once per message.
void Scheduler::take_batch(Node& n, Firing& f, std::vector<std::size_t>& pokes) {
  if (n.source || n.reentrant || n.model->sync != SyncPolicy::kAll || f.trigger == kNoInput) return;
  std::size_t forward = 0;
  bool feedback = false;
  for (const auto& in : n.inputs) {
    if (!in->connected) continue;
    if (in->feedback) feedback = true;
    else ++forward;
  }
  if (forward != 1 || feedback) return;
  InputState& in = *n.inputs[f.trigger];
  while (f.batch.size() + 1 < kMaxBatch && !in.queue.empty()) {
    std::uint64_t flow = 0;
    f.batch.push_back(pop_input(n, f.trigger, pokes, &flow));
    if (tracing_) f.batch_flows.push_back(flow);
    ++n.messages_in;
  }
}

// --trace: the call's slice, and the ends of the flows of the messages it consumed.
void Scheduler::trace_call(const Node& n, Firing& f, std::int64_t start, std::int64_t duration) {
  if (tracing_ && t_worker != nullptr) {
    const std::int64_t middle = start + duration / 2;
    const auto worker = static_cast<std::uint32_t>(t_worker->index);
    if (t_worker->trace.size() < kMaxTraceEvents) {
      t_worker->trace.push_back({static_cast<std::uint32_t>(n.index), worker, start, duration, f.header.sequence, f.header.episode});
    }
    for (const std::uint64_t id : f.flows_in) {
      if (t_worker->flows.size() < kMaxTraceEvents) t_worker->flows.push_back({id, middle, worker, 0, 0, false});
    }
  }
  f.flows_in.clear();
}

// A failed call: skipped with a warning (on_error: skip, returns true) or recorded as the run's error.
bool Scheduler::report_failure(const Node& n, const Firing& f, const Status& status, const std::string& thrown) {
  std::string where = "stage '" + n.model->id + "' (" + n.model->type + ")";
  if (f.trigger != kNoInput) {
    where += " on input '" + n.model->contract.inputs[f.trigger].name + "' message sequence " + std::to_string(f.header.sequence);
  } else {
    where += " at firing " + std::to_string(f.header.sequence);
  }
  const std::string what = thrown.empty() ? status.message() : "exception: " + thrown;
  if (n.model->on_error == OnError::kSkip) {
    log(n, "warn", "error skipped (on_error: skip) " + where + ": " + what);
    return true;
  }
  record_error(where + ": " + what);
  return false;
}

// Calls the stage on the firing's inputs, then on each batched message, delivering what each call
// emitted; stops early after a stop or a failure that stops the stage.
Scheduler::CallTally Scheduler::call_stage(Node& n, Firing& f, std::vector<Node*>& ready) {
  CallTally t;
  for (std::size_t next = 0;;) {
    const std::int64_t start = now_ns();
    std::string thrown;
    try {
      t.status = n.stage->process(f);
    } catch (const std::exception& e) {
      thrown = e.what();
    } catch (...) {
      thrown = "unknown exception";
    }
    const std::int64_t duration = now_ns() - start;
    t.durations[t.calls++] = duration;
    trace_call(n, f, start, duration);
    t.failed = !thrown.empty() || t.status.is_error();
    if (t.failed) {
      if (report_failure(n, f, t.status, thrown)) ++t.skipped;
      f.emitted.clear();
    }
    const std::int64_t middle = start + duration / 2;  // where this slice's flow events bind
    t.emitted += f.emitted.size();
    if (n.reentrant) {
      // Never batched (take_batch), so this is the firing's only call.
      release_in_order(n, f.ticket, std::move(f.emitted), ready, middle);
      f.emitted.clear();
    } else {
      for (const auto& [port, packet] : f.emitted) deliver(n, port, packet, ready, middle);
    }
    const bool stop = (t.failed && n.model->on_error == OnError::kStop) || (!t.failed && t.status.code() == Status::Code::kStop);
    if (stop || next == f.batch.size()) break;
    if (tracing_ && f.batch_flows[next] != 0) f.flows_in.push_back(f.batch_flows[next]);
    f.slots[f.trigger] = std::move(f.batch[next++]);
    ++f.call;
    f.emitted.clear();
    f.adopt_trigger_header();
    t.failed = false;
  }
  return t;
}

// Under the node's lock: statistics, the heavy-stage classification, and what the last call asked for.
void Scheduler::account(Node& n, const Firing& f, const CallTally& t) {
  --n.inflight;
  n.fired += t.calls;
  for (std::size_t i = 0; i < t.calls; ++i) {
    const auto d = static_cast<std::uint64_t>(std::max<std::int64_t>(t.durations[i], 0));
    n.process_time.record(d);
    n.mean_ns = n.mean_ns - n.mean_ns / 8 + d / 8;  // exponentially weighted, over ~8 firings
  }
  // Deterministic runs never classify by time, so their order does not depend on the clock.
  n.heavy.store(!options_.deterministic && n.mean_ns > kHeavyNs, std::memory_order_relaxed);
  n.messages_out += t.emitted;
  n.errors += t.skipped;
  if (t.calls < f.batch.size() + 1) n.inputs[f.trigger]->dropped += f.batch.size() + 1 - t.calls;  // after a stop or an error
  if (!t.failed) {
    if (t.status.code() == Status::Code::kStop) n.self_stop = true;
    // A reentrant source's wait stands only from its latest firing: a later one took its inputs after
    // this one's and reports the stage's state after it (it may have taken the feedback this one lacked).
    const bool latest = !n.reentrant || f.ticket + 1 == n.next_ticket;
    if (t.status.code() == Status::Code::kWait && n.source && latest) n.waiting = !n.wake_pending;
  }
  if (f.delay.count() >= 0) n.not_before = Clock::now() + f.delay;
}

void Scheduler::fire(Node& n, std::unique_lock<SpinLock>& lock, std::vector<std::size_t>& pokes, std::vector<Node*>& ready) {
  Firing f;
  f.scheduler = this;
  f.node = &n;
  f.slots.resize(n.inputs.size());
  f.present.assign(n.inputs.size(), 0);
  f.is_fresh.assign(n.inputs.size(), 0);
  f.header.origin = static_cast<std::uint32_t>(n.model->graph_index);
  n.wake_pending = false;
  take_inputs(n, f, pokes);
  take_batch(n, f, pokes);
  if (n.reentrant) f.ticket = n.next_ticket++;
  f.call = n.next_call;
  n.next_call += f.batch.size() + 1;
  ++n.inflight;
  // A reentrant stage may start another firing on another worker right away.
  if (n.reentrant && !n.queued && evaluate(n, pokes) == Action::kFire) {
    n.queued = true;
    pending_.fetch_add(1, std::memory_order_acq_rel);
    lock.unlock();
    push_global(n);
  } else {
    lock.unlock();
  }
  poke(pokes);
  pokes.clear();
  const CallTally tally = call_stage(n, f, ready);
  lock.lock();
  account(n, f, tally);
}

std::function<void()> Scheduler::waker_for(Node& n) {
  std::shared_ptr<WakeState> state;
  {
    std::lock_guard lock(n.mutex);
    if (!n.wake_state) {
      n.wake_state = std::make_shared<WakeState>();
      n.wake_state->scheduler = this;
      n.wake_state->node = &n;
      n.external = true;
    }
    state = n.wake_state;
  }
  return [state] {
    std::lock_guard lock(state->mutex);
    if (state->scheduler != nullptr) state->scheduler->wake(*state->node);
  };
}

void Scheduler::wake(Node& n) {
  std::vector<std::size_t> pokes;
  bool scheduled = false;
  {
    std::lock_guard lock(n.mutex);
    if (n.finished || n.finishing) return;
    n.wake_pending = true;
    n.waiting = false;
    scheduled = schedule_locked(n, pokes);
  }
  poke(pokes);
  if (scheduled) dispatch(n);
}

void Scheduler::deliver(Node& n, std::size_t port, const Packet& packet, std::vector<Node*>& ready, std::int64_t trace_ts,
                        std::uint32_t trace_worker) {
  if (recorder_) {
    if (const int channel = recorder_->channels()[n.index][port]; channel >= 0) {
      // Each worker has its own queue to the recorder; a thread that is not one of ours uses the shared one.
      const std::size_t lane = t_worker != nullptr && t_worker->index < workers_.size() && workers_[t_worker->index].get() == t_worker
                                   ? t_worker->index
                                   : workers_.size();
      recorder_->record(lane, channel, packet);
    }
  }
  for (const OutEdge& e : n.outputs[port]) {
    Node& c = *nodes_[e.consumer];
    std::vector<std::size_t> pokes;
    bool scheduled = false;
    {
      std::lock_guard lock(c.mutex);
      InputState& in = *c.inputs[e.input];
      if (c.finished || c.finishing) {
        ++in.dropped;
        continue;
      }
      if (in.policy != QueuePolicy::kBlock) {
        while (in.queue.size() >= in.depth) {
          in.queue.pop_front();
          in.size.fetch_sub(1, std::memory_order_acq_rel);
          ++in.dropped;
        }
      }
      std::uint64_t flow = 0;
      if (tracing_ && t_worker != nullptr && t_worker->flows.size() < kMaxTraceEvents) {
        flow = ++next_flow_;
        t_worker->flows.push_back({flow, trace_ts, trace_worker == kThisWorker ? static_cast<std::uint32_t>(t_worker->index) : trace_worker,
                                   static_cast<std::uint32_t>(e.consumer),
                                   static_cast<std::uint32_t>(e.input), true});
      }
      in.queue.push_back(Queued{packet, c.arrivals++, flow});
      const std::size_t size = in.size.fetch_add(1, std::memory_order_acq_rel) + 1;
      in.high_water = std::max<std::uint64_t>(in.high_water, size);
      if (tracing_) trace_queue(c, e.input, size);
      scheduled = schedule_locked(c, pokes);
    }
    poke(pokes);
    if (scheduled) ready.push_back(&c);
  }
}

// A reentrant stage's firing ends: its outputs wait until every earlier firing's have left, so consumers
// see them in sequence order (a `sync: all` join downstream would otherwise drop them). One worker at a
// time delivers; one that finds another delivering leaves its outputs to it. A failed or skipped firing
// releases an empty list, so nothing waits on it. Every firing releases before it is accounted, so the
// stage's end-of-stream (inflight == 0) follows its last output.
void Scheduler::release_in_order(Node& n, std::uint64_t ticket, std::vector<std::pair<std::size_t, Packet>> emitted,
                                 std::vector<Node*>& ready, std::int64_t trace_ts) {
  {
    std::lock_guard lock(n.mutex);
    Node::Held h;
    h.emitted = std::move(emitted);
    h.trace_ts = trace_ts;
    h.worker = t_worker != nullptr ? static_cast<std::uint32_t>(t_worker->index) : 0;
    n.held.emplace(ticket, std::move(h));
    if (n.releasing) return;
    n.releasing = true;
  }
  std::vector<std::pair<std::uint64_t, Node::Held>> due;
  std::vector<Node*> made_ready;
  for (;;) {
    due.clear();
    {
      std::lock_guard lock(n.mutex);
      while (!n.held.empty() && n.held.begin()->first == n.next_release) {
        due.emplace_back(n.held.begin()->first, std::move(n.held.begin()->second));
        n.held.erase(n.held.begin());
        ++n.next_release;
      }
      if (due.empty()) {
        n.releasing = false;
        return;
      }
    }
    for (const auto& [t, h] : due) {
      // This firing's consumers run next on this worker, as for any stage. Those that other firings'
      // outputs made ready go to the pool at once: this worker may go on delivering for a while.
      std::vector<Node*>& into = t == ticket ? ready : made_ready;
      for (const auto& [port, packet] : h.emitted) deliver(n, port, packet, into, h.trace_ts, h.worker);
      for (Node* c : made_ready) push_global(*c);
      made_ready.clear();
    }
  }
}

void Scheduler::finish(Node& n) {
  std::vector<std::size_t> pokes;
  {
    std::lock_guard lock(n.mutex);
    for (std::size_t i = 0; i < n.inputs.size(); ++i) {
      InputState& in = *n.inputs[i];
      // Leftovers on a feedback edge are the loop's last output after the loop ended: not drops.
      while (!in.queue.empty()) {
        pop_input(n, i, pokes);
        if (!in.feedback) ++in.dropped;
      }
      in.last = {};
    }
  }
  poke(pokes);
  if (n.opened) {
    const std::int64_t close_start = tracing_ ? now_ns() : 0;
    struct TraceClose {  // records the close() slice however close() ends
      Scheduler* self;
      const Node* node;
      std::int64_t start;
      ~TraceClose() {
        if (self->tracing_) self->trace_phase("close " + node->model->id, "close", start);
      }
    } trace_close{this, &n, close_start};
    try {
      n.stage->close();
    } catch (const std::exception& e) {
      record_error("stage '" + n.model->id + "' (" + n.model->type + "): close() threw: " + e.what());
    } catch (...) {
      record_error("stage '" + n.model->id + "' (" + n.model->type + "): close() threw an unknown exception");
    }
  }
  {
    std::lock_guard lock(n.mutex);
    n.finished = true;
  }
  for (const auto& port : n.outputs) {
    for (const OutEdge& e : port) {
      Node& c = *nodes_[e.consumer];
      std::vector<std::size_t> cpokes;
      bool scheduled = false;
      {
        std::lock_guard lock(c.mutex);
        c.inputs[e.input]->eos = true;
        scheduled = schedule_locked(c, cpokes);
      }
      poke(cpokes);
      if (scheduled) dispatch(c);
    }
  }
  finished_count_.fetch_add(1, std::memory_order_acq_rel);
}

void Scheduler::job_done() {
  if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) on_idle();
}

void Scheduler::on_idle() {
  if (finished_count_.load() == nodes_.size()) {
    std::lock_guard lock(queue_mutex_);
    done_ = true;
    done_cv_.notify_all();
    return;
  }
  // A stage waiting on events from outside the graph (a DDS reader, a device) can still make
  // progress: wait for it, using no CPU.
  for (auto& node : nodes_) {
    std::lock_guard lock(node->mutex);
    if (node->external && !node->finished && !abort_.load()) return;
  }
  // Nothing can make progress: the remaining sources wait on feedback that cannot come. Stop them;
  // end-of-stream then drains the rest of the graph.
  pending_.fetch_add(1, std::memory_order_acq_rel);
  bool any = false;
  for (auto& node : nodes_) {
    Node& n = *node;
    std::vector<std::size_t> pokes;
    bool scheduled = false;
    {
      std::lock_guard lock(n.mutex);
      if (n.finished) continue;
      if (!n.quiesce_stop && (n.source || n.model->sync == SyncPolicy::kAny)) any = true;
      n.quiesce_stop = true;
      scheduled = schedule_locked(n, pokes);
    }
    poke(pokes);
    if (scheduled) dispatch(n);
  }
  if (!any && !abort_.load()) {
    std::string stuck;
    for (auto& n : nodes_) {
      std::lock_guard lock(n->mutex);
      if (!n->finished) stuck += (stuck.empty() ? "" : ", ") + n->model->id;
    }
    record_error("the graph stalled with stages still open: " + stuck);
  }
  job_done();
}

void Scheduler::record_error(const std::string& message) {
  {
    std::lock_guard lock(error_mutex_);
    if (!error_.empty()) return;
    error_ = message;
  }
  abort_.store(true);
  for (auto& n : nodes_) try_schedule(*n);
}

void Scheduler::request_stop() {
  // Recorded whether or not the workers run yet: a stop that arrives while the stages are being opened
  // (or before run()) ends the run as soon as the opening is done, without firing anything.
  if (stop_sources_.exchange(true)) abort_.store(true);
  if (!running_.load()) return;
  pending_.fetch_add(1, std::memory_order_acq_rel);
  for (auto& n : nodes_) {
    {
      // A stage waiting on outside events fires once more, so it can see stop_requested().
      std::lock_guard lock(n->mutex);
      if (n->external) n->waiting = false;
    }
    try_schedule(*n);
  }
  job_done();
}

Node* Scheduler::next_job(Worker& w) {
  if (w.next != nullptr) {
    Node* n = w.next;
    w.next = nullptr;
    return n;
  }
  if (!w.local.empty()) {
    Node* n = w.local.front();
    w.local.pop_front();
    return n;
  }
  const int spins = workers_.size() > 1 ? kSpinsBeforeParking : 0;
  for (int spin = 0; spin < spins && queue_length_.load(std::memory_order_acquire) == 0; ++spin) {
    SGFLOW_PAUSE();
  }
  std::unique_lock lock(queue_mutex_);
  for (;;) {
    if (shutdown_) return nullptr;
    if (const auto now = Clock::now(); !timers_.empty() && timers_.top().first <= now) {
      Node* n = timers_.top().second;
      timers_.pop();
      // This worker takes one due timer and runs what it makes ready: another due timer, or queued work
      // whose wake-up this worker may have used, goes to the next parked worker rather than waiting.
      Worker* other = !run_queue_.empty() || (!timers_.empty() && timers_.top().first <= now) ? take_idle_locked() : nullptr;
      lock.unlock();
      if (other != nullptr) other->wake.notify_one();
      {
        std::lock_guard nlock(n->mutex);
        n->timer_armed = false;
      }
      try_schedule(*n);
      job_done();
      if (w.next != nullptr) {
        Node* next = w.next;
        w.next = nullptr;
        return next;
      }
      if (!w.local.empty()) {
        Node* next = w.local.front();
        w.local.pop_front();
        return next;
      }
      lock.lock();
      continue;
    }
    if (!run_queue_.empty()) {
      Node* n = run_queue_.front();
      run_queue_.pop_front();
      queue_length_.fetch_sub(1, std::memory_order_release);
      return n;
    }
    w.signaled = false;
    idle_.push_back(&w);
    if (timers_.empty()) w.wake.wait(lock, [&] { return w.signaled; });
    else w.wake.wait_until(lock, timers_.top().first, [&] { return w.signaled; });
    // Timed out for a timer: off the idle list before it looks again (signaled ones were taken off).
    if (!w.signaled) idle_.erase(std::find(idle_.begin(), idle_.end(), &w));
  }
}

void Scheduler::worker_main(std::size_t index) {
  Worker& w = *workers_[index];
  t_worker = &w;
  while (Node* n = next_job(w)) run_job(*n);
  t_worker = nullptr;
}

// ---------------------------------------------------------------------------------------------------
// The run

bool Scheduler::open_all(std::string& error) {
  for (auto& node : nodes_) {
    Node& n = *node;
    // Interrupted while opening: the rest stays unopened (and is never fired or closed); the run that
    // follows ends the sources at once, so nothing fires.
    if (stop_sources_.load()) return true;
    const std::string where = "stage '" + n.model->id + "' (" + n.model->type + ")";
    struct TraceOpen {  // records the open() slice however open() ends
      Scheduler* self;
      const Node* node;
      std::int64_t start;
      ~TraceOpen() {
        if (self->tracing_) self->trace_phase("open " + node->model->id, "open", start);
      }
    } trace_open{this, &n, tracing_ ? now_ns() : 0};
    try {
      n.stage = n.model->descriptor->create();
      if (!n.stage) {
        error = where + ": its factory returned no instance";
        return false;
      }
      Status s = n.stage->open(n.model->params);
      if (s.is_error()) {
        error = where + ": open failed: " + s.message();
        return false;
      }
      n.opened = true;
    } catch (const std::exception& e) {
      error = where + ": open threw: " + e.what();
      return false;
    } catch (...) {
      error = where + ": open threw an unknown exception";
      return false;
    }
  }
  return true;
}

std::size_t Scheduler::worker_count() const {
  const int threads = options_.deterministic ? 1 : options_.threads;
  return threads > 0 ? static_cast<std::size_t>(threads) : std::max(1u, std::thread::hardware_concurrency());
}

RunResult Scheduler::run() {
  // A run started from inside a stage (a stage that runs a pipeline of its own) is on a worker of
  // another scheduler: its thread's worker is not ours, and what this run makes ready must not go to
  // that worker's local queue, which nothing drains while it waits here. Restored when the run ends.
  struct OuterWorker {
    Worker* saved = t_worker;
    OuterWorker() { t_worker = nullptr; }
    ~OuterWorker() { t_worker = saved; }
    OuterWorker(const OuterWorker&) = delete;
    OuterWorker& operator=(const OuterWorker&) = delete;
  } outer;
  start_ = Clock::now();
  if (!options_.record_path.empty()) {
    try {
      recorder_ = std::make_unique<Recorder>(model_, options_, worker_count());
    } catch (const std::exception& e) {
      RunResult r = collect(RunResult::Outcome::kFailed, 0);
      r.error = e.what();
      return r;
    }
  }
  RunResult r = run_graph();
  if (recorder_) {
    const std::string error = recorder_->close();
    r.record_path = recorder_->path();
    r.record_messages = recorder_->written();
    r.record_dropped = recorder_->dropped();
    r.record_bytes = recorder_->file_bytes();
    if (!error.empty() && r.outcome == RunResult::Outcome::kCompleted) {
      r.outcome = RunResult::Outcome::kFailed;
      r.error = error;
    }
    recorder_.reset();
  }
  return r;
}

RunResult Scheduler::run_graph() {
  std::string open_error;
  const std::int64_t open_start = now_ns();
  const bool opened = open_all(open_error);
  if (tracing_) trace_phase("open", "phase", open_start);
  if (!opened) {
    for (auto it = nodes_.rbegin(); it != nodes_.rend(); ++it) {
      if ((*it)->opened) {
        try {
          (*it)->stage->close();
        } catch (...) {
        }
      }
    }
    if (tracing_) write_trace();
    RunResult r = collect(RunResult::Outcome::kFailed, 0);
    r.error = open_error;
    return r;
  }
  const std::int64_t run_start = now_ns();

  const std::size_t threads = worker_count();
  pending_.fetch_add(1);  // held by this thread until the sources are queued (before running_: see request_stop)
  running_.store(true);
  for (auto& n : nodes_) {
    if (n->source) try_schedule(*n);
  }
  for (std::size_t i = 0; i < threads; ++i) {
    auto w = std::make_unique<Worker>();
    w->index = i;
    workers_.push_back(std::move(w));
  }
  for (std::size_t i = 0; i < workers_.size(); ++i) workers_[i]->thread = std::thread([this, i] { worker_main(i); });
  job_done();

  {
    std::unique_lock lock(queue_mutex_);
    auto last_progress = Clock::now();
    while (!done_) {
      if (options_.progress_period.count() > 0 && !options_.quiet) {
        done_cv_.wait_for(lock, std::chrono::milliseconds(100));
        if (!done_ && Clock::now() - last_progress >= options_.progress_period) {
          last_progress = Clock::now();
          lock.unlock();
          std::uint64_t fired = 0;
          for (auto& n : nodes_) {
            std::lock_guard nlock(n->mutex);
            fired += n->fired;
          }
          const double t = std::chrono::duration<double>(Clock::now() - start_).count();
          std::fprintf(stderr, "[sgflow] %.1f s: %llu firings, %zu/%zu stages finished\n", t,
                       static_cast<unsigned long long>(fired), finished_count_.load(), nodes_.size());
          lock.lock();
        }
      } else {
        done_cv_.wait(lock);
      }
    }
    shutdown_ = true;
    while (Worker* w = take_idle_locked()) w->wake.notify_one();
  }
  for (auto& w : workers_) w->thread.join();
  running_.store(false);
  if (tracing_) trace_phase("run", "phase", run_start);
  for (auto& n : nodes_) {
    if (!n->wake_state) continue;
    std::lock_guard lock(n->wake_state->mutex);
    n->wake_state->scheduler = nullptr;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  if (!options_.trace_path.empty()) write_trace();

  RunResult::Outcome outcome = RunResult::Outcome::kCompleted;
  std::string error;
  {
    std::lock_guard lock(error_mutex_);
    error = error_;
  }
  if (!error.empty()) outcome = RunResult::Outcome::kFailed;
  else if (stop_sources_.load()) outcome = RunResult::Outcome::kInterrupted;
  RunResult r = collect(outcome, seconds);
  r.error = error;
  r.abandoned = outcome == RunResult::Outcome::kInterrupted && abort_.load();
  r.threads = static_cast<int>(threads);
  return r;
}

RunResult Scheduler::collect(RunResult::Outcome outcome, double seconds) {
  RunResult r;
  r.outcome = outcome;
  r.wall_seconds = seconds;
  for (auto& node : nodes_) {
    Node& n = *node;
    std::lock_guard lock(n.mutex);
    StageStats s;
    s.id = n.model->id;
    s.type = n.model->type;
    s.fired = n.fired;
    s.messages_in = n.messages_in;
    s.messages_out = n.messages_out;
    s.errors = n.errors;
    s.p50_us = n.process_time.percentile(0.50) / 1000.0;
    s.p99_us = n.process_time.percentile(0.99) / 1000.0;
    for (const auto& in : n.inputs) {
      s.dropped += in->dropped;
      s.queue_high_water = std::max(s.queue_high_water, in->high_water);
    }
    for (const auto& [k, v] : n.counters) s.counters[k] = v;
    r.stages.push_back(std::move(s));
  }
  return r;
}

void Scheduler::trace_queue(const Node& node, std::size_t input, std::size_t depth) {
  const TraceCounter c{static_cast<std::uint32_t>(node.index), static_cast<std::uint32_t>(input), now_ns(), depth};
  if (t_worker != nullptr) {
    if (t_worker->counters.size() < kMaxTraceEvents) t_worker->counters.push_back(c);
    return;
  }
  std::lock_guard lock(trace_mutex_);
  if (shared_counters_.size() < kMaxTraceEvents) shared_counters_.push_back(c);
}

void Scheduler::trace_phase(std::string name, const char* category, std::int64_t start_ns) {
  TracePhase p{std::move(name), category, t_worker != nullptr ? static_cast<std::int64_t>(t_worker->index) : kLifecycleTid, start_ns,
               now_ns() - start_ns};
  if (t_worker != nullptr) {
    if (t_worker->phases.size() < kMaxTraceEvents) t_worker->phases.push_back(std::move(p));
    return;
  }
  std::lock_guard lock(trace_mutex_);
  shared_phases_.push_back(std::move(p));
}

// Chrome trace events (JSON), as Perfetto and chrome://tracing read them:
//   - one slice ("X", category "stage") per firing on its worker's track, with the sequence number and
//     episode of the message it fired on in its args;
//   - one arrow per message from the firing that emitted it to the firing that consumed it: a flow
//     start ("s") inside the emitting slice and a flow end ("f", binding to the enclosing slice) inside
//     the consuming one, with the same id; messages that were dropped, or never consumed, have none;
//   - a counter track ("C") per edge with its queue depth after every push and pop;
//   - the lifecycle: "open <stage>" slices inside an "open" phase, then a "run" phase, on the track
//     "lifecycle", and "close <stage>" slices on the worker that closed the stage.
void Scheduler::write_trace() {
  std::ofstream out(options_.trace_path);
  if (!out) {
    std::fprintf(stderr, "sgflow: cannot write trace file %s\n", options_.trace_path.c_str());
    return;
  }
  const std::int64_t origin = std::chrono::duration_cast<std::chrono::nanoseconds>(start_.time_since_epoch()).count();
  char buffer[160];
  auto ts = [&](std::int64_t ns) {
    std::snprintf(buffer, sizeof buffer, "%.3f", static_cast<double>(ns - origin) / 1000.0);
    return std::string(buffer);
  };
  auto us = [&](std::int64_t ns) {
    std::snprintf(buffer, sizeof buffer, "%.3f", static_cast<double>(ns) / 1000.0);
    return std::string(buffer);
  };
  auto json = [](std::string_view text) {
    std::string s;
    detail::append_json_string(s, text);
    return s;
  };
  auto input_name = [&](std::uint32_t node, std::uint32_t input) {
    const auto& m = *nodes_[node]->model;
    return m.id + "." + m.contract.inputs[input].name;
  };
  out << "{\"displayTimeUnit\":\"ns\",\"traceEvents\":[\n";
  out << "{\"name\":\"process_name\",\"ph\":\"M\",\"pid\":1,\"args\":{\"name\":" << json("sgflow " + model_.name) << "}}";
  out << ",\n{\"name\":\"thread_name\",\"ph\":\"M\",\"pid\":1,\"tid\":" << kLifecycleTid << ",\"args\":{\"name\":\"lifecycle\"}}";
  for (const auto& w : workers_) {
    out << ",\n{\"name\":\"thread_name\",\"ph\":\"M\",\"pid\":1,\"tid\":" << w->index << ",\"args\":{\"name\":\"worker " << w->index << "\"}}";
  }
  std::vector<const TracePhase*> phases;
  for (const auto& p : shared_phases_) phases.push_back(&p);
  for (const auto& w : workers_) {
    for (const auto& p : w->phases) phases.push_back(&p);
  }
  for (const TracePhase* p : phases) {
    out << ",\n{\"name\":" << json(p->name) << ",\"cat\":\"" << p->category << "\",\"ph\":\"X\",\"pid\":1,\"tid\":" << p->tid
        << ",\"ts\":" << ts(p->start_ns) << ",\"dur\":" << us(p->duration_ns) << "}";
  }
  std::map<std::uint64_t, const TraceFlow*> starts;
  for (const auto& w : workers_) {
    for (const TraceEvent& e : w->trace) {
      out << ",\n{\"name\":" << json(nodes_[e.node]->model->id) << ",\"cat\":\"stage\",\"ph\":\"X\",\"pid\":1,\"tid\":" << e.worker
          << ",\"ts\":" << ts(e.start_ns) << ",\"dur\":" << us(e.duration_ns) << ",\"args\":{\"seq\":" << e.sequence
          << ",\"episode\":" << e.episode << "}}";
    }
    for (const TraceFlow& f : w->flows) {
      if (f.out) starts.emplace(f.id, &f);
    }
  }
  for (const auto& w : workers_) {
    for (const TraceFlow& f : w->flows) {
      if (f.out) continue;
      const auto it = starts.find(f.id);
      if (it == starts.end()) continue;
      const TraceFlow& s = *it->second;
      const std::size_t producer = nodes_[s.node]->inputs[s.input]->producer;  // an edge per input
      const std::string name = json(nodes_[producer]->model->id + " -> " + input_name(s.node, s.input));
      out << ",\n{\"name\":" << name << ",\"cat\":\"message\",\"ph\":\"s\",\"id\":" << f.id << ",\"pid\":1,\"tid\":" << s.worker
          << ",\"ts\":" << ts(s.ts_ns) << "}";
      out << ",\n{\"name\":" << name << ",\"cat\":\"message\",\"ph\":\"f\",\"bp\":\"e\",\"id\":" << f.id << ",\"pid\":1,\"tid\":"
          << f.worker << ",\"ts\":" << ts(f.ts_ns) << "}";
    }
  }
  std::vector<const TraceCounter*> counters;
  for (const auto& c : shared_counters_) counters.push_back(&c);
  for (const auto& w : workers_) {
    for (const auto& c : w->counters) counters.push_back(&c);
  }
  std::stable_sort(counters.begin(), counters.end(), [](const TraceCounter* a, const TraceCounter* b) { return a->ts_ns < b->ts_ns; });
  for (const TraceCounter* c : counters) {
    out << ",\n{\"name\":" << json("queue " + input_name(c->node, c->input)) << ",\"cat\":\"queue\",\"ph\":\"C\",\"pid\":1,\"ts\":"
        << ts(c->ts_ns) << ",\"args\":{\"depth\":" << c->depth << "}}";
  }
  out << "\n]}\n";
}

}  // namespace sgflow::detail
