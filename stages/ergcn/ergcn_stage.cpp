// ergcn: the unified scene graph G* of each capture sweep. It collects the sweep's tracks and local
// scene graphs, predicts with E-RGCN which same-class track ids are one object, and emits G* with the
// merge map when the sweep's last view has arrived.
#include "unify.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <limits>
#include <map>
#include <memory>

namespace sgflow::ergcn {

class ErgcnStage : public Stage {
 public:
  static constexpr Input<msg::RgbdFrame> kFrames{"frames"};
  static constexpr Input<msg::Tracks> kTracks{"tracks"};
  static constexpr Input<msg::LocalSceneGraph> kGraph{"graph"};
  static constexpr Output<msg::UnifiedSceneGraph> kUnified{"unified"};

  struct Settings {
    std::string model;
    double threshold = 0.5;
    double max_merge_distance = 0.15;
    std::string merge = "ergcn";
    double rule_distance = 0.111;
    std::string sizes;
    double size_factor = 1.3;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("model", &Settings::model, "E-RGCN weights written by `sgflow train ergcn` (examples/models/ergcn.model)");
    b.param("threshold", &Settings::threshold, "merge a pair when the predicted probability exceeds this").range(0.0, 1.0);
    b.param("max_merge_distance", &Settings::max_merge_distance,
            "metres: tracks farther apart than this are never merged, however likely the chain of pairs between them (complete linkage; 0: no limit)")
        .range(0.0, 100.0);
    b.param("merge", &Settings::merge,
            "what decides the merges: ergcn (the model), distance (the rule baseline: same-class tracks whose mean positions lie closer than "
            "rule_distance), none (every track its own node)")
        .one_of({"ergcn", "distance", "none"});
    b.param("rule_distance", &Settings::rule_distance,
            "metres, for merge: distance (0.111: the threshold `sgflow eval ergcn --rules-only` fits on the realistic profile's folds; "
            "0.055-0.061 on the clean profile's)")
        .range(0.0, 10.0);
    b.input_path("sizes", &Settings::sizes,
                 "palette file whose classes carry `size: [x, y, z]` (the catalogue: examples/models/tabletop_palette.yaml): two tracks "
                 "of a class are never merged when they lie farther apart than size_factor times its larger horizontal size (complete "
                 "linkage, as max_merge_distance, whichever is tighter); empty: max_merge_distance alone");
    b.param("size_factor", &Settings::size_factor, "multiple of a class's catalogue size beyond which its tracks are not merged (with sizes)")
        .range(0.1, 100.0);
  }

  static Contract contract() {
    Contract c("E-RGCN (paper 000, Sec. III-E): merges the track ids that name one physical object into the unified scene graph G* of each "
               "capture sweep (union of observation intervals, averaged positions, relations remapped and deduplicated, merge map kept).");
    c.input(kFrames, "the sweep's frames (step, view and views tell where a sweep ends)");
    c.input(kTracks, "the tracker's tracks of the same frame");
    c.input(kGraph, "the 2DSGG local scene graph of the same frame");
    c.output(kUnified, "G* once per sweep, after its last view: nodes class_k with f_i, edges, and which track ids each node merges");
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    threshold_ = s.threshold;
    max_merge_distance_ = s.max_merge_distance;
    merge_ = s.merge;
    rule_distance_ = s.rule_distance;
    if (max_merge_distance_ <= 0) max_merge_distance_ = std::numeric_limits<double>::infinity();
    try {
      model_ = std::make_unique<Model>(Model::load(s.model));
      class_max_distance_.clear();
      if (!s.sizes.empty()) {
        for (const auto& [name, size] : catalogue_sizes(s.sizes)) class_max_distance_[name] = s.size_factor * size;
      }
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    return Status::ok();
  }

  Status process(Context& ctx) override {
    const auto frame = ctx.get(kFrames);
    const auto tracks = ctx.get(kTracks);
    const auto graph = ctx.get(kGraph);
    if (!frames_.empty() && frame->step != step_) {
      ctx.log_warn("sweep of step " + std::to_string(step_) + " ended before its last view; emitting what it saw");
      emit(ctx);
    }
    step_ = frame->step;
    frames_.push_back(*graph);
    times_.push_back(static_cast<double>(frame->stamp_ns) * 1e-9);
    last_ = *tracks;
    if (frame->views == 0 || frame->view + 1 >= frame->views) emit(ctx);
    return Status::ok();
  }

 private:
  void emit(Context& ctx) {
    int unknown = 0;
    const Graph g = redundant_graph(last_, frames_, times_, &unknown);
    if (unknown > 0) ctx.count("triplets_without_track", unknown);
    std::vector<double> prob;
    if (merge_ == "ergcn") {
      try {
        prob = link_probabilities(*model_, g);
      } catch (const std::exception& e) {
        ctx.log_warn(std::string("E-RGCN: ") + e.what() + "; no merges for this sweep");
      }
    } else if (merge_ == "distance") {
      // The rule baseline: a pair is one object when the tracks' mean positions lie within rule_distance.
      std::map<unsigned, const Node*> by_id;
      for (const auto& n : g.nodes) by_id[n.id] = &n;
      // A closer pair scores higher (0.5 at the threshold, 1 at no distance), so the merges go nearest first.
      for (const auto& pr : g.pairs) {
        const double d = (by_id.at(pr.s)->position - by_id.at(pr.o)->position).norm();
        prob.push_back(d < rule_distance_ ? 0.5 + 0.5 * (1.0 - d / rule_distance_) : 0.0);
      }
    }  // none: no probabilities, no merges
    msg::UnifiedSceneGraph u = unify(g, prob, threshold_, max_merge_distance_, class_max_distance_);
    u.step = step_;
    u.stamp_ns = static_cast<std::uint64_t>(times_.empty() ? 0 : times_.back() * 1e9);
    ctx.count("sweeps");
    ctx.count("nodes_in", static_cast<std::int64_t>(g.nodes.size()));
    ctx.count("nodes_out", static_cast<std::int64_t>(u.nodes.size()));
    ctx.emit(kUnified, std::move(u));
    frames_.clear();
    times_.clear();
    last_ = msg::Tracks{};
  }

  std::unique_ptr<Model> model_;
  double threshold_ = 0.5;
  double max_merge_distance_ = 0.15;
  std::string merge_ = "ergcn";
  double rule_distance_ = 0.111;
  std::map<std::string, double> class_max_distance_;  // metres by class, from sizes and size_factor
  std::uint32_t step_ = 0;
  std::vector<msg::LocalSceneGraph> frames_;
  std::vector<double> times_;
  msg::Tracks last_;
};

}  // namespace sgflow::ergcn

SGFLOW_PLUGIN("sgflow_ergcn", sgflow::stage_type<sgflow::ergcn::ErgcnStage>("ergcn.unify"))
