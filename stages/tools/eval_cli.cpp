// sgflow eval: measurements of the stage families against the simulator's ground truth (and, for the
// tracker, the shared DanceTrack annotations), printed as tables.
#include "common.hpp"
#include "eval_throughput.hpp"
#include "episodes.hpp"
#include "ergcn_tools.hpp"
#include "eval_planning.hpp"

#include "coco_eval.hpp"
#include "evaluate.hpp"
#include "frame.hpp"
#include "mot_files.hpp"
#include "mot_metrics.hpp"
#include "relation_dataset.hpp"
#include "relations.hpp"
#include "parts.hpp"
#include "segment_reference.hpp"
#include "to_msg.hpp"
#include "world.hpp"

#include <interrupt.hpp>
#include <progress.hpp>
#include <sgflow/engine.hpp>
#include <sgflow/exit_codes.hpp>
#include <sgflow/testing.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <set>

#include <unistd.h>

using namespace sgflow;
using namespace sgflow::tools;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// SIGINT (stages/evaluation/interrupt.hpp): detector, tracker, sgg2d, ergcn, replan, failures and
// taskography stop between units of work (a sweep, a DanceTrack sequence, a fold, an episode, a problem):
// the first SIGINT finishes the one under way, the table of what was measured is printed marked as
// partial, and the exit status is 130. Any other command, or a second SIGINT, ends at once with 130.
using evaluation::check_interrupt;
using evaluation::interrupted;
using evaluation::interrupted_exit;
using evaluation::interruptible;

int eval_detector(EpisodeOptions o) {
  resolve_defaults(o);
  detector::DetectionEvaluator ev;
  int frames = 0, episodes = 0;
  const bool stopped = interruptible([&] {
    run_episodes(o, [&](const Sweep& s) {
      for (std::size_t i = 0; i < s.frames.size(); ++i) {
        ev.add(s.detections[i].detections, detector::truth_boxes(s.frames[i], 150));
        ++frames;
      }
      episodes = s.episode + 1;
      check_interrupt();
    }, true);
  });
  const auto r = ev.score();
  const std::string of = stopped ? std::to_string(episodes) + " of " : "";
  std::printf("detector.segment on %d simulated frames (%zu scenes, %s%d episodes, seed %llu, %dx%d; ground truth: instances with >= 150 visible pixels)\n",
              frames, o.scenes.size(), of.c_str(), o.episodes, static_cast<unsigned long long>(o.seed), o.width, o.height);
  std::printf("  %-16s %6s %6s %6s %9s %7s %7s\n", "class", "truth", "dets", "TP", "precision", "recall", "AP@0.5");
  for (const auto& [name, c] : r.per_class) {
    std::printf("  %-16s %6d %6d %6d %9.3f %7.3f %7.3f\n", name.c_str(), c.truth, c.detections, c.true_positives,
                c.detections ? static_cast<double>(c.true_positives) / c.detections : 0.0, c.truth ? static_cast<double>(c.true_positives) / c.truth : 0.0, c.ap);
  }
  std::printf("  %-16s %6d %6d %6d %9.3f %7.3f   mAP@0.5 %.3f\n", "all", r.truth, r.detections, r.true_positives, r.precision, r.recall, r.map50);
  return stopped ? interrupted_exit() : 0;
}

// sgflow eval detector --coco: COCO-style AP of a detector stage on annotated images (coco_eval.hpp), or
// of a COCO results file (--results).
struct CocoOptions {
  std::string annotations, images, results, detector = "detector.segment", classes, write_results;
  std::vector<std::string> params;
  bool json = false;
};

// The --classes file: DETECTOR_CLASS=COCO_CATEGORY per line (# comments).
std::map<std::string, std::string> read_class_map(const std::string& path) {
  std::map<std::string, std::string> out;
  if (path.empty()) return out;
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::string line;
  int n = 0;
  auto trim = [](const std::string& v) {
    const auto b = v.find_first_not_of(" \t\r");
    return b == std::string::npos ? std::string() : v.substr(b, v.find_last_not_of(" \t\r") - b + 1);
  };
  while (std::getline(in, line)) {
    ++n;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto eq = t.find('=');
    if (eq == std::string::npos || trim(t.substr(0, eq)).empty() || trim(t.substr(eq + 1)).empty()) {
      throw std::runtime_error(path + ":" + std::to_string(n) + ": expected DETECTOR_CLASS=COCO_CATEGORY");
    }
    out[trim(t.substr(0, eq))] = trim(t.substr(eq + 1));
  }
  return out;
}

std::string yaml_quoted(const std::string& v) {
  std::string out = "'";
  for (const char c : v) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

// The detector stage's graph: frames from a feeder, detections to a collector. --param values are
// written as they are (numbers, lists), paths that exist made absolute.
std::string detector_graph(const CocoOptions& o) {
  std::map<std::string, std::string> params;
  if (o.detector == "detector.segment") params["palette"] = project_file("examples/models/tabletop_palette.yaml");
  for (const auto& kv : o.params) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw std::runtime_error("--param " + kv + ": expected NAME=VALUE (a parameter of " + o.detector + ")");
    const std::string k = kv.substr(0, eq);
    if (!std::all_of(k.begin(), k.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'; })) {
      throw std::runtime_error("--param " + kv + ": '" + k + "' is not a parameter name");
    }
    std::string v = kv.substr(eq + 1);
    std::error_code ec;
    if (!v.empty() && v[0] != '[' && std::filesystem::exists(v, ec)) v = std::filesystem::absolute(v).string();
    if (v.find_first_of("\n\r") != std::string::npos) throw std::runtime_error("--param " + kv + ": a value on one line");
    params[k] = v.empty() || v[0] == '[' ? v : yaml_quoted(v);
  }
  std::string p;
  for (const auto& [k, v] : params) p += (p.empty() ? "" : ", ") + k + ": " + v;
  if (o.detector.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_.") != std::string::npos) {
    throw std::runtime_error("--detector " + o.detector + ": not a stage type name");
  }
  return "name: coco\nstages:\n  feed: {type: coco.frames}\n  detect: {type: " + o.detector + ", params: {" + p +
         "}, inputs: {frames: feed.frames}}\n  keep: {type: coco.collect, params: {key: detections}, inputs: {in: detect.detections}}\n";
}

// An image file as a frame: RGB8, no depth, a pinhole camera of focal length = width at the origin.
msg::RgbdFrame image_frame(const std::string& path, std::uint64_t index) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error(path + ": no such image (file_name is relative to --images)");
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) throw std::runtime_error(path + ": cannot read the image");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  msg::RgbdFrame f;
  f.stamp_ns = index * 100'000'000ULL;
  f.view = static_cast<std::uint32_t>(index);
  f.views = 1;
  f.intrinsics.width = static_cast<std::uint32_t>(rgb.cols);
  f.intrinsics.height = static_cast<std::uint32_t>(rgb.rows);
  f.intrinsics.fx = f.intrinsics.fy = rgb.cols;
  f.intrinsics.cx = rgb.cols / 2.0;
  f.intrinsics.cy = rgb.rows / 2.0;
  f.camera_in_base.parent = "base";
  f.camera_in_base.child = "camera";
  f.camera_in_base.orientation.w = 1;
  f.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
  return f;
}

std::vector<detector::CocoDetection> run_detector_on_coco(const detector::CocoDataset& gt, const CocoOptions& o, int& unmapped,
                                                          std::set<std::string>& unmapped_names, int& empty_frames, std::size_t& processed) {
  const auto class_map = read_class_map(o.classes);
  std::map<std::string, long long> category_of;
  for (const auto& c : gt.categories) category_of[c.name] = c.id;
  auto registry = PluginRegistry::with_defaults();
  testing::Feeder frames;
  frames.output<msg::RgbdFrame>("frames").install(*registry, "coco.frames");
  testing::Collector kept;
  kept.install(*registry, "coco.collect");
  const std::string yaml = detector_graph(o);
  RunOptions run;
  run.quiet = true;
  run.threads = 2;
  std::vector<detector::CocoDetection> out;
  constexpr std::size_t kBatch = 32;  // images decoded at a time
  evaluation::Progress line;
  for (std::size_t first = 0; first < gt.images.size() && !interrupted(); first += kBatch) {
    const std::size_t last = std::min(gt.images.size(), first + kBatch);
    for (std::size_t i = first; i < last; ++i) {
      const auto& im = gt.images[i];
      const std::string file = (std::filesystem::path(o.images) / im.file_name).string();
      msg::RgbdFrame f = image_frame(file, i);
      if ((im.width > 0 && static_cast<int>(f.intrinsics.width) != im.width) || (im.height > 0 && static_cast<int>(f.intrinsics.height) != im.height)) {
        throw std::runtime_error(file + ": " + std::to_string(f.intrinsics.width) + "x" + std::to_string(f.intrinsics.height) + " pixels, the COCO file says " +
                                 std::to_string(im.width) + "x" + std::to_string(im.height));
      }
      frames.push("frames", std::move(f));
    }
    kept.clear();
    const RunResult r = Pipeline::from_string(yaml, "<sgflow eval detector --coco>", registry)->run(run);
    if (r.outcome != RunResult::Outcome::kCompleted) throw std::runtime_error(o.detector + " failed: " + r.error);
    const auto dets = kept.take<msg::Detections>("detections");
    if (dets.size() != last - first) throw std::runtime_error(o.detector + ": " + std::to_string(dets.size()) + " detection lists for " + std::to_string(last - first) + " images");
    for (std::size_t i = first; i < last; ++i) {
      const auto& list = dets[i - first].detections;
      if (list.empty()) ++empty_frames;
      for (const auto& d : list) {
        const auto m = class_map.find(d.class_name);
        const std::string name = m != class_map.end() ? m->second : d.class_name;
        const auto c = category_of.find(name);
        if (c == category_of.end()) {
          ++unmapped;
          unmapped_names.insert(d.class_name);
          continue;
        }
        out.push_back({gt.images[i].id, c->second, d.box, d.score});
      }
    }
    processed = last;
    line.update("  images", last, gt.images.size());
  }
  return out;
}

