#include "episodes.hpp"
#include <interrupt.hpp>
#include <progress.hpp>

#include "frame.hpp"
#include "relations.hpp"
#include "to_msg.hpp"
#include "world.hpp"

#include <cstdio>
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

void run_episodes(const EpisodeOptions& o, const std::function<void(const Sweep&)>& visit, bool progress) {
  std::optional<Progress> line;  // on a terminal a line that rewrites itself; in a log, plain periodic lines
  if (progress) line.emplace();
  if (o.scenes.empty()) throw std::invalid_argument("run_episodes: no scene files");
  const detector::Segmenter segmenter(detector::Palette::load(o.palette), detector::SegmentOptions{});
  std::vector<tabletop::Scene> scenes;
  for (const auto& s : o.scenes) scenes.push_back(tabletop::load_scene(s));
  for (int e = 0; e < o.episodes; ++e) {
    if (evaluation::interrupted()) break;  // a SIGINT the command waits out (interrupt.hpp): the episodes so far
    const tabletop::Scene& scene = scenes[static_cast<std::size_t>(e) % scenes.size()];
    tabletop::WorldOptions wo;
    wo.width = o.width;
    wo.height = o.height;
    wo.views = o.views;
    wo.randomize = o.randomize;
    wo.seed = o.seed * 1000003ULL + static_cast<std::uint64_t>(e);
    wo.rgb_noise = static_cast<float>(o.rgb_noise);
    wo.depth_noise = static_cast<float>(o.depth_noise);
    wo.plan_time = 0.5;
    tabletop::TabletopWorld world(scene, wo);
    std::mt19937_64 rng(wo.seed ^ 0x9e3779b97f4a7c15ULL);
    std::uint64_t clock_ns = 0;
    auto sweep = [&] {
      Sweep s;
      s.scene = scene.file;
      s.episode = e;
      s.step = world.step();
      s.truth = world.truth();
      s.objects = world.objects();
      tracker::OcSort tracker(o.tracking);
      const auto views = world.capture();
      for (std::size_t i = 0; i < views.size(); ++i) {
        msg::RgbdFrame f = tabletop::to_frame(views[i], world.objects(), world.step(), static_cast<int>(i), static_cast<int>(views.size()), true);
        f.stamp_ns = clock_ns;
        clock_ns += 500'000'000ULL;
        msg::Detections d;
        d.stamp_ns = f.stamp_ns;
        d.view = f.view;
        for (const auto& seg : segmenter.segment(f).segments) d.detections.push_back(seg.detection);
        std::vector<std::vector<float>> emb;
        if (o.tracking.appearance_weight > 0) {
          for (const auto& det : d.detections) emb.push_back(tracker::colour_embedding(f, det.box));
        }
        const vision::CameraModel cam = vision::CameraModel::of(f);
        msg::Tracks t;
        t.stamp_ns = f.stamp_ns;
        t.view = f.view;
        t.tracks = tracker.update(d.detections, emb, &cam, static_cast<double>(f.stamp_ns) * 1e-9);
        s.frames.push_back(std::move(f));
        s.detections.push_back(std::move(d));
        s.tracks.push_back(std::move(t));
      }
      visit(s);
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
        p.label = p.duplicate ? 0 : sgg2d::relation_index(truth_relation(sweep.truth, a->truth, b->truth));
        out.push_back(p);
      }
    }
  }
  return out;
}

}  // namespace sgflow::tools
