#include "replay.hpp"

#include "recorder.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace sgflow::detail {

ReplayRate parse_replay_rate(const std::string& text) {
  if (text == "recorded") return {ReplayRate::Kind::kRecorded, 1.0};
  if (text == "max") return {ReplayRate::Kind::kMax, 1.0};
  double factor = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), factor);
  if (ec != std::errc() || end != text.data() + text.size() || !(factor > 0) || !std::isfinite(factor)) {
    throw std::invalid_argument("replay rate must be recorded, max or a positive factor of the recorded pace (2: twice as fast), not '" +
                                text + "'");
  }
  return {ReplayRate::Kind::kFactor, factor};
}

McapScan scan_recording(const std::string& path) {
  McapScan scan = scan_mcap(path, [](const McapChannelInfo&, const McapSchemaInfo*) {}, [](const McapMessageView&) { return true; });
  if (!scan.summary) {
    throw McapError(path + ": the recording is truncated (" + scan.incomplete + "; " + std::to_string(scan.chunks) +
                    " complete chunks): a replay needs a closed file (sgflow record info shows what it holds)");
  }
  return scan;
}

const McapChannelInfo* replay_channel(const McapScan& scan, const std::string& topic, const std::string& type, const std::string& port) {
  for (const auto& [id, ch] : scan.channels) {
    if (ch.topic != topic) continue;
    const auto schema = scan.schemas.find(ch.schema_id);
    check_recorded_channel(ch, schema == scan.schemas.end() ? nullptr : &schema->second);
    const std::string& recorded = ch.metadata.at("sgflow.type");  // check_recorded_channel found it
    if (!type.empty() && type != kAnyType && recorded != type) {
      throw McapError("channel '" + topic + "' (id " + std::to_string(id) + ") carries " + recorded + " but is mapped to " + port +
                      ", which carries " + type);
    }
    return &ch;
  }
  return nullptr;
}

namespace {
std::atomic<MessageTypeLookup> g_type_lookup{nullptr};
}

void set_message_type_lookup(MessageTypeLookup lookup) { g_type_lookup.store(lookup); }

const TypeInfo* find_graph_type(const GraphModel& graph, std::string_view name) {
  for (const auto& s : graph.stages) {
    for (const auto* ports : {&s.contract.inputs, &s.contract.outputs}) {
      for (const auto& p : *ports) {
        if (p.info != nullptr && p.type == name) return p.info;
      }
    }
  }
  const MessageTypeLookup lookup = g_type_lookup.load();
  return lookup != nullptr ? lookup(name) : nullptr;
}

namespace {

std::string topics_of(const McapScan& scan) {
  std::string list;
  for (const auto& [id, ch] : scan.channels) list += (list.empty() ? "" : ", ") + ch.topic;
  return list.empty() ? "none" : list;
}

/// core.replay: a source emitting a recording's messages with their recorded headers, one per firing
/// (the engine applies backpressure between firings), in the order the recorder received them.
class ReplaySource : public Stage {
 public:
  explicit ReplaySource(std::shared_ptr<const ReplaySettings> settings) : settings_(std::move(settings)) {}

