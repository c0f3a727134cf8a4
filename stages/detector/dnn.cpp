#include "dnn.hpp"

#include "frame.hpp"

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <stdexcept>

namespace sgflow::detector {

std::vector<std::string> read_class_names(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read the class-name file");
  std::vector<std::string> names;
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    if (!line.empty()) names.push_back(line);
  }
  if (names.empty()) throw std::runtime_error(path + ": the class-name file lists no names");
  return names;
}

std::vector<int> non_max_suppression(const std::vector<msg::Box2>& boxes, const std::vector<double>& scores,
                                     const std::vector<int>& classes, double iou_threshold) {
  std::vector<int> order(boxes.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[static_cast<std::size_t>(a)] > scores[static_cast<std::size_t>(b)]; });
  std::vector<int> kept;
  for (const int i : order) {
    bool suppressed = false;
    for (const int k : kept) {
      if (classes[static_cast<std::size_t>(k)] == classes[static_cast<std::size_t>(i)] &&
          vision::iou(boxes[static_cast<std::size_t>(k)], boxes[static_cast<std::size_t>(i)]) > iou_threshold) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(i);
  }
  return kept;
}

namespace {

void need_file(const std::string& path, const char* what) {
  if (path.empty()) throw std::runtime_error(std::string("no ") + what + " file given");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw std::runtime_error(path + ": " + what + " file not found");
}

// [net] width= / height= of a Darknet cfg.
std::pair<int, int> cfg_input_size(const std::string& cfg) {
  std::ifstream in(cfg);
  std::string line;
  int w = 0, h = 0;
  bool in_net = false;
  while (std::getline(in, line)) {
    line.erase(std::remove_if(line.begin(), line.end(), [](char c) { return c == ' ' || c == '\t' || c == '\r'; }), line.end());
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      if (in_net) break;
      in_net = line == "[net]" || line == "[network]";
      continue;
    }
    if (!in_net) continue;
    if (line.rfind("width=", 0) == 0) w = std::atoi(line.c_str() + 6);
    if (line.rfind("height=", 0) == 0) h = std::atoi(line.c_str() + 7);
  }
  return {w, h};
}

}  // namespace

struct DnnDetector::Impl {
  DnnOptions options;
  cv::dnn::Net net;
  std::vector<std::string> names;
  std::vector<std::string> outputs;
  int model_classes = 0;

  // The network's raw outputs for an RGB image: rows of (cx, cy, w, h, [objectness,] scores...).
  std::vector<cv::Mat> forward(const cv::Mat& rgb, double& scale, double& pad_x, double& pad_y) {
    cv::Mat blob;
    const int iw = options.input_width, ih = options.input_height;
    if (options.format == DnnFormat::kDarknet) {
      // Darknet resizes without keeping the aspect ratio; outputs are relative to the image.
      cv::dnn::blobFromImage(rgb, blob, 1.0 / 255.0, cv::Size(iw, ih), cv::Scalar(), false, false);
      scale = 1.0;
      pad_x = pad_y = 0;
    } else {
      scale = std::min(static_cast<double>(iw) / rgb.cols, static_cast<double>(ih) / rgb.rows);
      const int rw = std::max(1, static_cast<int>(std::round(rgb.cols * scale))), rh = std::max(1, static_cast<int>(std::round(rgb.rows * scale)));
      cv::Mat resized, boxed(ih, iw, CV_8UC3, cv::Scalar(114, 114, 114));
      cv::resize(rgb, resized, cv::Size(rw, rh), 0, 0, cv::INTER_LINEAR);
      pad_x = (iw - rw) / 2;
      pad_y = (ih - rh) / 2;
      resized.copyTo(boxed(cv::Rect(static_cast<int>(pad_x), static_cast<int>(pad_y), rw, rh)));
      cv::dnn::blobFromImage(boxed, blob, 1.0 / 255.0, cv::Size(), cv::Scalar(), false, false);
    }
    net.setInput(blob);
    std::vector<cv::Mat> out;
    net.forward(out, outputs);
    return out;
  }