std::string ap_text(double v) {
  char buf[32];
  if (v < 0) return "-";
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

int eval_coco(const CocoOptions& o) {
  auto gt = detector::read_coco(o.annotations);
  if (o.results.empty() == o.images.empty()) throw std::runtime_error("--coco needs --images DIR (run a detector) or --results FILE (score its detections), one of them");
  std::vector<detector::CocoDetection> dets;
  int unmapped = 0, empty_frames = 0;
  std::set<std::string> unmapped_names;
  std::string what;
  if (!o.results.empty()) {
    dets = detector::read_coco_results(o.results);
    what = o.results;
  } else {
    std::error_code ec;
    if (!std::filesystem::is_directory(o.images, ec)) throw std::runtime_error(o.images + ": not a folder of images");
    evaluation::stop_between_units();
    std::size_t processed = 0;
    dets = run_detector_on_coco(gt, o, unmapped, unmapped_names, empty_frames, processed);
    if (processed < gt.images.size()) {  // interrupted: score the images that ran
      std::fprintf(stderr, "sgflow eval: interrupted after %zu of %zu images; scoring those\n", processed, gt.images.size());
      gt.images.resize(processed);
    }
    what = o.detector;
    if (!o.write_results.empty()) {
      std::ofstream f(o.write_results);
      if (!f) throw std::runtime_error(o.write_results + ": cannot write");
      f << "[";
      for (std::size_t i = 0; i < dets.size(); ++i) {
        char buf[256];
        std::snprintf(buf, sizeof buf, "%s{\"image_id\": %lld, \"category_id\": %lld, \"bbox\": [%.2f, %.2f, %.2f, %.2f], \"score\": %.5f}", i ? ",\n " : "",
                      dets[i].image_id, dets[i].category_id, dets[i].bbox.x, dets[i].bbox.y, dets[i].bbox.width, dets[i].bbox.height, dets[i].score);
        f << buf;
      }
      f << "]\n";
    }
  }
  const auto s = detector::evaluate_coco(gt, dets);
  if (o.json) {
    std::printf("{\"AP\": %.6f, \"AP50\": %.6f, \"AP75\": %.6f, \"APs\": %.6f, \"APm\": %.6f, \"APl\": %.6f, \"images\": %d, \"truth\": %d, \"detections\": %d, \"per_class\": [",
                s.ap, s.ap50, s.ap75, s.ap_small, s.ap_medium, s.ap_large, s.images, s.truth, s.detections);
    for (std::size_t i = 0; i < s.per_class.size(); ++i) {
      const auto& c = s.per_class[i];
      std::string name;
      for (const char ch : c.name) {
        if (ch == '"' || ch == '\\') name += '\\';
        if (static_cast<unsigned char>(ch) >= 0x20) name += ch;
      }
      std::printf("%s{\"name\": \"%s\", \"truth\": %d, \"detections\": %d, \"AP\": %.6f, \"AP50\": %.6f, \"AP75\": %.6f}", i ? ", " : "", name.c_str(), c.truth,
                  c.detections, c.ap, c.ap50, c.ap75);
    }
    std::printf("]}\n");
    return interrupted() ? interrupted_exit() : 0;
  }
  std::printf("%s on %d images of %s (%d ground-truth boxes, %d detections; COCO definitions: IoU .50:.05:.95, 101 recall points, maxDets 100; -1 shown as -)\n",
              what.c_str(), s.images, o.annotations.c_str(), s.truth, s.detections);
  std::printf("  AP@[.5:.95] %s  AP50 %s  AP75 %s  AP small %s  medium %s  large %s\n", ap_text(s.ap).c_str(), ap_text(s.ap50).c_str(), ap_text(s.ap75).c_str(),
              ap_text(s.ap_small).c_str(), ap_text(s.ap_medium).c_str(), ap_text(s.ap_large).c_str());
  std::printf("  %-20s %6s %6s %7s %7s %7s\n", "class", "truth", "dets", "AP", "AP50", "AP75");
  for (const auto& c : s.per_class) {
    std::printf("  %-20s %6d %6d %7s %7s %7s\n", c.name.c_str(), c.truth, c.detections, ap_text(c.ap).c_str(), ap_text(c.ap50).c_str(), ap_text(c.ap75).c_str());
  }
  if (unmapped > 0) {
    std::string names;
    for (const auto& n : unmapped_names) names += (names.empty() ? "" : ", ") + n;
    std::printf("  left out: %d detections of classes the COCO file does not have (%s; map them with --classes)\n", unmapped, names.c_str());
  }
  if (interrupted()) std::printf("(interrupted: the figures above cover only the %d images that ran)\n", s.images);
  if (o.results.empty() && o.detector == "detector.segment" && empty_frames == s.images) {
    std::printf("  (detector.segment found nothing: it needs the simulated worlds' RGB-D frames with depth and camera pose; for photos use "
                "--detector detector.darknet or detector.onnx)\n");
  }
  return interrupted() ? interrupted_exit() : 0;
}

// A seeded detection-noise model over ground-truth boxes: misses, jitter and false positives.
struct NoiseModel {
  double miss = 0.1, jitter = 0.03, false_positives = 0.5;  // false positives per frame (Poisson mean)
  bool shuffle = false;  // hand the tracker each frame's detections in a seeded random order
};

tracker::MotScores track_dancetrack_sequence(const std::vector<std::vector<tracker::MotBox>>& gt, const NoiseModel& noise, double width,
                                             double height, std::uint64_t seed, const tracker::OcSortOptions& to,
                                             std::vector<tracker::MotFrame>& frames_out) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::poisson_distribution<int> fp(noise.false_positives);
  tracker::OcSort t(to);
  std::vector<tracker::MotFrame> seq;
  for (std::size_t f = 0; f < gt.size(); ++f) {
    std::vector<msg::Detection> dets;
    for (const auto& g : gt[f]) {
      if (u(rng) < noise.miss) continue;
      msg::Detection d;
      const double cx = g.box.x + g.box.width / 2 + noise.jitter * g.box.width * n01(rng);
      const double cy = g.box.y + g.box.height / 2 + noise.jitter * g.box.height * n01(rng);
      const double w = g.box.width * std::max(0.2, 1 + noise.jitter * n01(rng)), h = g.box.height * std::max(0.2, 1 + noise.jitter * n01(rng));
      d.box = {cx - w / 2, cy - h / 2, w, h};
      d.class_name = "dancer";
      d.score = 0.6 + 0.4 * u(rng);
      dets.push_back(d);
    }
    const int extra = fp(rng);
    for (int k = 0; k < extra; ++k) {
      msg::Detection d;
      const double w = 80 + 200 * u(rng), h = 2.5 * w;
      d.box = {u(rng) * (width - w), u(rng) * (height - h), w, h};
      d.class_name = "dancer";
      d.score = 0.3 + 0.4 * u(rng);
      dets.push_back(d);
    }
    if (noise.shuffle) std::shuffle(dets.begin(), dets.end(), rng);
    const auto tracks = t.update(dets, {}, nullptr, static_cast<double>(f) / 20.0);
    tracker::MotFrame mf;
    mf.truth = gt[f];
    for (const auto& tr : tracks) {
      if (tr.visible) mf.tracks.push_back({static_cast<int>(tr.id), tr.box});
    }
    seq.push_back(mf);
  }
  frames_out.insert(frames_out.end(), seq.begin(), seq.end());
  return tracker::evaluate_mot(seq);
}

void print_mot(const char* name, const tracker::MotScores& s) {
  std::printf("  %-22s %6.1f %6.1f %6.1f %6.1f %6.1f %7d %6d %6d %5d\n", name, 100 * s.hota, 100 * s.deta, 100 * s.assa, 100 * s.mota, 100 * s.idf1,
              s.truth, s.fp, s.fn, s.id_switches);
}

// Mean and sample standard deviation.
std::pair<double, double> mean_sd(const std::vector<double>& v) {
  const evaluation::Spread s = evaluation::spread(v);
  return {s.mean, s.sd};
}

void print_mot_spread(const char* name, const std::vector<tracker::MotScores>& runs) {
  auto col = [&](double tracker::MotScores::*field) {
    std::vector<double> v;
    for (const auto& r : runs) v.push_back(100 * (r.*field));
    return mean_sd(v);
  };
  const auto h = col(&tracker::MotScores::hota), d = col(&tracker::MotScores::deta), a = col(&tracker::MotScores::assa),
             m = col(&tracker::MotScores::mota), i = col(&tracker::MotScores::idf1);
  std::printf("  %-22s %5.1f±%-4.1f %5.1f±%-4.1f %5.1f±%-4.1f %5.1f±%-4.1f %5.1f±%-4.1f\n", name, h.first, h.second, d.first, d.second, a.first, a.second,
              m.first, m.second, i.first, i.second);
}

// sgflow eval mot: a user's MOTChallenge ground truth and tracker results, per sequence and combined.
int eval_mot(const std::string& gt, const std::string& results, const std::string& preprocessing, bool json) {
  const auto pre = preprocessing == "mot17" ? tracker::MotPreprocessing::kMot17 : tracker::MotPreprocessing::kPlain;
  const tracker::MotEvaluation e = tracker::evaluate_mot_folders(gt, results, pre);
  auto row_json = [](const std::string& raw_name, int length, const tracker::MotScores& m) {
    std::string name;  // a folder name, escaped for JSON
    for (const char c : raw_name) {
      if (c == '"' || c == '\\') name += '\\';
      if (static_cast<unsigned char>(c) < 0x20) continue;
      name += c;
    }
    std::vector<char> buf(name.size() + 512);
    std::snprintf(buf.data(), buf.size(),
                  "{\"sequence\": \"%s\", \"frames\": %d, \"HOTA\": %.6f, \"DetA\": %.6f, \"AssA\": %.6f, \"LocA\": %.6f, \"MOTA\": %.6f, "
                  "\"MOTP\": %.6f, \"IDF1\": %.6f, \"IDSW\": %d, \"GT\": %d, \"TP\": %d, \"FP\": %d, \"FN\": %d}",
                  name.c_str(), length, 100 * m.hota, 100 * m.deta, 100 * m.assa, 100 * m.loca, 100 * m.mota, 100 * m.motp, 100 * m.idf1,
                  m.id_switches, m.truth, m.tp, m.fp, m.fn);
    return std::string(buf.data());
  };
  if (json) {
    std::printf("{\"preprocessing\": \"%s\", \"sequences\": [", preprocessing.c_str());
    for (std::size_t i = 0; i < e.sequences.size(); ++i) {
      std::printf("%s%s", i ? ", " : "", row_json(e.sequences[i].name, e.sequences[i].length, e.sequences[i].scores).c_str());
    }
    int frames = 0;
    for (const auto& q : e.sequences) frames += q.length;
    std::printf("], \"combined\": %s}\n", row_json("COMBINED", frames, e.combined).c_str());
    return 0;
  }
  std::printf("MOT metrics (TrackEval's definitions; preprocessing %s) of %s against %s, %zu sequences\n", preprocessing.c_str(), results.c_str(), gt.c_str(),
              e.sequences.size());
  std::printf("  %-22s %6s %6s %6s %6s %6s %6s %6s %7s %6s %6s %5s\n", "", "HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDF1", "GT", "FP", "FN", "IDSW");
  auto row = [](const std::string& name, const tracker::MotScores& m) {
    std::printf("  %-22s %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f %7d %6d %6d %5d\n", name.c_str(), 100 * m.hota, 100 * m.deta, 100 * m.assa, 100 * m.loca,
                100 * m.mota, 100 * m.motp, 100 * m.idf1, m.truth, m.fp, m.fn, m.id_switches);
  };
  for (const auto& q : e.sequences) row(q.name, q.scores);
  row("COMBINED", e.combined);
  return 0;
}

