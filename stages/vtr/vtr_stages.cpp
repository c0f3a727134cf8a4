// The teach-and-repeat stages of paper 004: vtr.teach (the teach runs in the simulated farm, the map and
// its hierarchical scene graph), vtr.ground (instruction -> keyframes -> forward route), vtr.repeat (the
// drive along the taught path), and vtr.instructions (a list of instructions as a source).
#include "convert.hpp"
#include "ground.hpp"
#include "plot.hpp"

#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <cstdio>
#include <deque>
#include <memory>

namespace sgflow::vtr {

namespace {

// The farm's parameters, which teach and repeat share (they must drive the same farm).
void bind_farm(ParamBinder<FarmOptions>& b) {
  b.param("farm_seed", &FarmOptions::seed, "seeds the farm's layout (plant sizes, gaps); teach and repeat must use the same farm").at_least(0);
  b.param("lines", &FarmOptions::lines_per_section, "planting lines per section (a row lies between two lines of a section)");
}

// The four conditions by name, in their order.
std::vector<std::pair<std::string, Condition>> condition_choices() {
  std::vector<std::pair<std::string, Condition>> out;
  for (Condition c : kConditions) out.emplace_back(condition_name(c), c);
  return out;
}

// The map of a scene-graph message; an inconsistent message is the stage's error.
Status load_map(const msg::FarmSceneGraph& graph, std::unique_ptr<Map>& map) {
  try {
    map = std::make_unique<Map>(from_msg(graph));
  } catch (const std::invalid_argument& e) {
    return Status::error(std::string("the scene graph is inconsistent: ") + e.what());
  }
  return Status::ok();
}

std::string format(const char* f, double a) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, f, a);
  return buffer;
}

}  // namespace

class InstructionSource : public Stage {
 public:
  static constexpr Output<msg::Text> kOut{"instructions"};
  struct Settings {
    std::vector<std::string> instructions;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required("instructions", &Settings::instructions, "the instructions, e.g. [\"inspect plant 4 in line 2\"]");
  }
  static Contract contract() {
    Contract c("Emits each instruction of its list, in order, then ends.");
    c.output(kOut, "one Text per instruction");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    list_ = read_params(p, &bind).instructions;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (next_ >= list_.size()) return Status::stop();
    ctx.emit(kOut, msg::Text{list_[next_++]});
    return next_ >= list_.size() ? Status::stop() : Status::ok();
  }

 private:
  std::vector<std::string> list_;
  std::size_t next_ = 0;
};

class TeachStage : public Stage {
 public:
  static constexpr Output<msg::FarmSceneGraph> kGraph{"graph"};

  /// The teach's options as they are, the farm, and the further runs kept as experiences.
  struct Settings : TeachOptions {
    FarmOptions farm;
    std::vector<std::string> experiences;  // condition names, checked in open()
  };
  static void bind_route(ParamBinder<RouteSpec>& b) {
    b.param("rows", &RouteSpec::rows, "rows to drive, in order (alternating direction)");
    b.param("close_loop", &RouteSpec::close_loop, "with an even number of rows, drive back into the first row so that loop closures join the ends");
  }
  static void bind(ParamBinder<Settings>& b) {
    b.group(&Settings::farm, bind_farm);
    b.group(&Settings::route, bind_route);
    b.choice("condition", &Settings::condition, condition_choices(),
             "the privileged teach's condition: sunny_midday, sunny_afternoon, cloudy_midday, cloudy_afternoon");
    b.param("experiences", &Settings::experiences, "conditions of further teach runs kept as experiences, in order");
    b.param("speed", &Settings::speed, "teach speed, m/s").range(0.05, 3.0);
    b.param("keyframe_spacing", &Settings::keyframe_spacing, "metres driven between keyframes").range(0.1, 5.0);
    b.param("odometry_noise", &Settings::odometry_noise, "scales the wheel-odometry noise (0: perfect odometry)").range(0.0, 20.0);
    b.param("seed", &Settings::seed, "seeds the robot's slip, odometry and sensor noise").at_least(0);
    b.param("keep_images", &Settings::keep_images, "keep each keyframe's view (JPEG) in the robot layer");
    b.param("voxel_m", &Settings::voxel_m, "voxel size of the spatial vertices").range(0.02, 5.0);
  }