  // YOLOv8 output as rows (anchors x (4 + classes)).
  cv::Mat v8_rows(const cv::Mat& out) const {
    if (out.dims != 3 || out.size[0] != 1) {
      throw std::runtime_error(options.model + ": expected one output of shape [1, 4 + classes, anchors], got " + std::to_string(out.dims) + " dimensions");
    }
    const int a = out.size[1], b = out.size[2];
    const cv::Mat m(a, b, CV_32F, const_cast<void*>(static_cast<const void*>(out.ptr<float>())));
    if (a == 4 + model_classes) return m.t();
    return m.clone();
  }
};

DnnDetector::DnnDetector(DnnOptions options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.options = std::move(options);
  DnnOptions& o = m.options;
  need_file(o.model, o.format == DnnFormat::kDarknet ? "Darknet cfg" : "ONNX model");
  if (o.format == DnnFormat::kDarknet) need_file(o.weights, "Darknet weights");
  m.names = read_class_names(o.classes_file);
  try {
    m.net = o.format == DnnFormat::kDarknet ? cv::dnn::readNetFromDarknet(o.model, o.weights) : cv::dnn::readNetFromONNX(o.model);
  } catch (const cv::Exception& e) {
    throw std::runtime_error((o.format == DnnFormat::kDarknet ? o.model + " / " + o.weights : o.model) + ": OpenCV DNN cannot load it: " + e.msg);
  }
  if (m.net.empty()) throw std::runtime_error(o.model + ": OpenCV DNN loaded an empty network");
  m.net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  m.net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  cv::setNumThreads(o.threads);
  if (o.format == DnnFormat::kDarknet && (o.input_width <= 0 || o.input_height <= 0)) {
    const auto [w, h] = cfg_input_size(o.model);
    o.input_width = w;
    o.input_height = h;
  }
  if (o.input_width <= 0 || o.input_height <= 0) {
    if (o.format == DnnFormat::kDarknet) throw std::runtime_error(o.model + ": the cfg names no [net] width/height; set input_width and input_height");
    o.input_width = o.input_height = 640;
  }
  m.outputs = m.net.getUnconnectedOutLayersNames();
  // Dry run: the outputs must match the class file.
  double s = 1, px = 0, py = 0;
  std::vector<cv::Mat> outs;
  try {
    outs = m.forward(cv::Mat(o.input_height, o.input_width, CV_8UC3, cv::Scalar(0, 0, 0)), s, px, py);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(o.model + ": inference at " + std::to_string(o.input_width) + "x" + std::to_string(o.input_height) + " fails: " + e.msg);
  }
  if (outs.empty()) throw std::runtime_error(o.model + ": the network has no outputs");
  if (o.format == DnnFormat::kDarknet) {
    for (const cv::Mat& out : outs) {
      if (out.dims != 2 || out.cols < 6) throw std::runtime_error(o.model + ": an output is not a YOLO region output (rows of 5 + classes)");
      m.model_classes = out.cols - 5;
    }
  } else {
    if (outs.size() != 1 || outs[0].dims != 3) throw std::runtime_error(o.model + ": expected one output of shape [1, 4 + classes, anchors]");
    const int a = outs[0].size[1], b = outs[0].size[2];
    // The smaller dimension holds 4 + classes (anchors outnumber classes in every YOLOv8 export).
    m.model_classes = std::min(a, b) - 4;
    if (m.model_classes < 1) throw std::runtime_error(o.model + ": the output holds no class scores");
  }
  if (m.model_classes != static_cast<int>(m.names.size())) {
    throw std::runtime_error(o.classes_file + ": lists " + std::to_string(m.names.size()) + " class names but " + o.model + " outputs " +
                             std::to_string(m.model_classes) + " classes");
  }
  for (const auto& k : o.keep) {
    if (std::find(m.names.begin(), m.names.end(), k) == m.names.end()) {
      throw std::runtime_error("keep: '" + k + "' is not a class of " + o.classes_file);
    }
  }
}

DnnDetector::~DnnDetector() = default;

const std::vector<std::string>& DnnDetector::class_names() const { return impl_->names; }
int DnnDetector::model_classes() const { return impl_->model_classes; }
int DnnDetector::input_width() const { return impl_->options.input_width; }
int DnnDetector::input_height() const { return impl_->options.input_height; }

