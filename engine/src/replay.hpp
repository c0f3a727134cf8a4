// Internal: replaying recordings (README.md "Recording and replaying").
//
// core.replay is a source that reads an MCAP file written by `sgflow run --record` and emits, on one
// output port per recorded channel it is given, the messages of that channel with the headers they had
// when they were recorded (sequence, stamp, episode, origin: the envelope in front of each message, see
// recorder.hpp), so joins downstream pair them as they did live. It lives in the engine, not with the
// core stages' plugin, because it needs what the engine keeps private: the MCAP reader, the recorded
// envelope's decoder, the schema checks, and the loader, which gives it output ports typed by the file.
//
// `sgflow run G --replay FILE --from STAGE,...` rewrites the graph (plan_replay): the named stages and
// everything downstream of them stay; every other stage goes, and one core.replay source feeds the
// edges that entered the kept stages from outside with what FILE recorded on them, one message in
// flight per edge (depth 1), paced by the recorded feedback edges that cross the cut (ReplaySettings::gates).
#pragma once

#include "graph_model.hpp"
#include "mcap.hpp"

#include <memory>
#include <set>
#include <string>
#include <vector>

namespace sgflow::detail {

struct ReplayRate {
  enum class Kind { kRecorded, kMax, kFactor };
  Kind kind = Kind::kMax;
  double factor = 1.0;  // kFactor: 2 = twice the recorded pace
};
/// "recorded", "max" or a positive factor of the recorded pace; throws std::invalid_argument.
ReplayRate parse_replay_rate(const std::string& text);

struct ReplayOutput {
  std::string port;   // output port of the replay stage
  std::string topic;  // the recorded channel (stage.port of the recorded graph)
  std::string type;   // its sgflow.type
  const TypeInfo* info = nullptr;
};

struct ReplaySettings {
  std::string path;
  std::vector<ReplayOutput> outputs;
  ReplayRate rate;
  /// Window on the header stamps, in seconds after the first replayed message's; end < 0: to the end.
  double start_s = 0, end_s = -1;
  /// Start again at the end; pass k adds k * (sequence span) to every header sequence and k * (stamp
  /// span) to every stamp, so sequences and stamps keep increasing (spans over the replayed messages:
  /// largest - smallest + 1).
  bool loop = false;
  /// Recorded channels that kept stages emit again on feedback edges the cut crosses, each an input
  /// (a feedback edge) of the replay stage named by its topic: a recorded message waits until the kept
  /// stages have emitted as many messages there as the recording holds before it, so what answered a
  /// feedback message live (world.results after sequencer.actions) does not come before it.
  std::vector<std::string> gates;
};

/// Every channel (and schema) `path` defines, read through to the end. Throws McapError for a file that
/// is not MCAP, is corrupt, or was not closed (a replay needs the whole recording: the message names
/// the offset where it ends).
McapScan scan_recording(const std::string& path);

/// The channel of `scan` with this topic, checked as a replay input (check_recorded_channel) and for
/// `type` (when not empty or "any"): throws McapError naming the channel and `port`. Null when absent.
const McapChannelInfo* replay_channel(const McapScan& scan, const std::string& topic, const std::string& type, const std::string& port);

/// The run-time description of message type `name`: from any port of `graph` that declares it, else
/// from the lookup the program installed (the sgflow command installs its table of every schema type);
/// null when neither knows it.
const TypeInfo* find_graph_type(const GraphModel& graph, std::string_view name);
using MessageTypeLookup = const TypeInfo* (*)(std::string_view name);
void set_message_type_lookup(MessageTypeLookup lookup);

/// The builtin core.replay stage type: its contract (parameters; the loader adds the ports) and a
/// create() that only the loader's per-stage descriptor replaces (see complete_replay_stage).
StageDescriptor replay_stage_type();
inline constexpr std::string_view kReplayType = "core.replay";

/// The loader's part for a core.replay stage of a graph file: parses its `channels` parameter and opens
/// the file, giving the stage one output per channel typed as recorded (before edges are connected).
/// Returns the problems, empty when none.
std::string add_replay_ports(StageModel& stage);
/// After types are inferred: resolves each port's type and gives the stage a descriptor of its own,
/// owned by `model`. Returns the problem, empty when none.
std::string complete_replay_stage(GraphModel& model, std::size_t stage);

/// `--replay FILE --from STAGES`: the rewritten graph (see the top of this file). Empty `from`: every
/// stage that consumes a recorded edge. Throws std::runtime_error (McapError for the file) naming the
/// stage, edge or channel: an unknown stage, an edge entering the kept stages that FILE did not record,
/// a feedback edge crossing the cut that FILE did not record, a channel of another type.
GraphModel plan_replay(const GraphModel& graph, const std::string& path, const std::vector<std::string>& from, const std::string& rate);

}  // namespace sgflow::detail
