// The vision plugin: camera images from a folder (the real-data path into the detectors) and the
// annotation writer that draws boxes, track ids and relations onto the views as PNG files.
#include "frame.hpp"
#include "rgbd.hpp"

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
#include <optional>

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

// What the RGB-D sources share: the frames planned at open (files, pose, stamp), loaded one per process.
class RgbdSourceBase : public Stage {
 public:
  static constexpr Output<msg::RgbdFrame> kFrames{"frames"};
  struct Intrinsics {
    double fx = 0, fy = 0, cx = -1, cy = -1;
  };

 protected:
  struct Planned {
    std::string colour, depth;  // paths; depth "" when the frame has none
    std::optional<Eigen::Isometry3d> pose;
    std::uint64_t stamp_ns = 0;
  };
  Status emit_next(Context& ctx) {
    if (next_ >= plan_.size()) return Status::stop();
    const Planned& p = plan_[next_];
    msg::RgbdFrame f;
    const std::string problem = rgbd::load_images(p.colour, p.depth, metres_per_unit_, f);
    if (!problem.empty()) return Status::error(problem);
    f.stamp_ns = p.stamp_ns;
    f.view = static_cast<std::uint32_t>(next_);
    f.views = static_cast<std::uint32_t>(plan_.size());
    const double w = f.intrinsics.width, h = f.intrinsics.height;
    f.intrinsics.fx = k_.fx;
    f.intrinsics.fy = k_.fy;
    f.intrinsics.cx = k_.cx < 0 ? 0.5 * (w - 1) : k_.cx;
    f.intrinsics.cy = k_.cy < 0 ? 0.5 * (h - 1) : k_.cy;
    f.camera_in_base = to_pose(p.pose.value_or(Eigen::Isometry3d::Identity()), "base", "camera_optical");
    if (p.depth.empty()) ctx.count("frames_without_depth");
    if (!p.pose) ctx.count("frames_without_pose");
    ++next_;
    ctx.emit(kFrames, std::move(f));
    return Status::ok();
  }

  std::vector<Planned> plan_;
  Intrinsics k_;
  double metres_per_unit_ = 1.0;
  std::size_t next_ = 0;
};

std::string exists_or(const fs::path& file, const std::string& where) {
  std::error_code ec;
  if (fs::is_regular_file(file, ec)) return {};
  return where + file.string() + ": no such file";
}

