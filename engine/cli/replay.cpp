// `sgflow replay --check FILE G`: replays FILE into the cut of G (as `run G --replay FILE --from ...`),
// records what the kept stages emit, and compares it with what FILE recorded on those edges.
#include "record.hpp"

#include "mcap.hpp"
#include "recorder.hpp"
#include "replay.hpp"
#include "graph_model.hpp"
#include "json_arrays.hpp"

#include <sgflow/exit_codes.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <unistd.h>

namespace sgflow::detail {
const TypeInfo* find_message_type(std::string_view name);  // generated: msg_types.cpp
}

namespace sgflow::cli {

namespace {

constexpr std::size_t kEnvelopeBytes = 4 + 40;  // encapsulation, then the envelope (recorder.cpp)

struct Channel {
  std::string type;
  std::vector<std::string> data;  // every message, in file order
  std::vector<std::uint64_t> log_times;
};
using Channels = std::map<std::string, Channel>;  // by topic

Channels read_channels(const std::string& path, std::vector<std::string>* order) {
  Channels out;
  const auto scan = detail::scan_mcap(
      path,
      [&](const detail::McapChannelInfo& ch, const detail::McapSchemaInfo* schema) {
        if (detail::is_view_channel(ch)) return;  // a viewer's channel (foxglove images): not an edge
        detail::check_recorded_channel(ch, schema);
        out[ch.topic].type = ch.metadata.at("sgflow.type");
        if (order != nullptr) order->push_back(ch.topic);
      },
      [&](const detail::McapMessageView& m) {
        if (detail::is_view_channel(*m.channel)) return true;
        Channel& c = out[m.channel->topic];
        c.data.emplace_back(m.data);
        c.log_times.push_back(m.log_time);
        return true;
      });
  if (!scan.summary) throw detail::McapError(path + ": the recording is truncated (" + scan.incomplete + ")");
  return out;
}

std::string shorten(const nlohmann::json& v) {
  std::string s = v.dump();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

// The first place where a and b differ, as a path (objects[2].pose.x); false when they are equal.
bool json_difference(const nlohmann::json& a, const nlohmann::json& b, const std::string& path, std::string& where, std::string& left,
                     std::string& right) {
  if (a.type() != b.type() && !(a.is_number() && b.is_number())) {
    where = path.empty() ? "(message)" : path;
    left = shorten(a);
    right = shorten(b);
    return true;
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      const std::string sub = path.empty() ? it.key() : path + "." + it.key();
      if (!b.contains(it.key())) {
        where = sub;
        left = shorten(it.value());
        right = "(absent)";
        return true;
      }
      if (json_difference(it.value(), b.at(it.key()), sub, where, left, right)) return true;
    }
    for (auto it = b.begin(); it != b.end(); ++it) {
      if (!a.contains(it.key())) {
        where = path.empty() ? it.key() : path + "." + it.key();
        left = "(absent)";
        right = shorten(it.value());
        return true;
      }
    }
    return false;
  }
  if (a.is_array()) {
    for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
      if (json_difference(a[i], b[i], path + "[" + std::to_string(i) + "]", where, left, right)) return true;
    }
    if (a.size() != b.size()) {
      where = path + " (length)";
      left = std::to_string(a.size());
      right = std::to_string(b.size());
      return true;
    }
    return false;
  }
  if (a != b) {
    where = path.empty() ? "(message)" : path;
    left = shorten(a);
    right = shorten(b);
    return true;
  }
  return false;
}

struct Decoded {
  detail::RecordedMessage message;
};

Decoded decode(const std::string& topic, const std::string& bytes, std::uint64_t log_time, const TypeInfo& type) {
  detail::McapChannelInfo info;
  info.topic = topic;
  const detail::McapMessageView view{&info, 0, log_time, log_time, bytes};
  return Decoded{detail::decode_recorded(view, type)};
}

nlohmann::json json_of(const Decoded& d) { return nlohmann::json::parse(d.message.packet.to_json(), nullptr, false); }

// The first difference between a recorded and a replayed message, "" when none. `exact`: every header
// field and every byte; else the header's sequence, episode and origin and the payload's value.
std::string compare(const std::string& topic, const Channel& rec, std::size_t i, const Channel& rep, std::size_t j, const TypeInfo& type,
                    bool exact) {
  const Decoded a = decode(topic, rec.data[i], rec.log_times[i], type);
  const Decoded b = decode(topic, rep.data[j], rep.log_times[j], type);
  const Header& ha = a.message.packet.header;
  const Header& hb = b.message.packet.header;
  const std::string at = "edge " + topic + ", message " + std::to_string(i) + " (sequence " + std::to_string(ha.sequence) + "): ";
  auto field = [&](const char* name, auto x, auto y) -> std::string {
    if (x == y) return {};
    return at + "header." + name + ": recorded " + std::to_string(x) + ", replayed " + std::to_string(y);
  };
  for (const std::string& d : {field("sequence", ha.sequence, hb.sequence), field("episode", ha.episode, hb.episode), field("origin", ha.origin, hb.origin),
                        exact ? field("stamp_ns", ha.stamp_ns, hb.stamp_ns) : std::string(),
                        exact ? field("edge_sequence", a.message.edge_sequence, b.message.edge_sequence) : std::string()}) {
    if (!d.empty()) return d;
  }
  const std::string& x = rec.data[i];
  const std::string& y = rep.data[j];
  std::size_t k = kEnvelopeBytes;
  while (k < x.size() && k < y.size() && x[k] == y[k]) ++k;
  if (k == x.size() && k == y.size()) return {};  // the same payload bytes: the same value
  std::string where, left, right;
  bool value_differs = json_difference(json_of(a), json_of(b), "", where, left, right);
  if (!value_differs) {
    // The JSON writers summarise numeric sequences longer than 64 elements ({"size": N}: an image's
    // bytes, a depth map), so a difference inside one prints alike: again with every element, which
    // names the first differing one by its index (rgb[1234]).
    const detail::JsonFullArrays full;
    value_differs = json_difference(json_of(a), json_of(b), "", where, left, right);
  }
  if (!exact && !value_differs) return {};
  const std::string offset = "payload byte " + std::to_string(k - kEnvelopeBytes) + " (message byte " + std::to_string(k) + ")";
  if (value_differs) return at + "field " + where + ": recorded " + left + ", replayed " + right + " (first differing " + offset + ")";
  return at + "the payloads differ at " + offset + " though their values print alike (" + std::to_string(x.size()) + " and " +
         std::to_string(y.size()) + " bytes)";
}

}  // namespace

