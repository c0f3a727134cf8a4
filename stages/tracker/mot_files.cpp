#include "mot_files.hpp"

#include "assignment.hpp"
#include "frame.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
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

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool is_distractor(int cls) { return cls == 2 || cls == 7 || cls == 8 || cls == 12; }

}  // namespace

MotSequenceInfo read_seqinfo(const std::string& sequence_dir) {
  const std::string path = (fs::path(sequence_dir) / "seqinfo.ini").string();
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read (a MOTChallenge sequence folder has a seqinfo.ini)");
  MotSequenceInfo info;
  info.name = fs::path(sequence_dir).lexically_normal().filename().string();
  if (info.name.empty()) info.name = fs::path(sequence_dir).lexically_normal().parent_path().filename().string();
  bool have_length = false, have_width = false, have_height = false, have_rate = false;
  std::string line;
  int n = 0;
  auto trim = [](std::string v) {
    const auto b = v.find_first_not_of(" \t\r");
    if (b == std::string::npos) return std::string();
    const auto e = v.find_last_not_of(" \t\r");
    return v.substr(b, e - b + 1);
  };
  while (std::getline(in, line)) {
    ++n;
    const std::string t = trim(line);
    const std::string where = path + ":" + std::to_string(n) + ": ";
    if (t.empty() || t[0] == ';' || t[0] == '#') continue;
    if (t.front() == '[') {
      if (t.back() != ']') throw std::runtime_error(where + "a section header without its closing ]");
      continue;
    }
    const auto eq = t.find('=');
    if (eq == std::string::npos) throw std::runtime_error(where + "expected key=value");
    const std::string key = trim(t.substr(0, eq)), value = trim(t.substr(eq + 1));
    auto positive = [&](double max) {
      double v = 0;
      std::size_t used = 0;
      try {
        v = std::stod(value, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != value.size() || !(v > 0) || v > max) {
        throw std::runtime_error(where + key + " '" + value + "' is not a positive number (at most " + std::to_string(static_cast<long long>(max)) + ")");
      }
      return v;
    };
    auto whole = [&](double max) {
      const double v = positive(max);
      if (v != std::floor(v)) throw std::runtime_error(where + key + " '" + value + "' is not a whole number");
      return static_cast<int>(v);
    };
    if (key == "seqLength") {
      info.length = whole(kMaxFrames);
      have_length = true;
    } else if (key == "imWidth") {
      info.width = whole(100000);
      have_width = true;
    } else if (key == "imHeight") {
      info.height = whole(100000);
      have_height = true;
    } else if (key == "frameRate") {
      info.frame_rate = positive(100000);
      have_rate = true;
    } else if (key == "name" && !value.empty()) {
      info.name = value;
    } else if (key == "imDir" && !value.empty()) {
      info.image_dir = value;
    } else if (key == "imExt" && !value.empty()) {
      info.image_ext = value;
    }
  }
  for (const auto& [have, key] : {std::pair{have_length, "seqLength"}, {have_width, "imWidth"}, {have_height, "imHeight"}, {have_rate, "frameRate"}}) {
    if (!have) throw std::runtime_error(path + ": no " + key + "= line");
  }
  return info;
}

std::vector<std::vector<MotDetection>> read_mot_detections(const std::string& path, int length, double min_conf) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw std::runtime_error(path + ": no such file (public detections are SEQ/det/det.txt)");
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::vector<std::vector<MotDetection>> frames(static_cast<std::size_t>(std::max(length, 0)));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line == "\r") continue;
    const std::string where = path + ":" + std::to_string(n) + ": ";
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ss(line);
    double frame = 0, id = 0, x = 0, y = 0, w = 0, h = 0, conf = 1;
    if (!(ss >> frame >> id >> x >> y >> w >> h)) throw std::runtime_error(where + "expected frame,id,x,y,w,h,conf,...");
    if (!(ss >> conf)) {
      if (!ss.eof()) throw std::runtime_error(where + "the confidence (7th column) is not a number");
      conf = 1;
    }
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(w) || !std::isfinite(h) || !std::isfinite(conf)) {
      throw std::runtime_error(where + "a box or confidence that is not a finite number");
    }
    if (frame < 1 || frame != std::floor(frame) || frame > length) {
      throw std::runtime_error(where + "frame " + number_text(frame) + " is not a whole number in [1, " + std::to_string(length) + "] (seqLength)");
    }
    if (w <= 0 || h <= 0) throw std::runtime_error(where + "a box without area (width and height must be positive)");
    if (conf < min_conf) continue;
    frames[static_cast<std::size_t>(frame) - 1].push_back({{x, y, w, h}, conf});
  }
  return frames;
}

std::string mot_result_line(int frame, long long id, const msg::Box2& box, double conf) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%d,%lld,%.3f,%.3f,%.3f,%.3f,%.4f,-1,-1,-1\n", frame, id, box.x, box.y, box.width, box.height, conf);
  return buf;
}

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
