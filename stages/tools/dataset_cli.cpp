// sgflow dataset: writes training data for the learned stages from simulated episodes.
#include "common.hpp"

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
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  int graphs = 0, positives = 0, negatives = 0, nodes = 0, objects = 0;
  run_episodes(o, [&](const Sweep& s) {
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
  std::printf("wrote %s: %d graphs (sweeps), %d nodes for %d objects, %d positive and %d negative candidate pairs\n", path.c_str(), graphs, nodes, objects,
              positives, negatives);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sgflow dataset: write training data for the learned stages from simulated episodes (world -> detector.segment -> "
               "tracker.ocsort -> sgg2d.learned, with the simulator's identities as labels)."};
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
  state_exit_codes(app);
  if (unknown_command(app, argc, argv, "sgflow dataset")) return exit_code::kUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return usage_exit(app, e);
  }
  if (model == model_default) model = std::filesystem::path(project_file(model_default)).lexically_normal().string();
  try {
    if (*erg) return dataset_ergcn(o, out, model);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow dataset: %s\n", e.what());
    return 1;
  }
  return 0;
}
