// The stage harness: the stage under test runs inside a real three-part graph
//   harness_feed --(one output per fed input)--> stage --(each output)--> capture_<port>
// through the same loader, validator and scheduler as any pipeline.
#include <sgflow/testing.hpp>

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <system_error>
#include <unistd.h>
#include <atomic>
#include <map>
#include <mutex>
#include <numeric>
#include <stdexcept>

namespace sgflow::testing {

namespace {

// The folders scratch_dir made, each with the process that made it, removed at exit.
struct ScratchDirs {
  std::mutex mutex;
  std::vector<std::pair<std::filesystem::path, pid_t>> dirs;
  ~ScratchDirs() {
    const char* keep = std::getenv("SGFLOW_KEEP_TEST_DIRS");
    if (keep != nullptr && std::string(keep) == "1") return;
    for (const auto& [dir, maker] : dirs) {
      std::error_code ignored;
      if (maker == ::getpid()) std::filesystem::remove_all(dir, ignored);
    }
  }
};

ScratchDirs& scratch_dirs() {
  static ScratchDirs dirs;
  return dirs;
}

}  // namespace

std::string scratch_dir(const std::string& name) {
  ScratchDirs& s = scratch_dirs();
  const pid_t self = ::getpid();
  // Absolute, so that removal at exit does not depend on the working directory then.
  const auto dir = std::filesystem::absolute(std::filesystem::temp_directory_path() / ("sgflow-test-" + name + "-" + std::to_string(self)));
  std::lock_guard lock(s.mutex);
  const bool made = std::any_of(s.dirs.begin(), s.dirs.end(), [&](const auto& d) { return d.first == dir && d.second == self; });
  if (!made) {
    std::filesystem::remove_all(dir);
    s.dirs.emplace_back(dir, self);
  }
  std::filesystem::create_directories(dir);  // again if a test removed it
  return dir.string();
}

namespace {
std::atomic<int> g_harness_counter{0};

struct Feed {
  std::string port;
  Packet packet;
};
}  // namespace

struct StageHarness::Impl {
  std::shared_ptr<PluginRegistry> registry;
  YAML::Node snippet;
  std::string type;
  int uid = 0;
  std::vector<Feed> feeds;
  std::map<std::string, std::uint64_t, std::less<>> next_sequence;
  std::vector<std::string> overrides;
  std::map<std::string, std::size_t, std::less<>> stop_after;
  Contract contract;
  std::mutex outputs_mutex;
  std::map<std::string, std::vector<Packet>, std::less<>> outputs;
  std::unique_ptr<Pipeline> pipeline;
  RunResult result;
};

namespace {

class FeedStage : public Stage {
 public:
  FeedStage(StageHarness::Impl* impl) : impl_(impl) {}
  Status process(Context& ctx) override {
    if (next_ >= impl_->feeds.size()) return Status::stop();
    const Feed& f = impl_->feeds[next_++];
    Packet p = f.packet;
    p.header.stamp_ns = ctx.default_header().stamp_ns;
    p.header.origin = ctx.default_header().origin;
    ctx.emit_packet(f.port, std::move(p));
    return next_ >= impl_->feeds.size() ? Status::stop() : Status::ok();
  }

 private:
  StageHarness::Impl* impl_;
  std::size_t next_ = 0;
};

class CaptureStage : public Stage {
 public:
  CaptureStage(StageHarness::Impl* impl, std::string port) : impl_(impl), port_(std::move(port)) {}
  Status process(Context& ctx) override {
    const Packet* p = ctx.packet("in");
    if (p == nullptr) return Status::ok();
    std::size_t count = 0;
    {
      std::lock_guard lock(impl_->outputs_mutex);
      auto& list = impl_->outputs[port_];
      list.push_back(*p);
      count = list.size();
    }
    auto limit = impl_->stop_after.find(port_);
    if (limit != impl_->stop_after.end() && count == limit->second && impl_->pipeline) impl_->pipeline->request_stop();
    return Status::ok();
  }

