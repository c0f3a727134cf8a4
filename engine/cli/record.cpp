// `sgflow record info FILE` and `sgflow record cat FILE --channel TOPIC`: reading recordings back.
#include "record.hpp"

#include "json_arrays.hpp"
#include "mcap.hpp"
#include "recorder.hpp"

#include <sgflow/exit_codes.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <optional>
#include <string>

namespace sgflow::detail {
const TypeInfo* find_message_type(std::string_view name);  // generated: msg_types.cpp
}

namespace sgflow::cli {

namespace {

using detail::McapChannelInfo;
using detail::McapSchemaInfo;

std::string seconds(std::uint64_t ns) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", static_cast<double>(ns) * 1e-9);
  return b;
}

std::string type_of(const McapChannelInfo& ch) {
  if (detail::is_view_channel(ch)) return ch.metadata.at("sgflow.view");
  const auto it = ch.metadata.find("sgflow.type");
  return it == ch.metadata.end() ? std::string("?") : it->second;
}

// Arrays longer than 32 elements become {"array_length": N, "first": [8 elements]}.
void summarise(nlohmann::ordered_json& j) {
  if (j.is_array()) {
    if (j.size() > 32) {
      nlohmann::ordered_json first = nlohmann::ordered_json::array();
      for (std::size_t i = 0; i < 8; ++i) first.push_back(j[i]);
      for (auto& e : first) summarise(e);
      j = nlohmann::ordered_json{{"array_length", j.size()}, {"first", std::move(first)}};
      return;
    }
    for (auto& e : j) summarise(e);
  } else if (j.is_object()) {
    for (auto& [k, v] : j.items()) summarise(v);
  }
}

}  // namespace

int record_info(const std::string& path) {
  detail::McapScan scan;
  try {
    scan = detail::scan_mcap(
        path,
        [](const McapChannelInfo& ch, const McapSchemaInfo* schema) {
          if (!detail::is_view_channel(ch)) detail::check_recorded_channel(ch, schema);
        },
        [](const detail::McapMessageView&) { return true; });
  } catch (const detail::McapError& e) {
    std::fprintf(stderr, "sgflow: error: %s\n", e.what());
    return exit_code::kFailed;
  }
  std::string compression;
  for (const auto& [name, n] : scan.compressions) compression += (compression.empty() ? "" : ", ") + (name.empty() ? std::string("none") : name) + " " + std::to_string(n);
  std::printf("file: %s (%llu bytes), written by %s%s\n", path.c_str(), static_cast<unsigned long long>(scan.file_bytes),
              scan.library.empty() ? "?" : scan.library.c_str(), scan.profile.empty() ? "" : (", profile " + scan.profile).c_str());
  const double ratio = scan.compressed_bytes > 0 ? static_cast<double>(scan.uncompressed_bytes) / static_cast<double>(scan.compressed_bytes) : 1.0;
  std::printf("chunks: %llu (%s), %llu bytes of records in %llu bytes: compression ratio %.2f\n", static_cast<unsigned long long>(scan.chunks),
              compression.empty() ? "none" : compression.c_str(), static_cast<unsigned long long>(scan.uncompressed_bytes),
              static_cast<unsigned long long>(scan.compressed_bytes), ratio);
  if (!scan.summary) {
    std::printf("summary missing: file was not closed (read %llu complete chunks; %s)\n", static_cast<unsigned long long>(scan.chunks),
                scan.incomplete.c_str());
  }
  std::uint64_t messages = 0;
  std::printf("%-4s  %-32s  %-28s  %10s  %14s  %14s  %12s\n", "id", "topic", "type", "messages", "start (s)", "end (s)", "bytes");
  for (const auto& [id, ch] : scan.channels) {
    messages += ch.messages;
    std::printf("%-4u  %-32s  %-28s  %10llu  %14s  %14s  %12llu\n", static_cast<unsigned>(id), ch.topic.c_str(), type_of(ch).c_str(),
                static_cast<unsigned long long>(ch.messages), seconds(ch.start_time).c_str(), seconds(ch.end_time).c_str(),
                static_cast<unsigned long long>(ch.bytes));
  }
  std::printf("%llu messages on %zu channels\n", static_cast<unsigned long long>(messages), scan.channels.size());
  if (scan.statistics && scan.statistics_messages != messages) {
    std::fprintf(stderr, "sgflow: error: %s: the statistics say %llu messages, the chunks hold %llu\n", path.c_str(),
                 static_cast<unsigned long long>(scan.statistics_messages), static_cast<unsigned long long>(messages));
    return exit_code::kFailed;
  }
  return exit_code::kOk;
}

