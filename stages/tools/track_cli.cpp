// sgflow track: tracker.ocsort on a benchmark's public detections. Per MOTChallenge sequence folder
// (seqinfo.ini, det/det.txt, the images of imDir when present) it runs the graph
//   tracker.mot_detections -> tracker.ocsort -> tracker.mot_results
// through the engine and writes OUT/<seq>.txt (frame,id,x,y,w,h,conf,-1,-1,-1), which
// `sgflow eval mot --gt DIR --results OUT` scores.
#include "mot_files.hpp"

#include <sgflow/engine.hpp>
#include <sgflow/exit_codes.hpp>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

using namespace sgflow;
namespace fs = std::filesystem;

namespace {

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (const char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string number(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

// The tracker's parameters: sgflow track's defaults (no appearance cue, no camera motion: public
// detections come without camera poses), then the user's --param k=v.
std::map<std::string, std::string> tracker_params(const std::vector<std::string>& given) {
  std::map<std::string, std::string> p{{"appearance_weight", "0"}, {"camera_motion", "false"}, {"min_hits", "3"}, {"class_gated", "false"}};
  for (const auto& kv : given) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw std::runtime_error("--param " + kv + ": expected NAME=VALUE (a tracker.ocsort parameter)");
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (!std::all_of(k.begin(), k.end(), [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; })) {
      throw std::runtime_error("--param " + kv + ": '" + k + "' is not a parameter name");
    }
    if (v.empty() || v.find_first_of("{}[],:#'\"\n\r&*!|>%@`") != std::string::npos) {
      throw std::runtime_error("--param " + kv + ": the value must be a plain number, true/false or word");
    }
    p[k] = v;
  }
  return p;
}

std::string track_graph(const fs::path& seq, const fs::path& result, double min_conf, bool images, const std::map<std::string, std::string>& params) {
  std::string tp;
  for (const auto& [k, v] : params) tp += (tp.empty() ? "" : ", ") + k + ": " + v;
  const std::string conf = min_conf > std::numeric_limits<double>::lowest() ? ", min_conf: " + number(min_conf) : std::string();
  return "name: track\nstages:\n"
         "  source: {type: tracker.mot_detections, params: {sequence: " + quoted(fs::absolute(seq).string()) + conf +
         ", images: " + (images ? "true" : "false") + "}}\n"
         "  track: {type: tracker.ocsort, params: {" + tp + ", reset_each_sweep: true}, inputs: {frames: source.frames, detections: source.detections}}\n"
         "  write: {type: tracker.mot_results, params: {path: " + quoted(fs::absolute(result).string()) + "}, inputs: {tracks: track.tracks}}\n";
}

// The sequence folders under `dir` (those with a seqinfo.ini or a det folder), or `dir` itself when it
// is one.
std::vector<fs::path> sequences(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(dir + ": not a folder");
  auto is_sequence = [&](const fs::path& p) { return fs::is_regular_file(p / "seqinfo.ini", ec) || fs::is_directory(p / "det", ec); };
  if (is_sequence(dir)) return {fs::path(dir)};
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_directory(ec) && is_sequence(e.path())) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) throw std::runtime_error(dir + ": no MOTChallenge sequence (expected SEQ/seqinfo.ini and SEQ/det/det.txt)");
  return out;
}

int track(const std::string& det_dir, const std::string& out_dir, double min_conf, bool images, const std::vector<std::string>& given, bool quiet) {
  const auto params = tracker_params(given);
  const auto seqs = sequences(det_dir);
  // Every sequence is read once before anything runs, so that bad input stops the command before it
  // writes a file, with the reader's file:line.
  std::vector<tracker::MotSequenceInfo> infos;
  std::vector<std::size_t> counts;
  for (const auto& seq : seqs) {
    infos.push_back(tracker::read_seqinfo(seq.string()));
    std::size_t n = 0;
    for (const auto& f : tracker::read_mot_detections((seq / "det" / "det.txt").string(), infos.back().length, min_conf)) n += f.size();
    counts.push_back(n);
  }
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (!fs::is_directory(out_dir, ec)) throw std::runtime_error(out_dir + ": cannot create the output folder");
  auto registry = PluginRegistry::with_defaults();
  RunOptions run;
  run.quiet = true;
  run.threads = 2;
  if (!quiet) std::printf("tracker.ocsort on public detections of %zu sequences (min conf %s) -> %s\n", seqs.size(),
                          min_conf > std::numeric_limits<double>::lowest() ? number(min_conf).c_str() : "none", out_dir.c_str());
  for (std::size_t q = 0; q < seqs.size(); ++q) {
    const std::string name = seqs[q].filename().string();
    const fs::path result = fs::path(out_dir) / (name + ".txt");
    const RunResult r = Pipeline::from_string(track_graph(seqs[q], result, min_conf, images, params), "<sgflow track " + name + ">", registry)->run(run);
    if (r.outcome != RunResult::Outcome::kCompleted) throw std::runtime_error(name + ": the tracking graph failed: " + r.error);
    std::ifstream in(result);
    std::size_t rows = 0;
    std::string line;
    while (std::getline(in, line)) rows += line.empty() ? 0 : 1;
    if (!quiet) std::printf("  %-24s %7d frames %9zu detections %9zu result rows  %s\n", name.c_str(), infos[q].length, counts[q], rows, result.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sgflow track: tracker.ocsort on a benchmark's public detections. For every MOTChallenge sequence folder under --det "
               "(seqinfo.ini, det/det.txt, the images of imDir when present) it runs tracker.mot_detections -> tracker.ocsort -> "
               "tracker.mot_results as a graph and writes OUT/SEQ.txt (frame,id,x,y,w,h,conf,-1,-1,-1); score it with "
               "`sgflow eval mot --gt DIR --results OUT`."};
  app.name("sgflow track");
  std::string det, out;
  double min_conf = std::numeric_limits<double>::lowest();
  std::vector<std::string> params;
  bool no_images = false, quiet = false;
  app.add_option("--det", det, "A folder of MOTChallenge sequences (SEQ/seqinfo.ini, SEQ/det/det.txt), or one sequence folder")->required();
  app.add_option("--out", out, "Folder for the result files (SEQ.txt), created when absent")->required();
  app.add_option("--min-conf", min_conf, "Leave out detections whose confidence (det.txt's 7th column) is below this (default: keep all)");
  app.add_option("--param", params,
                 "A tracker.ocsort parameter NAME=VALUE (repeatable; sgflow track's defaults: appearance_weight=0 camera_motion=false "
                 "min_hits=3 class_gated=false)");
  app.add_flag("--no-images", no_images, "Do not read the sequences' images even when present (faster; the appearance cue needs them)");
  app.add_flag("--quiet,-q", quiet, "Print nothing but errors");
  state_exit_codes(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return usage_exit(app, e);
  }
  try {
    return track(det, out, min_conf, !no_images, params, quiet);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow track: %s\n", e.what());
    return 1;
  }
}
