// detector.darknet and detector.onnx: CNN detectors through OpenCV DNN. Darknet YOLO networks (region
// outputs: rows of centre x, centre y, width, height relative to the image, objectness, class scores)
// and YOLOv8-style ONNX exports (one output [1, 4 + classes, anchors]: centre and size in input pixels,
// class scores; letterboxed input), with per-class non-maximum suppression. OpenCV stays in dnn.cpp.
#pragma once

#include <sgflow/msg/perception.hpp>

#include <memory>
#include <string>
#include <vector>

namespace sgflow::detector {

enum class DnnFormat { kDarknet, kOnnx };

struct DnnOptions {
  DnnFormat format = DnnFormat::kDarknet;
  std::string model;         // .cfg (Darknet) or .onnx
  std::string weights;       // Darknet only
  std::string classes_file;  // one name per line
  int input_width = 0;       // 0: from the Darknet cfg (ONNX: 640)
  int input_height = 0;
  double score_threshold = 0.25;
  double nms_threshold = 0.45;
  std::vector<std::string> keep;  // report only these classes (empty: all)
  int threads = 1;
};

/// Reads a class-name file: one name per line, blank lines and trailing spaces ignored.
std::vector<std::string> read_class_names(const std::string& path);

/// Greedy per-class non-maximum suppression over boxes (x, y, w, h); returns the kept indices, highest
/// score first.
std::vector<int> non_max_suppression(const std::vector<msg::Box2>& boxes, const std::vector<double>& scores,
                                     const std::vector<int>& classes, double iou_threshold);

class DnnDetector {
 public:
  /// Loads the network and runs it once on a blank input to check that its outputs match the class
  /// file. Throws std::runtime_error naming the file when a file is missing, unreadable or mismatched.
  explicit DnnDetector(DnnOptions options);
  ~DnnDetector();
  DnnDetector(const DnnDetector&) = delete;
  DnnDetector& operator=(const DnnDetector&) = delete;

  /// Detections in frame pixels; with a depth image, positions from the median depth of the box centre.
  std::vector<msg::Detection> detect(const msg::RgbdFrame& frame);
  [[nodiscard]] const std::vector<std::string>& class_names() const;
  [[nodiscard]] int model_classes() const;
  [[nodiscard]] int input_width() const;
  [[nodiscard]] int input_height() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace sgflow::detector
