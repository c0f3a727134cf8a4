// The 2DSGG family: tracks of a frame in, the frame's local scene graph out. sgg2d.learned (OpenCV random
// trees trained on simulator frames), sgg2d.geometric (rules), sgg2d.onnx (a user's model).
#include "relations.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <memory>
#include <optional>

namespace sgflow::sgg2d {

namespace {

constexpr Input<msg::Tracks> kTracks{"tracks"};
constexpr Output<msg::LocalSceneGraph> kGraph{"graph"};

// What every backend's settings start with.
struct Common {
  double min_confidence = 0.0;
  std::string interiors;
};
void bind_common(ParamBinder<Common>& b) {
  b.param("min_confidence", &Common::min_confidence, "leave out triplets with a lower confidence").range(0.0, 1.0);
  b.input_path("interiors", &Common::interiors,
               "palette file whose container classes carry `interior: {floor}` (examples/models/tabletop_palette.yaml): an \"in\" "
               "whose subject is not inside the container's interior becomes next_to (stages/sgg2d/README.md); empty: every verdict as the model gives it");
}

// The interior check of the common settings, or none. Returns an error naming the file when it cannot be read.
Status open_interiors(const Common& c, std::optional<InteriorCheck>& out) {
  out.reset();
  if (c.interiors.empty()) return Status::ok();
  try {
    out = InteriorCheck::load(c.interiors);
  } catch (const std::exception& e) {
    return Status::error(e.what());
  }
  return Status::ok();
}

// A model file to load, and the common settings.
struct ModelSettings : Common {
  std::string model;
};

void declare(Contract& c) {
  c.input(kTracks, "the tracker's tracks of one frame (visible ones carry this frame's box, 3D extent and depth)");
  c.output(kGraph, "the frame's local scene graph: <subject, relation, object> over visible tracks named class#id, with confidence");
}

Status run(Context& ctx, PairClassifier& classifier, double min_confidence, const std::optional<InteriorCheck>& interiors) {
  const auto tracks = ctx.get(kTracks);
  msg::LocalSceneGraph g;
  try {
    g = local_graph(*tracks, classifier, min_confidence, interiors ? &*interiors : nullptr);
  } catch (const std::exception& e) {
    return Status::error(e.what());
  }
  ctx.count("triplets", static_cast<std::int64_t>(g.triplets.size()));
  ctx.emit(kGraph, std::move(g));
  return Status::ok();
}

}  // namespace

class LearnedStage : public Stage {
 public:
  static Contract contract() {
    Contract c("2D scene-graph generation with a random-forest pair classifier (OpenCV cv::ml) over box geometry, depth statistics and 3D extents; "
               "trained on simulator frames by `sgflow train sgg2d`.");
    declare(c);
    declare_params(c, &bind);
    c.set_reentrant();  // classification is const and keeps no per-call state
    return c;
  }
  static void bind(ParamBinder<ModelSettings>& b) {
    b.group(bind_common);
    b.required_input_path("model", &ModelSettings::model, "model file written by `sgflow train sgg2d` (examples/models/sgg2d_rtrees.yml.gz)");
  }
  Status open(const Params& p) override {
    const ModelSettings s = read_params(p, &bind);
    min_confidence_ = s.min_confidence;
    if (Status st = open_interiors(s, interiors_); !st.is_ok()) return st;
    try {
      model_ = ForestClassifier::load(s.model);
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    return Status::ok();
  }
  Status process(Context& ctx) override { return run(ctx, *model_, min_confidence_, interiors_); }

 private:
  std::unique_ptr<ForestClassifier> model_;
  double min_confidence_ = 0;
  std::optional<InteriorCheck> interiors_;
};

class GeometricStage : public Stage {
 public:
  static Contract contract() {
    Contract c("Rule-based 2D scene-graph generation: the tabletop relation definitions (on, in, under, next_to) applied to the tracks' observed 3D "
               "extents. The baseline sgg2d.learned is measured against.");
    declare(c);
    declare_params(c, &bind);
    c.set_reentrant();  // classification is const and keeps no per-call state
    return c;
  }
  struct Settings : Common {
    GeometricClassifier::Options rules;
  };
  static void bind_rules(ParamBinder<GeometricClassifier::Options>& b) {
    using O = GeometricClassifier::Options;
    b.param("contact", &O::contact, "on: |bottom(subject) - top(object)| within this, metres").range(0.0, 0.5);
    b.param("next_to", &O::next_to, "next_to: footprint gap within this, metres").range(0.0, 2.0);
  }
  static void bind(ParamBinder<Settings>& b) {
    b.group(bind_common);
    b.group(&Settings::rules, bind_rules);
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    min_confidence_ = s.min_confidence;
    if (Status st = open_interiors(s, interiors_); !st.is_ok()) return st;
    classifier_ = std::make_unique<GeometricClassifier>(s.rules);
    return Status::ok();
  }
  Status process(Context& ctx) override { return run(ctx, *classifier_, min_confidence_, interiors_); }

 private:
  std::unique_ptr<GeometricClassifier> classifier_;
  double min_confidence_ = 0;
  std::optional<InteriorCheck> interiors_;
};

class OnnxStage : public Stage {
 public:
  static Contract contract() {
    Contract c("2D scene-graph generation with a user's ONNX relation model through OpenCV DNN: input [pairs, 26] float32 pair features (see the "
               "sgg2d README), output [pairs, 5] scores for none, on, next_to, in, under.");
    declare(c);
    declare_params(c, &bind);
    return c;
  }
  static void bind(ParamBinder<ModelSettings>& b) {
    b.group(bind_common);
    b.required_input_path("model", &ModelSettings::model, "ONNX model file");
  }
  Status open(const Params& p) override {
    const ModelSettings s = read_params(p, &bind);
    min_confidence_ = s.min_confidence;
    if (Status st = open_interiors(s, interiors_); !st.is_ok()) return st;
    try {
      model_ = std::make_unique<OnnxClassifier>(s.model);
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    return Status::ok();
  }
  Status process(Context& ctx) override { return run(ctx, *model_, min_confidence_, interiors_); }

 private:
  std::unique_ptr<OnnxClassifier> model_;
  double min_confidence_ = 0;
  std::optional<InteriorCheck> interiors_;
};

}  // namespace sgflow::sgg2d

SGFLOW_PLUGIN("sgflow_sgg2d", sgflow::stage_type<sgflow::sgg2d::LearnedStage>("sgg2d.learned"),
              sgflow::stage_type<sgflow::sgg2d::GeometricStage>("sgg2d.geometric"),
              sgflow::stage_type<sgflow::sgg2d::OnnxStage>("sgg2d.onnx"))