  static Contract contract() {
    Contract c(
        "Teach in the simulated farm (paper 004 Sec. III): an expert drives the route; keyframes with ORB features and odometry form the "
        "robot layer, loop closures found by ORB matching join revisited places, the pose graph is optimized by Gauss-Newton with CHOLMOD, and "
        "plants (segmentation + depth), planting lines (RANSAC), rows and sections are built with the paper's addressing. Further runs in other "
        "conditions are kept as experiences. Emits the scene graph once.");
    c.output(kGraph, "the hierarchical scene graph with the robot layer and the prompt serialization");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    farm_ = s.farm;
    options_ = s;
    for (const auto& e : s.experiences) {
      try {
        experiences_.push_back(parse_condition(e));
      } catch (const std::invalid_argument& error) {
        return Status::error(std::string("experiences: ") + error.what());
      }
    }
    if (farm_.lines_per_section.empty()) return Status::error("lines: the farm needs at least one section");
    for (int n : farm_.lines_per_section) {
      if (n < 2 || n > 40) return Status::error("lines: a section needs 2 to 40 planting lines, got " + std::to_string(n));
    }
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const Farm farm(farm_);
    Map map;
    try {
      map = teach(farm, options_);
    } catch (const std::invalid_argument& e) {
      return Status::error(e.what());
    }
    ctx.log_info("privileged teach (" + condition_name(options_.condition) + "): " + std::to_string(map.privileged) + " keyframes, " +
                 std::to_string(map.loop_closures) + " loop closures, " + std::to_string(map.spatial.size()) + " spatial vertices, map error " + format("%.2f", map.drift_before_m) + " m -> " +
                 format("%.3f", map.drift_after_m) + " m after optimization; " + std::to_string(map.plants.size()) + " plants in " +
                 std::to_string(map.lines.size()) + " lines, " + std::to_string(map.rows.size()) + " rows, " + std::to_string(map.sections) + " section(s)");
    for (Condition c : experiences_) {
      const RepeatRun run = add_experience(map, farm, c, options_.seed + 101 * (map.experiences + 1));
      ctx.log_info("experience " + std::to_string(map.experiences - 1) + " (" + condition_name(c) + "): " + std::to_string(run.localizations) +
                   " localizations, " + (run.success ? std::string("route completed") : run.status));
    }
    ctx.count("keyframes", map.privileged);
    ctx.count("loop_closures", map.loop_closures);
    ctx.count("plants", static_cast<std::int64_t>(map.plants.size()));
    ctx.emit(kGraph, to_msg(map, world_name(farm_)));
    return Status::stop();
  }

 private:
  FarmOptions farm_;
  TeachOptions options_;
  std::vector<Condition> experiences_;
};

class GroundStage : public Stage {
 public:
  static constexpr Input<msg::FarmSceneGraph> kGraph{"graph"};
  static constexpr Input<msg::Text> kInstruction{"instruction"};
  static constexpr Output<msg::Route> kRoute{"route"};

  struct Settings {
    bool llm = false;
    LlmEndpoint endpoint;
    int start = 0;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.choice("backend", &Settings::llm, {{"parser", false}, {"llm", true}}, "parser or llm");
    b.group(&Settings::endpoint, llm::bind_params, "llm: ");
    b.param("start", &Settings::start, "the teach keyframe the robot is at").at_least(0);
  }

