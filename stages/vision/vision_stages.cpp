// The vision plugin: camera images from a folder (the real-data path into the detectors) and the
// annotation writer that draws boxes, track ids and relations onto the views as PNG files.
#include "frame.hpp"

#include <sgflow/messages.hpp>
#include <sgflow/plugin.hpp>
#include <sgflow/stage.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>

namespace sgflow::vision {

namespace fs = std::filesystem;

class ImagesStage : public Stage {
 public:
  static constexpr Output<msg::RgbdFrame> kFrames{"frames"};
  struct Settings {
    std::string folder;
    double hfov_deg = 60.0;
    double rate_hz = 10.0;
    std::int64_t repeat = 1;
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("folder", &Settings::folder, "folder of images (.jpg, .jpeg, .png, .bmp)");
    b.param("hfov_deg", &Settings::hfov_deg, "horizontal field of view for the intrinsics").range(1.0, 179.0);
    b.param("rate_hz", &Settings::rate_hz, "stamps advance by 1 / rate_hz per image (no waiting)").range(0.001, 1e6);
    b.param("repeat", &Settings::repeat, "pass over the folder this many times").at_least(1);
  }
  static Contract contract() {
    Contract c("Camera images from a folder, in file-name order, as RgbdFrame messages without depth (pinhole intrinsics from the image size "
               "and a horizontal field of view; camera pose the identity). The real-data path into detector.darknet and detector.onnx.");
    c.output(kFrames, "one frame per image: RGB8, no depth, stamp from the frame rate");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    const std::string& folder = s.folder;
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return Status::error(folder + ": not a folder");
    for (const auto& e : fs::directory_iterator(folder, ec)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
      if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp")) files_.push_back(e.path().string());
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty()) return Status::error(folder + ": no images (.jpg, .jpeg, .png, .bmp)");
    hfov_ = s.hfov_deg;
    period_ns_ = static_cast<std::uint64_t>(1e9 / s.rate_hz);
    repeat_ = s.repeat;
    return Status::ok();
  }
  Status process(Context& ctx) override {
    if (next_ >= files_.size() * static_cast<std::size_t>(repeat_)) return Status::stop();
    const std::string& file = files_[next_ % files_.size()];
    const cv::Mat bgr = cv::imread(file, cv::IMREAD_COLOR);
    if (bgr.empty()) return Status::error(file + ": cannot be decoded as an image");
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    msg::RgbdFrame f;
    f.stamp_ns = next_ * period_ns_;
    f.view = static_cast<std::uint32_t>(next_);
    f.views = static_cast<std::uint32_t>(files_.size());
    const double fx = 0.5 * rgb.cols / std::tan(0.5 * hfov_ * std::numbers::pi / 180.0);
    f.intrinsics = {static_cast<std::uint32_t>(rgb.cols), static_cast<std::uint32_t>(rgb.rows), fx, fx, 0.5 * (rgb.cols - 1), 0.5 * (rgb.rows - 1)};
    f.camera_in_base = to_pose(Eigen::Isometry3d::Identity(), "base", "camera_optical");
    f.rgb.assign(rgb.data, rgb.data + rgb.total() * 3);
    ++next_;
    ctx.emit(kFrames, std::move(f));
    return Status::ok();
  }

