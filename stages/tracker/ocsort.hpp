// tracker.ocsort's algorithm: OC-SORT (Cao et al., CVPR 2023) with Deep OC-SORT's appearance cue
// (Maggiolino et al., ICIP 2023) and camera-motion compensation from known camera poses.
//
//  * a Kalman filter per track over [u, v, s, r, u', v', s'] (box centre, area, aspect ratio; constant
//    velocity, as in SORT);
//  * association by the Hungarian method on IoU + the observation-centric momentum term (the angle
//    between the track's direction from its observation delta_t frames back and the direction to the
//    candidate) + appearance similarity (colour-histogram embeddings, exponential moving average with
//    Deep OC-SORT's confidence-dependent factor), gated by class;
//  * observation-centric re-update (ORU): a track re-found after k missed frames is rewound to its last
//    observation and updated along a virtual trajectory interpolated to the new one;
//  * observation-centric recovery (OCR): a second round matches what is left against the tracks' last
//    observations by IoU;
//  * camera-motion compensation: with camera poses, each track's 3D position is projected into the new
//    view to move its state (and its past observations) before association, the scene being static
//    while the camera moves.
// Each track keeps its 3D observations; its position is their mean over its observation interval.
#pragma once

#include <sgflow/msg/perception.hpp>

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace sgflow::vision {
struct CameraModel;
}

namespace sgflow::tracker {

struct OcSortOptions {
  double iou_threshold = 0.3;      // minimum IoU (plus cues) of an association
  int max_age = 30;                // frames a lost track is kept
  int min_hits = 1;                // observations before a track is reported
  int delta_t = 3;                 // frames back for the momentum direction
  double inertia = 0.2;            // weight of the momentum term
  double appearance_weight = 0.5;  // weight of the appearance similarity (0: off)
  double alpha_fixed = 0.95;       // Deep OC-SORT's embedding EMA factor at full confidence
  double score_floor = 0.5;        // detections scoring below this do not update the embedding as much
  bool class_gated = true;         // never associate a detection with a track of another class...
  double relabel_distance = 0.0;   // ...except, in a last round, a detection left over whose 3D position lies
                                   // within this many metres of a left-over track's, with a 3D extent
                                   // within 1.5x of its last one and a box overlapping its last by IoU
                                   // 0.5 (one object taken for another class in a view); a track's class
                                   // is then the one of most summed detection score (0: off)
  bool camera_motion = true;       // compensate camera motion from poses (when frames come with them)
};

/// A box in image pixels with its optional 3D observation.
struct Observation {
  msg::Box2 box;
  bool has_position = false;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

/// Colour-histogram embedding of a box (HSV, 8 hue x 3 saturation x 2 value bins, L2-normalised), from
/// the box's central part. Empty when the frame has no image.
std::vector<float> colour_embedding(const msg::RgbdFrame& frame, const msg::Box2& box);

class OcSort {
 public:
  explicit OcSort(OcSortOptions options = {});
  ~OcSort();
  OcSort(OcSort&&) noexcept;
  OcSort& operator=(OcSort&&) noexcept;

  /// One frame. `camera`: the frame's camera (for motion compensation), or null. `embeddings`: one per
  /// detection (may be empty: no appearance cue). `time`: seconds. Returns the tracks known so far (all
  /// of them, visible or not, with at least min_hits observations), in id order.
  std::vector<msg::Track> update(const std::vector<msg::Detection>& detections, const std::vector<std::vector<float>>& embeddings,
                                 const vision::CameraModel* camera, double time);
  /// Forgets every track; ids continue to grow.
  void reset();
  /// Which detection each reported track was matched to in the last update (-1: none), by track id.
  [[nodiscard]] const std::vector<std::pair<unsigned, int>>& last_matches() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace sgflow::tracker
