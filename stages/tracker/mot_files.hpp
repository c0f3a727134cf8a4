// A user's MOTChallenge files scored with the MOT metrics (mot_metrics.hpp): ground truth in TrackEval's
// folder layout (GT/<seq>/gt/gt.txt, GT/<seq>/seqinfo.ini) and tracker results (RESULTS/<seq>.txt, or
// RESULTS/data/<seq>.txt as TrackEval writes them). `sgflow eval mot` is built on this.
#pragma once

#include "mot_metrics.hpp"

#include <string>
#include <vector>

namespace sgflow::tracker {

/// TrackEval's preprocessing of the MOT benchmarks' files.
///  * kPlain (DanceTrack, and any file with one class): every ground-truth row with conf != 0 is a
///    target; every result row is a prediction.
///  * kMot17 (MOT15-20 style): only class 1 (pedestrian) rows with conf != 0 are targets; predictions
///    matched (IoU >= 0.5, one-to-one, maximising IoU per frame) against every ground-truth row of the
///    frame, zero-marked ones included, are removed when their partner is of a distractor class (2
///    person_on_vehicle, 7 static_person, 8 distractor, 12 reflection); other classes are ignored.
enum class MotPreprocessing { kPlain, kMot17 };

struct MotSequenceScore {
  std::string name;
  int length = 0;  // frames (seqinfo.ini's seqLength when present)
  MotScores scores;
};

struct MotEvaluation {
  std::vector<MotSequenceScore> sequences;  // in name order
  MotScores combined;                       // every sequence at once, ids kept apart
};

/// Scores every sequence of `gt_dir` against its result file in `results_dir`. Throws
/// std::runtime_error naming the folder or file: no sequence, a sequence without its result file (a
/// missing result is an error, not a zero), a malformed row (file:line), a result frame past seqLength.
MotEvaluation evaluate_mot_folders(const std::string& gt_dir, const std::string& results_dir, MotPreprocessing preprocessing);

/// A sequence folder's seqinfo.ini ([Sequence] name, imDir, frameRate, seqLength, imWidth, imHeight,
/// imExt). Read strictly: the file must exist, every line be a [section], key=value or a ; / # comment,
/// and seqLength, imWidth, imHeight and frameRate be present and positive. Throws std::runtime_error
/// naming the file (and line) otherwise.
struct MotSequenceInfo {
  std::string name;               // the folder's name when the file has none
  int length = 0;                 // seqLength
  int width = 0, height = 0;      // imWidth, imHeight
  double frame_rate = 0;          // frameRate
  std::string image_dir = "img1"; // imDir
  std::string image_ext = ".jpg"; // imExt
};
MotSequenceInfo read_seqinfo(const std::string& sequence_dir);

/// One row of a MOTChallenge detection file (det/det.txt: frame,-1,x,y,w,h,conf,...).
struct MotDetection {
  msg::Box2 box;
  double conf = 1;
};

/// The detections of det/det.txt by frame (index 0 is frame 1), `length` frames (seqLength), rows with
/// conf < min_conf left out. Throws std::runtime_error naming file:line for a malformed row or a frame
/// past `length`.
std::vector<std::vector<MotDetection>> read_mot_detections(const std::string& path, int length, double min_conf);

/// One line of a MOTChallenge result file: frame,id,x,y,w,h,conf,-1,-1,-1 (with the newline).
std::string mot_result_line(int frame, long long id, const msg::Box2& box, double conf);

/// The result rows of a MOTChallenge file (frame,id,x,y,w,h,conf,...), every row kept whatever its
/// conf: boxes by frame (frame numbers from 1).
std::vector<std::vector<MotBox>> read_mot_results(const std::string& path);

}  // namespace sgflow::tracker