int eval_tracker(EpisodeOptions o, const std::string& dancetrack, const NoiseModel& noise, std::uint64_t first_noise_seed, int noise_seeds) {
  resolve_defaults(o);
  // DanceTrack ground truth with seeded detection noise, over several noise seeds (never one chosen seed).
  std::error_code ec;
  if (!dancetrack.empty() && std::filesystem::is_directory(dancetrack, ec)) {
    std::printf("DanceTrack validation ground truth + noise (miss %.2f, jitter %.2f, false positives %.2f/frame), OC-SORT without appearance, "
                "%d noise seeds (%llu..%llu): mean ± sd over the seeds\n",
                noise.miss, noise.jitter, noise.false_positives, noise_seeds, static_cast<unsigned long long>(first_noise_seed),
                static_cast<unsigned long long>(first_noise_seed + static_cast<std::uint64_t>(noise_seeds) - 1));
    std::printf("  %-22s %-10s %-10s %-10s %-10s %-10s\n", "", "HOTA", "DetA", "AssA", "MOTA", "IDF1");
    tracker::OcSortOptions to;
    to.appearance_weight = 0;
    to.camera_motion = false;
    to.min_hits = 3;
    std::vector<std::string> seqs;
    for (const auto& e : std::filesystem::directory_iterator(dancetrack, ec)) {
      if (std::filesystem::is_regular_file(e.path() / "gt" / "gt.txt", ec)) seqs.push_back(e.path().string());
    }
    std::sort(seqs.begin(), seqs.end());
    std::vector<decltype(tracker::read_mot_file(std::string()))> truth;
    for (const auto& dir : seqs) truth.push_back(tracker::read_mot_file(dir + "/gt/gt.txt"));
    evaluation::stop_between_units();
    // Every sequence under each seed; per sequence and combined, mean ± sd over the seeds.
    auto run_seeds = [&](const NoiseModel& model) {
      std::vector<std::vector<tracker::MotScores>> per_sequence(seqs.size());
      std::vector<tracker::MotScores> combined;
      for (int k = 0; k < noise_seeds && !interrupted(); ++k) {
        const std::uint64_t noise_seed = first_noise_seed + static_cast<std::uint64_t>(k);
        std::vector<tracker::MotFrame> all;
        for (std::size_t q = 0; q < seqs.size(); ++q) {
          const int offset = static_cast<int>(q);
          std::vector<tracker::MotFrame> frames;
          per_sequence[q].push_back(track_dancetrack_sequence(truth[q], model, 1920, 1080, noise_seed + static_cast<std::uint64_t>(offset), to, frames));
          // Combined: ids offset per sequence so that they never collide.
          for (auto& f : frames) {
            for (auto& b : f.truth) b.id += offset * 100000;
            for (auto& b : f.tracks) b.id += offset * 100000;
            all.push_back(f);
          }
        }
        combined.push_back(tracker::evaluate_mot(all));
      }
      for (std::size_t q = 0; q < seqs.size(); ++q) print_mot_spread(std::filesystem::path(seqs[q]).filename().string().c_str(), per_sequence[q]);
      print_mot_spread("combined", combined);
      if (combined.size() < static_cast<std::size_t>(noise_seeds)) std::printf("  (interrupted: %zu of %d seeds)\n", combined.size(), noise_seeds);
    };
    run_seeds(noise);
    std::printf("  (published, DanceTrack test with a learned detector: OC-SORT HOTA 55.1 IDF1 54.2 MOTA 89.4; Deep OC-SORT HOTA 61.3 IDF1 61.5 MOTA 92.3)\n");
    if (!interrupted()) {
      // Association only: every ground-truth box exactly (no miss, jitter or false positive), without its
      // identity, in a seeded random order per frame. What is lost is the tracker's: identities confused
      // where dancers cross and occlude each other, and the first min_hits - 1 frames of each track.
      NoiseModel perfect;
      perfect.miss = perfect.jitter = perfect.false_positives = 0;
      perfect.shuffle = true;
      std::printf("\nAssociation only (same tracker): the ground-truth boxes exactly, identities withheld, detection order shuffled per frame; "
                  "%d seeds (%llu..%llu): mean ± sd\n", noise_seeds, static_cast<unsigned long long>(first_noise_seed),
                  static_cast<unsigned long long>(first_noise_seed + static_cast<std::uint64_t>(noise_seeds) - 1));
      std::printf("  %-22s %-10s %-10s %-10s %-10s %-10s\n", "", "HOTA", "DetA", "AssA", "MOTA", "IDF1");
      run_seeds(perfect);
    }
  } else {
    std::printf("DanceTrack: skipped, %s is not a directory (the shared data is absent)\n", dancetrack.c_str());
  }
  if (interrupted()) return interrupted_exit();
  std::printf("\n%-24s %6s %6s %6s %6s %6s %7s %6s %6s %5s\n", "", "HOTA", "DetA", "AssA", "MOTA", "IDF1", "GT", "FP", "FN", "IDSW");

  // Simulator sweeps: detector.segment + tracker.ocsort against instance ground truth.
  std::vector<tracker::MotFrame> all;
  int sweeps = 0;
  tracker::Fragmentation fragments;
  const bool stopped = interruptible([&] {
   run_episodes(o, [&](const Sweep& s) {
    std::vector<std::pair<std::string, std::uint32_t>> observed;
    for (std::size_t i = 0; i < s.frames.size(); ++i) {
      tracker::MotFrame mf;
      for (const auto& g : detector::truth_boxes(s.frames[i], 150)) {
        int idx = 0;
        for (std::size_t k = 0; k < s.frames[i].instance_names.size(); ++k) {
          if (s.frames[i].instance_names[k] == g.instance) idx = static_cast<int>(k) + 1;
        }
        mf.truth.push_back({sweeps * 1000 + idx, g.box});
      }
      for (const auto& t : s.tracks[i].tracks) {
        if (!t.visible) continue;
        mf.tracks.push_back({sweeps * 100000 + static_cast<int>(t.id), t.box});
        observed.emplace_back(t.truth, t.id);
      }
      all.push_back(mf);
    }
    fragments += tracker::sweep_fragmentation(observed);
    ++sweeps;
    check_interrupt();
   }, true);
  });
  std::printf("Simulator: %d sweeps of %d views (%zu scenes, %d episodes, seed %llu), detector.segment + tracker.ocsort:\n", sweeps, o.views, o.scenes.size(),
              o.episodes, static_cast<unsigned long long>(o.seed));
  print_mot("tabletop sweeps", tracker::evaluate_mot(all));
  std::printf("  objects tracked under more than one id within a sweep: %d of %d (%.1f %%; E-RGCN merges these)\n", fragments.fragmented, fragments.objects,
              100.0 * fragments.rate());
  return stopped ? interrupted_exit() : 0;
}

// sgflow eval fragmentation: per sensing profile and seed, the share of ground-truth objects that
// tracker.ocsort covers with two or more ids within a sweep (what E-RGCN has to merge), and the
// detector's precision and recall on the same frames; mean and sample standard deviation over the seeds.
int eval_fragmentation(EpisodeOptions o, const std::vector<std::string>& profiles, int seeds) {
  if (o.scenes.empty()) {
    o.scenes = task_scenes();
    for (const auto& f : identity_scenes()) o.scenes.push_back(f);
  }
  const int views_given = o.views;
  const std::uint64_t first_seed = o.seed;
  std::printf("Fragmentation: ground-truth objects covered by two or more track ids within one sweep (detector.segment + tracker.ocsort), "
              "%zu scenes, %d episodes of %d actions per seed, seeds %llu..%llu, %dx%d, detector denoise %s, fit_plane %s\n",
              o.scenes.size(), o.episodes, o.actions, static_cast<unsigned long long>(first_seed),
              static_cast<unsigned long long>(first_seed + static_cast<std::uint64_t>(seeds) - 1), o.width, o.height, o.denoise ? "on" : "off",
              o.fit_plane ? "on" : "off");
  evaluation::stop_between_units();
  bool stopped = false;
  for (const auto& profile : profiles) {
    if (interrupted()) break;
    o.profile = profile;
    o.views = views_given;
    resolve_defaults(o);
    std::printf("\nprofile %s, %d views per sweep\n", profile.c_str(), o.views);
    std::printf("  %-6s %7s %8s %10s %13s %9s %7s\n", "seed", "sweeps", "objects", "fragmented", "fragmentation", "precision", "recall");
    std::vector<double> rates, precisions, recalls;
    std::map<std::string, tracker::Fragmentation> per_scene;
    for (int k = 0; k < seeds && !interrupted(); ++k) {
      EpisodeOptions run = o;
      run.seed = first_seed + static_cast<std::uint64_t>(k);
      tracker::Fragmentation total;
      detector::DetectionEvaluator ev;
      int sweeps = 0;
      stopped = interruptible([&] {
        run_episodes(run, [&](const Sweep& s) {
          std::vector<std::pair<std::string, std::uint32_t>> observed;
          for (std::size_t i = 0; i < s.frames.size(); ++i) {
            ev.add(s.detections[i].detections, detector::truth_boxes(s.frames[i], 150));
            for (const auto& t : s.tracks[i].tracks) {
              if (t.visible) observed.emplace_back(t.truth, t.id);
            }
          }
          const tracker::Fragmentation f = tracker::sweep_fragmentation(observed);
          total += f;
          per_scene[std::filesystem::path(s.scene).stem().string()] += f;
          ++sweeps;
          check_interrupt();
        });
      }) || stopped;
      if (stopped) break;
      const auto d = ev.score();
      rates.push_back(100.0 * total.rate());
      precisions.push_back(d.precision);
      recalls.push_back(d.recall);
      std::printf("  %-6llu %7d %8d %10d %12.1f%% %9.3f %7.3f\n", static_cast<unsigned long long>(run.seed), sweeps, total.objects, total.fragmented,
                  100.0 * total.rate(), d.precision, d.recall);
    }
    if (rates.empty()) break;
    const auto r = mean_sd(rates), p = mean_sd(precisions), c = mean_sd(recalls);
    std::printf("  %-6s %7s %8s %10s %6.1f ± %4.1f%% %4.3f±%.3f %4.3f±%.3f   (mean ± sd over %zu seeds)\n", "all", "", "", "", r.first, r.second, p.first,
                p.second, c.first, c.second, rates.size());
    std::printf("  per scene (all seeds): ");
    bool first = true;
    for (const auto& [scene, f] : per_scene) {
      std::printf("%s%s %d/%d (%.0f%%)", first ? "" : ", ", scene.c_str(), f.fragmented, f.objects, 100.0 * f.rate());
      first = false;
    }
    std::printf("\n");
  }
  return stopped || interrupted() ? interrupted_exit() : 0;
}