// The TUM RGB-D benchmark layout (https://cvg.cit.tum.de/data/datasets/rgbd-dataset/file_formats).
class TumRgbdStage : public RgbdSourceBase {
 public:
  struct Settings {
    std::string folder;
    double depth_factor = 5000.0;
    double max_dt = 0.02;
    Intrinsics k{517.3, 516.5, 318.6, 255.3};  // freiburg1 (TUM's camera calibration page)
    bool keep_missing_depth = true;
    bool keep_missing_pose = true;
    bool interpolate_pose = true;
  };
  static void bind_intrinsics(ParamBinder<Intrinsics>& b) {
    b.param("fx", &Intrinsics::fx, "focal length in x, pixels (default: TUM freiburg1)").at_least(1e-9);
    b.param("fy", &Intrinsics::fy, "focal length in y, pixels (default: TUM freiburg1)").at_least(1e-9);
    b.param("cx", &Intrinsics::cx, "principal point x, pixels (negative: the image centre)");
    b.param("cy", &Intrinsics::cy, "principal point y, pixels (negative: the image centre)");
  }
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("folder", &Settings::folder, "a TUM RGB-D sequence folder: rgb.txt, depth.txt, optional groundtruth.txt");
    b.param("depth_factor", &Settings::depth_factor, "depth PNG units per metre (TUM: 5000)").at_least(1e-9);
    b.param("max_dt", &Settings::max_dt, "largest |t_colour - t_depth| (and gap to a groundtruth sample) that associates, seconds").at_least(0.0);
    b.group(&Settings::k, &bind_intrinsics);
    b.choice("missing_depth", &Settings::keep_missing_depth, {{"keep", true}, {"skip", false}},
             "a colour frame with no depth frame within max_dt: keep (a frame without depth) or skip");
    b.choice("missing_pose", &Settings::keep_missing_pose, {{"keep", true}, {"skip", false}},
             "a frame with no groundtruth within max_dt: keep (identity camera pose) or skip; without groundtruth.txt every frame keeps the identity");
    b.param("interpolate_pose", &Settings::interpolate_pose, "interpolate the groundtruth between the samples around the colour stamp (false: nearest)");
  }
  static Contract contract() {
    Contract c("A TUM RGB-D benchmark sequence as RgbdFrame messages: each colour frame of rgb.txt with its associated 16-bit depth PNG of "
               "depth.txt (nearest stamps within max_dt, each depth frame used once) in metres, the camera pose from groundtruth.txt, "
               "pinhole intrinsics from the parameters and stamps from the colour timestamps.");
    c.output(kFrames, "one frame per colour image: RGB8, depth in metres (0: no measurement) or none, camera pose in the groundtruth's world frame");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& params) override {
    const Settings s = read_params(params, &bind);
    const fs::path folder(s.folder);
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return Status::error(s.folder + ": not a folder");
    std::vector<rgbd::Stamped> colour, depth;
    for (const auto& [name, list] : {std::pair<const char*, std::vector<rgbd::Stamped>*>{"rgb.txt", &colour}, {"depth.txt", &depth}}) {
      const fs::path file = folder / name;
      if (!fs::is_regular_file(file, ec)) return Status::error(file.string() + ": not found (a TUM RGB-D sequence has rgb.txt and depth.txt)");
      std::string problem = rgbd::read_list(file.string(), *list);
      for (const auto& e : *list) {
        if (!problem.empty()) break;
        const std::string where = file.string() + ":" + std::to_string(e.line) + ": ";
        if (e.t < 0) problem = where + "negative timestamp";
        else problem = exists_or(folder / e.file, where);
      }
      if (!problem.empty()) return Status::error(problem);
    }
    if (colour.empty()) return Status::error((folder / "rgb.txt").string() + ": lists no frames");
    std::vector<rgbd::PoseSample> truth;
    const fs::path gt = folder / "groundtruth.txt";
    const bool has_truth = fs::is_regular_file(gt, ec);
    if (has_truth) {
      const std::string problem = rgbd::read_poses(gt.string(), true, truth);
      if (!problem.empty()) return Status::error(problem);
      std::stable_sort(truth.begin(), truth.end(), [](const auto& a, const auto& b) { return a.t < b.t; });
    }
    const std::vector<int> match = rgbd::associate(colour, depth, s.max_dt);
    for (std::size_t i = 0; i < colour.size(); ++i) {
      Planned p;
      p.colour = (folder / colour[i].file).string();
      if (match[i] >= 0) p.depth = (folder / depth[static_cast<std::size_t>(match[i])].file).string();
      else if (!s.keep_missing_depth) continue;
      if (has_truth) {
        p.pose = rgbd::pose_at(truth, colour[i].t, s.max_dt, s.interpolate_pose);
        if (!p.pose && !s.keep_missing_pose) continue;
      } else {
        p.pose = Eigen::Isometry3d::Identity();
      }
      p.stamp_ns = static_cast<std::uint64_t>(std::llround(colour[i].t * 1e9));
      plan_.push_back(std::move(p));
    }
    if (plan_.empty()) return Status::error(s.folder + ": no frame left (every colour frame lacks depth or a pose within max_dt and is skipped)");
    k_ = s.k;
    metres_per_unit_ = 1.0 / s.depth_factor;
    return Status::ok();
  }
  Status process(Context& ctx) override { return emit_next(ctx); }
};

