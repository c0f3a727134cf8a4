// tracker.ocsort: OC-SORT with Deep OC-SORT's appearance cue and camera-motion compensation from the
// frames' camera poses; emits, per frame, every track of the current sweep with the feature
// f_i = [id, class, t_start, t_end, p] of paper 000.
#include "ocsort.hpp"

#include "frame.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

namespace sgflow::tracker {

class OcSortStage : public Stage {
 public:
  static constexpr Input<msg::RgbdFrame> kFrames{"frames"};
  static constexpr Input<msg::Detections> kDetections{"detections"};
  static constexpr Output<msg::Tracks> kTracks{"tracks"};

  static Contract contract() {
    Contract c(
        "OC-SORT multi-object tracker (Kalman filter over box centre/area/aspect, Hungarian association with the observation-centric "
        "momentum term, re-update after occlusion, recovery from last observations) with Deep OC-SORT's appearance cue (colour-"
        "histogram embeddings) and camera-motion compensation from the frames' camera poses. Each track carries its 3D position "
        "averaged over its observation interval.");
    c.input(kFrames, "the frames the detections come from (camera pose, image for the appearance cue); matched by sequence");
    c.input(kDetections, "detections of the same frame");
    c.output(kTracks, "per frame: every track of the current sweep (visible ones with this frame's box, 3D extent and depth), id order");
    c.param<double>("iou_threshold", 0.3, "minimum IoU of an association").range(0.0, 1.0);
    c.param<std::int64_t>("max_age", 30, "frames a lost track is kept before it is retired (it stays in the report)").at_least(1);
    c.param<std::int64_t>("min_hits", 1, "observations before a track is reported").at_least(1);
    c.param<std::int64_t>("delta_t", 3, "frames back for the momentum direction").at_least(1);
    c.param<double>("inertia", 0.2, "weight of the observation-centric momentum term").range(0.0, 10.0);
    c.param<double>("appearance_weight", 0.5, "weight of the appearance similarity (0: plain OC-SORT)").range(0.0, 10.0);
    c.param<bool>("class_gated", true, "never associate a detection with a track of another class");
    c.param<bool>("camera_motion", true, "compensate camera motion from the frames' poses");
    c.param<bool>("reset_each_sweep", true, "start afresh when a new capture sweep begins (frame step changes): the world may have changed");
    return c;
  }

  Status open(const Params& p) override {
    options_.iou_threshold = p.get<double>("iou_threshold");
    options_.max_age = p.get<int>("max_age");
    options_.min_hits = p.get<int>("min_hits");
    options_.delta_t = p.get<int>("delta_t");
    options_.inertia = p.get<double>("inertia");
    options_.appearance_weight = p.get<double>("appearance_weight");
    options_.class_gated = p.get<bool>("class_gated");
    options_.camera_motion = p.get<bool>("camera_motion");
    reset_each_sweep_ = p.get<bool>("reset_each_sweep");
    tracker_ = OcSort(options_);
    return Status::ok();
  }

  Status process(Context& ctx) override {
    const auto frame = ctx.get(kFrames);
    const auto dets = ctx.get(kDetections);
    if (reset_each_sweep_ && (!have_step_ || frame->step != step_)) {
      if (have_step_) ctx.count("sweeps");
      tracker_.reset();
      step_ = frame->step;
      have_step_ = true;
    }
    msg::Tracks out;
    out.stamp_ns = frame->stamp_ns;
    out.view = frame->view;
    const std::string problem = vision::check_frame(*frame, false);
    std::vector<std::vector<float>> embeddings;
    std::optional<vision::CameraModel> camera;
    if (problem.empty()) {
      if (options_.appearance_weight > 0) {
        for (const auto& d : dets->detections) embeddings.push_back(colour_embedding(*frame, d.box));
      }
      camera = vision::CameraModel::of(*frame);
    } else {
      ctx.count("frames_without_camera");
    }
    out.tracks = tracker_.update(dets->detections, embeddings, camera ? &*camera : nullptr, static_cast<double>(frame->stamp_ns) * 1e-9);
    ctx.count("tracks_reported", static_cast<std::int64_t>(out.tracks.size()));
    ctx.emit(kTracks, std::move(out));
    return Status::ok();
  }

 private:
  OcSortOptions options_;
  OcSort tracker_;
  bool reset_each_sweep_ = true;
  bool have_step_ = false;
  std::uint32_t step_ = 0;
};

}  // namespace sgflow::tracker

SGFLOW_PLUGIN("sgflow_tracker", sgflow::stage_type<sgflow::tracker::OcSortStage>("tracker.ocsort"))
