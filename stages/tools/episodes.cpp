#include "episodes.hpp"
#include <interrupt.hpp>
#include <progress.hpp>

#include "frame.hpp"
#include "relations.hpp"
#include "to_msg.hpp"
#include "world.hpp"

#include <sgflow/engine.hpp>
#include <sgflow/testing.hpp>

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <optional>
#include <random>

#include <unistd.h>

namespace sgflow::tools {

using evaluation::Progress;

std::string truth_relation(const std::vector<tabletop::Relation>& truth, const std::string& subject, const std::string& object) {
  for (const auto& r : truth) {
    if (r.subject == subject && r.object == object) return r.relation;
  }
  return "none";
}

namespace {

std::string number(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// The perception half of the main job as a graph: the captured frames go through detector.segment and
// tracker.ocsort (which starts afresh at each sweep) as in graphs/tabletop_perception.yaml, but without
// its workspace (the datasets and figures made from these episodes predate it).
std::string perception_yaml(const EpisodeOptions& o) {
  const auto& t = o.tracking;
  const std::string palette = std::filesystem::absolute(o.palette).string();
  return "name: episodes\nstages:\n"
         "  feed: {type: episodes.frames}\n"
         "  detect: {type: detector.segment, params: {palette: '" + palette + "'" + (o.denoise ? ", denoise: true" : "") + (o.fit_plane ? ", fit_plane: true" : "") +
         "}, inputs: {frames: feed.frames}}\n"
         "  track:\n    type: tracker.ocsort\n"
         "    params: {iou_threshold: " + number(t.iou_threshold) + ", max_age: " + std::to_string(t.max_age) +
         ", min_hits: " + std::to_string(t.min_hits) + ", delta_t: " + std::to_string(t.delta_t) + ", inertia: " + number(t.inertia) +
         ", appearance_weight: " + number(t.appearance_weight) + ", class_gated: " + (t.class_gated ? "true" : "false") +
         ", camera_motion: " + (t.camera_motion ? "true" : "false") + ", reset_each_sweep: true}\n"
         "    inputs: {frames: feed.frames, detections: detect.detections}\n"
         "  keep_detections: {type: episodes.collect, params: {key: detections}, inputs: {in: detect.detections}}\n"
         "  keep_tracks: {type: episodes.collect, params: {key: tracks}, inputs: {in: track.tracks}}\n";
}

// The episode's world: seeded configuration, a capture sweep, then random pick_and_place actions with
// a sweep after each one that executed. Sweeps come back with their frames and ground truth.
std::vector<Sweep> simulate_episode(const EpisodeOptions& o, const tabletop::Scene& scene, int e) {
  tabletop::WorldOptions wo;
  wo.width = o.width;
  wo.height = o.height;
  wo.views = o.views;
  wo.profile = o.profile;
  wo.randomize = o.randomize;
  wo.seed = o.seed * 1000003ULL + static_cast<std::uint64_t>(e);
  wo.rgb_noise = static_cast<float>(o.rgb_noise);
  wo.depth_noise = static_cast<float>(o.depth_noise);
  wo.plan_time = 0.5;
  wo.failures.misplace = o.p_misplace;
  tabletop::TabletopWorld world(scene, wo);
  std::mt19937_64 rng(wo.seed ^ 0x9e3779b97f4a7c15ULL);
  std::uint64_t clock_ns = 0;
  std::vector<Sweep> sweeps;
  auto sweep = [&] {
    Sweep s;
    s.scene = scene.file;
    s.episode = e;
    s.step = world.step();
    s.truth = world.truth();
    s.objects = world.objects();
    const auto views = world.capture();
    for (std::size_t i = 0; i < views.size(); ++i) {
      msg::RgbdFrame f = tabletop::to_frame(views[i], world.objects(), world.step(), static_cast<int>(i), static_cast<int>(views.size()), true);
      f.stamp_ns = clock_ns;
      clock_ns += 500'000'000ULL;
      s.frames.push_back(std::move(f));
    }
    sweeps.push_back(std::move(s));
  };
  sweep();
  for (int a = 0; a < o.actions; ++a) {
    // A random pick_and_place: a movable object onto or into another object, or onto the table.
    std::vector<std::string> movable, targets{"table"};
    for (const auto& obj : world.objects()) {
      if (obj.info().movable && obj.info().shape != tabletop::Shape::kBowl && obj.info().shape != tabletop::Shape::kOpenBox) movable.push_back(obj.name);
      if (obj.info().support || obj.info().container) targets.push_back(obj.name);
    }
    if (movable.empty()) break;
    const std::string what = movable[std::uniform_int_distribution<std::size_t>(0, movable.size() - 1)(rng)];
    std::string where = targets[std::uniform_int_distribution<std::size_t>(0, targets.size() - 1)(rng)];
    if (where == what) where = "table";
    for (const auto& obj : world.objects()) {
      if (obj.name == where && obj.info().shape == tabletop::Shape::kMicrowave && !obj.door_open()) (void)world.execute("open", {where});
    }
    const auto report = world.execute("pick_and_place", {what, where});
    if (!report.executed) continue;
    sweep();
  }
  return sweeps;
}

}  // namespace

void run_episodes(const EpisodeOptions& o, const std::function<void(const Sweep&)>& visit, bool progress) {
  std::optional<Progress> line;  // on a terminal a line that rewrites itself; in a log, plain periodic lines
  if (progress) line.emplace();
  if (o.scenes.empty()) throw std::invalid_argument("run_episodes: no scene files");
  std::vector<tabletop::Scene> scenes;
  for (const auto& s : o.scenes) scenes.push_back(tabletop::load_scene(s));

  // One graph run per episode, through the engine like any pipeline; the frames come from a feeder
  // and what the evaluation reads is kept by a collector (sgflow/testing.hpp).
  auto registry = PluginRegistry::with_defaults();
  testing::Feeder frames;
  frames.output<msg::RgbdFrame>("frames").install(*registry, "episodes.frames");
  testing::Collector kept;
  kept.install(*registry, "episodes.collect");
  const std::string yaml = perception_yaml(o);
  RunOptions run;
  run.quiet = true;
  run.threads = 2;

  for (int e = 0; e < o.episodes; ++e) {
    if (evaluation::interrupted()) break;  // a SIGINT the command waits out (interrupt.hpp): the episodes so far
    std::vector<Sweep> sweeps = simulate_episode(o, scenes[static_cast<std::size_t>(e) % scenes.size()], e);
    for (const auto& s : sweeps) {
      for (const auto& f : s.frames) frames.push("frames", f);
    }
    kept.clear();
    const RunResult r = Pipeline::from_string(yaml, "<episodes>", registry)->run(run);
    if (r.outcome != RunResult::Outcome::kCompleted) throw std::runtime_error("episode " + std::to_string(e) + ": the perception graph failed: " + r.error);
    auto detections = kept.take<msg::Detections>("detections");
    auto tracks = kept.take<msg::Tracks>("tracks");
    std::size_t next = 0;
    for (auto& s : sweeps) {
      for (std::size_t i = 0; i < s.frames.size(); ++i, ++next) {
        if (next >= detections.size() || next >= tracks.size()) throw std::runtime_error("episode " + std::to_string(e) + ": the perception graph lost frames");
        s.detections.push_back(std::move(detections[next]));
        s.tracks.push_back(std::move(tracks[next]));
      }
      visit(s);
    }
    if (line) line->update("  episodes", static_cast<std::size_t>(e) + 1, static_cast<std::size_t>(o.episodes));
  }
}

}  // namespace sgflow::tools

namespace sgflow::tools {

std::vector<PairSample> pair_samples(const Sweep& sweep) {
  std::vector<PairSample> out;
  for (const auto& frame_tracks : sweep.tracks) {
    std::vector<const msg::Track*> visible;
    for (const auto& t : frame_tracks.tracks) {
      if (t.visible && !t.truth.empty()) visible.push_back(&t);
    }
    for (const auto* a : visible) {
      for (const auto* b : visible) {
        if (a == b) continue;
        PairSample p;
        p.features = sgg2d::pair_features(*a, *b);
        p.duplicate = a->truth == b->truth;
        p.subject = a;
        p.object = b;
        p.label = p.duplicate ? 0 : sgg2d::relation_index(truth_relation(sweep.truth, a->truth, b->truth));
        out.push_back(p);
      }
    }
  }
  return out;
}

}  // namespace sgflow::tools