int eval_sgg2d(EpisodeOptions o, const std::string& model_file, const sgg2d::InteriorCheck& interiors, double min_confidence) {
  resolve_defaults(o);
  auto forest = sgg2d::ForestClassifier::load(model_file);
  sgg2d::GeometricClassifier geometric;
  constexpr std::size_t kR = sgg2d::kRelations.size();
  struct Counts {
    std::array<int, kR> tp{}, predicted{}, truth{};
  } learned_c, geometric_c, learned_interior_c, geometric_interior_c;
  int pairs = 0, duplicates = 0;
  const bool stopped = interruptible([&] {
   run_episodes(o, [&](const Sweep& s) {
    const auto samples = pair_samples(s);
    std::vector<std::array<float, sgg2d::kFeatures>> x;
    for (const auto& p : samples) x.push_back(p.features);
    const auto lv = forest->classify(x);
    const auto gv = geometric.classify(x);
    for (std::size_t k = 0; k < samples.size(); ++k) {
      const auto y = static_cast<std::size_t>(samples[k].label);
      ++pairs;
      duplicates += samples[k].duplicate ? 1 : 0;
      // As the stages emit them: below min_confidence a verdict is none; with the interiors an "in" whose
      // subject is not inside the container's interior is next_to.
      const auto emitted = [&](const sgg2d::PairClassifier::Verdict& v, bool interior) {
        if (v.confidence < min_confidence) return 0;
        return interior ? interiors.relation(v.relation, *samples[k].subject, *samples[k].object) : v.relation;
      };
      for (auto [c, v] : {std::pair<Counts*, int>{&learned_c, emitted(lv[k], false)}, {&geometric_c, emitted(gv[k], false)},
                          {&learned_interior_c, emitted(lv[k], true)}, {&geometric_interior_c, emitted(gv[k], true)}}) {
        ++c->truth[y];
        ++c->predicted[static_cast<std::size_t>(v)];
        if (static_cast<std::size_t>(v) == y) ++c->tp[y];
      }
    }
    check_interrupt();
   }, true);
  });
  std::printf("2DSGG on held-out simulator frames: %d ordered pairs of visible tracks (%d of them two tracks of one object, truth none); "
              "%zu scenes, %d episodes, seed %llu\n", pairs, duplicates, o.scenes.size(), o.episodes, static_cast<unsigned long long>(o.seed));
  std::printf("  verdicts below confidence %.2f count as none; \"+ interior\": an \"in\" whose subject is not inside the container's interior "
              "is next_to (%zu container classes, floor tolerance %.3f m)\n",
              min_confidence, interiors.containers.size(), interiors.floor_tolerance);
  std::printf("  %-9s %7s | %-15s | %-15s | %-15s | %-15s\n", "relation", "truth", "learned   P   R", "+ interior P  R", "geometric P   R", "+ interior P  R");
  for (std::size_t r = 1; r < kR; ++r) {
    auto p = [&](const Counts& c) { return c.predicted[r] ? static_cast<double>(c.tp[r]) / c.predicted[r] : 0.0; };
    auto rc = [&](const Counts& c) { return c.truth[r] ? static_cast<double>(c.tp[r]) / c.truth[r] : 0.0; };
    std::printf("  %-9s %7d |", sgg2d::kRelations[r], learned_c.truth[r]);
    for (const Counts* c : {&learned_c, &learned_interior_c, &geometric_c, &geometric_interior_c}) std::printf("  %6.3f %6.3f |", p(*c), rc(*c));
    std::printf("\n");
  }
  return stopped ? interrupted_exit() : 0;
}

// sgflow eval sgg2d --relations: the stages' pair classifiers on a user's relation dataset
// (stages/sgg2d/relation_dataset.hpp; the JSON form is in stages/sgg2d/README.md).
struct RelationsOptions {
  std::string file, mapping, unmapped = "error", onnx_model;
  std::vector<std::string> stages;  // geometric, learned, onnx; empty: geometric and learned (and onnx with --onnx-model)
  double min_confidence = 0.0;
  bool json = false;
};

std::vector<std::string> relation_stages(const RelationsOptions& o) {
  std::vector<std::string> out;
  for (const auto& s : o.stages) {
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  }
  if (out.empty()) {
    out = {"geometric", "learned"};
    if (!o.onnx_model.empty()) out.emplace_back("onnx");
  }
  return out;
}

int eval_relations(const RelationsOptions& o, const std::string& model_file) {
  const auto data = sgg2d::read_relation_dataset(o.file);
  const auto mapping = o.mapping.empty() ? sgg2d::PredicateMapping::identity() : sgg2d::read_predicate_mapping(o.mapping);
  sgg2d::GeometricClassifier geometric;
  std::unique_ptr<sgg2d::ForestClassifier> forest;
  std::unique_ptr<sgg2d::OnnxClassifier> onnx;
  std::vector<sgg2d::NamedClassifier> classifiers;
  std::string models;
  for (const auto& s : relation_stages(o)) {
    if (s == "geometric") {
      classifiers.push_back({"sgg2d.geometric", &geometric});
    } else if (s == "learned") {
      forest = sgg2d::ForestClassifier::load(model_file);
      classifiers.push_back({"sgg2d.learned", forest.get()});
      models += (models.empty() ? "" : ", ") + ("sgg2d.learned " + model_file);
    } else {
      onnx = std::make_unique<sgg2d::OnnxClassifier>(o.onnx_model);
      classifiers.push_back({"sgg2d.onnx", onnx.get()});
      models += (models.empty() ? "" : ", ") + ("sgg2d.onnx " + o.onnx_model);
    }
  }
  const auto unmapped = o.unmapped == "ignore" ? sgg2d::Unmapped::kIgnore : sgg2d::Unmapped::kError;
  const auto ev = sgg2d::evaluate(data, mapping, unmapped, classifiers, o.min_confidence);
  if (o.json) {
    std::fputs(sgg2d::format_json(data, mapping, ev).c_str(), stdout);
    return 0;
  }
  std::fputs(sgg2d::format_table(data, mapping, ev).c_str(), stdout);
  if (!models.empty()) std::printf("  models: %s\n", models.c_str());
  if (o.min_confidence > 0) std::printf("  verdicts below confidence %.3f count as none\n", o.min_confidence);
  return 0;
}

int eval_latency(const std::string& scene_file, const std::string& palette_file, const std::string& model_file, int views, int width, int height,
                 const std::vector<std::string>& profiles) {
  const detector::Palette palette = detector::Palette::load(palette_file);
  const detector::Segmenter seg(palette, {});
  auto forest = sgg2d::ForestClassifier::load(model_file);
  sgg2d::GeometricClassifier geometric;
  bool different = false;  // the faster denoise gave other outputs than the reference
  for (const std::string& profile : profiles) {
    tabletop::WorldOptions wo;
    wo.width = width;
    wo.height = height;
    wo.views = views;
    wo.profile = profile;
    tabletop::TabletopWorld world(tabletop::load_scene(scene_file), wo);
    tracker::OcSort tracker;
    const auto rendered = world.capture();
    double t_clean = 0, t_denoise = 0, t_denoise_reference = 0, t_seg = 0, t_track = 0, t_learned = 0, t_geometric = 0;
    bool denoise_same = true;
    std::size_t dets = 0, visible = 0;
    const int rounds = 5;
    for (int round = 0; round < rounds; ++round) {
      tracker.reset();
      for (std::size_t i = 0; i < rendered.size(); ++i) {
        msg::RgbdFrame f = tabletop::to_frame(rendered[i], world.objects(), 0, static_cast<int>(i), static_cast<int>(rendered.size()), false);
        f.stamp_ns = i * 500'000'000ULL;
        // The clean-up a real camera's frames want (detector.segment's denoise and fit_plane), timed on
        // its own; the pipeline below runs on the frame as rendered, as the stages do by default.
        // The filter before its speed-up times itself beside it, alternating which goes first.
        msg::RgbdFrame cleaned = f, reference = f;
        const auto time_reference = [&] {
          const auto t = Clock::now();
          detector::reference::denoise_frame(f, reference);
          t_denoise_reference += ms_since(t);
        };
        if ((round + static_cast<int>(i)) % 2 == 0) time_reference();
        auto t0 = Clock::now();
        detector::denoise_frame(f, cleaned);
        t_denoise += ms_since(t0);
        if ((round + static_cast<int>(i)) % 2 == 1) time_reference();
        denoise_same = denoise_same && cleaned.rgb == reference.rgb && cleaned.depth == reference.depth;
        t0 = Clock::now();
        (void)detector::level_on_support_plane(cleaned, 0.0);
        t_clean += ms_since(t0);
        t0 = Clock::now();
        msg::Detections d;
        detector::SegmentResult r = seg.segment(f);
        (void)detector::resolve_parts(f, palette, r);  // as the stage does
        for (const auto& s : r.segments) d.detections.push_back(s.detection);
        t_seg += ms_since(t0);
        t0 = Clock::now();
        std::vector<std::vector<float>> emb;
        for (const auto& det : d.detections) emb.push_back(tracker::colour_embedding(f, det.box));
        const auto cam = vision::CameraModel::of(f);
        msg::Tracks tr;
        tr.tracks = tracker.update(d.detections, emb, &cam, static_cast<double>(f.stamp_ns) * 1e-9);
        t_track += ms_since(t0);
        t0 = Clock::now();
        const auto gl = sgg2d::local_graph(tr, *forest, 0.0);
        t_learned += ms_since(t0);
        t0 = Clock::now();
        const auto gg = sgg2d::local_graph(tr, geometric, 0.0);
        t_geometric += ms_since(t0);
        dets += d.detections.size();
        visible += gl.track_ids.size();
      }
    }
    const double n = static_cast<double>(rounds) * static_cast<double>(rendered.size());
    std::printf("per-frame latency, profile %s, %s: %dx%d, %zu views x %d rounds, %zu objects in the scene, %.1f detections and %.1f visible tracks "
                "per frame (one core)\n",
                profile.c_str(), scene_file.c_str(), width, height, rendered.size(), rounds, world.objects().size(), static_cast<double>(dets) / n,
                static_cast<double>(visible) / n);
    std::printf("  detector.segment (+ parts)  %8.2f ms\n", t_seg / n);
    std::printf("  denoise                     %8.2f ms   (off by default, as fit_plane; for a real camera's frames; before its speed-up %.2f ms, "
                "%.1fx; outputs %s)\n",
                t_denoise / n, t_denoise_reference / n, t_denoise_reference / std::max(t_denoise, 1e-9), denoise_same ? "identical" : "DIFFERENT");
    std::printf("  fit_plane                   %8.2f ms\n", t_clean / n);
    std::printf("  tracker.ocsort (+ embedding) %7.2f ms\n", t_track / n);
    std::printf("  sgg2d.learned               %8.3f ms\n", t_learned / n);
    std::printf("  sgg2d.geometric             %8.3f ms\n", t_geometric / n);
    if (!denoise_same) different = true;
  }
  return different ? 1 : 0;
}

