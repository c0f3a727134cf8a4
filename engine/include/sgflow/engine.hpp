// sgflow/engine.hpp: load, validate and run pipelines from code.
//
//   auto registry = sgflow::PluginRegistry::with_defaults();
//   auto pipeline = sgflow::Pipeline::from_file("graphs/counter.yaml", registry);  // throws ValidationError
//   sgflow::RunResult result = pipeline->run({.threads = 4});
//   std::cout << result.format_table();
#pragma once

#include <sgflow/plugin.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace sgflow {

/// One problem found in a graph file, printed as FILE:LINE:COL: message.
struct Diagnostic {
  std::string file;
  int line = 0;    ///< 1-based; 0 when the problem has no position
  int column = 0;  ///< 1-based
  std::string message;
  std::string str() const;
};

class ValidationError : public std::runtime_error {
 public:
  explicit ValidationError(std::vector<Diagnostic> diagnostics);
  const std::vector<Diagnostic>& diagnostics() const { return diagnostics_; }

 private:
  std::vector<Diagnostic> diagnostics_;
};

/// Where a stage type came from (for `sgflow plugins` and error messages).
struct StageTypeInfo {
  std::string type;
  std::string origin;  ///< plugin path, or "<builtin>"
  std::string plugin;  ///< plugin name from its table
  Contract contract;
};

/// Finds stage types along an ordered search path and owns the loaded plugin libraries.
/// Search order: entries added with Tier::kCommandLine, then kEnvironment (SGFLOW_PLUGIN_PATH), then the
/// graph file's `plugins:` list, then the build/install plugin directory. Within the path, the first
/// entry that provides a type wins. Entries are directories (every *.so in them, in name order) or .so
/// files. Looking up a type loads only what it needs: the entries up to the one that provides it, and of a
/// directory only the plugins whose type list (kept in the file by SGFLOW_PLUGIN, read without loading
/// it) names the type, or that carry no list; list_all() and closest() load everything.
class PluginRegistry {
 public:
  enum class Tier { kBuiltin = 0, kCommandLine = 1, kEnvironment = 2, kGraph = 3, kDefault = 4 };

  PluginRegistry();
  ~PluginRegistry();
  PluginRegistry(const PluginRegistry&) = delete;
  PluginRegistry& operator=(const PluginRegistry&) = delete;

  /// A registry with `extra_paths` (command line), SGFLOW_PLUGIN_PATH and the default plugin directory.
  static std::shared_ptr<PluginRegistry> with_defaults(const std::vector<std::string>& extra_paths = {});
  /// The build/install plugin directory: <dir of libsgflow.so>/sgflow/plugins.
  static std::string default_plugin_dir();

  void add_search_path(const std::string& path, Tier tier);
  /// Registers a stage type compiled into the calling program (tests, benchmarks, harness).
  void add_stage(StageDescriptor descriptor);

  /// Loads one plugin file now, as an entry of `tier`. Returns an empty string on success, else why it
  /// was refused (not found, not a plugin, ABI mismatch).
  std::string load_plugin(const std::string& path, Tier tier = Tier::kCommandLine);
  /// Loads a `scheme:path` entry now (`py:stages/x.py`: a file of Python stages; see
  /// register_source_loader in plugin.hpp). Returns an empty string on success, else why, starting
  /// "FILE:LINE: " when the problem is in the file. add_search_path takes such entries too.
  std::string load_source(const std::string& entry, Tier tier = Tier::kCommandLine);