  Status open(const Params&) override {
    if (settings_ == nullptr) return Status::error("core.replay runs only in a graph the loader completed (see graph_loader.cpp)");
    const ReplaySettings& s = *settings_;
    std::map<std::uint16_t, std::size_t> output_of, gate_of;  // channel id -> output, gate
    gate_total_.assign(s.gates.size(), 0);
    gate_seen_.assign(s.gates.size(), 0);
    channels_.resize(s.outputs.size());
    std::uint64_t first = std::numeric_limits<std::uint64_t>::max();  // the smallest message time (see Message::time)
    try {
      const McapScan scan = scan_mcap(
          s.path,
          [&](const McapChannelInfo& ch, const McapSchemaInfo* schema) {
            for (std::size_t o = 0; o < s.outputs.size(); ++o) {
              if (s.outputs[o].topic != ch.topic) continue;
              check_recorded_channel(ch, schema);
              const std::string& recorded = ch.metadata.at("sgflow.type");
              if (recorded != s.outputs[o].type) {
                throw McapError("channel '" + ch.topic + "' carries " + recorded + " but is mapped to port '" + s.outputs[o].port +
                                "', which carries " + s.outputs[o].type);
              }
              channels_[o] = ch;
              output_of[ch.id] = o;
            }
            for (std::size_t g = 0; g < s.gates.size(); ++g) {
              if (s.gates[g] == ch.topic) gate_of[ch.id] = g;
            }
          },
          [&](const McapMessageView& m) {
            if (const auto gate = gate_of.find(m.channel->id); gate != gate_of.end()) ++gate_total_[gate->second];
            const auto it = output_of.find(m.channel->id);
            if (it != output_of.end()) {
              const std::uint64_t time = time_of(recorded_stamp(m));
              first = std::min(first, time);
              messages_.push_back(Message{it->second, time, m.log_time, std::string(m.data)});
              needs_.insert(needs_.end(), gate_total_.begin(), gate_total_.end());
            }
            return true;
          });
      if (!scan.summary) {
        return Status::error(s.path + ": the recording is truncated (" + scan.incomplete + "): a replay needs a closed file");
      }
      for (std::size_t o = 0; o < s.outputs.size(); ++o) {
        if (channels_[o].topic.empty()) {
          return Status::error(s.path + ": no channel '" + s.outputs[o].topic + "' (its channels: " + topics_of(scan) + ")");
        }
      }
    } catch (const McapError& e) {
      return Status::error(e.what());
    }
    // The window, on header stamps after the first replayed message's (negative stamps included: the
    // log times clamp them at 0); bounds past the end of the stamp range saturate.
    if (!messages_.empty() && (s.start_s > 0 || s.end_s >= 0)) {
      const auto lo = window_bound(first, s.start_s);
      const auto hi = s.end_s < 0 ? std::numeric_limits<std::uint64_t>::max() : window_bound(first, s.end_s);
      std::vector<Message> in_window;
      std::vector<std::uint64_t> needs;
      for (std::size_t i = 0; i < messages_.size(); ++i) {
        if (messages_[i].time < lo || messages_[i].time > hi) continue;
        in_window.push_back(std::move(messages_[i]));
        needs.insert(needs.end(), needs_.begin() + static_cast<std::ptrdiff_t>(i * s.gates.size()),
                     needs_.begin() + static_cast<std::ptrdiff_t>((i + 1) * s.gates.size()));
      }
      messages_ = std::move(in_window);
      needs_ = std::move(needs);
    }
    if (s.loop && !messages_.empty()) {
      // Spans of the headers, for the passes after the first.
      for (const Message& m : messages_) {
        const Header h = decode(m).packet.header;
        seq_lo_ = std::min(seq_lo_, h.sequence);
        seq_hi_ = std::max(seq_hi_, h.sequence);
        stamp_lo_ = std::min(stamp_lo_, h.stamp_ns);
        stamp_hi_ = std::max(stamp_hi_, h.stamp_ns);
      }
      // Unsigned: from INT64_MIN to INT64_MAX the difference is 2^64 - 1, and + 1 wraps to 0 (flagged).
      stamp_span_ = static_cast<std::uint64_t>(stamp_hi_) - static_cast<std::uint64_t>(stamp_lo_) + 1;
      sequence_span_ = seq_hi_ - seq_lo_ + 1;
      stamp_span_fits_ = stamp_span_ != 0;
      sequence_span_fits_ = sequence_span_ != 0;
    }
    return Status::ok();
  }

