// sgflow/messages.hpp: the small message types the engine and its core stages exchange.
// Domain types (frames, detections, scene graphs, plans) live under schemas/.
#pragma once

#include <sgflow/message.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace sgflow::msg {

/// An integer value (counters, indices, acknowledgements).
struct Int {
  std::int64_t value = 0;
};
/// A floating-point value.
struct Real {
  double value = 0.0;
};
/// A line of text.
struct Text {
  std::string text;
};
/// An opaque byte payload (benchmarks, raw buffers).
struct Blob {
  std::vector<std::uint8_t> bytes;
};

void write_json(const Int& m, std::string& out);
void write_json(const Real& m, std::string& out);
void write_json(const Text& m, std::string& out);
void write_json(const Blob& m, std::string& out);

}  // namespace sgflow::msg

SGFLOW_MESSAGE_TYPE(sgflow::msg::Int, "sgflow.msg.Int");
SGFLOW_MESSAGE_TYPE(sgflow::msg::Real, "sgflow.msg.Real");
SGFLOW_MESSAGE_TYPE(sgflow::msg::Text, "sgflow.msg.Text");
SGFLOW_MESSAGE_TYPE(sgflow::msg::Blob, "sgflow.msg.Blob");
