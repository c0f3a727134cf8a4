#include "mot_files.hpp"

#include "assignment.hpp"
#include "frame.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

namespace sgflow::tracker {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxFrames = 10'000'000;  // a sequence longer than this (about 4 days at 30 Hz) is refused

struct Row {
  int frame, id, cls;
  double conf;
  msg::Box2 box;
};

// Every row of a MOTChallenge file; class defaults to 1 when the column is absent.
std::vector<Row> read_rows(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::vector<Row> rows;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line == "\r") continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    double frame = 0, id = 0, x = 0, y = 0, w = 0, h = 0, conf = 1, cls = 1;
    if (!(ss >> frame >> id >> x >> y >> w >> h)) throw std::runtime_error(path + ":" + std::to_string(n) + ": expected frame,id,x,y,w,h,...");
    if (!(ss >> conf)) conf = 1;
    if (!(ss >> cls)) cls = 1;
    if (frame < 1 || w < 0 || h < 0) throw std::runtime_error(path + ":" + std::to_string(n) + ": frame numbers start at 1 and sizes are not negative");
    if (frame != std::floor(frame) || frame > kMaxFrames) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": the frame number is not a whole number in [1, " + std::to_string(kMaxFrames) + "]");
    }
    if (id != std::floor(id) || std::abs(id) > 2147483647.0 || std::abs(cls) > 2147483647.0) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": the id (or class) is not a whole number that fits in 32 bits");
    }
    rows.push_back({static_cast<int>(frame), static_cast<int>(id), static_cast<int>(cls), conf, {x, y, w, h}});
  }
  return rows;
}

int sequence_length(const fs::path& seq) {
  std::ifstream in(seq / "seqinfo.ini");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("seqLength=", 0) == 0) {
      int n = 0;
      try {
        n = std::stoi(line.substr(10));
      } catch (const std::exception&) {
        throw std::runtime_error((seq / "seqinfo.ini").string() + ": seqLength is not a number");
      }
      if (n < 1 || n > kMaxFrames) {
        throw std::runtime_error((seq / "seqinfo.ini").string() + ": seqLength " + std::to_string(n) + " is not in [1, " + std::to_string(kMaxFrames) + "]");
      }
      return n;
    }
  }
  return 0;  // absent: the frames the files have
}

bool is_distractor(int cls) { return cls == 2 || cls == 7 || cls == 8 || cls == 12; }

}  // namespace

// The one reader of MOTChallenge rows (read_rows) serves both: ground truth skips zero-marked rows.
std::vector<std::vector<MotBox>> read_mot_file(const std::string& path) {
  std::vector<std::vector<MotBox>> frames;
  for (const auto& r : read_rows(path)) {
    if (r.conf == 0) continue;
    const auto f = static_cast<std::size_t>(r.frame) - 1;
    if (frames.size() <= f) frames.resize(f + 1);
    frames[f].push_back({r.id, r.box});
  }
  return frames;
}

std::vector<std::vector<MotBox>> read_mot_results(const std::string& path) {
  std::vector<std::vector<MotBox>> frames;
  for (const auto& r : read_rows(path)) {
    const auto f = static_cast<std::size_t>(r.frame) - 1;
    if (frames.size() <= f) frames.resize(f + 1);
    frames[f].push_back({r.id, r.box});
  }
  return frames;
}