  Status process(Context& ctx) override {
    const ReplaySettings& s = *settings_;
    if (!counted_) {  // what one pass replays: the run fails when fewer leave (see Pipeline::run)
      ctx.count("in_file", static_cast<std::int64_t>(messages_.size()));
      counted_ = true;
    }
    for (std::size_t g = 0; g < s.gates.size(); ++g) {
      if (ctx.has(s.gates[g])) ++gate_seen_[g];
    }
    if (next_ == messages_.size()) {
      if (!s.loop || messages_.empty() || ctx.stop_requested()) return Status::stop();
      if (const std::string refused = next_pass(); !refused.empty()) return Status::error(refused);
      next_ = 0;
    }
    for (std::size_t g = 0; g < s.gates.size(); ++g) {
      // Not before the kept stages have answered as often as they had when this message was recorded.
      if (gate_seen_[g] < needs_[next_ * s.gates.size() + g] + pass_ * gate_total_[g]) return Status::wait();
    }
    const Message& m = messages_[next_++];
    RecordedMessage r;
    try {
      r = decode(m);
    } catch (const McapError& e) {
      return Status::error(e.what());
    }
    // next_pass() checked that these stay in range: header + shift <= the pass's largest value.
    r.packet.header.sequence += sequence_shift_;
    r.packet.header.stamp_ns = static_cast<std::int64_t>(static_cast<std::uint64_t>(r.packet.header.stamp_ns) + stamp_shift_);
    ctx.emit_packet(s.outputs[m.output].port, std::move(r.packet));
    ctx.count("replayed");
    if (s.rate.kind != ReplayRate::Kind::kMax && next_ < messages_.size() && messages_[next_].time > m.time) {
      // Stamps span up to 2^64 ns and the factor may be small: the sleep saturates at INT64_MAX ns.
      const double gap = static_cast<double>(messages_[next_].time - m.time) / s.rate.factor;
      constexpr double kLongest = 9.2e18;  // below INT64_MAX (9.22e18): its conversion is defined
      ctx.fire_again_after(std::chrono::nanoseconds(gap < kLongest ? static_cast<std::int64_t>(gap) : static_cast<std::int64_t>(kLongest)));
    }
    return Status::ok();
  }

 private:
  /// A header stamp as an unsigned time that keeps its order: its offset from INT64_MIN.
  static std::uint64_t time_of(std::int64_t stamp) { return static_cast<std::uint64_t>(stamp) ^ (std::uint64_t{1} << 63); }

  /// `first` + `seconds` (>= 0) in nanoseconds of message time, saturating at the top of the range.
  static std::uint64_t window_bound(std::uint64_t first, double seconds) {
    const double ns = std::round(seconds * 1e9);
    const std::uint64_t room = std::numeric_limits<std::uint64_t>::max() - first;
    // 2^64 as a double: any offset at least that large is past the end of the range.
    if (!(ns < 18446744073709551616.0)) return std::numeric_limits<std::uint64_t>::max();
    const auto offset = static_cast<std::uint64_t>(ns);
    return offset > room ? std::numeric_limits<std::uint64_t>::max() : first + offset;
  }

  /// Moves to the next pass of a loop: pass k adds k x (sequence span) to every header sequence and
  /// k x (stamp span) to every stamp. Empty when it can; else why not (the shifted headers would run
  /// past UINT64_MAX or INT64_MAX, or the span itself does not fit in 64 bits), and the pass is not made.
  std::string next_pass() {
    const std::uint64_t pass = pass_ + 1;
    std::uint64_t sequence_shift = 0, stamp_shift = 0, top = 0;
    if (!sequence_span_fits_ || __builtin_mul_overflow(pass, sequence_span_, &sequence_shift) ||
        __builtin_add_overflow(seq_hi_, sequence_shift, &top)) {
      return "loop: pass " + std::to_string(pass) + " would take the header sequences past UINT64_MAX (recorded sequences " +
             std::to_string(seq_lo_) + " to " + std::to_string(seq_hi_) + ", " +
             (sequence_span_fits_ ? std::to_string(sequence_span_) : std::string("2^64")) + " a pass); the loop stops here";
    }
    // The stamps as offsets from INT64_MIN (unsigned): the largest shifted one must stay <= INT64_MAX.
    const std::uint64_t hi_offset = static_cast<std::uint64_t>(stamp_hi_) ^ (std::uint64_t{1} << 63);
    if (!stamp_span_fits_ || __builtin_mul_overflow(pass, stamp_span_, &stamp_shift) ||
        __builtin_add_overflow(hi_offset, stamp_shift, &top)) {
      return "loop: pass " + std::to_string(pass) + " would take the header stamps past INT64_MAX (recorded stamps " +
             std::to_string(stamp_lo_) + " to " + std::to_string(stamp_hi_) + ", " +
             (stamp_span_fits_ ? std::to_string(stamp_span_) : std::string("2^64")) + " ns a pass); the loop stops here";
    }
    pass_ = pass;
    sequence_shift_ = sequence_shift;
    stamp_shift_ = stamp_shift;
    return {};
  }

