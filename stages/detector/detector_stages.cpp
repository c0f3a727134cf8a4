// The detector family: one contract (RGB-D frames in, 2D detections with 3D positions out), several
// backends as stage types. detector.segment for the simulated worlds; detector.darknet and detector.onnx
// through OpenCV DNN for real images.
#include "dnn.hpp"
#include "segment.hpp"

#include "frame.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <memory>

namespace sgflow::detector {

using msg::Detections;
using msg::RgbdFrame;

namespace {

constexpr Input<RgbdFrame> kFrames{"frames"};
constexpr Output<Detections> kDetections{"detections"};

void declare_ports(Contract& c) {
  c.input(kFrames, "RGB-D frames (RGB8, depth in metres, intrinsics, camera pose in the base frame)");
  c.output(kDetections,
           "one Detections per frame (same stamp and view): boxes in pixels, class, score, 3D position and extent in the base frame "
           "when depth allows; empty for a frame that cannot be read (counted as bad_frames, with a warning)");
}

// A frame that cannot be used gives an empty detection list and a warning: downstream stages keep their
// timing, and the run goes on.
bool usable(Context& ctx, const RgbdFrame& f, Detections& out, bool need_depth) {
  out.stamp_ns = f.stamp_ns;
  out.view = f.view;
  const std::string problem = vision::check_frame(f, need_depth);
  if (problem.empty()) return true;
  ctx.count("bad_frames");
  ctx.log_warn("frame " + std::to_string(ctx.sequence()) + ": " + problem + "; emitting no detections");
  return false;
}

}  // namespace

class SegmentStage : public Stage {
 public:
  static Contract contract() {
    Contract c(
        "Detector for the simulated worlds: segments the RGB-D frame by colour and depth (objects above the support plane; touching "
        "instances split at depth discontinuities and colour edges) and names each segment with the closest class of a palette file "
        "(colour and 3D size).");
    declare_ports(c);
    c.required_param<std::string>("palette", "palette file (YAML; `sgflow sim palette` writes the tabletop one, examples/models/tabletop_palette.yaml)");
    c.param<double>("plane_z", 0.0, "height of the support plane (table top) in the base frame, metres");
    c.param<double>("min_height", 0.006, "foreground starts this far above the plane, metres").range(0.0, 0.5);
    c.param<double>("depth_jump", 0.008, "neighbouring pixels further apart in depth than depth_jump + depth_jump_rel * depth are not connected")
        .range(0.0005, 1.0);
    c.param<double>("depth_jump_rel", 0.012, "relative part of the depth-jump threshold").range(0.0, 1.0);
    c.param<double>("chroma_threshold", 0.06, "neighbouring pixels whose chromaticity differs more (L1) are not connected").range(0.001, 2.0);
    c.param<std::int64_t>("min_region", 40, "regions with fewer pixels join their best-connected neighbour").at_least(1);
    c.param<std::int64_t>("min_pixels", 60, "segments with fewer pixels are not reported").at_least(1);
    c.param<double>("max_cost", 4.0, "segments whose best class costs more are dropped as unknown (counted)").at_least(0.0);
    c.param<double>("min_score", 0.0, "detections with a lower score are dropped").range(0.0, 1.0);
    return c;
  }

  Status open(const Params& p) override {
    SegmentOptions o;
    o.plane_z = p.get<double>("plane_z");
    o.min_height = p.get<double>("min_height");
    o.depth_jump = p.get<double>("depth_jump");
    o.depth_jump_rel = p.get<double>("depth_jump_rel");
    o.chroma_threshold = p.get<double>("chroma_threshold");
    o.min_region = p.get<int>("min_region");
    o.min_pixels = p.get<int>("min_pixels");
    o.max_cost = p.get<double>("max_cost");
    min_score_ = p.get<double>("min_score");
    try {
      segmenter_ = std::make_unique<Segmenter>(Palette::load(p.input_path("palette")), o);
    } catch (const std::exception& e) {
      return Status::error(std::string("palette: ") + e.what());
    }
    return Status::ok();
  }