 private:
  StageHarness::Impl* impl_;
  std::string port_;
};

}  // namespace

StageHarness::StageHarness(std::string_view stage_yaml, std::shared_ptr<PluginRegistry> registry)
    : impl_(std::make_unique<Impl>()) {
  impl_->registry = registry ? std::move(registry) : PluginRegistry::with_defaults();
  impl_->uid = ++g_harness_counter;
  try {
    impl_->snippet = YAML::Load(std::string(stage_yaml));
  } catch (const YAML::ParserException& e) {
    throw ValidationError({Diagnostic{"<harness>", e.mark.line + 1, e.mark.column + 1, "malformed YAML: " + e.msg}});
  }
  if (!impl_->snippet.IsMap() || !impl_->snippet["type"] || !impl_->snippet["type"].IsScalar()) {
    throw ValidationError({Diagnostic{"<harness>", 1, 1, "the stage snippet must be a mapping with at least 'type'"}});
  }
  if (impl_->snippet["inputs"]) {
    throw ValidationError({Diagnostic{"<harness>", impl_->snippet["inputs"].Mark().line + 1, 1,
                                      "the harness connects the inputs itself: leave 'inputs' out of the snippet"}});
  }
  impl_->type = impl_->snippet["type"].Scalar();
  if (const StageDescriptor* d = impl_->registry->find(impl_->type)) impl_->contract = d->contract();
}

StageHarness::~StageHarness() {
  // Packets made by plugin code die while the registry (and its libraries) still lives.
  impl_->outputs.clear();
  impl_->feeds.clear();
  impl_->pipeline.reset();
}

void StageHarness::feed_packet(std::string_view port, Packet packet, std::optional<std::uint64_t> sequence, std::uint64_t episode) {
  auto& next = impl_->next_sequence[std::string(port)];
  packet.header.sequence = sequence.value_or(next);
  packet.header.episode = episode;
  next = packet.header.sequence + 1;
  impl_->feeds.push_back(Feed{std::string(port), std::move(packet)});
}

void StageHarness::set(std::string_view param, std::string_view value) {
  impl_->overrides.push_back("stage." + std::string(param) + "=" + std::string(value));
}

void StageHarness::stop_after(std::string_view port, std::size_t count) { impl_->stop_after[std::string(port)] = count; }

RunOptions StageHarness::deterministic_options() {
  RunOptions o;
  o.deterministic = true;
  o.threads = 1;
  return o;
}

const RunResult& StageHarness::run(RunOptions options) {
  Impl& m = *impl_;
  const std::string feed_type = "harness.feed_" + std::to_string(m.uid);
  const std::string capture_prefix = "harness.capture_" + std::to_string(m.uid) + ".";

  // The feeder has one output per input that is fed or required.
  std::vector<std::string> ports;
  auto add_port = [&](const std::string& p) {
    if (std::find(ports.begin(), ports.end(), p) == ports.end()) ports.push_back(p);
  };
  for (const auto& f : m.feeds) add_port(f.port);
  for (const auto& in : m.contract.inputs) {
    if (!in.optional) add_port(in.name);
  }
  std::vector<Diagnostic> wrong;
  for (const auto& f : m.feeds) {
    const PortSpec* spec = m.contract.find_input(f.port);
    if (spec != nullptr && spec->type != kAnyType && f.packet.type_name() != spec->type) {
      wrong.push_back(Diagnostic{"<harness " + m.type + ">", 0, 0,
                                 "fed a " + std::string(f.packet.type_name()) + " to input '" + f.port + "', which takes " + spec->type});
    }
  }
  if (!wrong.empty()) throw ValidationError(std::move(wrong));
  Contract feed_contract("harness feeder");
  for (const auto& p : ports) {
    const PortSpec* spec = m.contract.find_input(p);
    feed_contract.outputs.push_back(PortSpec{p, spec ? spec->type : std::string(kAnyType), "fed messages", false, {}});
  }
  Impl* raw = &m;
  m.registry->add_stage(StageDescriptor{feed_type, [feed_contract] { return feed_contract; },
                                        [raw]() -> std::unique_ptr<Stage> { return std::make_unique<FeedStage>(raw); }});

  YAML::Node graph;
  graph["name"] = "harness";
  YAML::Node stages;
  if (!ports.empty()) {
    YAML::Node feeder;
    feeder["type"] = feed_type;
    stages["harness_feed"] = feeder;
  }
  YAML::Node stage = YAML::Clone(m.snippet);
  if (!ports.empty()) {
    YAML::Node inputs;
    for (const auto& p : ports) inputs[p] = "harness_feed." + p;
    stage["inputs"] = inputs;
  }
  stages["stage"] = stage;
  for (const auto& out : m.contract.outputs) {
    const std::string capture_type = capture_prefix + out.name;
    Contract c("harness capture");
    c.inputs.push_back(PortSpec{"in", std::string(kAnyType), "captured messages", false, {}});
    const std::string port = out.name;
    m.registry->add_stage(StageDescriptor{capture_type, [c] { return c; },
                                          [raw, port]() -> std::unique_ptr<Stage> { return std::make_unique<CaptureStage>(raw, port); }});
    YAML::Node capture;
    capture["type"] = capture_type;
    capture["inputs"]["in"] = "stage." + out.name;
    stages["capture_" + out.name] = capture;
  }
  graph["stages"] = stages;
  YAML::Emitter emitter;
  emitter << graph;

  {
    std::lock_guard lock(m.outputs_mutex);
    m.outputs.clear();
  }
  LoadOptions load;
  load.overrides = m.overrides;
  m.pipeline = Pipeline::from_string(emitter.c_str(), "<harness " + m.type + ">", m.registry, load);
  m.result = m.pipeline->run(options);
  return m.result;
}

const std::vector<Packet>& StageHarness::outputs(std::string_view port) const {
  static const std::vector<Packet> none;
  std::lock_guard lock(impl_->outputs_mutex);
  auto it = impl_->outputs.find(port);
  return it == impl_->outputs.end() ? none : it->second;
}

const RunResult& StageHarness::result() const { return impl_->result; }
const Contract& StageHarness::contract() const { return impl_->contract; }
const std::shared_ptr<PluginRegistry>& StageHarness::registry() const { return impl_->registry; }

namespace {

struct PathStep {
  bool is_key;
  std::string key;
  std::size_t index = 0;
};

std::string path_text(const std::vector<PathStep>& path) {
  std::string out;
  for (const auto& step : path) {
    if (step.is_key) out += (out.empty() ? "" : ".") + step.key;
    else out += "[" + std::to_string(step.index) + "]";
  }
  return out.empty() ? "(document)" : out;
}

void collect_paths(const YAML::Node& node, std::vector<PathStep>& path, std::vector<std::vector<PathStep>>& out) {
  out.push_back(path);
  if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar()) continue;
      path.push_back({true, it->first.Scalar()});
      collect_paths(it->second, path, out);
      path.pop_back();
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      path.push_back({false, {}, i});
      collect_paths(node[i], path, out);
      path.pop_back();
    }
  }
}