  bool counted_ = false;
  struct Message {
    std::size_t output;
    std::uint64_t time;      // time_of(the header stamp): windows and the recorded pace
    std::uint64_t log_time;  // the file's (the stamp clamped at 0), for messages naming it
    std::string data;
  };
  RecordedMessage decode(const Message& m) const {
    const McapMessageView view{&channels_[m.output], 0, m.log_time, m.log_time, m.data};
    return decode_recorded(view, *settings_->outputs[m.output].info);
  }

  std::shared_ptr<const ReplaySettings> settings_;
  std::vector<McapChannelInfo> channels_;  // per output
  std::vector<Message> messages_;          // in file order (the order the recorder received them)
  std::vector<std::uint64_t> needs_;       // per message, per gate: gate messages recorded before it
  std::vector<std::uint64_t> gate_total_, gate_seen_;
  std::size_t next_ = 0;
  std::uint64_t pass_ = 0;
  // loop: the headers' ranges over the replayed messages, their spans (largest - smallest + 1; 0 with
  // *_fits_ false: 2^64, wider than 64 bits) and the current pass's shifts (pass x span).
  std::uint64_t seq_lo_ = std::numeric_limits<std::uint64_t>::max(), seq_hi_ = 0;
  std::int64_t stamp_lo_ = std::numeric_limits<std::int64_t>::max(), stamp_hi_ = std::numeric_limits<std::int64_t>::min();
  std::uint64_t sequence_span_ = 0, stamp_span_ = 0, sequence_shift_ = 0, stamp_shift_ = 0;
  bool sequence_span_fits_ = true, stamp_span_fits_ = true;
};

Contract replay_contract() {
  Contract c("Replays a recording made with sgflow run --record: one output per channel named in `channels`, typed as "
             "recorded, each message with its recorded header (sequence, stamp, episode, origin)");
  c.required_param<std::string>("path", "the MCAP file (beside the graph file first)");
  c.required_param<std::vector<std::string>>(
      "channels", "recorded channels, each 'PORT=STAGE.PORT' or 'STAGE.PORT' (the output port is then named with '_' for '.')");
  c.param<std::string>("rate", "recorded", "recorded (the recorded pace), max (as fast as backpressure allows) or a factor (2: twice as fast)");
  c.param<double>("start", 0.0, "replay from this many seconds of header stamp after the first replayed message's").at_least(0);
  c.param<double>("end", -1.0, "... up to this many seconds after it (negative: to the end)");
  c.param<bool>("loop", false, "start again at the end (sequences and stamps go on increasing), until the run is stopped");
  return c;
}

}  // namespace

StageDescriptor replay_stage_type() {
  return StageDescriptor{std::string(kReplayType), &replay_contract,
                         []() -> std::unique_ptr<Stage> { return std::make_unique<ReplaySource>(nullptr); }};
}

std::string add_replay_ports(StageModel& stage) {
  const std::string owner = "stage '" + stage.id + "' (core.replay)";
  if (!stage.params.has("path") || !stage.params.has("channels")) return {};  // reported as missing already
  const std::string path = stage.params.input_path("path");
  McapScan scan;
  try {
    scan = scan_recording(path);
  } catch (const McapError& e) {
    return owner + ": " + e.what();
  }
  std::string problems;
  for (const std::string& entry : stage.params.get<std::vector<std::string>>("channels")) {
    const auto eq = entry.find('=');
    const std::string topic = eq == std::string::npos ? entry : entry.substr(eq + 1);
    std::string port = eq == std::string::npos ? entry : entry.substr(0, eq);
    if (eq == std::string::npos) std::replace(port.begin(), port.end(), '.', '_');
    if (port.empty() || topic.empty()) {
      problems += (problems.empty() ? "" : "; ") + owner + ": channel entry '" + entry + "' is not PORT=STAGE.PORT or STAGE.PORT";
      continue;
    }
    if (stage.contract.find_output(port) != nullptr) {
      problems += (problems.empty() ? "" : "; ") + owner + ": output port '" + port + "' is named twice in channels";
      continue;
    }
    try {
      const McapChannelInfo* ch = replay_channel(scan, topic, "", port);
      if (ch == nullptr) {
        problems += (problems.empty() ? "" : "; ") + owner + ": " + path + " has no channel '" + topic + "' (its channels: " + topics_of(scan) + ")";
        continue;
      }
      const std::string& type = ch->metadata.at("sgflow.type");
      stage.contract.outputs.push_back(PortSpec{port, type, "channel " + topic + " of " + path, false, {}, nullptr});
    } catch (const McapError& e) {
      problems += (problems.empty() ? "" : "; ") + owner + ": " + e.what();
    }
  }
  return problems;
}

