// sim.tabletop: the tabletop world as a stage. It captures the multi-view RGB-D sweep of the current
// state at start and after every executed action, takes actions on a feedback input, reports each
// action's result, and publishes the ground-truth scene graph (evaluation only) on its own port.
#include "to_msg.hpp"
#include "world.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>

namespace sgflow::tabletop {

using msg::ActionCommand;
using msg::ActionResult;
using msg::RgbdFrame;
using msg::Text;
using msg::UnifiedSceneGraph;

class TabletopStage : public Stage {
 public:
  static constexpr Input<ActionCommand> kActions{"actions"};
  static constexpr Output<RgbdFrame> kFrames{"frames"};
  static constexpr Output<ActionResult> kResults{"results"};
  static constexpr Output<UnifiedSceneGraph> kTruth{"truth"};
  static constexpr Output<Text> kInstruction{"instruction"};

  /// The world's options as they are, the scene file and the episode's limits.
  struct Settings : WorldOptions {
    std::string scene;
    std::int64_t phrasing = 0;
    std::uint64_t episode = 0;
    std::int64_t max_actions = 100;
  };
  static void bind_failures(ParamBinder<FailureRates>& b) {
    b.param("p_grasp_miss", &FailureRates::grasp_miss, "probability that a grasp misses (the object stays)").range(0.0, 1.0);
    b.param("p_drop", &FailureRates::drop, "probability that the object drops on the way (lands under the path)").range(0.0, 1.0);
    b.param("p_misplace", &FailureRates::misplace, "probability that the object ends next_to the target instead of on/in it").range(0.0, 1.0);
    b.param("p_blocked", &FailureRates::blocked, "probability that something blocks the carry (nothing moves; the result names it)").range(0.0, 1.0);
  }
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("scene", &Settings::scene,
                          "scene file (YAML, see examples/scenes/); a relative path is looked up beside the graph file, then in the working directory");
    b.param("views", &Settings::views, "views per sweep (0: the profile's, 5 for realistic, else the scene's camera.views)").range(0, 360);
    b.param("width", &Settings::width, "image width in pixels").range(16, 4096);
    b.param("height", &Settings::height, "image height in pixels").range(16, 4096);
    b.param("hfov_deg", &Settings::hfov_deg, "horizontal field of view").range(10.0, 150.0);
    b.choice("mode", &Settings::single_view, {{"multi_view", false}, {"single_view", true}},
             "multi_view (the camera sweep) or single_view (fixed camera with the scene's occluders)");
    b.param("seed", &Settings::seed, "seeds the random configuration, the failure injection and the sensor noise").at_least(0);
    b.param("randomize", &Settings::randomize, "start from a seeded random configuration of the scene instead of its poses");
    b.param("rgb_noise", &Settings::rgb_noise, "RGB noise, standard deviation in 8-bit levels").range(0.0, 64.0);
    b.param("depth_noise", &Settings::depth_noise, "depth noise, standard deviation in metres at 1 m (grows with range squared)").range(0.0, 0.1);
    b.param("profile", &Settings::profile,
            "sensing profile: clean (exact depth and pose) or realistic (RGB-D camera error model, camera pose error, sparser sweep; "
            "stages/sim/README.md); a non-zero rgb_noise or depth_noise replaces the profile's")
        .one_of(sensing_profile_names());
    b.param("shadows", &Settings::shadows, "cast shadow rays");
    b.param("masks", &Settings::masks, "evaluation only: include instance masks, names and ground-truth boxes in the frames");
    b.group(&Settings::failures, bind_failures);
    b.param("phrasing", &Settings::phrasing, "which of the task's instruction phrasings to emit (-1: chosen by seed)").at_least(-1);
    b.param("episode", &Settings::episode, "episode id written into every header").at_least(0);
    b.param("max_actions", &Settings::max_actions, "refuse further actions after this many (guards a planner that never finishes)").at_least(1);
  }