// Replaces (or, with `remove`, deletes) the node at `path` in a fresh copy of `root`.
std::string mutated(const YAML::Node& root, const std::vector<PathStep>& path, const YAML::Node* replacement) {
  YAML::Node copy = YAML::Clone(root);
  if (path.empty()) {
    YAML::Emitter e;
    e << (replacement ? *replacement : YAML::Node());
    return e.c_str();
  }
  YAML::Node parent = copy;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    // reset() rebinds the handle; operator= would overwrite the node it points to.
    parent.reset(path[i].is_key ? parent[path[i].key] : parent[path[i].index]);
  }
  const PathStep& last = path.back();
  if (replacement == nullptr) {
    if (last.is_key) parent.remove(last.key);
    else parent.remove(last.index);
  } else if (last.is_key) {
    parent[last.key] = YAML::Clone(*replacement);
  } else {
    parent[last.index] = YAML::Clone(*replacement);
  }
  YAML::Emitter e;
  e << copy;
  return e.c_str();
}

}  // namespace

std::vector<YamlMutation> yaml_mutations(std::string_view yaml, std::size_t limit) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml));
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(std::string("yaml_mutations: the document does not parse: ") + e.what());
  }
  std::vector<std::vector<PathStep>> paths;
  std::vector<PathStep> path;
  collect_paths(root, path, paths);
  YAML::Node as_map = YAML::Load("{zz_unexpected: 1}");
  YAML::Node as_sequence = YAML::Load("[1, two]");
  YAML::Node as_null = YAML::Load("~");
  YAML::Node as_scalar = YAML::Load("zz_unexpected");
  const std::vector<std::pair<const char*, const YAML::Node*>> kinds = {
      {"a mapping", &as_map}, {"a sequence", &as_sequence}, {"null", &as_null}, {"a scalar", &as_scalar}};
  const std::size_t per_path = kinds.size() + 1;
  const std::size_t total = paths.size() * per_path;
  limit = std::max<std::size_t>(limit, 1);
  std::size_t stride = total <= limit ? 1 : (total + limit - 1) / limit;
  while (std::gcd(stride, per_path) != 1) ++stride;  // else every sample would be the same kind of mutation
  std::vector<YamlMutation> out;
  for (std::size_t k = 0; k < total; k += stride) {
    const auto& p = paths[k / per_path];
    const std::size_t variant = k % per_path;
    if (variant < kinds.size()) {
      out.push_back({path_text(p) + " -> " + kinds[variant].first, mutated(root, p, kinds[variant].second)});
    } else if (!p.empty() && p.back().is_key) {
      out.push_back({"remove " + path_text(p), mutated(root, p, nullptr)});
    }
  }
  return out;
}

}  // namespace sgflow::testing