std::string complete_replay_stage(GraphModel& model, std::size_t index) {
  StageModel& stage = model.stages[index];
  auto settings = std::make_shared<ReplaySettings>();
  settings->path = stage.params.input_path("path");
  try {
    settings->rate = parse_replay_rate(stage.params.get<std::string>("rate"));
  } catch (const std::invalid_argument& e) {
    return "stage '" + stage.id + "' (core.replay): " + e.what();
  }
  settings->start_s = stage.params.get<double>("start");
  settings->end_s = stage.params.get<double>("end");
  settings->loop = stage.params.get<bool>("loop");
  const auto& channels = stage.params.get<std::vector<std::string>>("channels");
  for (auto& port : stage.contract.outputs) {
    port.info = find_graph_type(model, port.type);
    if (port.info == nullptr || port.info->wire_read == nullptr) {
      return "stage '" + stage.id + "' (core.replay): output '" + port.name + "' carries " + port.type +
             ", which this program does not know (no port of the graph declares it)";
    }
    std::string topic;
    for (const auto& entry : channels) {
      const auto eq = entry.find('=');
      std::string name = eq == std::string::npos ? entry : entry.substr(0, eq);
      if (eq == std::string::npos) std::replace(name.begin(), name.end(), '.', '_');
      if (name == port.name) topic = eq == std::string::npos ? entry : entry.substr(eq + 1);
    }
    settings->outputs.push_back(ReplayOutput{port.name, topic, port.type, port.info});
  }
  auto descriptor = std::make_shared<StageDescriptor>();
  descriptor->type = std::string(kReplayType);
  const Contract contract = stage.contract;
  descriptor->contract = [contract] { return contract; };
  std::shared_ptr<const ReplaySettings> shared = settings;
  descriptor->create = [shared]() -> std::unique_ptr<Stage> { return std::make_unique<ReplaySource>(shared); };
  stage.descriptor = descriptor.get();
  model.owned_descriptors.push_back(std::move(descriptor));
  return {};
}

