// Graph file loading and validation: every problem is collected and reported at once as
// FILE:LINE:COL: message, before anything is constructed or run.
#include "graph_model.hpp"
#include "replay.hpp"

#include <yaml-cpp/depthguard.h>  // YAML::DeepRecursion
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_map>

namespace sgflow::detail {

namespace fs = std::filesystem;

std::string_view policy_name(QueuePolicy p) {
  switch (p) {
    case QueuePolicy::kBlock: return "block";
    case QueuePolicy::kDropOldest: return "drop_oldest";
    case QueuePolicy::kLatest: return "latest";
  }
  return "block";
}

std::size_t GraphModel::stage_index(std::string_view id) const {
  for (std::size_t i = 0; i < stages.size(); ++i) {
    if (stages[i].id == id) return i;
  }
  return static_cast<std::size_t>(-1);
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0u : 1u)});
      diagonal = up;
    }
  }
  return row[b.size()];
}


namespace {

Position position_of(const YAML::Node& node) {
  if (!node.IsDefined()) return {};  // a missing node has no mark (yaml-cpp throws for one)
  const YAML::Mark mark = node.Mark();
  if (mark.line < 0) return {};
  return {mark.line + 1, mark.column + 1};
}

std::string join(const std::vector<std::string>& items, std::string_view separator = ", ") {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i) out += separator;
    out += items[i];
  }
  return out;
}