  static Contract contract() {
    Contract c(
        "Instruction grounding (paper 004 Sec. IV): the instruction and the scene graph give the keyframes to drive to, then the forward-only "
        "search on the teach graph gives the route. backend parser: the deterministic grammar (Table I's categories in free phrasing); llm: the "
        "paper's prompt to an OpenAI-compatible endpoint. Refusals (unknown plant, line or row, ambiguous reference, no forward path, an "
        "instruction about nothing in the farm) are routes with found = false and the reason. Run it with `sync: any`.");
    c.input(kGraph, "the teach's scene graph");
    c.input(kInstruction, "instructions (queued until the scene graph has come)");
    c.output(kRoute, "one Route per instruction");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    llm_ = s.llm;
    endpoint_ = s.endpoint;
    start_ = s.start;
    return llm::check_options(endpoint_);
  }
  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      if (Status s = load_map(*ctx.get(kGraph), map_); !s.is_ok()) return s;
    }
    if (ctx.has(kInstruction.name) && ctx.fresh(kInstruction.name)) pending_.push_back(ctx.get(kInstruction)->text);
    endpoint_.deterministic = ctx.deterministic();  // a cache miss is announced in a --deterministic run
    while (map_ && !pending_.empty()) {
      const std::string instruction = pending_.front();
      pending_.pop_front();
      const Grounding g = llm_ ? ground_llm(instruction, *map_, endpoint_) : ground(instruction, *map_);
      msg::Route route;
      route.instruction = instruction;
      route.status = g.status;
      if (g.ok) {
        for (int k : g.keyframes) route.targets.push_back(static_cast<std::uint32_t>(k));
        const ForwardRoute r = forward_route(*map_, start_, g.keyframes);
        route.found = r.found;
        route.status = r.status;
        for (int k : r.keyframes) route.keyframes.push_back(static_cast<std::uint32_t>(k));
      }
      std::string targets;
      for (std::size_t i = 0; i < g.targets.size(); ++i) targets += (i ? ", " : "") + g.targets[i];
      ctx.log_info("'" + instruction + "' -> " +
                   (route.found ? targets + "; route of " + std::to_string(route.keyframes.size()) + " keyframes" : "refused: " + route.status));
      ctx.count(route.found ? "grounded" : "refused");
      ctx.emit(kRoute, std::move(route));
    }
    return Status::ok();
  }

 private:
  bool llm_ = false;
  LlmEndpoint endpoint_;
  int start_ = 0;
  std::unique_ptr<Map> map_;
  std::deque<std::string> pending_;
};

class RepeatStage : public Stage {
 public:
  static constexpr Input<msg::FarmSceneGraph> kGraph{"graph"};
  static constexpr Input<msg::Route> kRoute{"route"};
  static constexpr Output<msg::RepeatResult> kResult{"result"};

  /// The repeat's options as they are (but for the seed's default), the farm and the plot file.
  struct Settings : RepeatOptions {
    Settings() { seed = 2; }  // not the teach's default seed: the repeat's noise differs from the teach's
    FarmOptions farm;
    std::string plot;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.group(&Settings::farm, bind_farm);
    b.choice("condition", &Settings::condition, condition_choices(), "the repeat's condition");
    b.param("speed", &Settings::speed, "repeat speed, m/s").range(0.05, 3.0);
    b.param("lost_after_s", &Settings::lost_after_s, "seconds without a localization before the robot stops").range(0.1, 60.0);
    b.param("min_inliers", &Settings::min_inliers, "matches that must agree for a localization").range(5, 1000);
    b.param("odometry_noise", &Settings::odometry_noise, "scales the wheel-odometry noise").range(0.0, 20.0);
    b.param("seed", &Settings::seed, "seeds the robot's slip, odometry and sensor noise").at_least(0);
    b.param("plot", &Settings::plot, "PNG of the teach path, the plants and every repeat so far (empty: none)");
  }