GraphModel plan_replay(const GraphModel& graph, const std::string& path, const std::vector<std::string>& from, const std::string& rate) {
  const ReplayRate replay_rate = parse_replay_rate(rate);
  const McapScan scan = scan_recording(path);
  auto topic_of = [&](std::size_t stage, std::size_t port) { return graph.stages[stage].id + "." + graph.stages[stage].contract.outputs[port].name; };
  auto label = [&](const EdgeModel& e) {
    return topic_of(e.from_stage, e.from_port) + " -> " + graph.stages[e.to_stage].id + "." + graph.stages[e.to_stage].contract.inputs[e.to_port].name;
  };
  auto recorded = [&](const std::string& topic) {
    return std::any_of(scan.channels.begin(), scan.channels.end(), [&](const auto& c) { return c.second.topic == topic; });
  };
  const std::size_t n = graph.stages.size();
  std::vector<char> kept(n, 0);
  std::vector<std::size_t> roots;
  if (from.empty()) {
    for (const auto& e : graph.edges) {
      if (recorded(topic_of(e.from_stage, e.from_port))) roots.push_back(e.to_stage);
    }
    if (roots.empty()) throw std::runtime_error("--replay " + path + ": no stage of the graph consumes an edge it recorded (its channels: " + topics_of(scan) + ")");
  } else {
    for (const auto& id : from) {
      const std::size_t s = graph.stage_index(id);
      if (s == static_cast<std::size_t>(-1)) {
        std::vector<std::string> ids;
        for (const auto& st : graph.stages) ids.push_back(st.id);
        throw std::runtime_error("--from: the graph has no stage '" + id + "'" + did_you_mean(id, ids));
      }
      roots.push_back(s);
    }
  }
  // The named stages and everything downstream of them (feedback edges lead back, not down).
  std::vector<std::size_t> todo = roots;
  while (!todo.empty()) {
    const std::size_t s = todo.back();
    todo.pop_back();
    if (kept[s]) continue;
    kept[s] = 1;
    for (const auto& e : graph.edges) {
      if (e.from_stage == s && !e.feedback && !kept[e.to_stage]) todo.push_back(e.to_stage);
    }
  }
  std::string missing;
  std::vector<const EdgeModel*> entering, gating;
  for (const auto& e : graph.edges) {
    const bool in_from = kept[e.from_stage] != 0, in_to = kept[e.to_stage] != 0;
    if (in_from == in_to) continue;
    const std::string topic = topic_of(e.from_stage, e.from_port);
    if (!in_from) {
      if (recorded(topic)) entering.push_back(&e);
      else if (e.feedback) missing += (missing.empty() ? "" : "; ") + std::string("the feedback edge '") + label(e) + "' crosses the cut and " + path + " did not record it";
      else missing += (missing.empty() ? "" : "; ") + std::string("edge '") + label(e) + "' enters the replayed stages and " + path + " did not record '" + topic + "'";
    } else if (recorded(topic)) {
      gating.push_back(&e);
    } else {
      // Only a feedback edge leads from a kept stage to one that is left out.
      missing += (missing.empty() ? "" : "; ") + std::string("the feedback edge '") + label(e) + "' crosses the cut (its messages would answer stage '" +
                 graph.stages[e.to_stage].id + "', which is not replayed) and " + path + " did not record it";
    }
  }
  if (!missing.empty()) {
    throw std::runtime_error("--replay: cannot cut the graph there: " + missing + ". Record those edges too (--record-edges) or move the cut (--from)");
  }

  GraphModel m;
  m.file = graph.file;
  m.name = graph.name;
  m.dds = graph.dds;
  m.graph_stage_ids = graph.graph_stage_ids;
  m.owned_descriptors = graph.owned_descriptors;
  std::vector<std::size_t> local(n, static_cast<std::size_t>(-1));
  for (std::size_t i = 0; i < n; ++i) {
    if (!kept[i]) continue;
    local[i] = m.stages.size();
    m.stages.push_back(graph.stages[i]);
  }
  for (const auto& e : graph.edges) {
    if (!kept[e.from_stage] || !kept[e.to_stage]) continue;
    EdgeModel copy = e;
    copy.from_stage = local[e.from_stage];
    copy.to_stage = local[e.to_stage];
    m.edges.push_back(copy);
  }
  // One replay source, one output per recorded producer port that feeds the kept stages.
  auto settings = std::make_shared<ReplaySettings>();
  settings->path = path;
  settings->rate = replay_rate;
  StageModel replay;
  replay.id = "replay";
  while (m.stage_index(replay.id) != static_cast<std::size_t>(-1)) replay.id += "_";
  replay.graph_index = graph.stages.size();  // not a stage of the graph: never an origin
  replay.type = std::string(kReplayType);
  replay.contract.doc = "replays " + path;
  const std::size_t replay_index = m.stages.size();
  auto check_entering = [&](const EdgeModel& e) { replay_channel(scan, topic_of(e.from_stage, e.from_port), e.type, "edge '" + label(e) + "'"); };
  try {
    for (const EdgeModel* e : entering) check_entering(*e);
    for (const EdgeModel* e : gating) replay_channel(scan, topic_of(e->from_stage, e->from_port), e->type, "feedback edge '" + label(*e) + "'");
  } catch (const McapError& e) {
    throw McapError(path + ": " + e.what());  // the channel, in this file
  }
  for (const EdgeModel* e : entering) {
    const std::string topic = topic_of(e->from_stage, e->from_port);
    std::size_t port = 0;
    while (port < settings->outputs.size() && settings->outputs[port].topic != topic) ++port;
    if (port == settings->outputs.size()) {
      const McapChannelInfo* ch = replay_channel(scan, topic, e->type, "edge '" + label(*e) + "'");
      const std::string& type = ch->metadata.at("sgflow.type");
      const TypeInfo* info = find_graph_type(graph, type);
      if (info == nullptr || info->wire_read == nullptr) {
        throw std::runtime_error("--replay: channel '" + topic + "' carries " + type + ", which no port of the graph declares with a wire format");
      }
      settings->outputs.push_back(ReplayOutput{topic, topic, type, info});
      replay.contract.outputs.push_back(PortSpec{topic, type, "recorded " + topic, false, {}, info});
      replay.output_types.push_back(type);
    }
    EdgeModel copy = *e;
    copy.from_stage = replay_index;
    copy.from_port = port;
    copy.to_stage = local[e->to_stage];
    copy.type = settings->outputs[port].type;
    // Replayed edges are lossless (block), whatever the live edge's policy: a replay at `max` would
    // otherwise flood a drop_oldest edge. Into a stage that fires on any input, one message in flight:
    // the replay stage (one source for what live were several, each far upstream) fires again only once
    // the consumer has taken the last one, so the stage sees them one at a time, in the recorded order,
    // as it did live. Into a join (sync: all or latest), which holds a message on one input while it
    // waits for the others, a queue as deep as the channel's recorded messages: with depth 1 the replay
    // would wait on the held input while the message the join needs is next in the file.
    copy.policy = QueuePolicy::kBlock;
    if (m.stages[copy.to_stage].sync == SyncPolicy::kAny) {
      copy.depth = 1;
    } else {
      std::size_t on_channel = 0;
      for (const auto& [id, ch] : scan.channels) {
        if (ch.topic == topic) on_channel += ch.messages;
      }
      copy.depth = std::max<std::size_t>({copy.depth, on_channel, 1});
    }
    m.edges.push_back(copy);
  }
  // Each recorded feedback edge across the cut also feeds the replay stage (a feedback edge), which
  // counts what the kept stages send there (ReplaySettings::gates).
  for (const EdgeModel* e : gating) {
    const std::string topic = topic_of(e->from_stage, e->from_port);
    if (std::find(settings->gates.begin(), settings->gates.end(), topic) != settings->gates.end()) continue;
    replay_channel(scan, topic, e->type, "feedback edge '" + label(*e) + "'");
    settings->gates.push_back(topic);
    const StageModel& producer = graph.stages[e->from_stage];
    replay.contract.inputs.push_back(PortSpec{topic, e->type, "feedback from " + topic + " (paces the replay)", true, {}, producer.contract.outputs[e->from_port].info});
    InputSpec spec;
    spec.port = topic;
    spec.from_stage = producer.id;
    spec.from_port = producer.contract.outputs[e->from_port].name;
    spec.policy = e->policy;
    spec.depth = e->depth;
    spec.feedback = true;
    replay.inputs.push_back(std::move(spec));
    replay.listed_inputs.push_back(topic);
    EdgeModel copy = *e;
    copy.from_stage = local[e->from_stage];
    copy.to_stage = replay_index;
    copy.to_port = replay.contract.inputs.size() - 1;
    copy.feedback = true;
    m.edges.push_back(copy);
  }
  auto descriptor = std::make_shared<StageDescriptor>();
  descriptor->type = replay.type;
  const Contract contract = replay.contract;
  descriptor->contract = [contract] { return contract; };
  std::shared_ptr<const ReplaySettings> shared = settings;
  descriptor->create = [shared]() -> std::unique_ptr<Stage> { return std::make_unique<ReplaySource>(shared); };
  replay.descriptor = descriptor.get();
  m.owned_descriptors.push_back(std::move(descriptor));
  m.stages.push_back(std::move(replay));
  return m;
}

}  // namespace sgflow::detail