// detector.segment against the segmenter it replaced (issue 21; segment_reference.cpp), on the same
// rendered frames in one run: rounds alternate which goes first, after one untimed pass of each. Also
// checks that both give the same detections (the full comparison is test_segment_equivalence).
int eval_segment_bench(const std::string& scene_file, const std::string& palette_file, int views, int width, int height, int rounds) {
  tabletop::WorldOptions wo;
  wo.width = width;
  wo.height = height;
  wo.views = views;
  tabletop::TabletopWorld world(tabletop::load_scene(scene_file), wo);
  const auto rendered = world.capture();
  std::vector<msg::RgbdFrame> frames;
  for (std::size_t i = 0; i < rendered.size(); ++i) {
    frames.push_back(tabletop::to_frame(rendered[i], world.objects(), 0, static_cast<int>(i), static_cast<int>(rendered.size()), false));
  }
  const detector::Palette palette = detector::Palette::load(palette_file);
  const detector::SegmentOptions options;
  const detector::Segmenter seg(palette, options);
  std::size_t detections = 0, mismatched = 0;
  for (const auto& f : frames) {
    const auto a = seg.segment(f), b = detector::reference::segment(palette, options, f);
    detections += a.segments.size();
    bool same = a.segments.size() == b.segments.size() && a.unknown == b.unknown;
    for (std::size_t k = 0; same && k < a.segments.size(); ++k) {
      const auto& x = a.segments[k].detection;
      const auto& y = b.segments[k].detection;
      same = x.class_name == y.class_name && x.score == y.score && x.box.x == y.box.x && x.box.y == y.box.y && x.box.width == y.box.width &&
             x.box.height == y.box.height && x.pixels == y.pixels && x.depth == y.depth && x.position_in_base.x == y.position_in_base.x &&
             x.position_in_base.y == y.position_in_base.y && x.position_in_base.z == y.position_in_base.z && a.segments[k].pixels == b.segments[k].pixels;
    }
    mismatched += same ? 0 : 1;
  }
  // Wall time, and this thread's CPU time (which other processes on a busy machine do not inflate by
  // preempting it, though they still share its caches).
  auto cpu_ms = [] {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
  };
  struct Timing {
    std::vector<double> wall, cpu;
  };
  auto time = [&](auto&& run, Timing& into) {
    const auto t0 = Clock::now();
    const double c0 = cpu_ms();
    std::size_t segments = 0;
    for (const auto& f : frames) segments += run(f).segments.size();
    into.cpu.push_back((cpu_ms() - c0) / static_cast<double>(frames.size()));
    into.wall.push_back(ms_since(t0) / static_cast<double>(frames.size()));
    if (segments != detections) throw std::runtime_error("segment-bench: a run gave a different number of segments");
  };
  auto reference = [&](const msg::RgbdFrame& f) { return detector::reference::segment(palette, options, f); };
  auto current = [&](const msg::RgbdFrame& f) { return seg.segment(f); };
  Timing old_t, new_t;
  for (int r = 0; r < rounds; ++r) {
    if (r % 2 == 0) {
      time(reference, old_t);
      time(current, new_t);
    } else {
      time(current, new_t);
      time(reference, old_t);
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  std::printf("detector.segment, %s: %dx%d, %zu views x %d rounds (alternating), %.1f detections per frame, one core\n", scene_file.c_str(), width,
              height, frames.size(), rounds, static_cast<double>(detections) / static_cast<double>(frames.size()));
  auto row = [&](const char* name, const char* clock, const std::vector<double>& v) {
    std::printf("  %-28s %-4s", name, clock);
    for (const double x : v) std::printf(" %7.2f", x);
    std::printf("  ms/frame, median %.2f\n", median(v));
  };
  row("reference (before issue 21)", "wall", old_t.wall);
  row("detector.segment", "wall", new_t.wall);
  row("reference (before issue 21)", "cpu", old_t.cpu);
  row("detector.segment", "cpu", new_t.cpu);
  std::printf("  speed-up %.1fx wall, %.1fx cpu (ratios of the medians); outputs identical on %zu of %zu frames\n", median(old_t.wall) / median(new_t.wall),
              median(old_t.cpu) / median(new_t.cpu), frames.size() - mismatched, frames.size());
  return mismatched == 0 ? 0 : 1;
}

struct TableRow {
  const char* model;
  bool mlp, sg, l1, da;
  double paper[4];  // negative: not in the paper
  bool pair_distance = false;
};

// Paper 000, Table II (accuracy per split seed).
constexpr TableRow kTableII[] = {
    {"RGCN", false, false, false, false, {0.8437, 0.8123, 0.7861, 0.7916}}, {"RGCN", true, false, false, false, {0.8981, 0.8919, 0.9012, 0.8966}},
    {"RGCN", true, true, false, false, {0.9496, 0.9508, 0.9629, 0.9305}},   {"RGCN", true, false, true, false, {0.9270, 0.9435, 0.9696, 0.9345}},
    {"RGCN", true, false, false, true, {0.9357, 0.9289, 0.9595, 0.9285}},   {"RGCN", true, true, true, false, {0.9548, 0.9526, 0.9764, 0.9384}},
    {"RGCN", true, true, false, true, {0.9635, 0.9544, 0.9747, 0.9464}},    {"RGCN", true, false, true, true, {0.9218, 0.9453, 0.9663, 0.9365}},
    {"E-RGCN", true, true, true, true, {0.9670, 0.9581, 0.9797, 0.9523}},
    // Not in the paper: E-RGCN whose decoder also sees the pair's distance (issue 18 item 3's diagnostic).
    {"E-RGCN+d", true, true, true, true, {-1, -1, -1, -1}, true}};

int eval_ergcn(const std::string& data, ergcn::Config base, int folds, int seeds, const std::string& plot, const std::vector<int>& sizes, int threads,
               bool rules_only, const std::vector<int>& rows) {
  const auto graphs = ergcn::read_dataset(std::filesystem::is_directory(data) ? data + "/graphs.jsonl" : data);
  int pairs = 0, positives = 0, usable = 0;
  for (const auto& g : graphs) {
    pairs += static_cast<int>(g.pairs.size());
    usable += g.pairs.empty() ? 0 : 1;
    for (const auto& p : g.pairs) positives += p.y;
  }
  std::printf("E-RGCN ablation (paper 000, Table II): %d-fold cross-validation over the %d graphs with candidate pairs of %s (%d pairs, %d positive), "
              "%d split seeds; hidden %d, %d epochs, lr %g, lambda %g\n",
              folds, usable, data.c_str(), pairs, positives, seeds, base.hidden, base.epochs, base.learning_rate, base.lambda);
  // The rules first, on the same folds: a learned merge counts only where it beats them.
  std::printf("Rule baselines on the same folds (accuracy, F1 of 'same object'; thresholds fitted on the training folds, mean over folds):\n");
  std::printf("  %-34s |", "rule");
  for (int s = 1; s <= seeds; ++s) std::printf("  seed %d: acc   F1  ", s);
  std::printf("\n");
  std::vector<RuleBaselines> rules;
  for (int s = 1; s <= seeds; ++s) rules.push_back(cross_validate_rules(graphs, folds, static_cast<std::uint64_t>(s)));
  const std::pair<const char*, PairScore RuleBaselines::*> rule_rows[] = {{"never merge", &RuleBaselines::never},
                                                                          {"distance < fitted threshold", &RuleBaselines::distance},
                                                                          {"disjoint intervals", &RuleBaselines::disjoint},
                                                                          {"disjoint intervals + distance", &RuleBaselines::disjoint_distance}};
  double best_rule_accuracy = 0, best_rule_f1 = 0;
  for (const auto& [name, member] : rule_rows) {
    std::printf("  %-34s |", name);
    double acc = 0, f1 = 0;
    for (const auto& r : rules) {
      std::printf("     %.4f %.3f  ", (r.*member).accuracy(), (r.*member).f1());
      acc += (r.*member).accuracy() / seeds;
      f1 += (r.*member).f1() / seeds;
    }
    std::printf("\n");
    best_rule_accuracy = std::max(best_rule_accuracy, acc);
    best_rule_f1 = std::max(best_rule_f1, f1);
  }
  double thr = 0, thr_both = 0;
  for (const auto& r : rules) {
    thr += r.distance_threshold / seeds;
    thr_both += r.disjoint_distance_threshold / seeds;
  }
  std::printf("  fitted thresholds (mean): distance %.3f m, disjoint + distance %.3f m\n", thr, thr_both);
  if (rules_only) return 0;

  std::printf("  %-8s %3s %3s %3s %3s |", "model", "MLP", "SG", "L1", "DA");
  for (int s = 1; s <= seeds; ++s) std::printf("  seed %d: acc   F1  (paper) ", s);
  std::printf("\n");
  evaluation::stop_between_units();  // each row and column is printed when done: an interruption keeps the rows so far
  double ergcn_accuracy = 0, ergcn_f1 = 0, ergcn_d_accuracy = 0, ergcn_d_f1 = 0;
  for (const auto& row : kTableII) {
    if (interrupted()) return interrupted_exit();
    const int index = static_cast<int>(&row - kTableII) + 1;
    if (!rows.empty() && std::find(rows.begin(), rows.end(), index) == rows.end()) continue;
    ergcn::Config c = base;
    c.mlp = row.mlp;
    c.subgraphs = row.sg;
    c.l1 = row.l1;
    c.augment = row.da;
    c.pair_distance = row.pair_distance;
    std::printf("  %-8s %3s %3s %3s %3s |", row.model, row.mlp ? "x" : "", row.sg ? "x" : "", row.l1 ? "x" : "", row.da ? "x" : "");
    std::fflush(stdout);
    for (int s = 1; s <= seeds; ++s) {
      if (interrupted()) {
        std::printf("\n");
        return interrupted_exit();
      }
      const auto r = cross_validate(c, graphs, folds, static_cast<std::uint64_t>(s), threads);
      if (s <= 4 && row.paper[s - 1] >= 0) std::printf("     %.4f %.3f (%.4f) ", r.score.accuracy(), r.score.f1(), row.paper[s - 1]);
      else std::printf("     %.4f %.3f (  -   ) ", r.score.accuracy(), r.score.f1());
      std::fflush(stdout);
      if (&row == &kTableII[8]) {
        ergcn_accuracy += r.score.accuracy() / seeds;
        ergcn_f1 += r.score.f1() / seeds;
      }
      if (row.pair_distance) {
        ergcn_d_accuracy += r.score.accuracy() / seeds;
        ergcn_d_f1 += r.score.f1() / seeds;
      }
    }
    std::printf("\n");
  }
  if (rows.empty() || std::find(rows.begin(), rows.end(), 9) != rows.end())
    std::printf("E-RGCN minus the best rule (means over the seeds; the best accuracy and the best F1 of any rule): accuracy %+.4f, F1 %+.3f%s\n", ergcn_accuracy - best_rule_accuracy,
              ergcn_f1 - best_rule_f1, ergcn_accuracy - best_rule_accuracy >= 0.03 ? "" : " (issue 18's target: +0.03; not reached on this data)");
  if (rows.empty() || std::find(rows.begin(), rows.end(), 10) != rows.end())
    std::printf("E-RGCN+d (not in the paper: the decoder also sees the pair's distance) minus the best rule: accuracy %+.4f, F1 %+.3f\n",
                ergcn_d_accuracy - best_rule_accuracy, ergcn_d_f1 - best_rule_f1);
  if (sizes.empty()) return 0;
  // Fig. 5: accuracy and GFLOPs against the MLP's hidden size (0 = none: the raw features are decoded).
  std::printf("E-RGCN against the MLP hidden size (paper 000, Fig. 5), %d-fold cross-validation, split seed 1:\n", folds);
  std::printf("  %-6s %9s %14s %9s\n", "hidden", "accuracy", "MFLOP / graph", "seconds");
  std::string csv = "hidden accuracy gflops\n";
  for (const int h : sizes) {
    if (interrupted()) return interrupted_exit();
    ergcn::Config c = base;
    c.mlp = h > 0;
    c.hidden = h > 0 ? h : base.hidden;
    const auto r = cross_validate(c, graphs, folds, 1, threads);
    std::printf("  %-6s %9.4f %14.3f %9.1f\n", h > 0 ? std::to_string(h).c_str() : "none", r.score.accuracy(), r.flops_per_graph / 1e6, r.seconds);
    std::fflush(stdout);
    csv += (h > 0 ? std::to_string(h) : std::string("none")) + " " + std::to_string(r.score.accuracy()) + " " + std::to_string(r.flops_per_graph / 1e9) + "\n";
  }
  if (!plot.empty()) {
    const std::string dat = plot + ".dat";
    std::ofstream(dat) << csv;
    const std::string script = plot + ".gp";
    std::ofstream(script) << "set terminal pngcairo size 800,480\nset output '" << plot
                          << "'\nset title 'E-RGCN: accuracy and GFLOPs against the MLP hidden size'\nset xlabel 'MLP hidden size'\n"
                             "set ylabel 'accuracy'\nset y2label 'GFLOPs per graph'\nset ytics nomirror\nset y2tics\nset key bottom right\n"
                             "set grid\nplot '" << dat << "' using 0:2:xtic(1) with linespoints lw 2 title 'accuracy', '' using 0:3 axes x1y2 with linespoints lw 2 title 'GFLOPs'\n";
    const int rc = std::system(("gnuplot '" + script + "' 2>&1").c_str());
    if (rc == 0) std::printf("wrote %s (data %s)\n", plot.c_str(), dat.c_str());
    else std::printf("gnuplot failed or is not installed (apt-get install gnuplot-nox); the data is in %s\n", dat.c_str());
  }
  return 0;
}

// A redundant scene graph of n nodes: classes from a pool of 12, a third of the objects re-tracked under a
// second id, observation intervals over a 10 s sweep, about three relations per node.
ergcn::Graph synthetic_graph(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  ergcn::Graph g;
  unsigned id = 1;
  while (static_cast<int>(g.nodes.size()) < n) {
    ergcn::Node a;
    a.class_name = "class_" + std::to_string(static_cast<int>(u(rng) * 12));
    a.position = {u(rng), u(rng) - 0.5, 0.05 * u(rng)};
    a.truth = "object_" + std::to_string(id);
    a.id = id++;
    a.t_start = 8 * u(rng);
    a.t_end = a.t_start + 2 * u(rng);
    g.nodes.push_back(a);
    if (u(rng) < 0.33 && static_cast<int>(g.nodes.size()) < n) {
      ergcn::Node b = a;
      b.id = id++;
      b.t_start = a.t_end + 0.5;
      b.t_end = b.t_start + 1.0;
      g.nodes.push_back(b);
    }
  }
  for (int e = 0; e < 3 * n; ++e) {
    const auto& a = g.nodes[static_cast<std::size_t>(u(rng) * n) % g.nodes.size()];
    const auto& b = g.nodes[static_cast<std::size_t>(u(rng) * n) % g.nodes.size()];
    if (a.id == b.id) continue;
    g.edges.push_back({a.id, b.id, static_cast<int>(u(rng) * 4) % 4, std::max(a.t_start, b.t_start), 0.9});
  }
  g.pairs = ergcn::candidate_pairs(g.nodes);
  return g;
}

int eval_ergcn_bench(const std::string& model_file, const std::string& data) {
  [[maybe_unused]] volatile double sink = 0;
  const ergcn::Model m = ergcn::Model::load(model_file);
  std::printf("E-RGCN inference (%s: hidden %d, %s), one core:\n", model_file.c_str(), m.config().hidden, m.config().subgraphs ? "sub-graphs" : "one graph");
  std::printf("  %6s %8s %10s %8s %12s %14s %12s %8s\n", "nodes", "edges", "sub-graphs", "pairs", "ms / graph", "before (ms)", "MFLOP", "max |dp|");
  for (const int n : {20, 100, 1000}) {
    const ergcn::Graph g = synthetic_graph(n, 42);
    // Inference as it ran before (the per-sub-graph loop, one dim x dim product per pair), timed in the same
    // run, as the baseline.
    auto timed = [&](bool batched, std::vector<double>& probs) {
      const auto t0 = Clock::now();
      int reps = 0;
      do {
        const ergcn::Prepared p = ergcn::prepare(g, m.classes(), m.config().subgraphs, /*members=*/!batched);
        const Eigen::MatrixXd e = batched ? m.embed(p) : m.embed_reference(p);
        if (batched) {
          probs = m.probabilities(e, p.index_of_pair_s, p.index_of_pair_o, &p);
        } else {
          probs.assign(g.pairs.size(), 0.0);
          for (std::size_t k = 0; k < g.pairs.size(); ++k) probs[k] = m.probability(e, p.index_of_pair_s[k], p.index_of_pair_o[k], &p);
        }
        sink = probs.empty() ? 0.0 : probs.back();  // keeps the decoder from being optimised away
        ++reps;
      } while (ms_since(t0) < 1000 && reps < 1000);
      return ms_since(t0) / reps;
    };
    std::vector<double> batched, per_pair;
    const double ms = timed(true, batched);
    const double ms_per_pair = timed(false, per_pair);
    double worst = 0;
    for (std::size_t k = 0; k < batched.size(); ++k) worst = std::max(worst, std::abs(batched[k] - per_pair[k]));
    const ergcn::Prepared p = ergcn::prepare(g, m.classes(), m.config().subgraphs);
    std::printf("  %6d %8zu %10zu %8zu %12.3f %14.3f %12.2f %8.1e\n", n, g.edges.size(), p.subs.size(), g.pairs.size(), ms, ms_per_pair, m.flops(p) / 1e6, worst);
    if (n == 1000) {
      double t_prepare = 0, t_embed = 0, t_decode = 0;
      const int reps = 5;
      for (int r = 0; r < reps; ++r) {
        auto t = Clock::now();
        const ergcn::Prepared q = ergcn::prepare(g, m.classes(), m.config().subgraphs, /*members=*/false);
        t_prepare += ms_since(t);
        t = Clock::now();
        const Eigen::MatrixXd e = m.embed(q);
        t_embed += ms_since(t);
        t = Clock::now();
        sink = m.probabilities(e, q.index_of_pair_s, q.index_of_pair_o, &q).back();
        t_decode += ms_since(t);
      }
      std::printf("  at 1000 nodes: prepare %.1f ms, embed %.1f ms, decode %.1f ms\n", t_prepare / reps, t_embed / reps, t_decode / reps);
    }
  }
  std::error_code ec;
  const std::string file = std::filesystem::is_directory(data, ec) ? data + "/graphs.jsonl" : data;
  if (std::filesystem::is_regular_file(file, ec)) {
    const auto graphs = ergcn::read_dataset(file);
    ergcn::Config c = m.config();
    c.epochs = 3;
    const auto t0 = Clock::now();
    (void)fit_ergcn(c, graphs);
    std::printf("training: %.3f s per epoch over %s (hidden %d)\n", ms_since(t0) / 1e3 / c.epochs, file.c_str(), c.hidden);
  } else {
    std::printf("training time per epoch: skipped, no dataset at %s (sgflow dataset ergcn --out %s)\n", data.c_str(), data.c_str());
  }
  return 0;
}

}  // namespace

// A default file of the project, shown in --help as given (relative to the working directory, else
// to the source tree) and resolved after parsing; a path the user gives is left as it is.
void resolve_default(std::string& value, const std::string& relative) {
  if (value == relative) value = std::filesystem::path(project_file(relative)).lexically_normal().string();
}

// The families' own evaluations: `sgflow eval NAME` runs sgflow-eval-NAME beside this program, or, for
// NAME = FAMILY-SUB, sgflow-eval-FAMILY SUB (vtr-ground is sgflow-eval-vtr ground), as `sgflow NAME` runs
// sgflow-NAME.
std::filesystem::path self_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path(".") : exe.parent_path();
}

