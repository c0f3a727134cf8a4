// tracker.ocsort: OC-SORT with Deep OC-SORT's appearance cue and camera-motion compensation from the
// frames' camera poses; emits, per frame, every track of the current sweep with the feature
// f_i = [id, class, t_start, t_end, p] of paper 000.
#include "mot_stages.hpp"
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

  /// The tracker's options as they are, and when to start afresh.
  struct Settings : OcSortOptions {
    bool reset_each_sweep = true;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.param("iou_threshold", &Settings::iou_threshold, "minimum IoU of an association").range(0.0, 1.0);
    b.param("max_age", &Settings::max_age, "frames a lost track is kept before it is retired (it stays in the report)").at_least(1);
    b.param("min_hits", &Settings::min_hits, "observations before a track is reported").at_least(1);
    b.param("delta_t", &Settings::delta_t, "frames back for the momentum direction").at_least(1);
    b.param("inertia", &Settings::inertia, "weight of the observation-centric momentum term").range(0.0, 10.0);
    b.param("appearance_weight", &Settings::appearance_weight, "weight of the appearance similarity (0: plain OC-SORT)").range(0.0, 10.0);
    b.param("class_gated", &Settings::class_gated, "never associate a detection with a track of another class");
    b.param("relabel_distance", &Settings::relabel_distance,
            "metres: a detection no same-class track took joins a left-over track of another class whose 3D position lies this close (one "
            "object seen as another class in a view); the track's class is the one of most summed detection score (0: off)")
        .range(0.0, 1.0);
    b.param("camera_motion", &Settings::camera_motion, "compensate camera motion from the frames' poses");
    b.param("reset_each_sweep", &Settings::reset_each_sweep,
            "start afresh when a new capture sweep begins (frame step changes): the world may have changed");
  }

  static Contract contract() {
    Contract c(
        "OC-SORT multi-object tracker (Kalman filter over box centre/area/aspect, Hungarian association with the observation-centric "
        "momentum term, re-update after occlusion, recovery from last observations) with Deep OC-SORT's appearance cue (colour-"
        "histogram embeddings) and camera-motion compensation from the frames' camera poses. Each track carries its 3D position "
        "averaged over its observation interval.");
    c.input(kFrames, "the frames the detections come from (camera pose, image for the appearance cue); matched by sequence");
    c.input(kDetections, "detections of the same frame");
    c.output(kTracks, "per frame: every track of the current sweep (visible ones with this frame's box, 3D extent and depth), id order");
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    options_ = s;
    reset_each_sweep_ = s.reset_each_sweep;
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

SGFLOW_PLUGIN("sgflow_tracker", sgflow::stage_type<sgflow::tracker::OcSortStage>("tracker.ocsort"),
              sgflow::stage_type<sgflow::tracker::MotDetectionsSource>("tracker.mot_detections"),
              sgflow::stage_type<sgflow::tracker::MotResultsWriter>("tracker.mot_results"))
