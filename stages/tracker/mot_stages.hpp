// MOTChallenge files as stages: tracker.mot_detections (a sequence folder's public detections, and its
// images when present, as frames and detections) and tracker.mot_results (tracks written as a
// MOTChallenge result file). `sgflow track` runs tracker.mot_detections -> tracker.ocsort ->
// tracker.mot_results per sequence. Included by tracker_stage.cpp, which registers them.
//
// A sequence is one capture sweep: every frame has step 0, view = frame number - 1 and views = seqLength,
// so tracker.ocsort never starts afresh inside it and tracker.mot_results knows each frame's number.
#pragma once

#include "mot_files.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

namespace sgflow::tracker {

namespace fs = std::filesystem;

class MotDetectionsSource : public Stage {
 public:
  static constexpr Output<msg::RgbdFrame> kFrames{"frames"};
  static constexpr Output<msg::Detections> kDetections{"detections"};

  struct Settings {
    std::string sequence;
    double min_conf = std::numeric_limits<double>::lowest();
    bool images = true;
    std::string class_name = "object";
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("sequence", &Settings::sequence, "MOTChallenge sequence folder (seqinfo.ini, det/det.txt, optionally the images of imDir)");
    b.param("min_conf", &Settings::min_conf, "detections with a lower confidence (7th column) are left out (default: none)");
    b.param("images", &Settings::images, "read the frames' images from imDir when the folder has them (off: frames without pixels)");
    b.param("class_name", &Settings::class_name, "class given to every detection");
  }
  static Contract contract() {
    Contract c(
        "Public detections of a MOTChallenge sequence: reads seqinfo.ini (seqLength, imWidth, imHeight, frameRate, imDir, imExt) and "
        "det/det.txt (frame,-1,x,y,w,h,conf,...), and emits one frame and its detections for every frame 1..seqLength (frames "
        "without detections included), then ends. The frame carries the image (imDir/NNNNNN imExt, RGB8) when the folder has it; "
        "stamps follow frameRate; view is the frame number - 1. A missing or malformed file fails open() naming file:line.");
    c.output(kFrames, "per frame: size and stamp from seqinfo.ini, the image when present, identity camera pose");
    c.output(kDetections, "per frame: the detections of det.txt at or above min_conf, score = conf");
    declare_params(c, &bind);
    return c;
  }

  Status open(const Params& p) override {
    s_ = read_params(p, &bind);
    try {
      info_ = read_seqinfo(s_.sequence);
      dets_ = read_mot_detections((fs::path(s_.sequence) / "det" / "det.txt").string(), info_.length, s_.min_conf);
    } catch (const std::exception& e) {
      return Status::error(e.what());
    }
    std::error_code ec;
    image_dir_ = fs::path(s_.sequence) / info_.image_dir;
    with_images_ = s_.images && fs::is_directory(image_dir_, ec);
    next_ = 0;
    return Status::ok();
  }

  Status process(Context& ctx) override {
    if (next_ >= dets_.size()) return Status::stop();
    const std::size_t f = next_++;
    msg::RgbdFrame frame;
    frame.stamp_ns = static_cast<std::uint64_t>(static_cast<double>(f) * 1e9 / info_.frame_rate);
    frame.step = 0;
    frame.view = static_cast<std::uint32_t>(f);
    frame.views = static_cast<std::uint32_t>(dets_.size());
    frame.intrinsics.width = static_cast<std::uint32_t>(info_.width);
    frame.intrinsics.height = static_cast<std::uint32_t>(info_.height);
    frame.intrinsics.fx = frame.intrinsics.fy = info_.width;  // unknown: a 53-degree field of view
    frame.intrinsics.cx = info_.width / 2.0;
    frame.intrinsics.cy = info_.height / 2.0;
    frame.camera_in_base.parent = "base";
    frame.camera_in_base.child = "camera";
    frame.camera_in_base.orientation.w = 1;
    if (with_images_) {
      char name[32];
      std::snprintf(name, sizeof name, "%06zu", f + 1);
      const fs::path file = image_dir_ / (name + info_.image_ext);
      const cv::Mat bgr = cv::imread(file.string(), cv::IMREAD_COLOR);
      if (bgr.empty()) return Status::error(file.string() + ": cannot read the image of frame " + std::to_string(f + 1));
      if (bgr.cols != info_.width || bgr.rows != info_.height) {
        return Status::error(file.string() + ": " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " pixels, seqinfo.ini says " +
                             std::to_string(info_.width) + "x" + std::to_string(info_.height));
      }
      cv::Mat rgb;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      frame.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
      ctx.count("images");
    }
    msg::Detections out;
    out.stamp_ns = frame.stamp_ns;
    out.view = frame.view;
    for (const auto& d : dets_[f]) {
      msg::Detection m;
      m.box = d.box;
      m.score = d.conf;
      m.class_name = s_.class_name;
      out.detections.push_back(std::move(m));
    }
    ctx.count("detections", static_cast<std::int64_t>(out.detections.size()));
    ctx.emit(kFrames, std::move(frame));
    ctx.emit(kDetections, std::move(out));
    return next_ >= dets_.size() ? Status::stop() : Status::ok();
  }

 private:
  Settings s_;
  MotSequenceInfo info_;
  std::vector<std::vector<MotDetection>> dets_;
  fs::path image_dir_;
  bool with_images_ = false;
  std::size_t next_ = 0;
};

class MotResultsWriter : public Stage {
 public:
  static constexpr Input<msg::Tracks> kTracks{"tracks"};
  struct Settings {
    std::string path;
  };
  static void bind(ParamBinder<Settings>& b) { b.required("path", &Settings::path, "result file to write (parent folders are created)"); }
  static Contract contract() {
    Contract c(
        "Writes tracks as a MOTChallenge result file: one line frame,id,x,y,w,h,conf,-1,-1,-1 per visible track, the frame number "
        "being the message's view + 1 (as tracker.mot_detections numbers them).");
    c.input(kTracks, "tracks per frame");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    path_ = read_params(p, &bind).path;
    const auto parent = fs::path(path_).parent_path();
    std::error_code ec;
    if (!parent.empty()) fs::create_directories(parent, ec);
    file_.open(path_, std::ios::out | std::ios::trunc);
    if (!file_) return Status::error(path_ + ": cannot open for writing");
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const auto tracks = ctx.get(kTracks);
    const int frame = static_cast<int>(tracks->view) + 1;
    for (const auto& t : tracks->tracks) {
      if (!t.visible) continue;
      file_ << mot_result_line(frame, static_cast<long long>(t.id), t.box, t.score);
      ctx.count("rows");
    }
    if (!file_) return Status::error(path_ + ": write failed");
    return Status::ok();
  }
  void close() override { file_.close(); }

 private:
  std::string path_;
  std::ofstream file_;
};

}  // namespace sgflow::tracker