bool valid_identifier(std::string_view id) {
  if (id.empty() || !(std::isalpha(static_cast<unsigned char>(id[0])) || id[0] == '_')) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

std::string nesting_message() {
  return "nested deeper than " + std::to_string(Pipeline::kMaxNestingDepth) + " levels (the limit of a graph file)";
}

/// The first node below `root` at a depth greater than `limit` (root: depth 1), else an undefined node;
/// `too_many` when the walk meets more than `max_nodes` nodes. yaml-cpp shares one node among all the
/// aliases (*a) of an anchor, so a few hundred bytes of nested aliases expand to 2^60 nodes for any walk;
/// the budget stops such a file here, before any later walk could hang on it. Iterative: the depth it
/// checks is what keeps later recursive walks shallow.
struct ShapeCheck {
  YAML::Node too_deep{YAML::NodeType::Undefined};
  bool too_many = false;
};
ShapeCheck check_shape(const YAML::Node& root, int limit, std::size_t max_nodes) {
  ShapeCheck out;
  std::vector<std::pair<YAML::Node, int>> stack{{root, 1}};
  std::size_t visited = 0;
  while (!stack.empty()) {
    auto [node, depth] = stack.back();
    stack.pop_back();
    if (++visited > max_nodes) {
      out.too_many = true;
      return out;
    }
    if (depth > limit) {
      out.too_deep = node;
      return out;
    }
    if (node.IsSequence()) {
      for (const auto& child : node) stack.emplace_back(child, depth + 1);
    } else if (node.IsMap()) {
      for (const auto& kv : node) {
        stack.emplace_back(kv.first, depth + 1);
        stack.emplace_back(kv.second, depth + 1);
      }
    }
  }
  return out;
}

class Loader {
 public:
  Loader(std::string display_name, std::string base_dir, PluginRegistry& registry, const LoadOptions& options,
         std::vector<Diagnostic>& diagnostics)
      : file_(std::move(display_name)), base_dir_(std::move(base_dir)), registry_(registry), options_(options),
        diagnostics_(diagnostics) {}

  GraphModel load(std::string_view text) {
    model_.file = file_;
    try {
      return load_unguarded(text);
    } catch (const YAML::Exception& e) {
      // Every access above checks the node's kind first; this is the net under them, so that a
      // structure no check foresaw is still a positioned diagnostic and never an escaped exception.
      const Position p = e.mark.is_null() ? context_ : Position{e.mark.line + 1, e.mark.column + 1};
      report(p, "unexpected YAML structure here (" + e.msg + ")");
      return std::move(model_);
    }
  }

 private:
  GraphModel load_unguarded(std::string_view text) {
    if (text.size() > Pipeline::kMaxFileBytes) {
      report({}, "is " + std::to_string(text.size() >> 20) + " MiB; a graph file may be at most " + std::to_string(Pipeline::kMaxFileBytes >> 20) + " MiB");
      return std::move(model_);
    }
    YAML::Node root;
    try {
      root = YAML::Load(std::string(text));
    } catch (const YAML::DeepRecursion& e) {
      report({e.mark.line + 1, e.mark.column + 1}, nesting_message());
      return std::move(model_);
    } catch (const YAML::ParserException& e) {
      report({e.mark.line + 1, e.mark.column + 1}, "malformed YAML: " + e.msg);
      return std::move(model_);
    }
    if (!root.IsDefined() || root.IsNull()) {
      report({1, 1}, "empty file (a graph file is a mapping with the keys name, plugins and stages)");
      return std::move(model_);
    }
    // A file without aliases has fewer nodes than bytes: more than that is an alias expansion.
    if (const ShapeCheck shape = check_shape(root, Pipeline::kMaxNestingDepth, Pipeline::kMaxFileBytes); shape.too_many) {
      report({1, 1}, "the document expands to more than " + std::to_string(Pipeline::kMaxFileBytes) +
                         " nodes through its aliases (*name); a graph file may not");
      return std::move(model_);
    } else if (shape.too_deep.IsDefined()) {
      report(position_of(shape.too_deep), nesting_message());
      return std::move(model_);
    }
    if (!root.IsMap()) {
      report(root.IsDefined() && !root.IsNull() ? position_of(root) : Position{1, 1},
             "a graph file is a mapping with the keys name, plugins and stages");
      return std::move(model_);
    }
    check_keys(root, {"name", "description", "plugins", "stages", "dds", "record"}, "the graph");
    if (auto dds = root["dds"]) parse_dds(dds);
    if (auto record = root["record"]) parse_record(record);
    if (auto name = root["name"]) {
      if (name.IsScalar()) model_.name = name.Scalar();
      else report(position_of(name), "'name' must be a string");
    } else {
      model_.name = fs::path(file_).stem().string();
    }
    if (auto plugins = root["plugins"]) load_plugins(plugins);
    parse_overrides();
    if (auto stages = root["stages"]; stages && stages.IsMap() && stages.size() > 0) {
      parse_stages(stages);
    } else if (stages && !stages.IsMap()) {
      report(position_of(stages), "'stages' must be a mapping of stage id to stage");
    } else {
      report(stages ? position_of(stages) : Position{1, 1}, "the graph has no stages");
    }
    for (const auto& o : overrides_) {
      if (!o.used) diagnostics_.push_back({"--set", 0, 0, "--set " + o.text + ": unknown stage '" + o.stage + "'" +
                                                              did_you_mean(o.stage, stage_ids())});
    }
    for (std::size_t i = 0; i < model_.stages.size(); ++i) {
      model_.stages[i].graph_index = i;
      model_.graph_stage_ids.push_back(model_.stages[i].id);
    }
    check_record_edges();
    // Every check runs, so one pass reports everything; checks skip what earlier problems left unknown.
    connect_edges();
    infer_types_and_check();
    for (std::size_t i = 0; i < model_.stages.size(); ++i) {
      if (model_.stages[i].descriptor == nullptr || model_.stages[i].type != kReplayType) continue;
      if (std::string problem = complete_replay_stage(model_, i); !problem.empty()) report(model_.stages[i].type_position, std::move(problem));
    }
    check_cycles();
    check_feedback();
    std::stable_sort(diagnostics_.begin(), diagnostics_.end(), [](const Diagnostic& a, const Diagnostic& b) {
      return std::tie(a.file, a.line, a.column) < std::tie(b.file, b.line, b.column);
    });
    return std::move(model_);
  }

  struct Override {
    std::string text, stage, param, value;
    bool used = false;
  };

  void report(Position p, std::string message) { diagnostics_.push_back({file_, p.line, p.column, std::move(message)}); }

  std::vector<std::string> stage_ids() const {
    std::vector<std::string> ids;
    for (const auto& s : model_.stages) ids.push_back(s.id);
    return ids;
  }

  // Unknown and duplicate keys of a mapping.
  void check_keys(const YAML::Node& map, const std::vector<std::string>& allowed, const std::string& owner) {
    std::map<std::string, Position> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      const std::string key = it->first.Scalar();
      const Position p = position_of(it->first);
      if (auto [where, fresh] = seen.emplace(key, p); !fresh) {
        report(p, owner + ": duplicate key '" + key + "' (first at line " + std::to_string(where->second.line) + ")");
      }
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        report(p, owner + ": unknown key '" + key + "'" + did_you_mean(key, allowed) + " (allowed: " + join(allowed) + ")");
      }
    }
  }

  void load_plugins(const YAML::Node& plugins) {
    if (!plugins.IsSequence()) {
      report(position_of(plugins), "'plugins' must be a list of plugin names or paths");
      return;
    }
    for (const auto& entry : plugins) {
      if (!entry.IsScalar()) {
        report(position_of(entry), "a 'plugins' entry must be a plugin name or a path");
        continue;
      }
      const std::string text = entry.Scalar();
      if (text.starts_with("py:")) {
        // A file of Python stages, beside the graph file (README "Writing a stage in Python").
        const std::string file = text.substr(3);
        const std::string resolved = file.empty() || fs::path(file).is_absolute() ? file : (fs::path(base_dir_) / file).lexically_normal().string();
        if (file.empty() || !fs::is_regular_file(resolved)) {
          report(position_of(entry), "Python stage file '" + file + "' not found (resolved to " + resolved + ")");
        } else if (std::string why = registry_.load_source("py:" + resolved, PluginRegistry::Tier::kGraph); !why.empty()) {
          report(position_of(entry), "in " + text + ": " + why);
        }
        continue;
      }
      std::string path;
      const bool is_path = text.find('/') != std::string::npos || text.ends_with(".so");
      if (is_path) {
        path = fs::path(text).is_absolute() ? text : (fs::path(base_dir_) / text).lexically_normal().string();
        if (!fs::exists(path)) {
          report(position_of(entry), "plugin '" + text + "' not found (resolved to " + path + ")");
          continue;
        }
      } else {
        // A bare name: lib<name>.so in the command-line, environment and default directories.
        std::vector<std::string> looked;
        for (const auto& dir : registry_.search_path()) {
          if (!fs::is_directory(dir)) continue;
          for (const std::string& file : {"lib" + text + ".so", text + ".so"}) {
            const auto candidate = (fs::path(dir) / file).string();
            looked.push_back(candidate);
            if (path.empty() && fs::exists(candidate)) path = candidate;
          }
        }
        if (path.empty()) {
          report(position_of(entry), "plugin '" + text + "' not found; looked for " +
                                         (looked.empty() ? std::string("lib") + text + ".so in no directory" : join(looked)));
          continue;
        }
      }
      if (fs::is_directory(path)) {
        registry_.add_search_path(path, PluginRegistry::Tier::kGraph);
      } else if (std::string why = registry_.load_plugin(path, PluginRegistry::Tier::kGraph); !why.empty()) {
        report(position_of(entry), why);
      }
    }
  }

  void parse_dds(const YAML::Node& dds) {
    if (!dds.IsMap()) {
      report(position_of(dds), "'dds' must be a mapping (transport, interfaces, initial_peers, domain, profile, peer_timeout_s, on_peer_lost, max_message_bytes)");
      return;
    }
    check_keys(dds, {"transport", "interfaces", "initial_peers", "domain", "profile", "peer_timeout_s", "on_peer_lost", "max_message_bytes"}, "dds");
    DdsSettings& d = model_.dds;
    auto scalar = [&](const char* key) -> std::optional<std::string> {
      YAML::Node n = dds[key];
      if (!n) return std::nullopt;
      if (!n.IsScalar()) {
        report(position_of(n), std::string("dds: '") + key + "' must be a single value");
        return std::nullopt;
      }
      return n.Scalar();
    };
    auto list = [&](const char* key, std::vector<std::string>& out) {
      YAML::Node n = dds[key];
      if (!n) return;
      if (!n.IsSequence()) {
        report(position_of(n), std::string("dds: '") + key + "' must be a list of IPv4 addresses");
        return;
      }
      out.clear();
      for (const auto& item : n) {
        const std::string v = item.IsScalar() ? item.Scalar() : "";
        unsigned a = 0, b = 0, c = 0, e = 0;
        char tail = 0;
        if (std::sscanf(v.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &e, &tail) != 4 || a > 255 || b > 255 || c > 255 || e > 255) {
          report(position_of(item), std::string("dds: '") + key + "' entry '" + v + "' is not an IPv4 address");
          continue;
        }
        out.push_back(v);
      }
    };
    if (auto v = scalar("transport")) {
      if (*v == "shm" || *v == "udp" || *v == "shm+udp") d.transport = *v;
      else report(position_of(dds["transport"]), "dds: invalid 'transport': '" + *v + "' (must be shm, udp or shm+udp)");
    }
    list("interfaces", d.interfaces);
    list("initial_peers", d.initial_peers);
    if (auto v = scalar("domain")) {
      auto n = parse_int(*v);
      if (!n || *n < 0 || *n > 232) report(position_of(dds["domain"]), "dds: invalid 'domain': '" + *v + "' (must be an integer in [0, 232])");
      else {
        d.domain = static_cast<int>(*n);
        d.domain_set = true;
      }
    }
    if (auto v = scalar("profile")) {
      d.profile = fs::path(*v).is_absolute() ? *v : (fs::path(base_dir_) / *v).lexically_normal().string();
      if (!fs::exists(d.profile)) report(position_of(dds["profile"]), "dds: profile file '" + *v + "' not found (resolved to " + d.profile + ")");
    }
    if (auto v = scalar("peer_timeout_s")) {
      auto t = parse_real(*v);
      if (!t || *t <= 0 || *t > 3600) report(position_of(dds["peer_timeout_s"]), "dds: invalid 'peer_timeout_s': '" + *v + "' (must be in (0, 3600])");
      else d.peer_timeout_s = *t;
    }
    if (auto v = scalar("on_peer_lost")) {
      if (*v == "stop" || *v == "wait") d.wait_for_lost_peer = *v == "wait";
      else report(position_of(dds["on_peer_lost"]), "dds: invalid 'on_peer_lost': '" + *v + "' (must be stop or wait)");
    }
    if (auto v = scalar("max_message_bytes")) {
      auto n = parse_int(*v);
      if (!n || *n < 1024 || *n > (1LL << 31)) report(position_of(dds["max_message_bytes"]), "dds: invalid 'max_message_bytes': '" + *v + "' (must be in [1024, 2147483648])");
      else d.max_message_bytes = static_cast<std::uint64_t>(*n);
    }
  }

  void parse_record(const YAML::Node& record) {
    static const std::vector<std::string> keys{"path", "edges", "compression", "policy", "queue", "chunk_bytes", "viewer"};
    if (!record.IsMap()) {
      report(position_of(record), "'record' must be a mapping (" + join(keys) + ")");
      return;
    }
    check_keys(record, keys, "record");
    RecordSettings& r = model_.record;
    r.position = position_of(record);
    auto scalar = [&](const char* key) -> std::optional<std::string> {
      YAML::Node n = record[key];
      if (!n) return std::nullopt;
      if (!n.IsScalar()) {
        report(position_of(n), std::string("record: '") + key + "' must be a single value");
        return std::nullopt;
      }
      return n.Scalar();
    };
    if (auto v = scalar("path"); v && !v->empty()) {
      r.path = *v;
      r.present = true;
    } else {
      report(record["path"] ? position_of(record["path"]) : position_of(record), "record: 'path' (the MCAP file to write) is required");
    }
    if (YAML::Node edges = record["edges"]) {
      if (!edges.IsSequence()) {
        report(position_of(edges), "record: 'edges' must be a list of stage.port outputs");
      } else {
        for (const auto& e : edges) {
          if (!e.IsScalar() || e.Scalar().find('.') == std::string::npos) {
            report(position_of(e), "record: an 'edges' entry must be stage.port");
            continue;
          }
          r.edges.push_back(e.Scalar());
          record_edge_positions_.push_back(position_of(e));
        }
      }
    }
    if (auto v = scalar("compression")) {
      if (*v == "zstd" || *v == "lz4" || *v == "none") r.compression = *v;
      else report(position_of(record["compression"]), "record: invalid 'compression': '" + *v + "' (must be zstd, lz4 or none)");
    }
    if (auto v = scalar("viewer")) {
      if (*v == "foxglove" || *v == "none") r.viewer = *v == "none" ? "" : *v;
      else report(position_of(record["viewer"]), "record: invalid 'viewer': '" + *v + "' (must be foxglove or none)");
    }
    if (auto v = scalar("policy")) {
      if (*v == "block" || *v == "drop") r.policy = *v;
      else report(position_of(record["policy"]), "record: invalid 'policy': '" + *v + "' (must be block or drop)");
    }
    if (auto v = scalar("queue")) {
      auto n = parse_int(*v);
      if (!n || *n < 1 || *n > (1LL << 24)) report(position_of(record["queue"]), "record: invalid 'queue': '" + *v + "' (must be an integer in [1, 16777216])");
      else r.queue = static_cast<std::size_t>(*n);
    }
    if (auto v = scalar("chunk_bytes")) {
      auto n = parse_int(*v);
      if (!n || *n < 1 || *n > (1LL << 31)) report(position_of(record["chunk_bytes"]), "record: invalid 'chunk_bytes': '" + *v + "' (must be an integer in [1, 2147483648])");
      else r.chunk_bytes = static_cast<std::size_t>(*n);
    }
  }

  // record.edges name outputs of the graph's stages (checked once the stages are known).
  void check_record_edges() {
    const RecordSettings& r = model_.record;
    for (std::size_t i = 0; i < r.edges.size(); ++i) {
      const std::string& name = r.edges[i];
      const auto dot = name.rfind('.');
      const std::string stage = name.substr(0, dot), port = name.substr(dot + 1);
      const std::size_t s = model_.stage_index(stage);
      if (s == std::string::npos) {
        report(record_edge_positions_[i], "record: edge '" + name + "': unknown stage '" + stage + "'" + did_you_mean(stage, stage_ids()));
        continue;
      }
      const StageModel& st = model_.stages[s];
      if (st.descriptor == nullptr) continue;  // its type is unknown: reported already
      std::vector<std::string> outputs;
      for (const auto& o : st.contract.outputs) outputs.push_back(o.name);
      if (std::find(outputs.begin(), outputs.end(), port) == outputs.end()) {
        report(record_edge_positions_[i], "record: edge '" + name + "': stage '" + stage + "' (" + st.type + ") has no output '" + port + "'" +
                                              did_you_mean(port, outputs) + " (its outputs: " + (outputs.empty() ? std::string("none") : join(outputs)) + ")");
      }
    }
  }

  void parse_overrides() {
    for (const auto& text : options_.overrides) {
      const auto eq = text.find('=');
      const auto dot = text.find('.');
      if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq) {
        diagnostics_.push_back({"--set", 0, 0, "--set " + text + ": expected stage.param=value"});
        continue;
      }
      overrides_.push_back({text, text.substr(0, dot), text.substr(dot + 1, eq - dot - 1), text.substr(eq + 1)});
    }
  }

  void parse_stages(const YAML::Node& stages) {
    std::map<std::string, Position> seen;
    for (auto it = stages.begin(); it != stages.end(); ++it) {
      StageModel stage;
      stage.id = it->first.Scalar();
      stage.position = position_of(it->first);
      context_ = stage.position;
      if (auto [where, fresh] = seen.emplace(stage.id, stage.position); !fresh) {
        report(stage.position, "duplicate stage id '" + stage.id + "' (first defined at line " +
                                   std::to_string(where->second.line) + ")");
        continue;
      }
      if (!valid_identifier(stage.id)) {
        report(stage.position, "stage id '" + stage.id + "' may contain only letters, digits, '_' and '-', and start with a letter or '_'");
      }
      parse_stage(it->second, stage);
      model_.stages.push_back(std::move(stage));
    }
  }

  void parse_stage(const YAML::Node& node, StageModel& stage) {
    const std::string owner = "stage '" + stage.id + "'";
    if (!node.IsMap()) {
      report(node.IsNull() ? stage.position : position_of(node), owner + " must be a mapping with at least 'type'");
      return;
    }
    check_keys(node, {"type", "params", "inputs", "sync", "partition", "on_error"}, owner);
    const YAML::Node type = node["type"];
    if (!type || !type.IsScalar() || type.Scalar().empty()) {
      report(type ? position_of(type) : stage.position, owner + " has no 'type' (the stage type, e.g. core.counter)");
    } else {
      stage.type = type.Scalar();
      stage.type_position = position_of(type);
      stage.descriptor = registry_.find(stage.type);
      if (stage.descriptor == nullptr) {
        std::string message = owner + ": unknown stage type '" + stage.type + "'";
        const auto close = registry_.closest(stage.type);
        if (!close.empty()) message += "; closest known types: " + join(close);
        message += "; searched: " + (registry_.search_path().empty() ? std::string("(nothing)") : join(registry_.search_path()));
        for (const auto& why : registry_.load_errors()) message += "; refused " + why;
        message += ". Add its plugin with --plugin-path, SGFLOW_PLUGIN_PATH or the graph's 'plugins:' list";
        report(stage.type_position, message);
      } else {
        try {
          stage.contract = stage.descriptor->contract();
        } catch (const std::exception& e) {
          report(stage.type_position, owner + ": the contract of type '" + stage.type + "' threw: " + e.what());
          stage.descriptor = nullptr;
        }
      }
    }
    if (auto sync = node["sync"]) {
      const std::string v = sync.IsScalar() ? sync.Scalar() : "";
      if (v == "all") stage.sync = SyncPolicy::kAll;
      else if (v == "latest") stage.sync = SyncPolicy::kLatest;
      else if (v == "any") stage.sync = SyncPolicy::kAny;
      else report(position_of(sync), owner + " has invalid 'sync': '" + v + "' (must be all, latest or any)");
    }
    if (auto on_error = node["on_error"]) {
      const std::string v = on_error.IsScalar() ? on_error.Scalar() : "";
      if (v == "stop") stage.on_error = OnError::kStop;
      else if (v == "skip") stage.on_error = OnError::kSkip;
      else report(position_of(on_error), owner + " has invalid 'on_error': '" + v + "' (must be stop or skip)");
    }
    if (auto partition = node["partition"]) {
      if (!partition.IsScalar() || !valid_identifier(partition.Scalar())) {
        report(position_of(partition), owner + " has invalid 'partition' (must be a name of letters, digits, '_' and '-')");
      } else {
        stage.partition = partition.Scalar();
      }
    }
    if (auto inputs = node["inputs"]) parse_inputs(inputs, stage);
    parse_params(node["params"], stage);
    // core.replay's outputs are the channels it is given, typed as its recording says.
    if (stage.descriptor != nullptr && stage.type == kReplayType) {
      if (std::string problem = add_replay_ports(stage); !problem.empty()) report(stage.type_position, std::move(problem));
    }
  }

  void parse_inputs(const YAML::Node& inputs, StageModel& stage) {
    const std::string owner = "stage '" + stage.id + "'";
    if (!inputs.IsMap()) {
      report(position_of(inputs), owner + ": 'inputs' must map each input port to 'stage.port' or {from: stage.port, ...}");
      return;
    }
    std::set<std::string> seen;
    for (auto it = inputs.begin(); it != inputs.end(); ++it) {
      InputSpec in;
      in.port = it->first.Scalar();
      const Position key_position = position_of(it->first);
      if (!seen.insert(in.port).second) {
        report(key_position, owner + ": input '" + in.port + "' is connected twice");
        continue;
      }
      stage.listed_inputs.push_back(in.port);
      const YAML::Node value = it->second;
      // Constructed, never assigned: yaml-cpp throws when a missing ("zombie") node is assigned.
      const YAML::Node from = value.IsMap() ? value["from"] : value;
      if (value.IsScalar()) {
      } else if (value.IsMap()) {
        check_keys(value, {"from", "policy", "depth", "feedback", "reliability", "max_message_bytes"}, owner + " input '" + in.port + "'");
        if (auto policy = value["policy"]) {
          const std::string v = policy.IsScalar() ? policy.Scalar() : "";
          if (v == "block") in.policy = QueuePolicy::kBlock;
          else if (v == "drop_oldest") in.policy = QueuePolicy::kDropOldest;
          else if (v == "latest") in.policy = QueuePolicy::kLatest;
          else report(position_of(policy), owner + " input '" + in.port + "' has invalid 'policy': '" + v +
                                              "' (must be block, drop_oldest or latest)" + did_you_mean(v, {"block", "drop_oldest", "latest"}));
        }
        if (auto depth = value["depth"]) {
          std::int64_t d = 0;
          const std::string v = depth.IsScalar() ? depth.Scalar() : "";
          auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), d);
          if (ec != std::errc() || end != v.data() + v.size() || d < 1 || d > 1'000'000) {
            report(position_of(depth), owner + " input '" + in.port + "' has invalid 'depth': '" + v + "' (must be an integer in [1, 1000000])");
          } else {
            in.depth = static_cast<std::size_t>(d);
          }
        }
        if (auto feedback = value["feedback"]) {
          const std::string v = feedback.IsScalar() ? feedback.Scalar() : "";
          if (v == "true") in.feedback = true;
          else if (v == "false") in.feedback = false;
          else report(position_of(feedback), owner + " input '" + in.port + "' has invalid 'feedback': '" + v + "' (must be true or false)");
        }
        if (auto reliability = value["reliability"]) {
          const std::string v = reliability.IsScalar() ? reliability.Scalar() : "";
          if (v == "best_effort") in.best_effort = true;
          else if (v == "reliable") in.best_effort = false;
          else report(position_of(reliability), owner + " input '" + in.port + "' has invalid 'reliability': '" + v +
                                                   "' (must be reliable or best_effort)" + did_you_mean(v, {"reliable", "best_effort"}));
          if (in.best_effort && in.policy == QueuePolicy::kBlock) {
            report(position_of(reliability), owner + " input '" + in.port +
                                                 "': 'reliability: best_effort' may lose messages, but policy 'block' is lossless: "
                                                 "use policy drop_oldest or latest with it");
          }
        }
        if (auto bytes = value["max_message_bytes"]) {
          auto n = parse_int(bytes.IsScalar() ? bytes.Scalar() : "");
          if (!n || *n < 1024 || *n > (1LL << 31)) {
            report(position_of(bytes), owner + " input '" + in.port + "' has invalid 'max_message_bytes': '" +
                                           (bytes.IsScalar() ? bytes.Scalar() : "") + "' (must be an integer in [1024, 2147483648])");
          } else {
            in.max_message_bytes = static_cast<std::uint64_t>(*n);
          }
        }
        if (!from) {
          // A misspelt key is the usual cause: name it beside the missing one.
          std::string hint;
          for (auto key = value.begin(); key != value.end() && hint.empty(); ++key) {
            const std::string k = key->first.IsScalar() ? key->first.Scalar() : "";
            if (k != "from" && edit_distance(k, "from") <= 2 && k.size() >= 2) hint = "; did you mean 'from' for '" + k + "'?";
          }
          report(key_position, owner + ": input '" + in.port + "' has no 'from' (the producer, as stage.port)" + hint);
          continue;
        }
      } else {
        report(position_of(value).line ? position_of(value) : key_position,
               owner + " input '" + in.port + "' must be 'stage.port' or {from: stage.port, policy, depth, feedback, reliability, max_message_bytes}");
        continue;
      }
      in.position = position_of(from);
      const std::string text = from.IsScalar() ? from.Scalar() : "";
      const auto dot = text.find('.');
      if (dot == std::string::npos || dot == 0 || dot + 1 == text.size()) {
        report(in.position, owner + " input '" + in.port + "': '" + text + "' is not of the form stage.port");
        continue;
      }
      in.from_stage = text.substr(0, dot);
      in.from_port = text.substr(dot + 1);
      if (in.policy == QueuePolicy::kLatest) in.depth = 1;
      stage.inputs.push_back(std::move(in));
    }
  }

  static std::optional<std::int64_t> parse_int(const std::string& s) {
    std::int64_t v = 0;
    auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
    return v;
  }
  static std::optional<double> parse_real(const std::string& s) {
    if (s == ".inf" || s == "+.inf") return HUGE_VAL;
    if (s == "-.inf") return -HUGE_VAL;
    std::istringstream in(s);
    in.imbue(std::locale::classic());
    double v = 0;
    in >> v;
    if (in.fail() || !in.eof()) return std::nullopt;
    return v;
  }
  static std::optional<bool> parse_bool(const std::string& s) {
    if (s == "true" || s == "True" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "False" || s == "no" || s == "off") return false;
    return std::nullopt;
  }

  // Converts a YAML value to the declared type; empty optional + reason on failure.
  static std::optional<ParamValue> convert(const YAML::Node& node, ParamType type, std::string& why) {
    auto scalar_list = [&](auto parse) -> std::optional<std::vector<typename decltype(parse(std::string()))::value_type>> {
      using Element = typename decltype(parse(std::string()))::value_type;
      if (!node.IsSequence()) return std::nullopt;
      std::vector<Element> out;
      for (const auto& item : node) {
        if (!item.IsScalar()) return std::nullopt;
        auto v = parse(item.Scalar());
        if (!v) return std::nullopt;
        out.push_back(*v);
      }
      return out;
    };
    const std::string expected = std::string(param_type_name(type));
    const std::string got = node.IsScalar() ? "'" + node.Scalar() + "'" : node.IsSequence() ? "a list" : node.IsMap() ? "a mapping" : "nothing";
    why = "must be of type " + expected + ", got " + got;
    switch (type) {
      case ParamType::kBool:
        if (node.IsScalar()) if (auto v = parse_bool(node.Scalar())) return ParamValue(*v);
        return std::nullopt;
      case ParamType::kInt:
        if (node.IsScalar()) if (auto v = parse_int(node.Scalar())) return ParamValue(*v);
        return std::nullopt;
      case ParamType::kReal:
        if (node.IsScalar()) if (auto v = parse_real(node.Scalar())) return ParamValue(*v);
        return std::nullopt;
      case ParamType::kString:
        if (node.IsScalar()) return ParamValue(node.Scalar());
        return std::nullopt;
      case ParamType::kIntList:
        if (auto v = scalar_list(parse_int)) return ParamValue(std::move(*v));
        return std::nullopt;
      case ParamType::kRealList:
        if (auto v = scalar_list(parse_real)) return ParamValue(std::move(*v));
        return std::nullopt;
      case ParamType::kStringList:
        if (auto v = scalar_list([](const std::string& s) { return std::optional<std::string>(s); })) return ParamValue(std::move(*v));
        return std::nullopt;
    }
    return std::nullopt;
  }

  void parse_params(const YAML::Node& params, StageModel& stage) {
    const std::string owner = "stage '" + stage.id + "'";
    std::map<std::string, ParamValue, std::less<>> values;
    std::map<std::string, std::pair<YAML::Node, Position>> given;
    if (params) {
      if (!params.IsMap()) {
        report(position_of(params), owner + ": 'params' must be a mapping of parameter name to value");
      } else {
        std::set<std::string> seen;
        for (auto it = params.begin(); it != params.end(); ++it) {
          const std::string key = it->first.Scalar();
          if (!seen.insert(key).second) {
            report(position_of(it->first), owner + ": parameter '" + key + "' is set twice");
            continue;
          }
          given[key] = {it->second, position_of(it->second).line ? position_of(it->second) : position_of(it->first)};
        }
      }
    }
    for (auto& o : overrides_) {
      if (o.stage != stage.id) continue;
      o.used = true;
      YAML::Node value;
      try {
        value = YAML::Load(o.value);
      } catch (const YAML::Exception&) {
        value = YAML::Node(o.value);
      }
      if (!value.IsDefined() || value.IsNull()) value = YAML::Node(o.value);
      given[o.param] = {value, Position{-1, 0}};
    }
    if (stage.descriptor == nullptr) return;  // the type is unknown: its parameters cannot be checked
    std::vector<std::string> names;
    for (const auto& spec : stage.contract.params) names.push_back(spec.name);
    for (const auto& [key, entry] : given) {
      const auto& [node, where] = entry;
      // Captured through plain references: clang 14 (the fuzz build) cannot capture structured bindings.
      auto emit = [&, &name = key, &at = where](const std::string& text) {
        if (at.line == -1) diagnostics_.push_back({"--set", 0, 0, "--set " + stage.id + "." + name + ": " + text});
        else report(at, text);
      };
      const ParamSpec* spec = stage.contract.find_param(key);
      if (spec == nullptr) {
        emit(owner + " (" + stage.type + ") has no parameter '" + key + "'" + did_you_mean(key, names) +
             (names.empty() ? " (it takes none)" : " (parameters: " + join(names) + ")"));
        continue;
      }
      std::string why;
      auto value = convert(node, spec->type, why);
      if (!value) {
        emit(owner + " has invalid '" + key + "': " + why);
        continue;
      }
      if (std::string problem = spec->check(*value); !problem.empty()) {
        emit(owner + " has invalid '" + key + "': " + format_param(*value) + " (" + problem + ")");
        continue;
      }
      values[key] = std::move(*value);
    }
    for (const auto& spec : stage.contract.params) {
      if (values.count(spec.name) || given.count(spec.name)) continue;
      if (spec.required()) {
        report(stage.position, owner + " (" + stage.type + ") is missing required parameter '" + spec.name + "' (" +
                                   std::string(param_type_name(spec.type)) + ": " + spec.doc + ")");
      } else {
        values[spec.name] = *spec.default_value;
      }
    }
    stage.params = Params(std::move(values));
    stage.params.set_base_dir(base_dir_);
  }

  void connect_edges() {
    // Ids to indices once: a search per edge made loading quadratic (150 000 stages took 73 s).
    std::unordered_map<std::string_view, std::size_t> index_of;
    index_of.reserve(model_.stages.size());
    for (std::size_t i = 0; i < model_.stages.size(); ++i) index_of.emplace(model_.stages[i].id, i);
    for (std::size_t consumer = 0; consumer < model_.stages.size(); ++consumer) {
      StageModel& stage = model_.stages[consumer];
      if (stage.descriptor == nullptr) continue;
      const std::string owner = "stage '" + stage.id + "'";
      for (const InputSpec& in : stage.inputs) {
        const auto& inputs = stage.contract.inputs;
        auto port = std::find_if(inputs.begin(), inputs.end(), [&](const PortSpec& p) { return p.name == in.port; });
        bool ok = true;
        if (port == inputs.end()) {
          std::vector<std::string> names;
          for (const auto& p : inputs) names.push_back(p.name);
          report(in.position, owner + " (" + stage.type + ") has no input '" + in.port + "'" + did_you_mean(in.port, names) +
                                  (names.empty() ? " (it is a source and takes no inputs)" : " (inputs: " + join(names) + ")"));
          ok = false;
        }
        const auto found = index_of.find(in.from_stage);
        const std::size_t producer = found == index_of.end() ? static_cast<std::size_t>(-1) : found->second;
        if (producer == static_cast<std::size_t>(-1)) {
          report(in.position, owner + " input '" + in.port + "': unknown stage '" + in.from_stage + "'" + did_you_mean(in.from_stage, stage_ids()));
          continue;
        }
        const StageModel& from = model_.stages[producer];
        if (from.descriptor == nullptr) continue;
        const auto& outputs = from.contract.outputs;
        auto out = std::find_if(outputs.begin(), outputs.end(), [&](const PortSpec& p) { return p.name == in.from_port; });
        if (out == outputs.end()) {
          std::vector<std::string> names;
          for (const auto& p : outputs) names.push_back(p.name);
          report(in.position, owner + " input '" + in.port + "': stage '" + from.id + "' (" + from.type + ") has no output '" +
                                  in.from_port + "'" + did_you_mean(in.from_port, names) +
                                  (names.empty() ? " (it is a sink)" : " (outputs: " + join(names) + ")"));
          ok = false;
        }
        if (!ok) continue;
        EdgeModel edge;
        edge.from_stage = producer;
        edge.from_port = static_cast<std::size_t>(out - outputs.begin());
        edge.to_stage = consumer;
        edge.to_port = static_cast<std::size_t>(port - inputs.begin());
        edge.policy = in.policy;
        edge.depth = in.depth;
        edge.feedback = in.feedback;
        edge.best_effort = in.best_effort;
        edge.max_message_bytes = in.max_message_bytes;
        model_.edges.push_back(edge);
      }
    }
  }

  const InputSpec& spec_of(const EdgeModel& e) const {
    const StageModel& s = model_.stages[e.to_stage];
    const std::string& port = s.contract.inputs[e.to_port].name;
    return *std::find_if(s.inputs.begin(), s.inputs.end(), [&](const InputSpec& in) { return in.port == port; });
  }

  void infer_types_and_check() {
    for (auto& s : model_.stages) {
      s.output_types.clear();
      for (const auto& p : s.contract.outputs) s.output_types.push_back(p.type);
    }
    // An "any" output with type_from takes the type of what is connected to that input; iterate to a
    // fixed point so chains of generic stages resolve.
    for (std::size_t round = 0; round <= model_.stages.size(); ++round) {
      bool changed = false;
      for (const auto& e : model_.edges) {
        StageModel& consumer = model_.stages[e.to_stage];
        const std::string& carried = model_.stages[e.from_stage].output_types[e.from_port];
        for (std::size_t o = 0; o < consumer.contract.outputs.size(); ++o) {
          const PortSpec& out = consumer.contract.outputs[o];
          if (out.type_from == consumer.contract.inputs[e.to_port].name && consumer.output_types[o] != carried) {
            consumer.output_types[o] = carried;
            changed = true;
          }
        }
      }
      if (!changed) break;
    }
    for (auto& e : model_.edges) {
      const StageModel& from = model_.stages[e.from_stage];
      const StageModel& to = model_.stages[e.to_stage];
      const std::string& carried = from.output_types[e.from_port];
      const PortSpec& port = to.contract.inputs[e.to_port];
      e.type = carried;
      if (port.type != kAnyType && carried != kAnyType && carried != port.type && from.type == kReplayType && from.descriptor != nullptr) {
        const PortSpec& out = from.contract.outputs[e.from_port];
        report(spec_of(e).position, "stage '" + to.id + "': input '" + port.name + "' expects " + port.type + " but core.replay stage '" +
                                        from.id + "' maps its port '" + out.name + "' to a recorded " + out.doc + " that carries " + carried);
      } else if (port.type != kAnyType && carried != kAnyType && carried != port.type) {
        report(spec_of(e).position, "stage '" + to.id + "': input '" + port.name + "' expects " + port.type + " but '" + from.id +
                                        "." + from.contract.outputs[e.from_port].name + "' carries " + carried);
      }
    }
    for (std::size_t i = 0; i < model_.stages.size(); ++i) {
      const StageModel& s = model_.stages[i];
      for (std::size_t p = 0; p < s.contract.inputs.size(); ++p) {
        const PortSpec& port = s.contract.inputs[p];
        if (port.optional) continue;
        // Listed in the file counts as connected: a broken connection was reported already. So does a
        // stage with a misspelt input port, whose did-you-mean already names the port.
        const bool listed = std::find(s.listed_inputs.begin(), s.listed_inputs.end(), port.name) != s.listed_inputs.end();
        const bool misspelt = std::any_of(s.listed_inputs.begin(), s.listed_inputs.end(),
                                          [&](const std::string& name) { return s.contract.find_input(name) == nullptr; });
        if (!listed && !misspelt) {
          report(s.position, "stage '" + s.id + "' (" + s.type + "): required input '" + port.name + "' (" + port.type +
                                 ") is not connected");
        }
      }
    }
  }

  // Strongly connected components over every edge, feedback included (Kosaraju, iterative).
  std::vector<std::size_t> components() const {
    const std::size_t n = model_.stages.size();
    std::vector<std::vector<std::size_t>> next(n), prev(n);
    for (const auto& e : model_.edges) {
      next[e.from_stage].push_back(e.to_stage);
      prev[e.to_stage].push_back(e.from_stage);
    }
    std::vector<std::size_t> order;
    std::vector<char> seen(n, 0);
    for (std::size_t start = 0; start < n; ++start) {
      if (seen[start]) continue;
      std::vector<std::pair<std::size_t, std::size_t>> frames{{start, 0}};
      seen[start] = 1;
      while (!frames.empty()) {
        auto& [node, cursor] = frames.back();
        if (cursor == next[node].size()) {
          order.push_back(node);
          frames.pop_back();
          continue;
        }
        const std::size_t to = next[node][cursor++];
        if (!seen[to]) {
          seen[to] = 1;
          frames.push_back({to, 0});
        }
      }
    }
    constexpr std::size_t kNone = static_cast<std::size_t>(-1);
    std::vector<std::size_t> component(n, kNone);
    std::size_t count = 0;
    for (auto it = order.rbegin(); it != order.rend(); ++it) {
      if (component[*it] != kNone) continue;
      std::vector<std::size_t> stack{*it};
      component[*it] = count;
      while (!stack.empty()) {
        const std::size_t node = stack.back();
        stack.pop_back();
        for (std::size_t from : prev[node]) {
          if (component[from] == kNone) {
            component[from] = count;
            stack.push_back(from);
          }
        }
      }
      ++count;
    }
    return component;
  }

  // A feedback edge closes a cycle: its consumer leads back to its producer. One that closes none waits on
  // nothing a loop sends, and a stage whose every input is a feedback edge fires on its own, as a source,
  // with nothing on its inputs: a required one would be missing (the run crashed on it, issue 26).
  void check_feedback() {
    if (std::none_of(model_.edges.begin(), model_.edges.end(), [](const EdgeModel& e) { return e.feedback; })) return;
    const std::vector<std::size_t> component = components();
    std::vector<char> forward(model_.stages.size(), 0);
    for (const auto& e : model_.edges) forward[e.to_stage] |= e.feedback ? 0 : 1;
    for (const auto& e : model_.edges) {
      if (!e.feedback) continue;
      const StageModel& to = model_.stages[e.to_stage];
      const StageModel& from = model_.stages[e.from_stage];
      const PortSpec& port = to.contract.inputs[e.to_port];
      const std::string owner = "stage '" + to.id + "' input '" + port.name + "'";
      if (component[e.to_stage] != component[e.from_stage]) {
        report(spec_of(e).position, owner + " is marked 'feedback: true', but nothing leads from '" + to.id + "' back to '" + from.id +
                                        "', so it closes no cycle: remove 'feedback: true' (it marks the edge that closes a loop)");
      } else if (!forward[e.to_stage] && !port.optional) {
        report(spec_of(e).position, "stage '" + to.id + "' (" + to.type + "): every input is a feedback edge, so it fires on its own, as a source, "
                                        "with nothing yet on its required input '" + port.name + "'; give it a forward input from outside the loop");
      }
    }
  }

  void check_cycles() {
    const std::size_t n = model_.stages.size();
    std::vector<std::vector<std::size_t>> next(n);
    for (std::size_t i = 0; i < model_.edges.size(); ++i) {
      if (!model_.edges[i].feedback) next[model_.edges[i].from_stage].push_back(i);
    }
    std::vector<int> color(n, 0);  // 0 new, 1 on the stack, 2 done
    std::vector<std::size_t> stack_edges;
    std::set<std::set<std::size_t>> reported;
    // Iterative DFS keeps deep generated graphs off the call stack.
    for (std::size_t start = 0; start < n; ++start) {
      if (color[start]) continue;
      std::vector<std::pair<std::size_t, std::size_t>> frames{{start, 0}};
      color[start] = 1;
      while (!frames.empty()) {
        auto& [node, cursor] = frames.back();
        if (cursor == next[node].size()) {
          color[node] = 2;
          frames.pop_back();
          if (!stack_edges.empty()) stack_edges.pop_back();
          continue;
        }
        const std::size_t edge = next[node][cursor++];
        const std::size_t to = model_.edges[edge].to_stage;
        if (color[to] == 0) {
          color[to] = 1;
          stack_edges.push_back(edge);
          frames.push_back({to, 0});
        } else if (color[to] == 1) {
          // The cycle: edges on the stack from the one leaving `to`, plus this edge.
          std::vector<std::size_t> cycle;
          std::size_t k = stack_edges.size();
          while (k > 0 && model_.edges[stack_edges[k - 1]].to_stage != to) --k;
          for (std::size_t j = (k > 0 ? k : 0); j < stack_edges.size(); ++j) cycle.push_back(stack_edges[j]);
          if (to == start && k == 0) cycle.assign(stack_edges.begin(), stack_edges.end());
          cycle.push_back(edge);
          std::set<std::size_t> members;
          std::string path = model_.stages[to].id;
          for (std::size_t e : cycle) {
            members.insert(model_.edges[e].to_stage);
            path += " -> " + model_.stages[model_.edges[e].to_stage].id;
          }
          if (reported.insert(members).second) {
            report(spec_of(model_.edges[edge]).position,
                   "cycle " + path + " has no feedback edge; mark one of its inputs with 'feedback: true'");
          }
        }
      }
    }
  }

  std::string file_;
  std::string base_dir_;
  PluginRegistry& registry_;
  const LoadOptions& options_;
  std::vector<Diagnostic>& diagnostics_;
  std::vector<Override> overrides_;
  std::vector<Position> record_edge_positions_;  // of each record.edges entry kept
  GraphModel model_;
  Position context_{1, 1};  // where the stage being read starts, for diagnostics without a mark
};

}  // namespace

GraphModel load_graph(std::string_view text, const std::string& display_name, const std::string& base_dir,
                      PluginRegistry& registry, const LoadOptions& options, std::vector<Diagnostic>& diagnostics) {
  Loader loader(display_name, base_dir, registry, options, diagnostics);
  return loader.load(text);
}

}  // namespace sgflow::detail

namespace sgflow {

std::string did_you_mean(std::string_view word, const std::vector<std::string>& candidates) {
  std::size_t best = static_cast<std::size_t>(-1);
  const std::string* choice = nullptr;
  for (const auto& c : candidates) {
    const std::size_t d = detail::edit_distance(word, c);
    if (d < best) {
      best = d;
      choice = &c;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  if (choice == nullptr || best > limit) return {};
  return "; did you mean '" + *choice + "'?";
}

}  // namespace sgflow