  /// The descriptor of `type`, loading search-path entries lazily; nullptr when no entry provides it.
  const StageDescriptor* find(std::string_view type);
  /// Loads every search-path entry and lists every known type (first provider wins).
  std::vector<StageTypeInfo> list_all();
  /// One type's provider and contract, loading only the entries up to the first that provides it
  /// (as find); nullopt when none does.
  std::optional<StageTypeInfo> describe(std::string_view type);
  /// Known type names closest to `type` (for did-you-mean), best first.
  std::vector<std::string> closest(std::string_view type, std::size_t max_count = 3);
  /// The search-path entries in order, for error messages.
  std::vector<std::string> search_path() const;
  /// Plugins that were refused while scanning (path: why).
  std::vector<std::string> load_errors() const;
  /// The plugin files this registry has loaded (dlopen'ed), in order.
  std::vector<std::string> loaded_plugins() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

struct LoadOptions {
  /// `stage.param=value` overrides, applied before validation (as `--set`).
  std::vector<std::string> overrides;
};

struct RunOptions {
  int threads = 0;             ///< workers; 0 = the number of cores
  bool deterministic = false;  ///< one worker, stable order: identical outputs run after run
  std::string trace_path;      ///< write Chrome trace events (Perfetto) here when not empty
  bool quiet = false;          ///< no progress or log lines on stderr
  /// Called with every log line (default: stderr).
  std::function<void(std::string_view)> log;
  /// Progress line period on stderr (0 = none).
  std::chrono::milliseconds progress_period{0};
  /// Run only this partition of the graph; its edges to other partitions go over Fast DDS (empty: the
  /// whole graph in this process, every edge in-process).
  std::string partition;
  /// Names this run of a split graph in its DDS topics, so concurrent runs of one graph do not mix.
  /// Every partition of one run must use the same id.
  std::string run_id = "default";
  /// DDS domain of a partition run; -1: the graph's dds.domain (default 0). `--all-partitions` picks
  /// a free one per run when the graph sets none, so runs on one host stay apart.
  int dds_domain = -1;
  /// Record to this MCAP file (empty: no recording, unless the graph file has a `record:` section);
  /// see README.md "Recording and replaying".
  std::string record_path;
  /// With record_path empty, the graph file's `record:` section (if any) records the run; false: no
  /// recording whatever the file says (`sgflow run --no-record`).
  bool record_from_graph = true;
  /// Ports to record, "stage.port"; empty: every output port that has a consumer.
  std::vector<std::string> record_edges;
  std::string record_compression = "zstd";  ///< chunk compression: "zstd", "lz4" or "none"
  /// "block": an emitting worker waits while its queue to the writer is full (lossless); "drop": the
  /// message is not recorded and counted.
  std::string record_policy = "block";
  std::size_t record_queue = 4096;             ///< messages each worker's queue to the writer holds (one ring per worker and one shared by other threads)
  std::size_t record_chunk_bytes = 1u << 20;   ///< a chunk is written once its records reach this size
  /// "foxglove": image edges (sgflow.msg.RgbdFrame) also get a foxglove::CompressedImage channel (JPEG)
  /// that Foxglove shows; "": none.
  std::string record_viewer;
  /// Replay (README.md "Recording and replaying"): run only the stages `replay_from` names and those
  /// downstream of them, fed on the edges that enter them by the messages this MCAP file recorded
  /// there, headers included. Empty: no replay.
  std::string replay_path;
  /// The cut; empty: every stage that consumes a recorded edge.
  std::vector<std::string> replay_from;
  /// "recorded" (the recording's pace, from log-time deltas), "max" (as fast as backpressure allows) or
  /// a factor of the recorded pace ("2": twice as fast).
  std::string replay_rate = "max";
};

struct StageStats {
  std::string id;
  std::string type;
  std::uint64_t fired = 0;
  std::uint64_t messages_in = 0;
  std::uint64_t messages_out = 0;
  std::uint64_t dropped = 0;  ///< dropped by drop_oldest/latest queues and by sync alignment
  std::uint64_t errors = 0;   ///< errors skipped under on_error: skip
  double p50_us = 0;
  double p99_us = 0;
  std::uint64_t queue_high_water = 0;
  std::map<std::string, std::int64_t> counters;
};

struct RunResult {
  enum class Outcome { kCompleted, kInterrupted, kFailed };
  Outcome outcome = Outcome::kCompleted;
  /// Interrupted by a second stop request: queued messages were abandoned (counted as drops) instead
  /// of drained.
  bool abandoned = false;
  std::string error;  ///< names stage id, port and message sequence when Failed
  std::vector<StageStats> stages;
  double wall_seconds = 0;
  int threads = 0;
  /// Partition runs: the DDS locators the peer partitions announced (diagnostics; "SHM:..." by default).
  std::vector<std::string> peer_locators;
  /// Recording (RunOptions::record_path): messages written to the file and messages the `drop`
  /// policy did not record; the file's path (empty: no recording).
  std::string record_path;
  std::uint64_t record_messages = 0;
  std::uint64_t record_dropped = 0;
  std::uint64_t record_bytes = 0;  ///< size of the file when it was closed

  /// 0 completed, 1 failed, 130 interrupted.
  int exit_code() const;
  std::string format_table() const;
  const StageStats* stage(std::string_view id) const;
};

/// A loaded and validated graph.
class Pipeline {
 public:
  /// Loader limits: a larger file, or one nested deeper, is refused with a diagnostic before it is
  /// parsed further (a real graph is a few kilobytes and five or six levels deep; 4 MiB is about
  /// 75 000 stages, which take about 5 s and 550 MB to load and check on this machine).
  static constexpr std::size_t kMaxFileBytes = std::size_t{4} << 20;
  static constexpr int kMaxNestingDepth = 64;

  /// Loads and validates; throws ValidationError listing every problem at once.
  static std::unique_ptr<Pipeline> from_file(const std::string& path, std::shared_ptr<PluginRegistry> registry,
                                             const LoadOptions& options = {});
  /// As from_file, from text; `display_name` is used in diagnostics and `base_dir` resolves relative
  /// plugin paths.
  static std::unique_ptr<Pipeline> from_string(std::string_view yaml, const std::string& display_name,
                                               std::shared_ptr<PluginRegistry> registry,
                                               const LoadOptions& options = {}, const std::string& base_dir = ".");
  ~Pipeline();

  const std::string& name() const;
  std::vector<std::string> stage_ids() const;
  std::vector<std::string> partitions() const;
  /// The graph's dds.domain, or -1 when the graph does not set one.
  int dds_domain() const;
  /// Graphviz DOT of stages and typed edges.
  std::string to_dot() const;

  /// Runs to completion (or until request_stop / an error). May be called again for a fresh run.
  RunResult run(const RunOptions& options = {});
  /// Sets every record_* field of `options` from the graph file's `record:` section (path, edges,
  /// compression, policy, queue, chunk_bytes; the defaults for keys it leaves out). False, and
  /// `options` untouched, when the file has no such section.
  bool apply_record_section(RunOptions& options) const;
  /// Thread-safe: stops the sources; the graph drains and run() returns kInterrupted. A second call
  /// abandons queued messages.
  void request_stop();

  struct Impl;

 private:
  explicit Pipeline(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sgflow