int record_cat(const std::string& path, const std::string& channel, long long limit, bool full) {
  long long printed = 0;
  bool found = false, limited = false;
  std::string topics;
  try {
    const auto scan = detail::scan_mcap(
        path,
        [&](const McapChannelInfo& ch, const McapSchemaInfo* schema) {
          topics += (topics.empty() ? "" : ", ") + ch.topic;
          if (ch.topic != channel) return;
          if (!detail::is_view_channel(ch)) detail::check_recorded_channel(ch, schema);
          found = true;
        },
        [&](const detail::McapMessageView& m) {
          if (m.channel->topic != channel) return true;
          if (limit >= 0 && printed >= limit) {
            limited = true;
            return false;
          }
          if (detail::is_view_channel(*m.channel)) {  // a foxglove::CompressedImage of the viewer
            const detail::CompressedImage image = detail::decode_compressed_image(m);
            nlohmann::ordered_json data = full ? nlohmann::ordered_json(image.data) : nlohmann::ordered_json{{"size", image.data.size()}};
            nlohmann::ordered_json line{{"log_time", m.log_time},
                                        {"sequence", m.sequence},
                                        {"message", {{"timestamp", {{"sec", image.sec}, {"nsec", image.nsec}}},
                                                     {"frame_id", image.frame_id},
                                                     {"data", std::move(data)},
                                                     {"format", image.format}}}};
            std::printf("%s\n", line.dump().c_str());
            ++printed;
            return true;
          }
          const TypeInfo* type = detail::find_message_type(type_of(*m.channel));
          if (type == nullptr) throw detail::McapError("channel '" + channel + "': type " + type_of(*m.channel) + " is unknown to this build");
          const auto r = detail::decode_recorded(m, *type);
          std::optional<detail::JsonFullArrays> every_element;
          if (full) every_element.emplace();
          nlohmann::ordered_json message = nlohmann::ordered_json::parse(r.packet.to_json(), nullptr, false);
          if (!full) summarise(message);
          const Header& h = r.packet.header;
          nlohmann::ordered_json line{{"log_time", m.log_time},
                              {"sequence", h.sequence},
                              {"header", {{"sequence", h.sequence}, {"stamp_ns", h.stamp_ns}, {"episode", h.episode}, {"origin", h.origin},
                                          {"edge_sequence", r.edge_sequence}}},
                              {"message", std::move(message)}};
          std::printf("%s\n", line.dump().c_str());
          ++printed;
          return true;
        });
    if (!found) {
      std::fprintf(stderr, "sgflow: error: %s: no channel '%s' (its channels: %s)\n", path.c_str(), channel.c_str(),
                   topics.empty() ? "none" : topics.c_str());
      return exit_code::kFailed;
    }
    if (!scan.summary && !limited) std::fprintf(stderr, "sgflow: summary missing: file was not closed (read %llu complete chunks)\n",
                                    static_cast<unsigned long long>(scan.chunks));
  } catch (const detail::McapError& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "sgflow: error: %s\n", e.what());
    return exit_code::kFailed;
  }
  return exit_code::kOk;
}

}  // namespace sgflow::cli
