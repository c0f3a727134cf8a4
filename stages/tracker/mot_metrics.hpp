// Multi-object tracking metrics, following TrackEval's definitions (Luiten et al., "HOTA", IJCV 2021;
// the CLEAR MOT metrics of Bernardin & Stiefelhagen 2008; the identity metrics of Ristani et al. 2016):
//  * CLEAR: per frame, a Hungarian matching at IoU >= 0.5 that prefers continuing the previous frame's
//    pairs; MOTA = (TP - FP - IDSW) / GT, MOTP = mean IoU of the matches;
//  * Identity: one global matching of ground-truth ids to tracker ids maximising the frames they overlap
//    at IoU >= 0.5; IDF1 = IDTP / (IDTP + (IDFP + IDFN) / 2);
//  * HOTA: for alpha = 0.05, 0.10, ..., 0.95, per-frame matchings weighted by the global alignment score,
//    DetA = TP / (TP + FN + FP), AssA = mean over TPs of the association IoU of their id pair,
//    HOTA = sqrt(DetA * AssA), averaged over alpha.
#pragma once

#include <sgflow/msg/geometry.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sgflow::tracker {

struct MotBox {
  int id;
  msg::Box2 box;
};

struct MotFrame {
  std::vector<MotBox> truth;
  std::vector<MotBox> tracks;
};

struct MotScores {
  int frames = 0, truth = 0, predictions = 0;
  // CLEAR
  int tp = 0, fp = 0, fn = 0, id_switches = 0;
  double mota = 0, motp = 0;
  // Identity
  double idf1 = 0, idp = 0, idr = 0;
  // HOTA (means over alpha)
  double hota = 0, deta = 0, assa = 0, loca = 0;
  std::vector<double> hota_alpha;
};

MotScores evaluate_mot(const std::vector<MotFrame>& sequence);

/// Identity fragmentation of one sweep (paper 000's problem): of the ground-truth objects some track
/// covered, those covered by two or more distinct track ids. `observations` holds one (object, track id)
/// pair per visible track per frame of the sweep; an empty object name (a track on no object) is skipped.
struct Fragmentation {
  int objects = 0;     // ground-truth objects covered by at least one track
  int fragmented = 0;  // of them, covered by two or more track ids
  [[nodiscard]] double rate() const { return objects > 0 ? static_cast<double>(fragmented) / objects : 0.0; }
  Fragmentation& operator+=(const Fragmentation& o) {
    objects += o.objects;
    fragmented += o.fragmented;
    return *this;
  }
};
Fragmentation sweep_fragmentation(const std::vector<std::pair<std::string, std::uint32_t>>& observations);

/// A MOTChallenge text file (frame,id,x,y,w,h,conf,class,visibility...): boxes grouped by frame (1-based
/// frame numbers become indices frame - 1). Rows with conf == 0 are skipped (ignored regions). Throws
/// std::runtime_error naming the file and line of a malformed row.
std::vector<std::vector<MotBox>> read_mot_file(const std::string& path);

}  // namespace sgflow::tracker
