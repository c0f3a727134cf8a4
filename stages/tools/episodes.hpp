// Simulated perception episodes: the tabletop world, seeded random configurations and random actions,
// each episode's capture sweeps run through detector.segment and tracker.ocsort as a graph on the engine
// (frames from an SDK Feeder, outputs kept by an SDK Collector), with the simulator's ground truth beside it. The data behind `sgflow train sgg2d`, `sgflow eval detector|tracker|sgg2d`
// and the E-RGCN dataset.
#pragma once

#include "ocsort.hpp"
#include "scene.hpp"
#include "segment.hpp"

#include <sgflow/messages.hpp>

#include <array>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace sgflow::tools {

struct EpisodeOptions {
  std::vector<std::string> scenes;   // scene files; episodes cycle through them
  std::string palette;               // detector palette
  int episodes = 10;
  int actions = 2;                   // random pick_and_place actions per episode (a sweep after each)
  int views = 0;                     // 0: the sensing profile's (resolve_defaults: clean 8, realistic 5)
  std::string profile = "clean";     // sensing profile of the world (tabletop::sensing_profile)
  bool denoise = false;              // detector.segment's denoise (median filters before segmentation)
  bool fit_plane = false;            // detector.segment's fit_plane (the camera pose levelled on the table)
  int width = 320, height = 240;
  std::uint64_t seed = 1;
  bool randomize = true;             // start each episode from a seeded random configuration
  double rgb_noise = 0, depth_noise = 0;
  double p_misplace = 0;             // a random action ends beside its target instead of on or in it
  tracker::OcSortOptions tracking;
};

struct Sweep {
  std::string scene;
  int episode = 0;
  int step = 0;                                  // world step (0: before any action)
  std::vector<msg::RgbdFrame> frames;            // with evaluation masks
  std::vector<msg::Detections> detections;       // per frame
  std::vector<msg::Tracks> tracks;               // per frame
  std::vector<tabletop::Relation> truth;         // ground-truth relations of this state
  std::vector<tabletop::Object> objects;         // the objects of this state
};

/// Runs the episodes, calling `visit` once per sweep, in order. Progress goes to stderr when `progress`.
/// After a SIGINT that the command waits out (evaluation::stop_between_units), it returns after the
/// episode under way.
void run_episodes(const EpisodeOptions& options, const std::function<void(const Sweep&)>& visit, bool progress = false);

/// The ground-truth relation between two instances ("none" when there is none).
std::string truth_relation(const std::vector<tabletop::Relation>& truth, const std::string& subject, const std::string& object);

}  // namespace sgflow::tools

namespace sgflow::tools {

/// The ordered pairs of visible tracks of every frame of a sweep, with their ground-truth label (two
/// tracks of one object: none). Pairs with a track the simulator cannot name are left out.
struct PairSample {
  std::array<float, 26> features;
  int label;            // index into sgg2d::kRelations
  bool duplicate;       // both tracks cover the same object
  const msg::Track* subject = nullptr;  // the pair's tracks, in the sweep pair_samples read
  const msg::Track* object = nullptr;
};
std::vector<PairSample> pair_samples(const Sweep& sweep);

}  // namespace sgflow::tools