MotEvaluation evaluate_mot_folders(const std::string& gt_dir, const std::string& results_dir, MotPreprocessing preprocessing) {
  std::error_code ec;
  if (!fs::is_directory(gt_dir, ec)) throw std::runtime_error(gt_dir + ": not a folder of sequences");
  if (!fs::is_directory(results_dir, ec)) throw std::runtime_error(results_dir + ": not a folder of result files");
  std::vector<fs::path> seqs;
  for (const auto& e : fs::directory_iterator(gt_dir, ec)) {
    if (fs::is_regular_file(e.path() / "gt" / "gt.txt", ec)) seqs.push_back(e.path());
  }
  std::sort(seqs.begin(), seqs.end());
  if (seqs.empty()) throw std::runtime_error(gt_dir + ": no sequence (expected SEQ/gt/gt.txt)");
  MotEvaluation out;
  std::vector<MotFrame> all;
  int next_truth_id = 1, next_track_id = 1;
  for (const auto& seq : seqs) {
    const std::string name = seq.filename().string();
    fs::path result = fs::path(results_dir) / (name + ".txt");
    if (!fs::is_regular_file(result, ec)) result = fs::path(results_dir) / "data" / (name + ".txt");
    if (!fs::is_regular_file(result, ec)) throw std::runtime_error(results_dir + ": no result file for sequence " + name + " (" + name + ".txt)");
    const std::vector<Row> gt = read_rows((seq / "gt" / "gt.txt").string());
    const std::vector<Row> res = read_rows(result.string());
    int length = sequence_length(seq);
    int last = 0;
    for (const auto& r : gt) {
      if (length > 0 && r.frame > length) {
        throw std::runtime_error((seq / "gt" / "gt.txt").string() + ": frame " + std::to_string(r.frame) + " is past the sequence's " + std::to_string(length) + " frames (seqinfo.ini)");
      }
      last = std::max(last, r.frame);
    }
    for (const auto& r : res) {
      if (length > 0 && r.frame > length) {
        throw std::runtime_error(result.string() + ": frame " + std::to_string(r.frame) + " is past the sequence's " + std::to_string(length) + " frames (seqinfo.ini)");
      }
      last = std::max(last, r.frame);
    }
    if (length == 0) length = last;
    std::vector<MotFrame> frames(static_cast<std::size_t>(length));
    std::vector<std::vector<const Row*>> rows_of(frames.size());  // mot17: every ground-truth row, for the matching
    for (const auto& r : gt) {
      rows_of[static_cast<std::size_t>(r.frame) - 1].push_back(&r);
      if (r.conf == 0) continue;  // zero-marked: never a target
      if (preprocessing == MotPreprocessing::kMot17 && r.cls != 1) continue;
      frames[static_cast<std::size_t>(r.frame) - 1].truth.push_back({r.id, r.box});
    }
    for (const auto& r : res) frames[static_cast<std::size_t>(r.frame) - 1].tracks.push_back({r.id, r.box});
    if (preprocessing == MotPreprocessing::kMot17) {
      // Predictions on distractors: matched one-to-one to every ground-truth row of the frame, whatever its
      // class or mark (IoU >= 0.5, most overlap first); those whose partner is of a distractor class go.
      for (std::size_t f = 0; f < frames.size(); ++f) {
        auto& tracks = frames[f].tracks;
        const auto& targets = rows_of[f];
        const bool any_distractor = std::any_of(targets.begin(), targets.end(), [](const Row* r) { return is_distractor(r->cls); });
        if (!any_distractor || tracks.empty()) continue;
        std::vector<double> benefit(tracks.size() * targets.size());
        for (std::size_t i = 0; i < tracks.size(); ++i)
          for (std::size_t j = 0; j < targets.size(); ++j) {
            const double v = vision::iou(tracks[i].box, targets[j]->box);
            benefit[i * targets.size() + j] = v >= 0.5 - 1e-12 ? v : 0.0;
          }
        const auto match = vision::max_benefit_matching(benefit, static_cast<int>(tracks.size()), static_cast<int>(targets.size()), 0.0);
        std::vector<MotBox> kept;
        for (std::size_t i = 0; i < tracks.size(); ++i) {
          if (match[i] >= 0 && is_distractor(targets[static_cast<std::size_t>(match[i])]->cls)) continue;
          kept.push_back(tracks[i]);
        }
        tracks = std::move(kept);
      }
    }
    MotSequenceScore s;
    s.name = name;
    s.length = length;
    s.scores = evaluate_mot(frames);
    out.sequences.push_back(s);
    // Combined: each sequence's ids renumbered after the previous sequences', so that none collide.
    std::map<int, int> truth_ids, track_ids;
    for (auto& f : frames) {
      for (auto& b : f.truth) b.id = truth_ids.emplace(b.id, next_truth_id + static_cast<int>(truth_ids.size())).first->second;
      for (auto& b : f.tracks) b.id = track_ids.emplace(b.id, next_track_id + static_cast<int>(track_ids.size())).first->second;
      all.push_back(std::move(f));
    }
    next_truth_id += static_cast<int>(truth_ids.size());
    next_track_id += static_cast<int>(track_ids.size());
  }
  out.combined = evaluate_mot(all);
  return out;
}

}  // namespace sgflow::tracker