  static Contract contract() {
    Contract c(
        "The tabletop world of paper 000, rendered with Embree: emits the RGB-D sweep of the end-effector camera (or the fixed "
        "camera of the harsh single-view setting) at start and after each executed action; executes pick_and_place(A, B), "
        "open(A) and close(A) along OMPL paths with seeded failure injection; publishes the ground-truth scene graph for "
        "evaluation. Without an `actions` input it emits one sweep and ends.");
    c.optional_input(kActions, "actions to execute (connect with feedback: true); a command with done = true ends the episode. With `positions`, "
                                "each argument names a class (class_k) and the object of that class nearest to its position (within 15 cm of its footprint) is used");
    c.output(kFrames, "one RgbdFrame per view; step, view and views say where it belongs in the sweep; stamp_ns is simulated robot time");
    c.output(kResults, "one ActionResult per action: executed, success, outcome, error, blocking object, injected failure, the arguments and the world objects they were resolved to");
    c.output(kTruth, "ground truth (evaluation only): every object with its class and centre, the relations among them");
    c.output(kInstruction, "the task's instruction (phrasing chosen by `phrasing`), once at start");
    declare_params(c, &bind);
    // Firings overlap (process() below): views render concurrently, their outputs leave in firing order.
    c.set_reentrant();
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    const WorldOptions& o = s;
    if (o.failures.grasp_miss + o.failures.drop + o.failures.misplace + o.failures.blocked > 1.0 + 1e-9) {
      return Status::error("p_grasp_miss + p_drop + p_misplace + p_blocked must not exceed 1");
    }
    masks_ = o.masks;
    episode_ = s.episode;
    phrasing_ = s.phrasing;
    max_actions_ = s.max_actions;
    try {
      world_ = std::make_unique<TabletopWorld>(load_scene(s.scene), o);
    } catch (const SceneError& e) {
      return Status::error("scene: " + std::string(e.what()));
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    if (o.single_view && world_->scene().single_view.line == 0) {
      return Status::error("mode single_view: scene '" + world_->scene().file + "' has no single_view: section (camera and occluders)");
    }
    return Status::ok();
  }

  // Fed by a feedback edge (the closed loop) or by nothing (a perception graph), the stage is a source and
  // renders one view per firing: a consumer works on a view while the next is rendered, so a sweep spreads
  // over the workers. An action that arrives during a sweep waits for the sweep to end. Fed by a forward
  // edge (a test harness pushing actions), it fires only when an action arrives, so each firing renders
  // its sweep whole, as before. Which of the two it is shows at the first firing: a source's brings no action.
  //
  // The stage is reentrant: several firings may run at once, and what they render is independent. Each
  // firing first takes its turn (Context::firing(), the order in which the firings took their inputs,
  // which is the order the engine releases their outputs in) and, holding the stage's lock, advances the
  // episode: it takes an action, executes it, decides which views it renders and with which sequence
  // numbers and stamps, and captures the state they show (the committed ray scene, the objects, the
  // step). Only then, without the lock, does it render and emit, while the next firing takes its turn and
  // renders the next view on another worker. So every firing emits what the same firing would emit in a
  // one-worker run, and the sensor noise depends on (seed, step, view) only. A --deterministic run is not
  // reentrant: its firings take their turns one after another.
  Status process(Context& ctx) override {
    Emits emits;  // this firing's outputs, in order
    Status status = Status::ok();
    {
      std::unique_lock lock(mutex_);
      const std::uint64_t mine = ctx.firing();
      turn_cv_.wait(lock, [&] { return turn_ == mine; });
      // The next firing's turn comes however this one leaves (an exception from the world included).
      struct PassTurn {
        TabletopStage* self;
        std::unique_lock<std::mutex>& lock;
        ~PassTurn() {
          ++self->turn_;
          lock.unlock();
          self->turn_cv_.notify_all();
        }
      } pass{this, lock};
      status = advance_episode(ctx, emits);
    }
    for (auto& e : emits) e(ctx);
    return status;
  }

 private:
  using Emits = std::vector<std::function<void(Context&)>>;

  // The episode's state machine, under the lock and in firing order: what was process() when one firing
  // ran at a time, with each output queued on `emits` instead of emitted (views still to be rendered).
  Status advance_episode(Context& ctx, Emits& emits) {
    if (stopped_) return Status::stop();  // a firing that had started when an earlier one ended the episode
    const auto arrived = ctx.get(kActions);
    if (!started_) {
      started_ = true;
      streaming_ = !arrived;
      const Task& task = world_->scene().task;
      if (!task.instructions.empty()) {
        const std::size_t n = task.instructions.size();
        const std::size_t pick = phrasing_ < 0 ? static_cast<std::size_t>(world_->options().seed % n) : static_cast<std::size_t>(phrasing_) % n;
        queue(emits, kInstruction, Text{task.instructions[pick]}, 0);
      }
      begin_sweep();
    }
    if (arrived) commands_.push_back(*arrived);
    if (sweeping()) {
      advance(emits);
      // Without an `actions` input nothing comes back: the engine ends the stage once the sweep drained.
      if (sweeping()) return Status::ok();
    }
    if (commands_.empty()) return Status::wait();
    const ActionCommand cmd = std::move(commands_.front());
    commands_.pop_front();
    if (cmd.done) {
      stopped_ = true;
      return Status::stop();
    }
    ActionResult r;
    r.episode = cmd.episode;
    r.step = cmd.step;
    r.action = cmd.action;
    r.arguments = cmd.arguments;
    if (actions_ >= max_actions_) {
      r.outcome = "refused";
      r.error = "max_actions (" + std::to_string(max_actions_) + ") reached";
      queue(emits, kResults, std::move(r), cmd.step);
      stopped_ = true;
      return Status::stop();
    }
    ++actions_;
    clock_ns_ += kActionNs;
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<std::string> args = cmd.arguments;
    std::string unresolved;
    if (!cmd.positions.empty()) unresolved = resolve(args, cmd.positions);
    const ActionReport rep = unresolved.empty() ? world_->execute(cmd.action, args) : refused_report(unresolved);
    ctx.count("plan_us", std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count());
    r.executed = rep.executed;
    r.success = rep.success;
    r.outcome = rep.outcome;
    r.error = rep.error;
    r.blocking_object = rep.blocking;
    r.injected_failure = rep.injected;
    if (unresolved.empty()) r.resolved = args;
    ctx.count(rep.outcome.empty() ? "unknown" : rep.outcome);
    queue(emits, kResults, std::move(r), cmd.step);
    if (rep.executed) {
      begin_sweep();
      advance(emits);
    }
    return sweeping() || !commands_.empty() ? Status::ok() : Status::wait();
  }

  template <class T>
  void emit(Context& ctx, const Output<T>& port, T value, std::uint64_t sequence) const {
    Header h = ctx.default_header();
    h.sequence = sequence;
    h.episode = episode_;
    ctx.emit_packet(port.name, make_packet<T>(std::move(value), h));
  }
  // A message that is ready now, emitted in its place among the firing's outputs.
  template <class T>
  void queue(Emits& emits, const Output<T>& port, T value, std::uint64_t sequence) {
    emits.emplace_back([this, &port, value = std::move(value), sequence](Context& ctx) mutable { emit(ctx, port, std::move(value), sequence); });
  }

  // Perceived names (class_k, as the planner calls objects) resolved to the world's objects by class and
  // nearest position: the robot grasps what it saw where it saw it. Returns why one cannot be, or "".
  std::string resolve(std::vector<std::string>& args, const std::vector<msg::Vector3>& positions) const {
    if (positions.size() != args.size()) return "the command has " + std::to_string(positions.size()) + " positions for " + std::to_string(args.size()) + " arguments";
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (args[i] == "table") continue;
      std::string label = args[i];
      if (const auto u = label.find_last_of('_'); u != std::string::npos && u + 1 < label.size() &&
                                                 label.find_first_not_of("0123456789", u + 1) == std::string::npos) {
        label.resize(u);
      }
      const Object* best = nullptr;
      double best_d = kResolveRadius;
      for (const auto& o : world_->objects()) {
        if (o.label != label) continue;
        // Horizontal distance from the perceived position to the object's footprint (0 over it): a large
        // object's perceived centre (what the camera saw of it) need not be its geometric centre.
        const double dx = positions[i].x - o.position.x(), dy = positions[i].y - o.position.y();
        const double c = std::cos(o.yaw), s = std::sin(o.yaw);
        const double lx = std::max(0.0, std::abs(c * dx + s * dy) - 0.5 * o.size.x());
        const double ly = std::max(0.0, std::abs(-s * dx + c * dy) - 0.5 * o.size.y());
        const double d = std::hypot(lx, ly) + 1e-3 * std::hypot(dx, dy);  // ties: the nearer centre
        if (d < best_d) {
          best_d = d;
          best = &o;
        }
      }
      if (!best) {
        char where[64];
        std::snprintf(where, sizeof where, "(%.2f, %.2f)", positions[i].x, positions[i].y);
        return "there is no " + label + " within " + std::to_string(static_cast<int>(kResolveRadius * 100)) + " cm of " + where + " (" + args[i] + ")";
      }
      args[i] = best->name;
    }
    return {};
  }

