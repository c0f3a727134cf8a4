// sgflow train: fits the learned stages' models on simulated data, reproducibly from a seed.
#include "common.hpp"

#include <interrupt.hpp>
#include <sgflow/exit_codes.hpp>
#include "episodes.hpp"

#include "ergcn_tools.hpp"
#include "palette_calibration.hpp"
#include "relations.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <cstdio>

using namespace sgflow;
using namespace sgflow::tools;

namespace {

using evaluation::interrupted;

// SIGINT (stages/evaluation/interrupt.hpp): the first one ends the simulation after the episode under
// way, or the E-RGCN training after the epoch under way; a model file is only ever replaced whole
// (written beside it, then renamed). sgg2d then writes nothing (its model is fitted only on the whole
// data); ergcn writes the model of the epochs run. Both exit 130; a second SIGINT exits 130 at once.

int train_sgg2d(EpisodeOptions o, const std::string& out, const sgg2d::ForestClassifier::TrainOptions& to) {
  resolve_defaults(o);
  std::vector<std::array<float, sgg2d::kFeatures>> x;
  std::vector<int> y;
  std::array<int, sgg2d::kRelations.size()> counts{};
  int frames = 0, episodes = 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::fprintf(stderr, "sgflow train sgg2d: simulating %d episodes over %zu scenes (seed %llu)\n", o.episodes, o.scenes.size(),
               static_cast<unsigned long long>(o.seed));
  run_episodes(o, [&](const Sweep& s) {
    episodes = s.episode + 1;
    frames += static_cast<int>(s.frames.size());
    for (const auto& p : pair_samples(s)) {
      x.push_back(p.features);
      y.push_back(p.label);
      ++counts[static_cast<std::size_t>(p.label)];
    }
  }, true);
  if (interrupted()) {
    std::printf("sgflow train sgg2d: interrupted after %d of %d episodes: nothing written (%s is as it was)\n", episodes, o.episodes, out.c_str());
    return exit_code::kInterrupted;
  }
  const double t_data = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%d frames, %zu ordered pairs:", frames, x.size());
  for (std::size_t k = 0; k < counts.size(); ++k) std::printf(" %s %d", sgg2d::kRelations[k], counts[k]);
  std::printf("  (%.1f s)\n", t_data);
  const auto t1 = std::chrono::steady_clock::now();
  const auto model = sgg2d::ForestClassifier::train(x, y, to);
  const double t_train = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const auto v = model->classify(x);
  int right = 0;
  for (std::size_t k = 0; k < v.size(); ++k) right += v[k].relation == y[k] ? 1 : 0;
  std::printf("random trees: %d trees, depth %d: trained in %.1f s, training accuracy %.3f\n", to.trees, to.max_depth, t_train,
              static_cast<double>(right) / static_cast<double>(v.size()));
  char provenance[512];
  std::snprintf(provenance, sizeof provenance, "sgflow train sgg2d --episodes %d --actions %d --views %d --width %d --height %d --seed %llu --trees %d --depth %d; %zu pairs from %d frames",
                o.episodes, o.actions, o.views, o.width, o.height, static_cast<unsigned long long>(o.seed), to.trees, to.max_depth, x.size(), frames);
  if (interrupted()) {
    std::printf("sgflow train sgg2d: interrupted while fitting the trees: nothing written (%s is as it was)\n", out.c_str());
    return exit_code::kInterrupted;
  }
  write_replacing(out, [&](const std::string& temp) {
    model->save(temp, provenance);
    return true;
  });
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

void add_ergcn_options(CLI::App* app, ergcn::Config& c) {
  app->add_option("--hidden", c.hidden, "MLP / embedding width")->capture_default_str()->check(CLI::Range(1, 1024));
  app->add_option("--epochs", c.epochs, "Full-batch Adam epochs")->capture_default_str()->check(CLI::Range(1, 100000));
  app->add_option("--lr", c.learning_rate, "Adam learning rate")->capture_default_str()->check(CLI::Range(1e-6, 1.0));
  app->add_option("--lambda", c.lambda, "Weight of BCE against the L1 symmetry loss (eq. 10)")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  app->add_option("--bases", c.bases, "Bases of the relation weights")->capture_default_str()->check(CLI::Range(1, 32));
  app->add_option("--seed", c.seed, "Initialisation seed")->capture_default_str();
  app->add_flag("!--no-mlp", c.mlp, "Without the MLP input encoder");
  app->add_flag("!--no-subgraphs", c.subgraphs, "Without temporal sub-graphs (one graph)");
  app->add_flag("!--no-l1", c.l1, "Without the L1 symmetry loss");
  app->add_flag("!--no-augment", c.augment, "Without swapped training pairs");
  app->add_flag("--pair-distance", c.pair_distance, "The decoder also sees the pair's distance (not in paper 000: the diagnostic of issue 18 item 3)");
}

int train_ergcn(const std::string& data, const std::string& out, const ergcn::Config& c) {
  const auto graphs = ergcn::read_dataset(std::filesystem::is_directory(data) ? data + "/graphs.jsonl" : data);
  int pairs = 0, positives = 0;
  for (const auto& g : graphs) {
    pairs += static_cast<int>(g.pairs.size());
    for (const auto& p : g.pairs) positives += p.y;
  }
  std::printf("%zu graphs, %d candidate pairs (%d positive)\n", graphs.size(), pairs, positives);
  if (interrupted()) {
    std::printf("sgflow train ergcn: interrupted before the first epoch: nothing written (%s is as it was)\n", out.c_str());
    return exit_code::kInterrupted;
  }
  const auto t0 = std::chrono::steady_clock::now();
  int epochs = 0;
  const ergcn::Model m = fit_ergcn(c, graphs, true, [] { return interrupted(); }, &epochs);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto sc = score_ergcn(m, graphs);
  std::printf("trained %d epochs in %.1f s (%.3f s per epoch); training accuracy %.4f\n", epochs, secs, secs / std::max(1, epochs), sc.accuracy());
  write_replacing(out, [&](const std::string& temp) {
    m.save(temp);
    return true;
  });
  if (interrupted()) {
    std::printf("sgflow train ergcn: interrupted: kept the model after %d of %d epochs in %s\n", epochs, c.epochs, out.c_str());
    return exit_code::kInterrupted;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}


// A detector palette from rendered training episodes (issue 18, item 6): colours and sizes measured on the
// labelled instances; the class list gives only names, top kinds, parts and colour counts.
int train_palette(EpisodeOptions o, const std::string& classes_file, const std::string& out, int argc, char** argv) {
  resolve_defaults(o);
  const detector::Palette classes = detector::Palette::load(classes_file.empty() ? project_file("examples/models/tabletop_palette.yaml") : classes_file);
  const PaletteCalibration options;
  std::map<std::string, ClassObservations> seen;
  int frames = 0, episodes = 0;
  std::fprintf(stderr, "sgflow train palette: simulating %d episodes over %zu scenes (seed %llu, profile %s)\n", o.episodes, o.scenes.size(),
               static_cast<unsigned long long>(o.seed), o.profile.c_str());
  run_episodes(o, [&](const Sweep& s) {
    episodes = s.episode + 1;
    std::map<std::string, std::string> label_of;
    std::map<std::string, bool> at_rest;
    for (const auto& obj : s.objects) {
      label_of[obj.name] = obj.label;
      at_rest[obj.name] = obj.door < 0.05;
    }
    SweepPoints points;
    for (const auto& raw : s.frames) {
      msg::RgbdFrame f = raw;
      if (o.denoise) detector::denoise_frame(raw, f);  // what detector.segment would see
      if (o.fit_plane) (void)detector::level_on_support_plane(f, 0.0);
      observe_frame(f, label_of, at_rest, options, seen, points);
      ++frames;
    }
    finish_sweep(points, seen);
  }, true);
  if (interrupted()) {
    std::printf("sgflow train palette: interrupted after %d of %d episodes: nothing written (%s is as it was)\n", episodes, o.episodes, out.c_str());
    return exit_code::kInterrupted;
  }
  std::vector<std::string> left_out;
  const detector::Palette p = calibrate_palette(classes, seen, options, o.seed, &left_out);
  std::string command = "sgflow train";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  std::string header = "# detector.segment classes calibrated from rendered training episodes (" + std::to_string(frames) + " frames):\n# " + command +
                       "\n# colours and sizes measured on the labelled instances; names, top kinds, parts and colour counts from " +
                       (classes_file.empty() ? std::string("examples/models/tabletop_palette.yaml") : classes_file) + "\n";
  if (!left_out.empty()) {
    header += "# left out (seen in fewer than " + std::to_string(options.min_views) + " frames, or never whole):";
    for (const auto& n : left_out) header += " " + n;
    header += "\n";
  }
  std::printf("%d frames; %zu classes calibrated, %zu left out (seen in fewer than %d frames or never whole)%s\n", frames, p.classes.size(), left_out.size(), options.min_views, left_out.empty() ? "" : ":");
  for (const auto& n : left_out) {
    const auto it = seen.find(n);
    if (it == seen.end()) std::printf("  %-16s never seen\n", n.c_str());
    else std::printf("  %-16s %d views, %zu sizes (sweeps at rest)\n", n.c_str(), it->second.views, it->second.heights.size());
  }
  std::printf("  %-16s %6s %9s  %-24s %s\n", "class", "views", "samples", "size (m)", "colours (linear)");
  for (const auto& k : p.classes) {
    const auto& obs = seen.at(k.name);
    std::printf("  %-16s %6d %9zu  %.3f %.3f %.3f        ", k.name.c_str(), obs.views, obs.colours.size(), k.size.x(), k.size.y(), k.size.z());
    for (const auto& c : k.colors) std::printf(" [%.2f %.2f %.2f]", static_cast<double>(c.x()), static_cast<double>(c.y()), static_cast<double>(c.z()));
    std::printf("\n");
  }
  const std::string text = palette_yaml(p, header);
  (void)detector::Palette::parse(text, out);  // what is written must read back
  write_replacing(out, [&](const std::string& temp) {
    std::ofstream f(temp);
    f << text;
    return static_cast<bool>(f);
  });
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sgflow train: fit the learned stages' models on simulated episodes, reproducibly from a seed; evaluate them with `sgflow eval`. "
               "SIGINT stops after the current episode or epoch (exit 130): ergcn keeps the model of the epochs run, sgg2d writes "
               "nothing; a model file is only ever replaced whole."};
  app.name("sgflow train");
  app.require_subcommand(1);
  EpisodeOptions o;
  o.episodes = 150;
  o.actions = 3;
  std::string out;
  sgg2d::ForestClassifier::TrainOptions to;
  auto* sgg = app.add_subcommand("sgg2d", "Train sgg2d.learned's random trees on simulated frames (pairs of tracked objects labelled by the simulator)");
  add_episode_options(sgg, o);
  sgg->add_option("--out,-o", out, "Model file to write (.yml.gz)")->required();
  sgg->add_option("--trees", to.trees, "Trees")->capture_default_str()->check(CLI::Range(1, 2000));
  sgg->add_option("--depth", to.max_depth, "Maximum tree depth")->capture_default_str()->check(CLI::Range(1, 64));
  std::string data;
  ergcn::Config ec;
  auto* erg = app.add_subcommand("ergcn", "Train E-RGCN on a `sgflow dataset ergcn` folder (or its graphs.jsonl)");
  erg->add_option("--data", data, "Dataset folder or file")->required();
  erg->add_option("--out,-o", out, "Model file to write")->required();
  add_ergcn_options(erg, ec);
  EpisodeOptions po;
  po.episodes = 40;
  po.seed = 20000;
  std::string classes_file;
  auto* pal = app.add_subcommand("palette", "Calibrate detector.segment's palette from rendered training episodes: each class's colours, colour shares and "
                                            "size measured on its labelled instances (the simulator's albedos and body sizes are not read; parts are copied from the class list)");
  add_episode_options(pal, po);
  pal->add_option("--classes", classes_file, "The class list: names, top kinds, parts and colour counts are read from it, nothing else "
                                             "(default: examples/models/tabletop_palette.yaml)");
  pal->add_option("--out,-o", out, "Palette file to write (.yaml)")->required();
    evaluation::install_interrupt_handler("sgflow train", "finishing this episode or epoch, then keeping only what is complete");
  state_exit_codes(app);
  if (unknown_command(app, argc, argv, "sgflow train")) return exit_code::kUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return usage_exit(app, e);
  }
  try {
    evaluation::stop_between_units();
    if (*sgg) return train_sgg2d(o, out, to);
    if (*erg) return train_ergcn(data, out, ec);
    if (*pal) return train_palette(po, classes_file, out, argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow train: %s\n", e.what());
    return 1;
  }
  return 0;
}