  static Contract contract() {
    Contract c(
        "Repeat (paper 004 Sec. IV-B, V) in the simulated farm: the robot starts at the route's first keyframe, localizes against the teach "
        "keyframes at every step (ORB, guided matching, planar relative pose, the best of the experiences), tracks the taught path with pure "
        "pursuit in the frame of the vertex it is at, and stops safely when localization is lost for lost_after_s. Run it with `sync: any`.");
    c.input(kGraph, "the teach's scene graph (its world must be this stage's farm)");
    c.input(kRoute, "routes to drive (queued until the scene graph has come)");
    c.output(kResult, "one RepeatResult per route: success, status, estimated and true paths, RMSE against the teach path");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    farm_options_ = s.farm;
    options_ = s;
    plot_ = s.plot;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (ctx.has(kGraph.name) && ctx.fresh(kGraph.name)) {
      const auto g = ctx.get(kGraph);
      if (g->world != world_name(farm_options_)) {
        return Status::error("the scene graph was taught in '" + g->world + "' but this stage drives '" + world_name(farm_options_) +
                             "': give vtr.repeat the teach's farm_seed and lines");
      }
      if (Status s = load_map(*g, map_); !s.is_ok()) return s;
      if (!farm_) farm_ = std::make_unique<Farm>(farm_options_);
    }
    if (ctx.has(kRoute.name) && ctx.fresh(kRoute.name)) pending_.push_back(ctx.get(kRoute));
    while (map_ && !pending_.empty()) {
      const auto route = pending_.front();
      pending_.pop_front();
      ForwardRoute r;
      r.found = route->found;
      r.status = route->status;
      for (auto k : route->keyframes) r.keyframes.push_back(static_cast<int>(k));
      std::vector<int> targets;
      for (auto k : route->targets) targets.push_back(static_cast<int>(k));
      for (int k : r.keyframes) {
        if (k < 0 || k >= map_->privileged) {
          r.found = false;
          r.status = "the route names Keyframe " + std::to_string(k) + ", which the teach map does not have";
        }
      }
      RepeatOptions o = options_;
      o.seed = options_.seed + 7 * runs_.size();
      RepeatRun run = r.found ? repeat(*farm_, *map_, r, targets, o) : RepeatRun{};
      if (!r.found) run.status = "no route: " + r.status;
      msg::RepeatResult m;
      m.route = *route;
      m.success = run.success;
      m.status = run.status;
      m.condition = condition_name(options_.condition);
      for (const auto& p : run.estimated) m.estimated.push_back(to_msg(p));
      for (const auto& p : run.truth) m.truth.push_back(to_msg(p));
      m.rmse = run.rmse;
      m.max_error = run.max_error;
      m.localizations = static_cast<std::uint32_t>(run.localizations);
      m.failed_localizations = static_cast<std::uint32_t>(run.failed_localizations);
      for (int n : run.per_experience) m.experiences_used.push_back(static_cast<std::uint32_t>(n));
      ctx.log_info(condition_name(options_.condition) + ": '" + route->instruction + "': " +
                   (run.success ? "reached every target" : run.status) + (run.truth.empty() ? "" : ", RMSE " + format("%.3f", run.rmse) + " m against the teach path, " +
                   format("%.1f", run.seconds) + " s driven, " + std::to_string(run.localizations) + " localizations"));
      ctx.count(run.success ? "succeeded" : "failed");
      if (!run.truth.empty()) {
        runs_.push_back(run);
        targets_.insert(targets_.end(), targets.begin(), targets.end());
        if (!plot_.empty()) {
          const std::string error = plot_runs(plot_, *map_, runs_, targets_);
          if (!error.empty()) return Status::error("plot: " + error);
        }
      }
      ctx.emit(kResult, std::move(m));
    }
    return Status::ok();
  }

 private:
  FarmOptions farm_options_;
  RepeatOptions options_;
  std::string plot_;
  std::unique_ptr<Farm> farm_;
  std::unique_ptr<Map> map_;
  std::deque<std::shared_ptr<const msg::Route>> pending_;
  std::vector<RepeatRun> runs_;
  std::vector<int> targets_;
};

}  // namespace sgflow::vtr

SGFLOW_PLUGIN("sgflow_vtr", sgflow::stage_type<sgflow::vtr::TeachStage>("vtr.teach"), sgflow::stage_type<sgflow::vtr::GroundStage>("vtr.ground"),
              sgflow::stage_type<sgflow::vtr::RepeatStage>("vtr.repeat"), sgflow::stage_type<sgflow::vtr::InstructionSource>("vtr.instructions"))
