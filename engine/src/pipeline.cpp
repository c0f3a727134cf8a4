// Pipeline: a loaded, validated graph that can be run, rendered and inspected.
#include "graph_model.hpp"
#include "dds_transport.hpp"
#include "replay.hpp"
#include "scheduler.hpp"

#include <atomic>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

namespace sgflow {

namespace fs = std::filesystem;

struct Pipeline::Impl {
  std::shared_ptr<PluginRegistry> registry;  // outlives every stage instance created from it
  detail::GraphModel model;
  std::mutex mutex;
  detail::Scheduler* active = nullptr;
  std::atomic<int> stops_before_start{0};
};

Pipeline::Pipeline(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Pipeline::~Pipeline() = default;

std::unique_ptr<Pipeline> Pipeline::from_string(std::string_view yaml, const std::string& display_name,
                                                std::shared_ptr<PluginRegistry> registry, const LoadOptions& options,
                                                const std::string& base_dir) {
  if (!registry) registry = PluginRegistry::with_defaults();
  std::vector<Diagnostic> diagnostics;
  auto impl = std::make_unique<Impl>();
  impl->model = detail::load_graph(yaml, display_name, base_dir, *registry, options, diagnostics);
  if (!diagnostics.empty()) throw ValidationError(std::move(diagnostics));
  impl->registry = std::move(registry);
  return std::unique_ptr<Pipeline>(new Pipeline(std::move(impl)));
}

std::unique_ptr<Pipeline> Pipeline::from_file(const std::string& path, std::shared_ptr<PluginRegistry> registry,
                                              const LoadOptions& options) {
  auto refuse = [&](const std::string& why) { return ValidationError({Diagnostic{path, 0, 0, why}}); };
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (fs::is_directory(status)) throw refuse("is a directory, not a graph file");
  if (fs::is_regular_file(status)) {
    // Refused before it is read: parsing a 50 MB graph takes a minute and gigabytes.
    const auto size = fs::file_size(path, ec);
    if (!ec && size > kMaxFileBytes) {
      char buffer[96];
      std::snprintf(buffer, sizeof buffer, "is %.1f MiB; a graph file may be at most %zu MiB", static_cast<double>(size) / (1 << 20),
                    kMaxFileBytes >> 20);
      throw refuse(buffer);
    }
  }
  std::ifstream in(path);
  if (!in) throw refuse("cannot read the graph file (" + std::string(fs::exists(status) ? "permission denied" : "no such file") + ")");
  std::stringstream text;
  text << in.rdbuf();
  if (text.str().empty()) throw refuse("empty file (a graph file is a mapping with the keys name, plugins and stages)");
  const std::string base = fs::path(path).has_parent_path() ? fs::path(path).parent_path().string() : std::string(".");
  return from_string(text.str(), path, std::move(registry), options, base);
}

const std::string& Pipeline::name() const { return impl_->model.name; }

std::vector<std::string> Pipeline::stage_ids() const {
  std::vector<std::string> ids;
  for (const auto& s : impl_->model.stages) ids.push_back(s.id);
  return ids;
}

int Pipeline::dds_domain() const { return impl_->model.dds.domain_set ? impl_->model.dds.domain : -1; }

std::vector<std::string> Pipeline::partitions() const {
  std::set<std::string> names;
  for (const auto& s : impl_->model.stages) names.insert(s.partition);
  return {names.begin(), names.end()};
}

namespace {
// Whether two paths name one file: the same inode when both exist, else the same normalized path.
bool same_file(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ea, eb;
  if (fs::exists(a, ea) && fs::exists(b, eb)) return fs::equivalent(a, b, ea) && !ea;
  const fs::path ca = fs::weakly_canonical(a, ea), cb = fs::weakly_canonical(b, eb);
  if (ea || eb) return fs::path(a).lexically_normal() == fs::path(b).lexically_normal();
  return ca == cb;
}
}  // namespace

bool Pipeline::apply_record_section(RunOptions& options) const {
  const detail::RecordSettings& r = impl_->model.record;
  if (!r.present) return false;
  options.record_path = r.path;
  options.record_edges = r.edges;
  options.record_compression = r.compression;
  options.record_policy = r.policy;
  options.record_queue = r.queue;
  options.record_chunk_bytes = r.chunk_bytes;
  options.record_viewer = r.viewer;
  return true;
}

RunResult Pipeline::run(const RunOptions& given) {
  RunOptions from_graph;
  // A partition run leaves the section out: every partition would write the same file (--record FILE
  // records one partition's process).
  const bool graph_records = given.record_path.empty() && given.record_from_graph && impl_->model.record.present && given.partition.empty();
  if (graph_records) {
    from_graph = given;
    apply_record_section(from_graph);
  }
  const RunOptions& options = graph_records ? from_graph : given;
  if (!options.record_path.empty()) {
    // The recorder truncates its file before any replay reads: never the file a replay reads, whether
    // --replay's or a core.replay stage's (the same file through another name or a hard link too).
    std::vector<std::pair<std::string, std::string>> replayed_files;  // path, what reads it
    if (!options.replay_path.empty()) replayed_files.emplace_back(options.replay_path, "--replay");
    for (const auto& s : impl_->model.stages) {
      if (s.type == "core.replay") replayed_files.emplace_back(s.params.input_path("path"), "stage '" + s.id + "' (core.replay)");
    }
    for (const auto& [path, reader] : replayed_files) {
      if (!same_file(options.record_path, path)) continue;
      RunResult failed;
      failed.outcome = RunResult::Outcome::kFailed;
      failed.error = "the recording " + options.record_path + (graph_records ? " (the graph's record: section)" : "") +
                     " would overwrite the file being replayed by " + reader +
                     ": record to another file (--record) or not at all (--no-record)";
      std::lock_guard lock(impl_->mutex);
      impl_->stops_before_start = 0;
      return failed;
    }
  }
  // Stops requested before this call (between loading and running, as a SIGINT may come) count for
  // this run; they are cleared when it ends, so a later run starts afresh.
  const detail::GraphModel* model = &impl_->model;
  detail::PartitionPlan plan;  // declared before the scheduler: its DDS session outlives the proxies
  detail::GraphModel replayed;
  if (!options.replay_path.empty()) {
    RunResult failed;
    failed.outcome = RunResult::Outcome::kFailed;
    if (!options.partition.empty()) {
      failed.error = "--replay runs the whole graph in one process: not with --partition";
      return failed;
    }
    try {
      replayed = detail::plan_replay(impl_->model, options.replay_path, options.replay_from, options.replay_rate);
    } catch (const std::exception& e) {
      failed.error = e.what();
      std::lock_guard lock(impl_->mutex);
      impl_->stops_before_start = 0;
      return failed;
    }
    model = &replayed;
  }
  if (!options.partition.empty()) {
    try {
      plan = detail::plan_partition(impl_->model, options.partition, options.run_id, options.dds_domain,
                                    [this] { return impl_->stops_before_start.load() > 0; });
    } catch (const std::exception& e) {
      RunResult failed;
      std::lock_guard lock(impl_->mutex);
      // A stop while waiting for the peers is an interruption, not a failure.
      failed.outcome = impl_->stops_before_start.load() > 0 ? RunResult::Outcome::kInterrupted : RunResult::Outcome::kFailed;
      failed.error = "partition '" + options.partition + "': " + e.what();
      impl_->stops_before_start = 0;
      return failed;
    }
    model = &plan.model;
  }
  RunResult result;
  {
    detail::Scheduler scheduler(*model, options);
    {
      std::lock_guard lock(impl_->mutex);
      impl_->active = &scheduler;
      // The replay of earlier stops: the scheduler records them although it is not running yet.
      for (int i = std::min(impl_->stops_before_start.load(), 2); i > 0; --i) scheduler.request_stop();
    }
    result = scheduler.run();
    {
      std::lock_guard lock(impl_->mutex);
      impl_->active = nullptr;
      impl_->stops_before_start = 0;
    }
  }
  // A replay the engine had to stop (nothing downstream could take its next message) did not replay its
  // file: a failure, not a run that completed with fewer messages.
  if (result.outcome == RunResult::Outcome::kCompleted) {
    for (const auto& st : result.stages) {
      if (st.type != detail::kReplayType) continue;
      const auto planned = st.counters.find("in_file"), sent = st.counters.find("replayed");
      const std::int64_t n = sent == st.counters.end() ? 0 : sent->second;
      if (planned != st.counters.end() && n < planned->second) {
        result.outcome = RunResult::Outcome::kFailed;
        result.error = "stage '" + st.id + "' (core.replay): the replay stalled after " + std::to_string(n) + " of " + std::to_string(planned->second) +
                       " messages: nothing downstream could take the next one (a stage waiting for a message the file holds later, or a "
                       "recorded feedback edge that the kept stages did not answer)";
        break;
      }
    }
  }
  if (plan.session) {
    // The DDS side may know why a proxy failed (peer lost, schema mismatch) better than the stage did.
    result.peer_locators = detail::dds_session_locators(*plan.session);
    const std::string dds_error = detail::dds_session_error(*plan.session);
    if (!dds_error.empty() && result.outcome != RunResult::Outcome::kFailed) {
      result.outcome = RunResult::Outcome::kFailed;
      result.error = dds_error;
    }
  }
  return result;
}

void Pipeline::request_stop() {
  std::lock_guard lock(impl_->mutex);
  if (impl_->active != nullptr) impl_->active->request_stop();
  else ++impl_->stops_before_start;
}

namespace {
std::string dot_escape(std::string_view s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}
}  // namespace

std::string Pipeline::to_dot() const {
  const auto& m = impl_->model;
  std::ostringstream out;
  out << "digraph \"" << dot_escape(m.name) << "\" {\n  rankdir=LR;\n  node [shape=box, style=rounded, fontname=\"Helvetica\"];\n"
      << "  edge [fontname=\"Helvetica\", fontsize=10];\n";
  std::map<std::string, std::vector<std::size_t>> by_partition;
  for (std::size_t i = 0; i < m.stages.size(); ++i) by_partition[m.stages[i].partition].push_back(i);
  for (const auto& [partition, members] : by_partition) {
    const bool cluster = !partition.empty() && by_partition.size() > 1;
    if (cluster) out << "  subgraph \"cluster_" << dot_escape(partition) << "\" {\n    label=\"partition " << dot_escape(partition) << "\";\n";
    for (std::size_t i : members) {
      const auto& s = m.stages[i];
      out << (cluster ? "    " : "  ") << "\"" << dot_escape(s.id) << "\" [label=\"" << dot_escape(s.id) << "\\n" << dot_escape(s.type) << "\"];\n";
    }
    if (cluster) out << "  }\n";
  }
  for (const auto& e : m.edges) {
    const auto& from = m.stages[e.from_stage];
    const auto& to = m.stages[e.to_stage];
    out << "  \"" << dot_escape(from.id) << "\" -> \"" << dot_escape(to.id) << "\" [label=\""
        << dot_escape(from.contract.outputs[e.from_port].name) << " -> " << dot_escape(to.contract.inputs[e.to_port].name) << "\\n"
        << dot_escape(e.type);
    if (e.policy != detail::QueuePolicy::kBlock) out << "\\n" << detail::policy_name(e.policy) << "(" << e.depth << ")";
    out << "\"";
    if (e.feedback) out << ", style=dashed, constraint=false";
    out << "];\n";
  }
  out << "}\n";
  return out.str();
}

int RunResult::exit_code() const {
  switch (outcome) {
    case Outcome::kCompleted: return 0;
    case Outcome::kFailed: return 1;
    case Outcome::kInterrupted: return 130;
  }
  return 1;
}

const StageStats* RunResult::stage(std::string_view id) const {
  for (const auto& s : stages) {
    if (s.id == id) return &s;
  }
  return nullptr;
}

std::string RunResult::format_table() const {
  std::vector<std::vector<std::string>> rows;
  rows.push_back({"stage", "type", "fired", "in", "out", "drops", "errors", "p50 us", "p99 us", "queue hwm"});
  char buffer[32];
  auto fmt_us = [&](double v) {
    std::snprintf(buffer, sizeof buffer, v < 10 ? "%.2f" : v < 1000 ? "%.1f" : "%.0f", v);
    return std::string(buffer);
  };
  for (const auto& s : stages) {
    rows.push_back({s.id, s.type, std::to_string(s.fired), std::to_string(s.messages_in), std::to_string(s.messages_out),
                    std::to_string(s.dropped), std::to_string(s.errors), fmt_us(s.p50_us), fmt_us(s.p99_us),
                    std::to_string(s.queue_high_water)});
  }
  std::vector<std::size_t> width(rows[0].size(), 0);
  for (const auto& r : rows) {
    for (std::size_t c = 0; c < r.size(); ++c) width[c] = std::max(width[c], r[c].size());
  }
  std::string out;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t c = 0; c < rows[i].size(); ++c) {
      const std::string& cell = rows[i][c];
      const bool right = c >= 2;
      const std::string pad(width[c] - cell.size(), ' ');
      out += (c ? "  " : "") + (right ? pad + cell : cell + (c + 1 < rows[i].size() ? pad : ""));
    }
    out += '\n';
    if (i == 0) {
      std::size_t total = 0;
      for (auto w : width) total += w + 2;
      out += std::string(total - 2, '-') + '\n';
    }
  }
  for (const auto& s : stages) {
    for (const auto& [name, value] : s.counters) out += "  " + s.id + "." + name + " = " + std::to_string(value) + "\n";
  }
  if (!record_path.empty()) {
    out += "recorded " + std::to_string(record_messages) + " messages (" + std::to_string(record_bytes) + " bytes) to " + record_path;
    out += record_dropped > 0 ? ", " + std::to_string(record_dropped) + " not recorded (--record-policy drop)\n" : "\n";
  }
  std::snprintf(buffer, sizeof buffer, "%.3f", wall_seconds);
  out += std::string(outcome == Outcome::kCompleted ? "completed" : outcome == Outcome::kInterrupted ? "interrupted" : "failed") +
         " in " + buffer + " s on " + std::to_string(threads) + " worker" + (threads == 1 ? "" : "s") + "\n";
  return out;
}

}  // namespace sgflow