  Status process(Context& ctx) override {
    const auto frame = ctx.get(kFrames);
    Detections out;
    if (usable(ctx, *frame, out, true)) {
      const SegmentResult r = segmenter_->segment(*frame);
      if (r.invalid_depth > 0) ctx.count("invalid_depth_pixels", r.invalid_depth);
      ctx.count("unknown_segments", r.unknown);
      for (const auto& s : r.segments) {
        if (s.detection.score >= min_score_) out.detections.push_back(s.detection);
      }
      ctx.count("detections", static_cast<std::int64_t>(out.detections.size()));
    }
    ctx.emit(kDetections, std::move(out));
    return Status::ok();
  }

 private:
  std::unique_ptr<Segmenter> segmenter_;
  double min_score_ = 0;
};

// Darknet YOLO and YOLOv8-style ONNX share everything but the network loader and the output decoder.
template <DnnFormat kFormat>
class DnnStage : public Stage {
 public:
  static Contract contract() {
    Contract c(kFormat == DnnFormat::kDarknet
                   ? "Darknet YOLO detector through OpenCV DNN (v3/v4-style region outputs, e.g. Yolo-Fastest), with per-class "
                     "non-maximum suppression; 3D positions from the frame's depth where it has one."
                   : "YOLOv8-style ONNX detector through OpenCV DNN (output [1, 4 + classes, anchors]: centre, size, class scores), "
                     "letterboxed input, per-class non-maximum suppression; 3D positions from the frame's depth where it has one.");
    declare_ports(c);
    if (kFormat == DnnFormat::kDarknet) {
      c.required_param<std::string>("cfg", "Darknet network description (.cfg)");
      c.required_param<std::string>("weights", "Darknet weights (.weights)");
    } else {
      c.required_param<std::string>("model", "ONNX model file");
    }
    c.required_param<std::string>("classes", "class names, one per line in the model's output order (coco.names)");
    c.param<std::int64_t>("input_width", kFormat == DnnFormat::kDarknet ? 320 : 640, "network input width (0: from the cfg / model)").at_least(0);
    c.param<std::int64_t>("input_height", kFormat == DnnFormat::kDarknet ? 320 : 640, "network input height").at_least(0);
    c.param<double>("score_threshold", 0.25, "minimum class confidence").range(0.0, 1.0);
    c.param<double>("nms_threshold", 0.45, "IoU above which the weaker of two same-class boxes is suppressed").range(0.0, 1.0);
    c.param<std::vector<std::string>>("keep", {}, "report only these class names (empty: all)");
    c.param<std::int64_t>("threads", 1, "OpenCV threads for inference").range(1, 64);
    return c;
  }

  Status open(const Params& p) override {
    DnnOptions o;
    o.format = kFormat;
    if (kFormat == DnnFormat::kDarknet) {
      o.model = p.input_path("cfg");
      o.weights = p.input_path("weights");
    } else {
      o.model = p.input_path("model");
    }
    o.classes_file = p.input_path("classes");
    o.input_width = p.get<int>("input_width");
    o.input_height = p.get<int>("input_height");
    o.score_threshold = p.get<double>("score_threshold");
    o.nms_threshold = p.get<double>("nms_threshold");
    o.keep = p.get<std::vector<std::string>>("keep");
    o.threads = p.get<int>("threads");
    try {
      detector_ = std::make_unique<DnnDetector>(o);
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    return Status::ok();
  }

  Status process(Context& ctx) override {
    const auto frame = ctx.get(kFrames);
    Detections out;
    if (usable(ctx, *frame, out, false)) {
      try {
        out.detections = detector_->detect(*frame);
      } catch (const std::exception& e) {
        return Status::error(e.what());
      }
      ctx.count("detections", static_cast<std::int64_t>(out.detections.size()));
    }
    ctx.emit(kDetections, std::move(out));
    return Status::ok();
  }

 private:
  std::unique_ptr<DnnDetector> detector_;
};

}  // namespace sgflow::detector

SGFLOW_PLUGIN("sgflow_detector", sgflow::stage_type<sgflow::detector::SegmentStage>("detector.segment"),
              sgflow::stage_type<sgflow::detector::DnnStage<sgflow::detector::DnnFormat::kDarknet>>("detector.darknet"),
              sgflow::stage_type<sgflow::detector::DnnStage<sgflow::detector::DnnFormat::kOnnx>>("detector.onnx"))