// A plain folder: colour and depth images matched by file stem, an optional poses file.
class RgbdFolderStage : public RgbdSourceBase {
 public:
  struct Settings {
    std::string folder;
    std::string color = "color";
    std::string depth = "depth";
    std::string poses;
    double depth_scale = 0.001;
    double rate_hz = 30.0;
    Intrinsics k;
    bool keep_missing_depth = true;
    bool keep_missing_pose = true;
  };
  static void bind_intrinsics(ParamBinder<Intrinsics>& b) {
    b.required("fx", &Intrinsics::fx, "focal length in x, pixels").at_least(1e-9);
    b.required("fy", &Intrinsics::fy, "focal length in y, pixels").at_least(1e-9);
    b.param("cx", &Intrinsics::cx, "principal point x, pixels (negative: the image centre)");
    b.param("cy", &Intrinsics::cy, "principal point y, pixels (negative: the image centre)");
  }
  static void bind(ParamBinder<Settings>& b) {
    b.required_input_path("folder", &Settings::folder, "the recording folder");
    b.param("color", &Settings::color, "sub-folder of the colour images (.png, .jpg, .jpeg)");
    b.param("depth", &Settings::depth, "sub-folder of the 16-bit depth PNGs, named as their colour image (stem.png)");
    b.input_path("poses", &Settings::poses, "poses file, lines 'stem tx ty tz qx qy qz qw' ('': every camera pose the identity)");
    b.param("depth_scale", &Settings::depth_scale, "metres per depth PNG unit (0.001: millimetres)").at_least(1e-12);
    b.param("rate_hz", &Settings::rate_hz, "stamps advance by 1 / rate_hz per frame, in file-name order").range(0.001, 1e6);
    b.group(&Settings::k, &bind_intrinsics);
    b.choice("missing_depth", &Settings::keep_missing_depth, {{"keep", true}, {"skip", false}},
             "a colour image with no depth image of its stem: keep (a frame without depth) or skip");
    b.choice("missing_pose", &Settings::keep_missing_pose, {{"keep", true}, {"skip", false}},
             "with a poses file, a colour image whose stem has no pose: keep (identity camera pose) or skip");
  }
  static Contract contract() {
    Contract c("A folder of colour images and 16-bit depth PNGs matched by file stem (color/000001.png + depth/000001.png) as RgbdFrame "
               "messages in file-name order, depth in metres (depth_scale), camera poses from an optional poses file, pinhole intrinsics "
               "from the parameters.");
    c.output(kFrames, "one frame per colour image: RGB8, depth in metres (0: no measurement) or none, camera pose from the poses file");
    declare_params(c, &bind);
    return c;
  }
  Status open(const Params& params) override {
    const Settings s = read_params(params, &bind);
    const fs::path colour_dir = fs::path(s.folder) / s.color, depth_dir = fs::path(s.folder) / s.depth;
    std::error_code ec;
    if (!fs::is_directory(colour_dir, ec)) return Status::error(colour_dir.string() + ": not a folder (the colour images)");
    const bool has_depth_dir = fs::is_directory(depth_dir, ec);
    std::map<std::string, fs::path> by_stem;
    for (const auto& e : fs::directory_iterator(colour_dir, ec)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
      if (!e.is_regular_file() || (ext != ".png" && ext != ".jpg" && ext != ".jpeg")) continue;
      const std::string stem = e.path().stem().string();
      const auto [it, fresh] = by_stem.emplace(stem, e.path());
      if (!fresh) {
        // std::minmax returns references: to named strings, not to temporaries that end with the statement.
        const std::string first = it->second.string(), second = e.path().string();
        const auto& [a, b] = std::minmax(first, second);
        return Status::error(a + " and " + b + ": two colour images with the stem '" + stem + "'");
      }
    }
    if (by_stem.empty()) return Status::error(colour_dir.string() + ": no colour images (.png, .jpg, .jpeg)");
    std::map<std::string, Eigen::Isometry3d> poses;
    if (!s.poses.empty()) {
      std::vector<rgbd::PoseSample> samples;
      std::string problem = rgbd::read_poses(s.poses, false, samples);
      for (const auto& p : samples) {
        if (!problem.empty()) break;
        const std::string where = s.poses + ":" + std::to_string(p.line) + ": ";
        if (by_stem.count(p.key) == 0) problem = where + "no colour image with the stem '" + p.key + "' in " + colour_dir.string();
        else if (!poses.emplace(p.key, p.pose).second) problem = where + "a second pose for the stem '" + p.key + "'";
      }
      if (!problem.empty()) return Status::error(problem);
    }
    const double period_ns = 1e9 / s.rate_hz;
    std::size_t index = 0;
    for (const auto& [stem, file] : by_stem) {
      Planned p;
      p.colour = file.string();
      const fs::path d = depth_dir / (stem + ".png");
      if (has_depth_dir && fs::is_regular_file(d, ec)) p.depth = d.string();
      else if (!s.keep_missing_depth) continue;
      if (!s.poses.empty()) {
        const auto it = poses.find(stem);
        if (it != poses.end()) p.pose = it->second;
        else if (!s.keep_missing_pose) continue;
      } else {
        p.pose = Eigen::Isometry3d::Identity();
      }
      p.stamp_ns = static_cast<std::uint64_t>(std::llround(static_cast<double>(index++) * period_ns));
      plan_.push_back(std::move(p));
    }
    if (plan_.empty()) return Status::error(colour_dir.string() + ": no frame left (every colour image lacks depth or a pose and is skipped)");
    k_ = s.k;
    metres_per_unit_ = s.depth_scale;
    return Status::ok();
  }
  Status process(Context& ctx) override { return emit_next(ctx); }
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
              sgflow::stage_type<sgflow::vision::AnnotateStage>("vision.annotate"),
              sgflow::stage_type<sgflow::vision::TumRgbdStage>("vision.tum_rgbd"),
              sgflow::stage_type<sgflow::vision::RgbdFolderStage>("vision.rgbd_folder"))
