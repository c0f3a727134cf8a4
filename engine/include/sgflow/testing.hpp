// sgflow/testing.hpp: the stage harness. Build one stage from a YAML snippet, feed messages to its named
// inputs, run it deterministically through the real engine, and read what came out of each output.
//
//   sgflow::testing::StageHarness h(R"(
//     type: core.throttle
//     params: {keep_every: 2}
//   )");
//   for (int i = 0; i < 6; ++i) h.feed("in", sgflow::msg::Int{i});
//   h.run();
//   EXPECT_EQ(h.values<sgflow::msg::Int>("out").size(), 3u);
#pragma once

#include <sgflow/engine.hpp>
#include <sgflow/message.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sgflow::testing {

class StageHarness {
 public:
  /// `stage_yaml` is the stage's entry as it would appear under `stages:` (type, params, sync, ...),
  /// without `inputs:`. `registry` defaults to PluginRegistry::with_defaults(): the command-line-free
  /// search path (SGFLOW_PLUGIN_PATH, then the installed or build-tree plugin directory), searched for the
  /// snippet's type only. Only the plugin that provides it is loaded: the registry reads each plugin's
  /// type list from its file without loading it (SGFLOW_PLUGIN keeps the list there, plugin.hpp), so a
  /// test of core.throttle maps libsgflow_core.so and none of the OpenCV, Embree or DDS-heavy plugins;
  /// a plugin without a list (another SDK's, or types made at run time) is loaded whenever its directory
  /// is searched, as before. A test that needs more passes its own registry: with_defaults() and then
  /// load_plugin(path) for one more file, or list_all() for every installed plugin.
  explicit StageHarness(std::string_view stage_yaml, std::shared_ptr<PluginRegistry> registry = nullptr);
  ~StageHarness();
  StageHarness(const StageHarness&) = delete;
  StageHarness& operator=(const StageHarness&) = delete;

  /// Queues a message for input `port`. Messages reach the stage in the order they were fed, across
  /// ports. `sequence` defaults to the number of messages fed to that port before.
  template <class T>
  void feed(std::string_view port, T value, std::optional<std::uint64_t> sequence = std::nullopt,
            std::uint64_t episode = 0) {
    feed_packet(port, make_packet<T>(std::move(value)), sequence, episode);
  }
  void feed_packet(std::string_view port, Packet packet, std::optional<std::uint64_t> sequence = std::nullopt,
                   std::uint64_t episode = 0);
  /// Overrides a parameter (as `--set stage.param=value`).
  void set(std::string_view param, std::string_view value);
  /// For source stages: stop the run once `port` has produced `count` messages.
  void stop_after(std::string_view port, std::size_t count);

  /// Validates and runs: every fed message is delivered, then end-of-stream; the stage is closed.
  /// Throws ValidationError when the snippet or the feeds do not fit the stage's contract.
  const RunResult& run(RunOptions options = deterministic_options());

  /// What the stage emitted on `port`, in order.
  const std::vector<Packet>& outputs(std::string_view port) const;
  template <class T>
  std::vector<T> values(std::string_view port) const {
    std::vector<T> out;
    for (const Packet& p : outputs(port)) {
      if (auto v = p.as<T>()) out.push_back(*v);
    }
    return out;
  }
  const RunResult& result() const;
  /// The contract of the stage under test.
  const Contract& contract() const;
  /// The registry the stage comes from (registry->loaded_plugins(): what was loaded for it).
  const std::shared_ptr<PluginRegistry>& registry() const;

  static RunOptions deterministic_options();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// A folder for a test's files, `<temp>/sgflow-test-NAME-PID`: empty when a process first asks for it
/// (left from an earlier process of the same id, it is emptied), the same folder with its files when
/// the process asks again (made again if the test removed it). Every folder a process made this way is removed when it exits normally;
/// a process forked from it removes only the ones it made itself. SGFLOW_KEEP_TEST_DIRS=1 keeps them.
std::string scratch_dir(const std::string& name);

/// One structural mutation of a YAML document, for testing a reader's errors.
struct YamlMutation {
  std::string what;  ///< e.g. "stages.write.inputs.in -> a mapping", "remove stages.numbers.type"
  std::string text;  ///< the mutated document
};

/// Mutations of a YAML document that a reader must answer with an error value (or accept), never with a
/// crash or an escaped yaml-cpp exception: every node replaced in turn by a mapping, a sequence, a null
/// and an unexpected scalar, and every mapping key removed. At most `limit` mutations, spread evenly
/// over the document. Throws std::invalid_argument when `yaml` itself does not parse.
std::vector<YamlMutation> yaml_mutations(std::string_view yaml, std::size_t limit = 2000);

/// A sink for graphs assembled in tests and evaluations. `install` adds a stage type (one input `in` of
/// any type, a parameter `key`) to a registry; every message those stages receive is kept under their
/// key, in arrival order, until taken or cleared. Thread-safe; copies share one store.
///
///   sgflow::testing::Collector sink;
///   sink.install(*registry, "eval.collect");
///   // ... a graph with  c: {type: eval.collect, params: {key: plans}, inputs: {in: planner.plan}}
///   auto plans = sink.take<sgflow::msg::TaskPlan>("plans");
class Collector {
 public:
  Collector();
  void install(PluginRegistry& registry, std::string type = "testing.collect") const;

  void add(std::string_view key, const Packet& packet);
  std::vector<Packet> packets(std::string_view key) const;
  std::size_t size(std::string_view key) const;
  /// What was kept under `key`, which is then emptied.
  std::vector<Packet> take_packets(std::string_view key);
  void clear();

  template <class T>
  std::vector<T> values(std::string_view key) const {
    return unpack<T>(packets(key));
  }
  template <class T>
  std::vector<T> take(std::string_view key) {
    return unpack<T>(take_packets(key));
  }

 private:
  template <class T>
  static std::vector<T> unpack(const std::vector<Packet>& packets) {
    std::vector<T> out;
    for (const Packet& p : packets) {
      if (auto v = p.as<T>()) out.push_back(*v);
    }
    return out;
  }
  struct Store;
  std::shared_ptr<Store> store_;
};

/// A source for graphs assembled in tests and evaluations. Declare its outputs, `install` it under a
/// type name, `push` messages; at the next run a stage of that type emits them in the order pushed, one
/// per firing, then ends its stream. Each port numbers its messages 0, 1, ... (the sequence a `sync:
/// all` consumer matches on); what a run emitted is gone. Copies share one queue.
///
///   sgflow::testing::Feeder frames;
///   frames.output<sgflow::msg::RgbdFrame>("frames").install(*registry, "eval.frames");
///   for (auto& f : captured) frames.push("frames", f);
///   // ... a graph with  feed: {type: eval.frames},  detect: {..., inputs: {frames: feed.frames}}
class Feeder {
 public:
  Feeder();
  template <class T>
  Feeder& output(std::string port) {
    return add_output(std::move(port), std::string(port_type_name<T>()));
  }
  Feeder& add_output(std::string port, std::string type);
  void install(PluginRegistry& registry, std::string type = "testing.feed") const;

  template <class T>
  void push(std::string_view port, T value) {
    push_packet(port, make_packet<T>(std::move(value)));
  }
  /// Throws std::invalid_argument for a port that was not declared.
  void push_packet(std::string_view port, Packet packet);
  std::size_t pending() const;

  struct Queue;

 private:
  std::shared_ptr<Queue> queue_;
};

}  // namespace sgflow::testing