int replay_check(Pipeline& pipeline, const std::string& graph_file, const std::vector<std::string>& plugin_paths,
                 const std::vector<std::string>& overrides, const std::string& recording, RunOptions options, const std::string& keep,
                 const std::function<bool()>& interrupted) {
  Channels recorded;
  std::vector<std::string> order;
  std::set<std::string> kept;
  try {
    recorded = read_channels(recording, &order);
    // The cut, planned as the run will plan it: which recorded edges are downstream of it. Those are
    // recorded again by name (a kept port whose only consumer was left out has none in the replay).
    std::ifstream in(graph_file);
    std::stringstream text;
    text << in.rdbuf();
    auto registry = PluginRegistry::with_defaults(plugin_paths);
    std::vector<Diagnostic> diagnostics;
    const std::string base = std::filesystem::path(graph_file).has_parent_path() ? std::filesystem::path(graph_file).parent_path().string() : ".";
    const detail::GraphModel model = detail::load_graph(text.str(), graph_file, base, *registry, LoadOptions{overrides}, diagnostics);
    if (!diagnostics.empty()) throw std::runtime_error(diagnostics.front().str());
    const detail::GraphModel cut = detail::plan_replay(model, recording, options.replay_from, "max");
    for (const auto& s : cut.stages) {
      if (s.type != detail::kReplayType) kept.insert(s.id);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow: error: %s\n", e.what());
    return exit_code::kFailed;
  }
  for (const std::string& topic : order) {
    if (kept.count(topic.substr(0, topic.rfind('.')))) options.record_edges.push_back(topic);
  }
  if (options.record_edges.empty()) {
    std::fprintf(stderr, "sgflow: error: %s recorded no edge downstream of the cut: nothing to compare\n", recording.c_str());
    return exit_code::kFailed;
  }
  const std::string out = !keep.empty() ? keep
                                        : (std::filesystem::temp_directory_path() / ("sgflow-replay-check-" + std::to_string(::getpid()) + ".mcap")).string();
  options.replay_path = recording;
  options.replay_rate = "max";
  options.record_path = out;
  options.record_policy = "block";
  const RunResult result = pipeline.run(options);
  struct Cleanup {
    std::string path;
    bool keep;
    ~Cleanup() {
      std::error_code ec;
      if (!keep) std::filesystem::remove(path, ec);
    }
  } cleanup{out, !keep.empty()};
  if (result.outcome == RunResult::Outcome::kInterrupted || (result.outcome == RunResult::Outcome::kCompleted && interrupted())) {
    // A replay stopped early emitted fewer messages than FILE recorded: comparing them would report
    // differences that are only the interruption.
    std::fprintf(stderr, "sgflow: replay --check interrupted: nothing compared\n");
    return exit_code::kInterrupted;
  }
  if (result.outcome != RunResult::Outcome::kCompleted) {
    std::fprintf(stderr, "sgflow: error: the replay failed: %s\n", result.error.c_str());
    return result.exit_code();
  }
  Channels replayed;
  try {
    replayed = read_channels(out, nullptr);
  } catch (const detail::McapError& e) {
    std::fprintf(stderr, "sgflow: error: reading the replay's own recording: %s\n", e.what());
    return exit_code::kFailed;
  }
  const bool exact = options.deterministic;
  std::size_t edges = 0, differing = 0, messages = 0;
  std::string inputs;
  for (const std::string& topic : order) {
    if (interrupted()) {
      std::fprintf(stderr, "sgflow: replay --check interrupted after comparing %zu edges (%zu differ)\n", edges, differing);
      return exit_code::kInterrupted;
    }
    const std::string stage = topic.substr(0, topic.rfind('.'));
    if (!kept.count(stage)) {
      inputs += (inputs.empty() ? "" : ", ") + topic;
      continue;
    }
    ++edges;
    const Channel& rec = recorded.at(topic);
    static const Channel kNone;
    const auto found = replayed.find(topic);
    const Channel& rep = found == replayed.end() ? kNone : found->second;
    const TypeInfo* type = detail::find_message_type(rec.type);
    std::string difference;
    try {
      if (type == nullptr) throw detail::McapError("channel '" + topic + "': type " + rec.type + " is unknown to this build");
      if (exact) {
        for (std::size_t i = 0; i < std::min(rec.data.size(), rep.data.size()) && difference.empty(); ++i) {
          difference = compare(topic, rec, i, rep, i, *type, true);
          ++messages;
        }
      } else {
        // Matched by header sequence: the order between firings may differ from run to run.
        std::multimap<std::uint64_t, std::size_t> by_sequence;
        for (std::size_t j = 0; j < rep.data.size(); ++j) {
          by_sequence.emplace(decode(topic, rep.data[j], rep.log_times[j], *type).message.packet.header.sequence, j);
        }
        for (std::size_t i = 0; i < rec.data.size() && difference.empty(); ++i) {
          const std::uint64_t seq = decode(topic, rec.data[i], rec.log_times[i], *type).message.packet.header.sequence;
          const auto it = by_sequence.find(seq);
          if (it == by_sequence.end()) {
            difference = "edge " + topic + ", message " + std::to_string(i) + " (sequence " + std::to_string(seq) + "): the replay emitted no message with this sequence";
            break;
          }
          difference = compare(topic, rec, i, rep, it->second, *type, false);
          by_sequence.erase(it);
          ++messages;
        }
      }
      if (difference.empty() && rec.data.size() != rep.data.size()) {
        const std::size_t k = std::min(rec.data.size(), rep.data.size());
        const bool fewer = rep.data.size() < rec.data.size();
        const Channel& longer = fewer ? rec : rep;
        const auto seq = decode(topic, longer.data[k], longer.log_times[k], *type).message.packet.header.sequence;
        difference = "edge " + topic + ": recorded " + std::to_string(rec.data.size()) + " messages, the replay emitted " +
                     std::to_string(rep.data.size()) + " (first " + (fewer ? "missing" : "extra") + ": message " + std::to_string(k) + ", sequence " +
                     std::to_string(seq) + ")";
      }
    } catch (const detail::McapError& e) {
      difference = e.what();
    }
    if (difference.empty()) {
      std::printf("same  %-36s %zu messages\n", topic.c_str(), rec.data.size());
    } else {
      ++differing;
      std::printf("DIFF  %s\n", difference.c_str());
    }
  }
  std::printf("not compared (upstream of the cut): %s\n", inputs.empty() ? "nothing" : inputs.c_str());
  if (edges == 0) {
    std::fprintf(stderr, "sgflow: error: %s recorded no edge downstream of the cut: nothing to compare\n", recording.c_str());
    return exit_code::kFailed;
  }
  if (differing > 0) {
    std::printf("replay --check: %zu of %zu edges differ from %s%s\n", differing, edges, recording.c_str(), exact ? " (byte for byte)" : "");
    return exit_code::kFailed;
  }
  std::printf("replay --check: %zu edges, %zu messages: identical to %s%s\n", edges, messages, recording.c_str(), exact ? " (byte for byte)" : "");
  return exit_code::kOk;
}

}  // namespace sgflow::cli