int dispatch_to_family(int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return -1;
  const std::string name = argv[1];
  if (name.find('/') != std::string::npos) return -1;
  std::vector<std::string> args;
  auto tool = self_dir() / ("sgflow-eval-" + name);
  if (::access(tool.c_str(), X_OK) != 0) {
    const auto dash = name.find('-');
    if (dash == std::string::npos) return -1;
    tool = self_dir() / ("sgflow-eval-" + name.substr(0, dash));
    if (::access(tool.c_str(), X_OK) != 0) return -1;
    args.push_back(name.substr(dash + 1));
  }
  std::vector<std::string> all{"sgflow eval " + name};
  all.insert(all.end(), args.begin(), args.end());
  for (int i = 2; i < argc; ++i) all.emplace_back(argv[i]);
  std::vector<char*> raw;
  for (auto& a : all) raw.push_back(a.data());
  raw.push_back(nullptr);
  ::execv(tool.c_str(), raw.data());
  std::fprintf(stderr, "sgflow eval: cannot run %s: %s\n", tool.c_str(), std::strerror(errno));
  return 1;
}

std::vector<std::string> family_evaluations() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(self_dir(), ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("sgflow-eval-", 0) != 0) continue;
    if (f.substr(12) == "vtr") out.insert(out.end(), {"vtr-ground", "vtr-repeat"});
    else out.push_back(f.substr(12));
  }
  std::sort(out.begin(), out.end());
  return out;
}

