// Internal: the parsed and validated form of a graph file.
#pragma once

#include <sgflow/text.hpp>

#include <sgflow/engine.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace sgflow::detail {

enum class QueuePolicy { kBlock, kDropOldest, kLatest };
enum class SyncPolicy { kAll, kLatest, kAny };
enum class OnError { kStop, kSkip };

std::string_view policy_name(QueuePolicy p);

struct Position {
  int line = 0;  // 1-based, 0 = unknown
  int column = 0;
};

inline constexpr std::size_t kDefaultDepth = 16;

/// One connection into a stage input, as written in the file.
struct InputSpec {
  std::string port;
  std::string from_stage;
  std::string from_port;
  QueuePolicy policy = QueuePolicy::kBlock;
  std::size_t depth = kDefaultDepth;
  bool feedback = false;
  bool best_effort = false;             // DDS reliability when the edge crosses partitions
  std::uint64_t max_message_bytes = 0;  // largest message across DDS; 0 = the dds: section's
  Position position;  // of the value naming the source
};

inline constexpr std::string_view kDefaultPartition = "main";

/// The graph file's `dds:` section: how partitions of a split graph find each other.
struct DdsSettings {
  std::string transport = "shm";  // shm | udp | shm+udp
  std::vector<std::string> interfaces{"127.0.0.1"};
  std::vector<std::string> initial_peers{"127.0.0.1"};
  int domain = 0;
  bool domain_set = false;  // the file names a domain
  std::string profile;  // Fast DDS XML profile file; its participant profile "sgflow" is used
  double peer_timeout_s = 10.0;
  bool wait_for_lost_peer = false;  // on_peer_lost: wait (else stop)
  std::uint64_t max_message_bytes = 8u << 20;
};

/// The graph file's `record:` section (README "Recording and replaying"); RunOptions' record fields.
struct RecordSettings {
  bool present = false;
  Position position;  // of the `record` key
  std::string path;
  std::vector<std::string> edges;
  std::string compression = "zstd";
  std::string policy = "block";
  std::size_t queue = 4096;
  std::size_t chunk_bytes = 1u << 20;
  std::string viewer;  // "" or "foxglove"
};

struct StageModel {
  std::string id;
  std::size_t graph_index = 0;  // index in the whole graph (what Header::origin holds)
  std::string type;
  Position position;       // of the id key
  Position type_position;  // of the type value
  SyncPolicy sync = SyncPolicy::kAll;
  OnError on_error = OnError::kStop;
  std::string partition{kDefaultPartition};
  std::vector<InputSpec> inputs;  // in file order
  std::vector<std::string> listed_inputs;  // every port named under inputs:, well-formed or not
  const StageDescriptor* descriptor = nullptr;
  Contract contract;
  Params params;
  std::vector<std::string> output_types;  // resolved (an "any" output takes its input's type)
};

/// A validated edge: producer output -> consumer input.
struct EdgeModel {
  std::size_t from_stage = 0;
  std::size_t from_port = 0;  // index into the producer's contract outputs
  std::size_t to_stage = 0;
  std::size_t to_port = 0;  // index into the consumer's contract inputs
  QueuePolicy policy = QueuePolicy::kBlock;
  std::size_t depth = kDefaultDepth;
  bool feedback = false;
  bool best_effort = false;             // crossing partitions: BEST_EFFORT instead of RELIABLE
  std::uint64_t max_message_bytes = 0;  // crossing partitions: sizes shared memory; 0 = dds.max_message_bytes
  std::string type;
};

struct GraphModel {
  std::string file;
  std::string name;
  std::vector<StageModel> stages;
  std::vector<EdgeModel> edges;
  std::vector<std::string> graph_stage_ids;  // every stage id of the whole graph, by graph_index
  DdsSettings dds;
  RecordSettings record;
  /// Descriptors made for single stages of this model (core.replay's, typed by its recording); stages
  /// point into them, copies of the model share them.
  std::vector<std::shared_ptr<const StageDescriptor>> owned_descriptors;
  std::size_t stage_index(std::string_view id) const;  // npos when absent
};

/// Parses and validates. Fills `diagnostics` with every problem; the model is usable when it stays empty.
GraphModel load_graph(std::string_view text, const std::string& display_name, const std::string& base_dir,
                      PluginRegistry& registry, const LoadOptions& options, std::vector<Diagnostic>& diagnostics);

/// Levenshtein distance (for did-you-mean).
std::size_t edit_distance(std::string_view a, std::string_view b);
using sgflow::did_you_mean;  // sgflow/text.hpp

}  // namespace sgflow::detail
