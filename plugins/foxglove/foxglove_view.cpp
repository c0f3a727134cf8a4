// The Foxglove view of a recording: the RGB image of an sgflow.msg.RgbdFrame as JPEG bytes (OpenCV),
// for the foxglove::CompressedImage channel the recorder writes beside the frame's own channel
// (engine/src/recorder.cpp serializes the CompressedImage; this library only encodes the image, so the
// engine itself links no OpenCV).
#include <sgflow/messages.hpp>
#include <sgflow/message.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <string>
#include <vector>

namespace {
thread_local std::string t_error;
}

extern "C" {

/// The message types this view shows, comma-separated.
__attribute__((visibility("default"))) const char* sgflow_foxglove_view_types() { return "sgflow.msg.RgbdFrame"; }

/// Encodes the image of `packet` (one of the types above) as JPEG of `quality` (1-100) into `jpeg` and
/// its frame of reference into `frame_id`. Returns nullptr, or why it could not (valid until the next
/// call on this thread).
__attribute__((visibility("default"))) const char* sgflow_foxglove_view_jpeg(const sgflow::Packet& packet, int quality,
                                                                              std::vector<unsigned char>& jpeg, std::string& frame_id) {
  if (packet.type == nullptr || packet.payload == nullptr || std::string_view(packet.type->name) != "sgflow.msg.RgbdFrame") {
    t_error = "not an sgflow.msg.RgbdFrame";
    return t_error.c_str();
  }
  const auto& frame = *static_cast<const sgflow::msg::RgbdFrame*>(packet.payload.get());
  const auto w = static_cast<std::size_t>(frame.intrinsics.width), h = static_cast<std::size_t>(frame.intrinsics.height);
  if (w == 0 || h == 0 || frame.rgb.size() != w * h * 3) {
    t_error = "the frame's rgb holds " + std::to_string(frame.rgb.size()) + " bytes, not width x height x 3 = " + std::to_string(w) +
              " x " + std::to_string(h) + " x 3";
    return t_error.c_str();
  }
  try {
    const cv::Mat rgb(static_cast<int>(h), static_cast<int>(w), CV_8UC3, const_cast<unsigned char*>(frame.rgb.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    if (!cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality})) {
      t_error = "OpenCV could not encode the image as JPEG";
      return t_error.c_str();
    }
  } catch (const cv::Exception& e) {
    t_error = std::string("OpenCV: ") + e.what();
    return t_error.c_str();
  }
  frame_id = frame.camera_in_base.child;
  return nullptr;
}
}
