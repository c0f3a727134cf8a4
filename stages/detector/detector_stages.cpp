// The detector family: one contract (RGB-D frames in, 2D detections with 3D positions out), several
// backends as stage types. detector.segment for the simulated worlds; detector.darknet and detector.onnx
// through OpenCV DNN for real images.
#include "dnn.hpp"
#include "parts.hpp"
#include "segment.hpp"

#include "frame.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <memory>
#include <stdexcept>
#include <utility>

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
  /// The segmenter's options as they are, the palette and the score floor.
  struct Settings : SegmentOptions {
    std::string palette;
    double min_score = 0.0;
    bool denoise = false;
    bool fit_plane = false;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("palette", &Settings::palette,
                          "palette file (YAML; `sgflow sim palette` writes the tabletop one, examples/models/tabletop_palette.yaml)");
    b.param("plane_z", &Settings::plane_z, "height of the support plane (table top) in the base frame, metres");
    b.param("min_height", &Settings::min_height, "foreground starts this far above the plane, metres").range(0.0, 0.5);
    b.param("depth_jump", &Settings::depth_jump, "neighbouring pixels further apart in depth than depth_jump + depth_jump_rel * depth are not connected")
        .range(0.0005, 1.0);
    b.param("depth_jump_rel", &Settings::depth_jump_rel, "relative part of the depth-jump threshold").range(0.0, 1.0);
    b.param("chroma_threshold", &Settings::chroma_threshold, "neighbouring pixels whose chromaticity differs more (L1) are not connected").range(0.001, 2.0);
    b.param("min_region", &Settings::min_region, "regions with fewer pixels join their best-connected neighbour").at_least(1);
    b.param("min_pixels", &Settings::min_pixels, "segments with fewer pixels are not reported").at_least(1);
    b.param("max_cost", &Settings::max_cost, "segments whose best class costs more are dropped as unknown (counted)").at_least(0.0);
    b.param("min_score", &Settings::min_score, "detections with a lower score are dropped").range(0.0, 1.0);
    b.param("workspace", &Settings::workspace,
            "[x_min, x_max, y_min, y_max], metres in the base frame: segments whose centre lies outside are dropped (counted as "
            "outside_workspace); empty: everywhere");
    b.param("denoise", &Settings::denoise,
            "clean up a real depth camera's frame first: 3x3 median of each colour channel, 5x5 median of the valid depths (fills small holes)");
    b.param("fit_plane", &Settings::fit_plane,
            "level the camera pose on the support plane fitted to the depth near plane_z (a reported pose off by mm and a degree)");
  }

  static Contract contract() {
    Contract c(
        "Detector for the simulated worlds: segments the RGB-D frame by colour and depth (objects above the support plane; touching "
        "instances split at depth discontinuities and colour edges) and names each segment with the closest class of a palette file "
        "(colour and 3D size). A class's articulated parts (palette `parts`, a microwave's door) stay in its detection: a part seen "
        "alone is not reported, a part joined to the body is cut off its bounds, and either gives the detection the part's state "
        "(`attributes`, e.g. open).");
    declare_ports(c);
    declare_params(c, &bind);
    c.set_reentrant();  // Segmenter::segment is const with a per-thread workspace
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    min_score_ = s.min_score;
    denoise_ = s.denoise;
    fit_plane_ = s.fit_plane;
    plane_z_ = s.plane_z;
    Palette palette;
    try {
      palette = Palette::load(s.palette);
    } catch (const std::exception& e) {
      return Status::error(std::string("palette: ") + e.what());
    }
    try {
      segmenter_ = std::make_unique<Segmenter>(std::move(palette), s);  // checks the workspace
    } catch (const std::invalid_argument& e) {
      return Status::error(e.what());
    }
    return Status::ok();
  }

  Status process(Context& ctx) override {
    const auto frame = ctx.get(kFrames);
    Detections out;
    if (usable(ctx, *frame, out, true)) {
      msg::RgbdFrame cleaned;
      if (denoise_ || fit_plane_) cleaned = *frame;  // the evaluation masks too (they name each detection's object)
      if (denoise_) denoise_frame(*frame, cleaned);
      if (fit_plane_ && !level_on_support_plane(cleaned, plane_z_)) ctx.count("plane_not_fitted");
      const msg::RgbdFrame& segmented = denoise_ || fit_plane_ ? cleaned : *frame;
      SegmentResult r = segmenter_->segment(segmented);
      const PartsReport parts = resolve_parts(segmented, segmenter_->palette(), r);
      if (parts.detached > 0) ctx.count("parts_detached", parts.detached);
      if (parts.split > 0) ctx.count("parts_split", parts.split);
      if (parts.orphans > 0) ctx.count("parts_orphaned", parts.orphans);
      if (r.invalid_depth > 0) ctx.count("invalid_depth_pixels", r.invalid_depth);
      ctx.count("unknown_segments", r.unknown);
      if (r.outside_workspace > 0) ctx.count("outside_workspace", r.outside_workspace);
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
  bool denoise_ = false;
  bool fit_plane_ = false;
  double plane_z_ = 0;
};

// Darknet YOLO and YOLOv8-style ONNX share everything but the network loader and the output decoder.
template <DnnFormat kFormat>
class DnnStage : public Stage {
 public:
  /// The detector's options as they are; the stage's input size defaults to the usual network size where
  /// the library's 0 means "from the cfg / model".
  struct Settings : DnnOptions {
    Settings() {
      format = kFormat;
      input_width = input_height = kFormat == DnnFormat::kDarknet ? 320 : 640;
    }
  };
  static void bind(ParamBinder<Settings>& b) {
    if (kFormat == DnnFormat::kDarknet) {
      b.required_input_path("cfg", &Settings::model, "Darknet network description (.cfg)");
      b.required_input_path("weights", &Settings::weights, "Darknet weights (.weights)");
    } else {
      b.required_input_path("model", &Settings::model, "ONNX model file");
    }
    b.required_input_path("classes", &Settings::classes_file, "class names, one per line in the model's output order (coco.names)");
    b.param("input_width", &Settings::input_width, "network input width (0: from the cfg / model)").at_least(0);
    b.param("input_height", &Settings::input_height, "network input height").at_least(0);
    b.param("score_threshold", &Settings::score_threshold, "minimum class confidence").range(0.0, 1.0);
    b.param("nms_threshold", &Settings::nms_threshold, "IoU above which the weaker of two same-class boxes is suppressed").range(0.0, 1.0);
    b.param("keep", &Settings::keep, "report only these class names (empty: all)");
    b.param("threads", &Settings::threads, "OpenCV threads for inference").range(1, 64);
  }

  static Contract contract() {
    Contract c(kFormat == DnnFormat::kDarknet
                   ? "Darknet YOLO detector through OpenCV DNN (v3/v4-style region outputs, e.g. Yolo-Fastest), with per-class "
                     "non-maximum suppression; 3D positions from the frame's depth where it has one."
                   : "YOLOv8-style ONNX detector through OpenCV DNN (output [1, 4 + classes, anchors]: centre, size, class scores), "
                     "letterboxed input, per-class non-maximum suppression; 3D positions from the frame's depth where it has one.");
    declare_ports(c);
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    try {
      detector_ = std::make_unique<DnnDetector>(s);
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