  static ActionReport refused_report(const std::string& why) {
    ActionReport r;
    r.outcome = "refused";
    r.error = why;
    return r;
  }

  // What a sweep's views show, captured when it begins: the world may have moved on (a later firing's
  // action) by the time a view is rendered.
  struct Sweep {
    std::vector<world::Camera> cameras;
    TabletopWorld::RenderState state;  // the committed ray scene and the step
    std::vector<Object> objects;
  };

  void begin_sweep() {
    auto s = std::make_shared<Sweep>();
    s->cameras = world_->cameras();
    s->state = world_->render_state();  // builds and commits the ray scene here, in firing order
    s->objects = world_->objects();
    sweep_ = std::move(s);
    next_view_ = 0;
  }
  bool sweeping() const { return sweep_ && next_view_ < sweep_->cameras.size(); }
  // The sweep's next view, or (not streaming) the rest of it.
  void advance(Emits& emits) {
    do capture_next(emits);
    while (!streaming_ && sweeping());
  }

  // Queues the sweep's next view (rendered when emitted, outside the lock); after the last, the ground
  // truth of this state.
  void capture_next(Emits& emits) {
    const auto view = static_cast<int>(next_view_);
    emits.emplace_back([this, sweep = sweep_, view, stamp = clock_ns_, sequence = frames_++](Context& ctx) {
      const auto t0 = std::chrono::steady_clock::now();
      const View v = world_->render_view(sweep->cameras[static_cast<std::size_t>(view)], view, sweep->state);
      ctx.count("render_us", std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0).count());
      RgbdFrame f = to_frame(v, sweep->objects, sweep->state.step, view, static_cast<int>(sweep->cameras.size()), masks_);
      f.stamp_ns = stamp;
      emit(ctx, kFrames, std::move(f), sequence);
      ctx.count("views", 1);
    });
    clock_ns_ += kViewNs;
    if (++next_view_ < sweep_->cameras.size()) return;
    UnifiedSceneGraph truth = to_truth(*world_);
    truth.stamp_ns = clock_ns_;
    queue(emits, kTruth, std::move(truth), static_cast<std::uint64_t>(world_->step()));
  }

  // Simulated time, stamped on frames (RgbdFrame.stamp_ns): the arm takes 0.5 s from one view of the sweep
  // to the next and 5 s per action, so observation intervals (paper 000's t_start, t_end) are in seconds of
  // robot time, the same in every run.
  static constexpr double kResolveRadius = 0.15;  // metres, horizontal, from the footprint
  static constexpr std::uint64_t kViewNs = 500'000'000ULL;
  static constexpr std::uint64_t kActionNs = 5'000'000'000ULL;
  std::uint64_t clock_ns_ = 0;
  std::unique_ptr<TabletopWorld> world_;
  bool started_ = false;
  bool masks_ = true;
  std::uint64_t episode_ = 0;
  std::int64_t phrasing_ = 0;
  std::int64_t max_actions_ = 100;
  std::int64_t actions_ = 0;
  std::uint64_t frames_ = 0;
  std::shared_ptr<const Sweep> sweep_;  // the sweep under way
  std::size_t next_view_ = 0;
  std::deque<ActionCommand> commands_;  // actions not yet executed
  bool streaming_ = false;              // a source: one view per firing
  bool stopped_ = false;                // the episode ended (done, or max_actions)
  // Firings take their turns in order (process()). The members above change only under `mutex_`, in a
  // firing's turn; the world's settings and the captured sweeps are read without it.
  std::mutex mutex_;
  std::condition_variable turn_cv_;
  std::uint64_t turn_ = 0;
};

}  // namespace sgflow::tabletop

SGFLOW_PLUGIN("sgflow_sim_tabletop", sgflow::stage_type<sgflow::tabletop::TabletopStage>("sim.tabletop"))