int main(int argc, char** argv) {
  if (const int rc = dispatch_to_family(argc, argv); rc >= 0) return rc;
  // Also when started with SIGINT ignored (a script's background job); stdout line-buffered.
  evaluation::install_interrupt_handler("sgflow eval");
  CLI::App app{"sgflow eval: measure the stage families against the simulator's ground truth and the shared public data, and print the "
               "figures beside the papers' where they exist. SIGINT stops detector, tracker, sgg2d, ergcn, replan, failures, "
               "taskography and the families' evaluations after the current step and prints the partial table (exit 130); other "
               "commands, or a second SIGINT, stop at once."};
  app.name("sgflow eval");
  app.require_subcommand(1);
  std::string families;
  for (const auto& f : family_evaluations()) families += (families.empty() ? "" : ", ") + f;
  if (!families.empty()) app.footer("The families' own evaluations (sgflow eval NAME --help): " + families);
  EpisodeOptions o;
  o.seed = 1000;  // held out: `sgflow train` uses seeds from 1
  o.episodes = 20;

  auto* det = app.add_subcommand("detector", "Precision, recall and mAP@0.5 of detector.segment on simulated sweeps; with --coco, COCO-style AP "
                                             "(AP@[.5:.95], AP50, AP75, small/medium/large, per class) of a detector stage on annotated images");
  add_episode_options(det, o);
  CocoOptions coco;
  det->add_option("--coco", coco.annotations, "COCO annotation file (images, categories, annotations with bbox, area, iscrowd): score on it instead of simulated sweeps");
  det->add_option("--images", coco.images, "With --coco: the folder of its images (file_name relative to it); each runs through --detector");
  det->add_option("--results", coco.results, "With --coco: score this COCO results file ([{image_id, category_id, bbox, score}]) instead of running a detector");
  det->add_option("--detector", coco.detector, "With --images: the detector stage type (detector.segment, detector.darknet, detector.onnx)")->capture_default_str();
  det->add_option("--param", coco.params, "With --images: a parameter of the detector stage NAME=VALUE (repeatable; e.g. cfg=..., weights=..., classes=...)");
  det->add_option("--classes", coco.classes, "With --images: a file of DETECTOR_CLASS=COCO_CATEGORY lines (default: classes match categories by name)");
  det->add_option("--write-results", coco.write_results, "With --images: also write the detections as a COCO results file");
  det->add_flag("--json", coco.json, "With --coco: one JSON object instead of the table");

  const std::string dancetrack_default = "../shared/data/dancetrack";
  std::string dancetrack = dancetrack_default;
  NoiseModel noise;
  std::uint64_t noise_seed = 1;
  int noise_seeds = 5;
  auto* trk = app.add_subcommand("tracker", "HOTA, MOTA and IDF1 of tracker.ocsort: DanceTrack ground truth with seeded detection noise, and simulated sweeps");
  add_episode_options(trk, o);
  trk->add_option("--dancetrack", dancetrack, "DanceTrack folder (sequences with gt/gt.txt); relative to the working directory, else to the source tree")
      ->capture_default_str();
  trk->add_option("--miss", noise.miss, "Noise model: probability that a ground-truth box is missed")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  trk->add_option("--jitter", noise.jitter, "Noise model: box jitter, standard deviation relative to the box size")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  trk->add_option("--false-positives", noise.false_positives, "Noise model: false positives per frame (Poisson mean)")->capture_default_str()->check(CLI::Range(0.0, 100.0));
  trk->add_option("--noise-seed", noise_seed, "First noise model seed")->capture_default_str();
  trk->add_option("--noise-seeds", noise_seeds, "Noise model seeds (mean and standard deviation over them)")->capture_default_str()->check(CLI::Range(1, 1000));

  std::string mot_gt, mot_results, mot_pre = "plain";
  bool mot_json = false;
  auto* mot = app.add_subcommand("mot", "HOTA, DetA, AssA, LocA, MOTA, MOTP, IDF1 and IDSW of a tracker's MOTChallenge results against ground truth, per "
                                        "sequence and combined (TrackEval's folder layout and definitions)");
  mot->add_option("--gt", mot_gt, "Ground truth: a folder of sequences SEQ/gt/gt.txt (with SEQ/seqinfo.ini)")->required();
  mot->add_option("--results", mot_results, "Tracker results: SEQ.txt per sequence (or data/SEQ.txt)")->required();
  mot->add_option("--preprocessing", mot_pre, "plain (every row with conf != 0 a target) or mot17 (pedestrians only; predictions on distractors removed)")
      ->capture_default_str()->check(CLI::IsMember({"plain", "mot17"}));
  mot->add_flag("--json", mot_json, "One JSON object (per-sequence and combined figures, in percent) instead of the table");

  const std::string model_default = "examples/models/sgg2d_rtrees.yml.gz";
  std::string model = model_default;
  auto* sgg = app.add_subcommand("sgg2d", "Precision and recall per relation of sgg2d.learned and sgg2d.geometric on held-out simulated scenes; "
                                         "with --relations, precision, recall and F1 per relation of sgg2d.geometric, sgg2d.learned and "
                                         "sgg2d.onnx on a relation dataset");
  add_episode_options(sgg, o);
  sgg->add_option("--model", model, "sgg2d model")->capture_default_str();
  std::string interiors_file = "examples/models/tabletop_palette.yaml";
  double interior_floor_tolerance = sgg2d::InteriorCheck{}.floor_tolerance;
  std::vector<CLI::Option*> simulated_only{
      sgg->add_option("--interiors", interiors_file, "Palette whose container classes carry `interior: {floor}`, for the \"+ interior\" columns")
          ->capture_default_str(),
      sgg->add_option("--interior-floor-tolerance", interior_floor_tolerance, "Slack of the interior's floor test, metres")->capture_default_str()->check(CLI::Range(0.0, 0.5))};
  RelationsOptions rel;
  auto* rel_file = sgg->add_option("--relations", rel.file, "Score on this relation dataset (JSON: images with object boxes, classes, optional 3D "
                                                       "centroids, extents and depths, and subject-predicate-object triples; stages/sgg2d/README.md) "
                                                       "instead of simulated scenes")->type_name("FILE");
  std::vector<CLI::Option*> with_relations{
      sgg->add_option("--mapping", rel.mapping, "With --relations: a YAML or JSON map from the dataset's predicate names to on, next_to, in, under "
                                                "or ignore (default: the predicates are those names)")->type_name("FILE"),
      sgg->add_option("--unmapped", rel.unmapped, "With --relations: a predicate the mapping does not name is an error, or ignore it (its "
                                                  "triples left out and counted)")->capture_default_str()->check(CLI::IsMember({"error", "ignore"})),
      sgg->add_option("--stage", rel.stages, "With --relations: the classifiers to score, repeatable: geometric, learned, onnx (default: "
                                             "geometric and learned, and onnx with --onnx-model)")->check(CLI::IsMember({"geometric", "learned", "onnx"})),
      sgg->add_option("--onnx-model", rel.onnx_model, "With --relations: the ONNX relation model of sgg2d.onnx (input [pairs, 26] features, output "
                                                      "[pairs, 5] scores)")->type_name("FILE"),
      sgg->add_flag("--json", rel.json, "With --relations: one JSON object instead of the table")};
  for (auto* opt : with_relations) opt->needs(rel_file);
  sgg->add_option("--min-confidence", rel.min_confidence, "Verdicts below this confidence count as none (the stages' min_confidence; the main "
                                                          "graph's is 0.5)")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  for (const char* name : {"--scenes", "--palette", "--episodes", "--actions", "--views", "--width", "--height", "--seed", "--rgb-noise", "--depth-noise", "--p-misplace"}) {
    rel_file->excludes(sgg->get_option(name));
  }
  for (auto* opt : simulated_only) rel_file->excludes(opt);

  EpisodeOptions frag;
  frag.seed = 1000;
  frag.episodes = 18;  // two per default scene
  std::vector<std::string> frag_profiles = tabletop::sensing_profile_names();
  int frag_seeds = 5;
  auto* fra = app.add_subcommand("fragmentation", "Per sensing profile: the share of objects tracked under two or more ids within a sweep, and the detector's "
                                                  "precision and recall, per seed and as mean ± sd (default scenes: the tasks' and the identity scenes)");
  add_episode_options(fra, frag);
  fra->remove_option(fra->get_option("--profile"));
  fra->add_option("--profile", frag_profiles, "Sensing profiles to measure (clean, realistic)")
      ->capture_default_str()
      ->check(CLI::IsMember(tabletop::sensing_profile_names()));
  fra->add_option("--seeds", frag_seeds, "Seeds from --seed (mean and standard deviation over them)")->capture_default_str()->check(CLI::Range(1, 1000));

  const std::string scene_default = "examples/scenes/tabletop/crowded.yaml";
  std::string scene = scene_default;
  int views = 8, width = 640, height = 480;
  auto* lat = app.add_subcommand("latency", "Per-frame latency of detector.segment, tracker.ocsort and the 2DSGG backends at 640x480 on a crowded table");
  lat->add_option("--scene", scene, "Scene")->capture_default_str();
  lat->add_option("--model", model, "sgg2d model")->capture_default_str();
  lat->add_option("--views", views, "Views")->capture_default_str()->check(CLI::Range(1, 360));
  lat->add_option("--width", width, "Width")->capture_default_str()->check(CLI::Range(16, 4096));
  lat->add_option("--height", height, "Height")->capture_default_str()->check(CLI::Range(16, 4096));
  std::vector<std::string> lat_profiles = tabletop::sensing_profile_names();
  lat->add_option("--profile", lat_profiles, "Sensing profiles to measure, one table each (clean, realistic)")
      ->capture_default_str()
      ->check(CLI::IsMember(tabletop::sensing_profile_names()));

  ThroughputOptions tp;
  auto* thr = app.add_subcommand("throughput", "Frames per second of the perception graph (graphs/tabletop_perception.yaml without its file outputs) "
                                               "with 1 and 2 workers, interleaved rounds in one run");
  thr->add_option("--graph", tp.graph, "Graph file (default graphs/tabletop_perception.yaml; its world stage must be 'world')")->type_name("FILE");
  thr->add_option("--views", tp.views, "Frames per run")->capture_default_str()->check(CLI::Range(1, 360));
  thr->add_option("--width", tp.width, "Width")->capture_default_str()->check(CLI::Range(16, 4096));
  thr->add_option("--height", tp.height, "Height")->capture_default_str()->check(CLI::Range(16, 4096));
  thr->add_option("--rounds", tp.rounds, "Runs per worker count")->capture_default_str()->check(CLI::Range(1, 100));
  thr->add_option("--max-workers", tp.max_workers, "Worker counts 1..N")->capture_default_str()->check(CLI::Range(1, 64));

  std::string data = "out/ergcn_data", plot = "out/ergcn_fig5.png";
  ergcn::Config ec;
  ec.hidden = 32;
  ec.epochs = 100;
  ec.learning_rate = 0.01;
  int folds = 10, seeds = 4, threads = 2;
  std::vector<int> sizes{0, 8, 16, 32, 64, 128, 256};
  auto* erg = app.add_subcommand("ergcn", "Table II of paper 000 (the E-RGCN ablation, k-fold cross-validation per split seed, beside the paper's values) "
                                          "and Fig. 5 (accuracy and GFLOPs against the MLP hidden size, as a PNG through gnuplot)");
  erg->add_option("--data", data, "Dataset folder (sgflow dataset ergcn --out DIR) or its graphs.jsonl")->capture_default_str();
  erg->add_option("--folds", folds, "Cross-validation folds")->capture_default_str()->check(CLI::Range(2, 100));
  erg->add_option("--seeds", seeds, "Split seeds (Table II columns)")->capture_default_str()->check(CLI::Range(1, 16));
  erg->add_option("--hidden", ec.hidden, "Hidden size of the Table II models")->capture_default_str()->check(CLI::Range(1, 1024));
  erg->add_option("--epochs", ec.epochs, "Training epochs per fold")->capture_default_str()->check(CLI::Range(1, 100000));
  erg->add_option("--lr", ec.learning_rate, "Adam learning rate")->capture_default_str();
  bool no_figure = false;
  erg->add_option("--sizes", sizes, "Fig. 5 hidden sizes (0: no MLP)")->capture_default_str();
  erg->add_flag("--no-figure", no_figure, "Table II only");
  bool rules_only = false;
  erg->add_flag("--rules-only", rules_only, "Only the rule baselines (never merge, distance, disjoint intervals, both) on the folds: no training");
  erg->add_option("--plot", plot, "Fig. 5 PNG")->capture_default_str();
  erg->add_option("--threads", threads, "Folds trained at once")->capture_default_str()->check(CLI::Range(1, 64));
  std::vector<int> table_rows;
  erg->add_option("--rows", table_rows, 
                  "Only these rows of Table II (1 = plain RGCN ... 9 = E-RGCN, 10 = E-RGCN+d, not in the paper: its decoder also sees the pair's distance; default: all)")
      ->check(CLI::Range(1, 10));

  const std::string ergcn_model_default = "examples/models/ergcn.model";
  std::string ergcn_model = ergcn_model_default;
  auto* ebench = app.add_subcommand("ergcn-bench", "E-RGCN inference time on redundant graphs of 20, 100 and 1000 nodes, and training time per epoch");
  ebench->add_option("--model", ergcn_model, "E-RGCN model")->capture_default_str();
  ebench->add_option("--data", data, "Dataset for the training time")->capture_default_str();

  TaskographyOptions tg;
  auto* tgc = app.add_subcommand("taskography", "sgflow plan on every Taskography problem of ../shared/data/taskography: success, validity (each plan "
                                                "simulated), plan length and time per problem, beside the published figures");
  tgc->add_option("--data", tg.data, "Folder of the Taskography domains and problems (default ../shared/data/taskography)");
  tgc->add_option("--sets", tg.sets, "Problem sets")->capture_default_str();
  tgc->add_option("--time-limit", tg.time_limit, "Seconds per problem")->capture_default_str()->check(CLI::Range(0.01, 3600.0));
  tgc->add_option("--limit", tg.limit, "Problems per set (0: all)")->capture_default_str()->check(CLI::NonNegativeNumber);
  tgc->add_flag("!--no-process", tg.process, "Do not also time `sgflow plan` as its own process per problem");
  tgc->add_option("--optimal-time", tg.optimal_time,
                  "Also find each problem's optimal length by A* with h_max, within this many seconds (0: not run; some tiny1 problems take minutes)")
      ->capture_default_str()->check(CLI::Range(0.0, 3600.0));
  LoopOptions lo_replan, lo_fail;
  lo_fail.p_failure = 0.6;  // Table III wants failures in most episodes
  auto add_loop = [&](CLI::App* c, LoopOptions& lo, bool failures) {
    c->add_option("--scenes", lo.scenes, failures ? "Scene files (default: the single-instance tasks' scenes under examples/scenes/tabletop)"
                                                  : "Scene files (default: every task's scene under examples/scenes/tabletop)");
    c->add_option("--trials", lo.trials, failures ? "Failure scenarios per task and setting" : "Trials per task and phase (planning, replanning)")
        ->capture_default_str()->check(CLI::Range(1, 10000));
    c->add_option("--seed", lo.seed, "First seed")->capture_default_str();
    c->add_option("--views", lo.views, "Views per sweep")->capture_default_str()->check(CLI::Range(1, 64));
    c->add_option("--width", lo.width, "Image width")->capture_default_str()->check(CLI::Range(64, 4096));
    c->add_option("--height", lo.height, "Image height")->capture_default_str()->check(CLI::Range(48, 4096));
    c->add_option("--p-failure", lo.p_failure,
                  std::string(failures ? "Per-action failure probability" : "Replanning phase: per-action failure probability") +
                      " (half misplace, a quarter each grasp miss and drop)")
        ->capture_default_str()->check(CLI::Range(0.0, 1.0));
    c->add_option("--max-episodes", lo.max_episodes,
                  failures ? "Episodes per task and setting at most while collecting failure scenarios (0: 4 x trials)"
                           : "Replanning phase: episodes per task at most while looking for episodes with a failure (0: 4 x trials)")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    c->add_option("--logs", lo.log_dir, "Write every episode's log into this folder");
    c->add_option("--profile", lo.profile, "Sensing profile of the world (clean, realistic; stages/sim/README.md)")
        ->capture_default_str()
        ->check(CLI::IsMember(tabletop::sensing_profile_names()));
    c->add_option("--merge", lo.merge, "What merges duplicate track ids in G*: ergcn (the model), distance (the rule baseline), none")
        ->capture_default_str()
        ->check(CLI::IsMember({"ergcn", "distance", "none"}));
    c->add_option("--set", lo.sets, "STAGE.PARAM=VALUE override of graphs/tabletop_replan.yaml, applied last (repeatable; e.g. detect.denoise=true)");
  };
  auto* rep = app.add_subcommand("replan", "Table I of paper 000: planning and replanning success of the closed loop per task, beside the paper");
  add_loop(rep, lo_replan, false);
  auto* fail = app.add_subcommand("failures", "Table III of paper 000: failure detection and reasoning, sub-task and final validation, multi-view, "
                                              "single-view harsh and without E-RGCN, beside the paper");
  add_loop(fail, lo_fail, true);
  bool no_single = false, no_ablation = false;
  fail->add_flag("--no-single-view", no_single, "Skip the single-view setting");
  fail->add_flag("--no-ablation", no_ablation, "Skip the setting without E-RGCN");

  int seg_rounds = 5;
  auto* sbench = app.add_subcommand("segment-bench", "Per-frame time of detector.segment and of the segmenter it replaced (issue 21) on the same "
                                                     "640x480 frames of a crowded table, one core, and whether their outputs are identical");
  sbench->add_option("--scene", scene, "Scene")->capture_default_str();
  sbench->add_option("--views", views, "Views")->capture_default_str()->check(CLI::Range(1, 360));
  sbench->add_option("--width", width, "Width")->capture_default_str()->check(CLI::Range(16, 4096));
  sbench->add_option("--height", height, "Height")->capture_default_str()->check(CLI::Range(16, 4096));
  sbench->add_option("--rounds", seg_rounds, "Timed rounds of each")->capture_default_str()->check(CLI::Range(1, 1000));

  auto* dbench = app.add_subcommand("diff-bench", "Time of the diff's validation on scene graphs of 100 to 100 000 nodes");

  state_exit_codes(app);
  if (unknown_command(app, argc, argv, "sgflow eval", family_evaluations())) return exit_code::kUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return usage_exit(app, e);
  }
  resolve_default(dancetrack, dancetrack_default);
  resolve_default(model, model_default);
  resolve_default(scene, scene_default);
  resolve_default(ergcn_model, ergcn_model_default);
  try {
    if (*dbench) return eval_diff_bench();
    if (*tgc) return eval_taskography(tg);
    if (*rep) return eval_replan(lo_replan);
    if (*fail) {
      lo_fail.single_view = !no_single;
      lo_fail.ablation = !no_ablation;
      return eval_failures(lo_fail);
    }
    if (*ebench) return eval_ergcn_bench(ergcn_model, data);
    if (*erg) return eval_ergcn(data, ec, folds, seeds, plot, no_figure ? std::vector<int>{} : sizes, threads, rules_only, table_rows);
    if (*det && !coco.annotations.empty()) return eval_coco(coco);
    if (*det && (!coco.images.empty() || !coco.results.empty())) throw std::runtime_error("--images and --results go with --coco FILE");
    if (*det) return eval_detector(o);
    if (*mot) return eval_mot(mot_gt, mot_results, mot_pre, mot_json);
    if (*trk) return eval_tracker(o, dancetrack, noise, noise_seed, noise_seeds);
    if (*fra) return eval_fragmentation(frag, frag_profiles, frag_seeds);
    if (*sgg && !rel.file.empty()) {
      const auto stages = relation_stages(rel);
      const bool with_onnx = std::find(stages.begin(), stages.end(), "onnx") != stages.end();
      if (with_onnx != !rel.onnx_model.empty()) {
        std::fprintf(stderr, "sgflow eval sgg2d: %s\n", with_onnx ? "--stage onnx needs --onnx-model FILE" : "--onnx-model goes with --stage onnx");
        return exit_code::kUsage;
      }
      return eval_relations(rel, model);
    }
    if (*sgg) {
      sgg2d::InteriorCheck check = sgg2d::InteriorCheck::load(project_file(interiors_file));
      check.floor_tolerance = interior_floor_tolerance;
      return eval_sgg2d(o, model, check, rel.min_confidence);
    }
    if (*thr) return eval_throughput(tp);
    if (*sbench) return eval_segment_bench(scene, project_file("examples/models/tabletop_palette.yaml"), views, width, height, seg_rounds);
    if (*lat) return eval_latency(scene, project_file("examples/models/tabletop_palette.yaml"), model, views, width, height, lat_profiles);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