 private:
  std::vector<std::string> files_;
  double hfov_ = 60;
  std::uint64_t period_ns_ = 0;
  std::int64_t repeat_ = 1;
  std::size_t next_ = 0;
};

class AnnotateStage : public Stage {
 public:
  static constexpr Input<msg::RgbdFrame> kFrames{"frames"};
  static constexpr Input<msg::Tracks> kTracks{"tracks"};
  static constexpr Input<msg::Detections> kDetections{"detections"};
  static constexpr Input<msg::LocalSceneGraph> kGraph{"graph"};
  struct Settings {
    std::string out;
    std::string prefix = "view";
  };
  static void bind(ParamBinder<Settings>& b) {
    b.required("out", &Settings::out, "folder for the PNG files (created); relative paths are relative to the working directory");
    b.param("prefix", &Settings::prefix, "file names: PREFIX_STEP_VIEW.png");
  }
  static Contract contract() {
    Contract c("Draws what perception found onto each view and writes it as a PNG file: tracks (box, class#id) or detections (box, class, "
               "score), and the frame's relations listed beside the image. Connect frames and at least one of tracks or detections.");
    c.input(kFrames, "the views");
    c.optional_input(kTracks, "tracks of the same frame (drawn with their ids)");
    c.optional_input(kDetections, "detections of the same frame (drawn when no tracks are connected)");
    c.optional_input(kGraph, "the frame's local scene graph (relations listed beside the image)");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& p) override {
    const Settings s = read_params(p, &bind);
    out_ = s.out;
    prefix_ = s.prefix;
    std::error_code ec;
    fs::create_directories(out_, ec);
    if (ec) return Status::error(out_ + ": cannot create the folder: " + ec.message());
    return Status::ok();
  }
  Status process(Context& ctx) override {
    const auto frame = ctx.get(kFrames);
    const std::string problem = check_frame(*frame, false);
    if (!problem.empty()) {
      ctx.count("bad_frames");
      ctx.log_warn("frame " + std::to_string(ctx.sequence()) + ": " + problem + "; not drawn");
      return Status::ok();
    }
    const int w = static_cast<int>(frame->intrinsics.width), h = static_cast<int>(frame->intrinsics.height);
    const cv::Mat rgb(h, w, CV_8UC3, const_cast<std::uint8_t*>(frame->rgb.data()));
    const int panel = 260;
    cv::Mat canvas(h, w + panel, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::cvtColor(rgb, canvas(cv::Rect(0, 0, w, h)), cv::COLOR_RGB2BGR);
    auto colour_of = [](std::uint32_t id) {
      const double hue = std::fmod(id * 47.0, 180.0);
      cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, 220, 230)), bgr;
      cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
      const auto v = bgr.at<cv::Vec3b>(0, 0);
      return cv::Scalar(v[0], v[1], v[2]);
    };
    const double scale = std::max(0.35, w / 1400.0);
    auto label = [&](const msg::Box2& b, const std::string& text, const cv::Scalar& colour) {
      cv::rectangle(canvas, cv::Rect(static_cast<int>(b.x), static_cast<int>(b.y), static_cast<int>(b.width), static_cast<int>(b.height)), colour, 2);
      int base = 0;
      const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &base);
      const cv::Point org(static_cast<int>(b.x), std::max(ts.height + 2, static_cast<int>(b.y) - 3));
      cv::rectangle(canvas, cv::Rect(org.x, org.y - ts.height - 2, ts.width + 2, ts.height + base + 2), colour, cv::FILLED);
      cv::putText(canvas, text, org + cv::Point(1, 0), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    };
    int drawn = 0;
    if (const auto tracks = ctx.get(kTracks)) {
      for (const auto& t : tracks->tracks) {
        if (!t.visible) continue;
        label(t.box, t.class_name + "#" + std::to_string(t.id), colour_of(t.id));
        ++drawn;
      }
    } else if (const auto dets = ctx.get(kDetections)) {
      for (std::size_t k = 0; k < dets->detections.size(); ++k) {
        const auto& d = dets->detections[k];
        char text[128];
        std::snprintf(text, sizeof text, "%s %.2f", d.class_name.c_str(), d.score);
        label(d.box, text, colour_of(static_cast<std::uint32_t>(k + 1)));
        ++drawn;
      }
    }
    int y = 18;
    auto line = [&](const std::string& text, double s = 0.42) {
      if (y > h - 6) return;
      cv::putText(canvas, text, cv::Point(w + 8, y), cv::FONT_HERSHEY_SIMPLEX, s, cv::Scalar(30, 30, 30), 1, cv::LINE_AA);
      y += 17;
    };
    line("step " + std::to_string(frame->step) + "  view " + std::to_string(frame->view + 1) + "/" + std::to_string(std::max(1U, frame->views)), 0.5);
    if (const auto g = ctx.get(kGraph)) {
      for (const auto& t : g->triplets) line(t.subject + " " + t.relation + " " + t.object);
      if (g->triplets.empty()) line("(no relations)");
    }
    char name[64];
    std::snprintf(name, sizeof name, "_%02u_%03u.png", frame->step, frame->view);
    const std::string file = (fs::path(out_) / (prefix_ + name)).string();
    if (!cv::imwrite(file, canvas)) return Status::error(file + ": cannot write the PNG file");
    ctx.count("images_written");
    ctx.count("objects_drawn", drawn);
    return Status::ok();
  }

 private:
  std::string out_, prefix_;
};

}  // namespace sgflow::vision

SGFLOW_PLUGIN("sgflow_vision_stages", sgflow::stage_type<sgflow::vision::ImagesStage>("vision.images"),
              sgflow::stage_type<sgflow::vision::AnnotateStage>("vision.annotate"))
