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

}  // namespace sgflow::testing
