// What sgflow-eval and sgflow-train share: default file locations and the episode options on the
// command line.
#pragma once

#include "episodes.hpp"
#include "world.hpp"

#include <evaluation.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

namespace sgflow::tools {

using evaluation::project_file;

/// The scene files of examples/scenes/tabletop whose names start with `prefix`, in name order.
inline std::vector<std::string> scenes_named(const std::string& prefix) {
  std::vector<std::string> out;
  const std::string dir = project_file("examples/scenes/tabletop");
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(prefix, 0) == 0 && e.path().extension() == ".yaml") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

/// The five tasks' scenes (single- and multi-instance variants).
inline std::vector<std::string> task_scenes() { return scenes_named("task"); }

/// The scenes where identity is hard (several same-class instances close together, look-alike classes,
/// objects at the table's sides): examples/scenes/tabletop/identity_*.yaml.
inline std::vector<std::string> identity_scenes() { return scenes_named("identity"); }

inline void add_episode_options(CLI::App* app, EpisodeOptions& o) {
  app->add_option("--scenes", o.scenes, "Scene files (default: the five tasks' scenes under examples/scenes/tabletop)");
  app->add_option("--palette", o.palette, "Detector palette (default: examples/models/tabletop_palette.yaml)");
  app->add_option("--episodes", o.episodes, "Episodes to simulate")->capture_default_str()->check(CLI::Range(1, 1000000));
  app->add_option("--actions", o.actions, "Random pick_and_place actions per episode (a capture sweep after each)")->capture_default_str()->check(CLI::Range(0, 100));
  app->add_option("--views", o.views, "Views per sweep (0: the profile's, clean 8 and realistic 5)")->capture_default_str()->check(CLI::Range(0, 360));
  app->add_option("--profile", o.profile, "Sensing profile of the world: clean or realistic (stages/sim/README.md)")
      ->capture_default_str()
      ->check(CLI::IsMember(tabletop::sensing_profile_names()));
  app->add_flag("--denoise", o.denoise, "detector.segment with denoise: true (median filters of colour and depth before segmentation)");
  app->add_flag("--fit-plane", o.fit_plane, "detector.segment with fit_plane: true (the camera pose levelled on the table fitted to the depth)");
  app->add_option("--width", o.width, "Image width")->capture_default_str()->check(CLI::Range(16, 4096));
  app->add_option("--height", o.height, "Image height")->capture_default_str()->check(CLI::Range(16, 4096));
  app->add_option("--seed", o.seed, "Seed of the configurations and actions")->capture_default_str();
  app->add_option("--rgb-noise", o.rgb_noise, "RGB noise (8-bit levels)")->capture_default_str()->check(CLI::Range(0.0, 64.0));
  app->add_option("--depth-noise", o.depth_noise, "Depth noise at 1 m (metres)")->capture_default_str()->check(CLI::Range(0.0, 0.1));
  app->add_option("--p-misplace", o.p_misplace, "Probability that a random action puts its object down beside the target instead of on or in "
                                                "it (the closed loop's misplace failure)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
}

inline void resolve_defaults(EpisodeOptions& o) {
  if (o.scenes.empty()) o.scenes = task_scenes();
  if (o.palette.empty()) o.palette = project_file("examples/models/tabletop_palette.yaml");
  if (o.views <= 0) {
    const int profile_views = tabletop::sensing_profile(o.profile).views;
    o.views = profile_views > 0 ? profile_views : 8;
  }
}

/// Writes `path` whole or not at all: `write(temp)` writes a temporary file beside it (".partial-PID-NAME",
/// so that its extension still names the format) and returns whether to keep it; kept, it replaces `path`
/// by a rename, else it is removed and `path` stays as it was. Returns whether `path` was replaced. An
/// exception from `write` removes the temporary file and goes on.
template <class F>
bool write_replacing(const std::string& path, F&& write) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path temp = target.parent_path() / (".partial-" + std::to_string(::getpid()) + "-" + target.filename().string());
  std::error_code ec;
  bool keep = false;
  try {
    keep = write(temp.string());
  } catch (...) {
    fs::remove(temp, ec);
    throw;
  }
  if (!keep) {
    fs::remove(temp, ec);
    return false;
  }
  fs::rename(temp, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw std::runtime_error(path + ": cannot replace it by the file written beside it: " + ec.message());
  }
  return true;
}

}  // namespace sgflow::tools
