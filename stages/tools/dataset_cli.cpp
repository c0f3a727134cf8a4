// sgflow dataset: writes training data for the learned stages from simulated episodes.
#include "common.hpp"

#include <interrupt.hpp>
#include <sgflow/exit_codes.hpp>
#include "episodes.hpp"

#include "relations.hpp"
#include "unify.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>

using namespace sgflow;
using namespace sgflow::tools;

namespace {

int dataset_ergcn(EpisodeOptions o, const std::string& out_dir, const std::string& model_file) {
  resolve_defaults(o);
  auto sgg = sgg2d::ForestClassifier::load(model_file);
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw std::runtime_error(out_dir + ": cannot create the folder: " + ec.message());
  const std::string path = (std::filesystem::path(out_dir) / "graphs.jsonl").string();
  // SIGINT (stages/evaluation/interrupt.hpp): the first one ends the run after the episode under way; the
  // graphs of the finished episodes replace graphs.jsonl whole (written beside it, then renamed), or, if
  // no episode finished, graphs.jsonl is left as it was. Exit 130; a second SIGINT exits 130 at once.
  int graphs = 0, positives = 0, negatives = 0, nodes = 0, objects = 0, episodes = 0;
  const bool written = write_replacing(path, [&](const std::string& temp) {
    std::ofstream out(temp);
    if (!out) throw std::runtime_error(temp + ": cannot write");
    run_episodes(o, [&](const Sweep& s) {
      episodes = s.episode + 1;
      std::vector<msg::LocalSceneGraph> locals;
      std::vector<double> times;
      for (const auto& t : s.tracks) {
        locals.push_back(sgg2d::local_graph(t, *sgg, 0.5));
        times.push_back(static_cast<double>(t.stamp_ns) * 1e-9);
      }
      ergcn::Graph g = ergcn::redundant_graph(s.tracks.back(), locals, times);
      g.source = std::filesystem::path(s.scene).filename().string() + " episode " + std::to_string(s.episode) + " step " + std::to_string(s.step);
      // Tracks the simulator cannot name (false detections) stay as nodes; their pairs are unlabelled.
      std::erase_if(g.pairs, [&](const ergcn::Pair& p) {
        for (const auto& n : g.nodes) {
          if ((n.id == p.s || n.id == p.o) && n.truth.empty()) return true;
        }
        return false;
      });
      for (const auto& p : g.pairs) (p.y ? positives : negatives)++;
      nodes += static_cast<int>(g.nodes.size());
      objects += static_cast<int>(s.objects.size());
      ergcn::write_graph_line(out, g);
      ++graphs;
    }, true);
    out.close();
    if (!out) throw std::runtime_error(temp + ": cannot write");
    return episodes > 0;
  });
  if (evaluation::interrupted()) {
    if (written) {
      std::printf("sgflow dataset ergcn: interrupted: kept the %d graphs of the %d finished episodes (of %d) in %s\n", graphs, episodes, o.episodes,
                  path.c_str());
    } else {
      std::printf("sgflow dataset ergcn: interrupted before the first episode finished: nothing written (%s is as it was)\n", path.c_str());
    }
    return exit_code::kInterrupted;
  }
  std::printf("wrote %s: %d graphs (sweeps), %d nodes for %d objects, %d positive and %d negative candidate pairs\n", path.c_str(), graphs, nodes, objects,
              positives, negatives);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sgflow dataset: write training data for the learned stages from simulated episodes (world -> detector.segment -> "
               "tracker.ocsort -> sgg2d.learned, with the simulator's identities as labels). SIGINT stops after the current episode "
               "and keeps the finished episodes' data, replacing the file whole (exit 130)."};
  app.name("sgflow dataset");
  app.require_subcommand(1);
  EpisodeOptions o;
  o.episodes = 200;
  o.actions = 2;
  o.seed = 1;
  const std::string model_default = "examples/models/sgg2d_rtrees.yml.gz";  // shown as given, resolved after parsing
  std::string out, model = model_default;
  auto* erg = app.add_subcommand("ergcn", "E-RGCN graphs: one redundant scene graph G+ per sweep (nodes = tracks with f_i, edges = 2DSGG triplets "
                                          "with their times, candidate pairs labelled 1 when two ids cover one object) as JSON lines in DIR/graphs.jsonl");
  add_episode_options(erg, o);
  erg->add_option("--out,-o", out, "Output folder")->required();
  erg->add_option("--sgg2d-model", model, "2DSGG model for the edges")->capture_default_str();
  evaluation::install_interrupt_handler("sgflow dataset", "finishing this episode, then keeping the finished ones");
  state_exit_codes(app);
  if (unknown_command(app, argc, argv, "sgflow dataset")) return exit_code::kUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return usage_exit(app, e);
  }
  if (model == model_default) model = std::filesystem::path(project_file(model_default)).lexically_normal().string();
  try {
    evaluation::stop_between_units();
    if (*erg) return dataset_ergcn(o, out, model);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow dataset: %s\n", e.what());
    return 1;
  }
  return 0;
}