std::vector<msg::Detection> DnnDetector::detect(const msg::RgbdFrame& f) {
  Impl& m = *impl_;
  const int w = static_cast<int>(f.intrinsics.width), h = static_cast<int>(f.intrinsics.height);
  const cv::Mat rgb(h, w, CV_8UC3, const_cast<std::uint8_t*>(f.rgb.data()));
  double scale = 1, pad_x = 0, pad_y = 0;
  std::vector<cv::Mat> outs;
  try {
    outs = m.forward(rgb, scale, pad_x, pad_y);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(m.options.model + ": inference fails: " + e.msg);
  }
  std::vector<msg::Box2> boxes;
  std::vector<double> scores;
  std::vector<int> classes;
  auto consider = [&](double cx, double cy, double bw, double bh, const float* class_scores) {
    int best = 0;
    for (int c = 1; c < m.model_classes; ++c) {
      if (class_scores[c] > class_scores[best]) best = c;
    }
    const double score = class_scores[best];
    if (!(score >= m.options.score_threshold)) return;
    if (!m.options.keep.empty() &&
        std::find(m.options.keep.begin(), m.options.keep.end(), m.names[static_cast<std::size_t>(best)]) == m.options.keep.end()) {
      return;
    }
    double x0 = std::clamp(cx - bw / 2, 0.0, static_cast<double>(w)), y0 = std::clamp(cy - bh / 2, 0.0, static_cast<double>(h));
    double x1 = std::clamp(cx + bw / 2, 0.0, static_cast<double>(w)), y1 = std::clamp(cy + bh / 2, 0.0, static_cast<double>(h));
    if (x1 - x0 < 1 || y1 - y0 < 1) return;
    boxes.push_back({x0, y0, x1 - x0, y1 - y0});
    scores.push_back(score);
    classes.push_back(best);
  };
  if (m.options.format == DnnFormat::kDarknet) {
    for (const cv::Mat& out : outs) {
      for (int r = 0; r < out.rows; ++r) {
        const float* row = out.ptr<float>(r);
        consider(row[0] * w, row[1] * h, row[2] * w, row[3] * h, row + 5);
      }
    }
  } else {
    const cv::Mat rows = m.v8_rows(outs[0]);
    for (int r = 0; r < rows.rows; ++r) {
      const float* row = rows.ptr<float>(r);
      consider((row[0] - pad_x) / scale, (row[1] - pad_y) / scale, row[2] / scale, row[3] / scale, row + 4);
    }
  }
  const std::vector<int> kept = non_max_suppression(boxes, scores, classes, m.options.nms_threshold);
  const bool has_depth = f.depth.size() == static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  const vision::CameraModel cam = vision::CameraModel::of(f);
  std::vector<msg::Detection> dets;
  for (const int i : kept) {
    msg::Detection d;
    d.box = boxes[static_cast<std::size_t>(i)];
    d.class_name = m.names[static_cast<std::size_t>(classes[static_cast<std::size_t>(i)])];
    d.score = scores[static_cast<std::size_t>(i)];
    if (has_depth) {
      // Median valid depth of the box's central half.
      std::vector<float> ds;
      const int u0 = static_cast<int>(d.box.x + d.box.width / 4), u1 = static_cast<int>(d.box.x + 3 * d.box.width / 4);
      const int v0 = static_cast<int>(d.box.y + d.box.height / 4), v1 = static_cast<int>(d.box.y + 3 * d.box.height / 4);
      for (int v = std::max(0, v0); v <= std::min(h - 1, v1); ++v) {
        for (int u = std::max(0, u0); u <= std::min(w - 1, u1); ++u) {
          const float z = f.depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u)];
          if (std::isfinite(z) && z > 0) ds.push_back(z);
        }
      }
      if (!ds.empty()) {
        std::nth_element(ds.begin(), ds.begin() + static_cast<long>(ds.size() / 2), ds.end());
        d.depth = ds[ds.size() / 2];
        const Eigen::Vector3d p = cam.backproject(d.box.x + d.box.width / 2, d.box.y + d.box.height / 2, d.depth);
        d.position_in_base = vision::to_msg(p);
        d.extent_min = d.extent_max = d.position_in_base;
        d.has_position = true;
      }
    }
    dets.push_back(std::move(d));
  }
  return dets;
}

}  // namespace sgflow::detector
