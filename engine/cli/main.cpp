// The `sgflow` command: run, validate, graph, plugins, bench.
#include <sgflow/engine.hpp>
#include <sgflow/exit_codes.hpp>

#include "record.hpp"
#include "replay.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include <cerrno>
#include <cstring>
#include <random>

#include <poll.h>
#include <pthread.h>
#include <sys/wait.h>
#include <unistd.h>

int run_engine_benchmarks(int argc, char** argv);  // engine/bench/engine_bench.cpp

namespace {

using sgflow::PluginRegistry;

struct Common {
  std::vector<std::string> plugin_paths;
  std::vector<std::string> overrides;
};

void add_common(CLI::App* app, Common& c, bool with_set) {
  app->add_option("--plugin-path", c.plugin_paths,
                  "Directory, .so, or py:FILE.py (Python stages) searched for stage types before SGFLOW_PLUGIN_PATH, the graph's plugins: list and "
                  "the installed plugin directory (repeatable)")
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  if (with_set) {
    app->add_option("--set", c.overrides, "Override a parameter: stage.param=value (repeatable)")
        ->allow_extra_args(false)
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  }
}

int print_validation_error(const sgflow::ValidationError& e) {
  for (const auto& d : e.diagnostics()) std::fprintf(stderr, "%s\n", d.str().c_str());
  std::fprintf(stderr, "%zu problem%s found\n", e.diagnostics().size(), e.diagnostics().size() == 1 ? "" : "s");
  return 1;
}

// Loads and validates `file`; prints every problem and returns null when it is not valid.
std::unique_ptr<sgflow::Pipeline> load(const std::string& file, const Common& common) {
  try {
    return sgflow::Pipeline::from_file(file, PluginRegistry::with_defaults(common.plugin_paths), {common.overrides});
  } catch (const sgflow::ValidationError& e) {
    print_validation_error(e);
    return nullptr;
  }
}

// SIGINT/SIGTERM are blocked in every thread and taken by one watcher with sigtimedwait, so no
// handler runs in a worker. The first signal stops the sources (the graph drains); a second abandons
// queued messages. A handler is installed all the same (it never runs while the signals are blocked):
// a signal whose disposition is "ignore" is discarded before sigtimedwait could see it, and a command
// started with SIGINT ignored (a background job of a script) must still be interruptible.
void ignore_signal(int) {}

// SIGINT / SIGTERM taken by a thread that does not block them: the watcher blocks them in the threads
// it knows, but a library may have started threads before (OpenBLAS starts its pool when a plugin
// that links it is loaded), and the kernel may deliver the signal to one of those. Its handler counts
// it here for the watcher, instead of the signal being lost (lock-free atomics: async-signal-safe).
std::atomic<int> g_caught_int{0}, g_caught_term{0};
void note_signal(int sig) {
  if (sig == SIGINT) g_caught_int.fetch_add(1, std::memory_order_relaxed);
  else if (sig == SIGTERM) g_caught_term.fetch_add(1, std::memory_order_relaxed);
}

class SignalWatcher {
 public:
  /// `abandon_at_once`: the first signal also abandons queued messages (what a second does otherwise):
  /// for `replay --check`, which compares nothing after an interruption, so draining would only delay
  /// the exit (a replayed edge into a join is as deep as its recorded channel).
  explicit SignalWatcher(sgflow::Pipeline& pipeline, bool abandon_at_once = false) : pipeline_(pipeline), abandon_at_once_(abandon_at_once) {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
    struct sigaction action {};
    action.sa_handler = note_signal;
    sigemptyset(&action.sa_mask);
    g_caught_int.store(0);
    g_caught_term.store(0);
    sigaction(SIGINT, &action, &old_int_);
    sigaction(SIGTERM, &action, &old_term_);
    thread_ = std::thread([this] {
      const timespec timeout{0, 50'000'000};
      while (!done_.load()) {
        int sig = sigtimedwait(&set_, nullptr, &timeout);
        if (sig <= 0) {  // none pending for the process: one a handler took on another thread?
          if (g_caught_int.load() > 0) {
            g_caught_int.fetch_sub(1);
            sig = SIGINT;
          } else if (g_caught_term.load() > 0) {
            g_caught_term.fetch_sub(1);
            sig = SIGTERM;
          }
        }
        if (sig == SIGINT || sig == SIGTERM) {
          const int n = ++count_;
          std::fprintf(stderr, "\nsgflow: %s received: %s\n", sig == SIGINT ? "SIGINT" : "SIGTERM",
                       abandon_at_once_ ? (n == 1 ? "stopping the replay (queued messages abandoned)" : "already stopping")
                       : n == 1         ? "stopping the sources and draining (again to abandon queued messages)"
                                        : "abandoning queued messages");
          pipeline_.request_stop();
          if (abandon_at_once_ && n == 1) pipeline_.request_stop();
        }
      }
    });
  }
  ~SignalWatcher() {
    done_.store(true);
    thread_.join();
    // A signal that came after the run ended is taken here, not left pending to kill the process once
    // it is unblocked: the run is over and its result stands.
    const timespec no_wait{0, 0};
    while (sigtimedwait(&set_, nullptr, &no_wait) > 0) ++count_;
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
    pthread_sigmask(SIG_UNBLOCK, &set_, nullptr);
  }
  int count() const { return count_.load(); }

 private:
  sgflow::Pipeline& pipeline_;
  const bool abandon_at_once_;
  sigset_t set_{};
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
  std::atomic<bool> done_{false};
  std::atomic<int> count_{0};
  std::thread thread_;
};

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

/// Which recording options the command line gave: they override the graph file's `record:` section
/// one by one (the others keep the section's values).
struct RecordFlags {
  bool path = false, edges = false, compression = false, policy = false, queue = false, chunk_bytes = false, viewer = false;
  bool no_record = false;
};

int cmd_run(const std::string& file, const Common& common, sgflow::RunOptions options, bool print_stats, const RecordFlags& flags = {}) {
  auto pipeline = load(file, common);
  if (!pipeline) return sgflow::exit_code::kFailed;
  if (flags.no_record) {
    options.record_from_graph = false;
  } else if (options.partition.empty()) {
    sgflow::RunOptions section = options;
    if (pipeline->apply_record_section(section)) {
      if (flags.path) section.record_path = options.record_path;
      if (flags.edges) section.record_edges = options.record_edges;
      if (flags.compression) section.record_compression = options.record_compression;
      if (flags.policy) section.record_policy = options.record_policy;
      if (flags.queue) section.record_queue = options.record_queue;
      if (flags.chunk_bytes) section.record_chunk_bytes = options.record_chunk_bytes;
      if (flags.viewer) section.record_viewer = options.record_viewer;
      options = std::move(section);
    }
  }
  if (!options.partition.empty()) {
    // Before anything is announced or waited for: a partition the graph does not have.
    const auto partitions = pipeline->partitions();
    if (std::find(partitions.begin(), partitions.end(), options.partition) == partitions.end()) {
      std::fprintf(stderr, "sgflow: error: %s: the graph has no partition '%s' (its partitions: %s)\n", file.c_str(), options.partition.c_str(),
                   join_names(partitions).c_str());
      return sgflow::exit_code::kFailed;
    }
  }
  if (!options.quiet) {
    if (options.partition.empty()) {
      std::fprintf(stderr, "sgflow: running '%s' (%zu stages)\n", pipeline->name().c_str(), pipeline->stage_ids().size());
    } else {
      std::fprintf(stderr, "sgflow: running partition '%s' of '%s' (run %s); waiting for its peers\n", options.partition.c_str(),
                   pipeline->name().c_str(), options.run_id.c_str());
    }
  }
  sgflow::RunResult result;
  {
    SignalWatcher watcher(*pipeline);
    result = pipeline->run(options);
  }
  // A run that ended before its stages existed (a partition that found no peers) has no table.
  if (print_stats && !result.stages.empty()) std::fprintf(stderr, "\n%s", result.format_table().c_str());
  if (result.outcome == sgflow::RunResult::Outcome::kFailed) std::fprintf(stderr, "sgflow: error: %s\n", result.error.c_str());
  if (result.outcome == sgflow::RunResult::Outcome::kInterrupted) {
    std::uint64_t fired = 0, dropped = 0;
    for (const auto& s : result.stages) {
      fired += s.fired;
      dropped += s.dropped;
    }
    if (result.stages.empty() || fired == 0) {
      std::fprintf(stderr, "sgflow: interrupted before any stage fired\n");
    } else if (result.abandoned) {
      std::fprintf(stderr, "sgflow: interrupted; queued messages were abandoned, not drained (%llu dropped in all)\n",
                   static_cast<unsigned long long>(dropped));
    } else {
      std::fprintf(stderr, "sgflow: interrupted; the graph drained and stopped\n");
    }
  }
  return result.exit_code();
}

// --all-partitions: every partition in its own `sgflow run --partition` process on this host, with one
// run id; stderr lines are prefixed with the partition name. The first failure stops the others.
int cmd_run_all_partitions(const std::string& file, const Common& common, const sgflow::RunOptions& options,
                           const std::vector<std::string>& passthrough) {
  auto pipeline = load(file, common);
  if (!pipeline) return 1;
  const auto partitions = pipeline->partitions();
  std::string run_id = options.run_id;
  if (run_id == "default") {
    std::random_device rd;
    char buffer[24];
    std::snprintf(buffer, sizeof buffer, "%08x%04x", rd(), static_cast<unsigned>(::getpid()) & 0xFFFF);
    run_id = buffer;
  }
  // Processes of one host-local run share a domain of their own (unless the graph or the user names
  // one), so concurrent runs and other DDS programs on this host never meet them.
  int domain = options.dds_domain >= 0 ? options.dds_domain : pipeline->dds_domain();
  if (domain < 0) domain = 100 + static_cast<int>(std::random_device{}() % 133);
  if (!options.quiet) {
    std::fprintf(stderr, "sgflow: running '%s' as %zu processes (run %s, DDS domain %d):", pipeline->name().c_str(), partitions.size(),
                 run_id.c_str(), domain);
    for (const auto& p : partitions) std::fprintf(stderr, " %s", p.c_str());
    std::fprintf(stderr, "\n");
  }
  struct Child {
    std::string partition;
    pid_t pid = -1;
    int err = -1;
    std::string pending;
    int status = -1;
    bool done = false;
  };
  std::vector<Child> children;
  for (const auto& partition : partitions) {
    int pipe_fds[2];
    if (pipe(pipe_fds) != 0) {
      std::perror("sgflow: pipe");
      return 1;
    }
    std::vector<std::string> args{"sgflow", "run", file, "--partition", partition, "--run-id", run_id, "--dds-domain",
                                  std::to_string(domain)};
    args.insert(args.end(), passthrough.begin(), passthrough.end());
    if (!options.trace_path.empty()) {
      args.push_back("--trace");
      args.push_back(options.trace_path + "." + partition + ".json");
    }
    const pid_t pid = fork();
    if (pid < 0) {
      std::perror("sgflow: fork");
      return 1;
    }
    if (pid == 0) {
      setpgid(0, 0);  // signals reach the children through the launcher only
      dup2(pipe_fds[1], STDERR_FILENO);
      close(pipe_fds[0]);
      close(pipe_fds[1]);
      sigset_t none;
      sigemptyset(&none);
      pthread_sigmask(SIG_SETMASK, &none, nullptr);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv("/proc/self/exe", argv.data());
      std::fprintf(stderr, "sgflow: cannot start a partition process: %s\n", std::strerror(errno));
      _exit(127);
    }
    close(pipe_fds[1]);
    children.push_back(Child{partition, pid, pipe_fds[0], {}, -1, false});
  }

  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  struct sigaction forward {};
  forward.sa_handler = ignore_signal;  // see SignalWatcher: an ignored signal would never be forwarded
  sigemptyset(&forward.sa_mask);
  sigaction(SIGINT, &forward, nullptr);
  sigaction(SIGTERM, &forward, nullptr);
  int first_failure = 0;
  std::string failed_partition;
  auto stop_deadline = std::chrono::steady_clock::time_point::max();
  auto flush_line = [&](Child& c, bool all) {
    std::size_t nl;
    while ((nl = c.pending.find('\n')) != std::string::npos) {
      std::fprintf(stderr, "[%s] %s\n", c.partition.c_str(), c.pending.substr(0, nl).c_str());
      c.pending.erase(0, nl + 1);
    }
    if (all && !c.pending.empty()) {
      std::fprintf(stderr, "[%s] %s\n", c.partition.c_str(), c.pending.c_str());
      c.pending.clear();
    }
  };
  for (;;) {
    const timespec no_wait{0, 0};
    const int sig = sigtimedwait(&signals, nullptr, &no_wait);
    if (sig == SIGINT || sig == SIGTERM) {
      for (auto& c : children) {
        if (!c.done) kill(c.pid, sig);
      }
    }
    std::vector<pollfd> fds;
    for (auto& c : children) {
      if (c.err >= 0) fds.push_back(pollfd{c.err, POLLIN, 0});
    }
    if (!fds.empty()) poll(fds.data(), fds.size(), 50);
    for (auto& c : children) {
      if (c.err < 0) continue;
      pollfd one{c.err, POLLIN, 0};
      if (poll(&one, 1, 0) <= 0) continue;
      char buffer[4096];
      const ssize_t n = read(c.err, buffer, sizeof buffer);
      if (n <= 0) {
        flush_line(c, true);
        close(c.err);
        c.err = -1;
      } else {
        c.pending.append(buffer, static_cast<std::size_t>(n));
        flush_line(c, false);
      }
    }
    bool all_done = true;
    for (auto& c : children) {
      if (!c.done && waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
        c.done = true;
        const int code = WIFEXITED(c.status) ? WEXITSTATUS(c.status) : 128 + WTERMSIG(c.status);
        if (code != 0 && first_failure == 0) {
          first_failure = code;
          failed_partition = c.partition;
          stop_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
        }
      }
      all_done = all_done && c.done && c.err < 0;
    }
    if (all_done) break;
    if (std::chrono::steady_clock::now() > stop_deadline) {
      // A partition failed and the others did not end by themselves: end them.
      for (auto& c : children) {
        if (!c.done) kill(c.pid, SIGKILL);
      }
      stop_deadline = std::chrono::steady_clock::time_point::max();
    }
  }
  pthread_sigmask(SIG_UNBLOCK, &signals, nullptr);
  const bool all_interrupted = std::all_of(children.begin(), children.end(), [](const Child& c) {
    return WIFEXITED(c.status) && WEXITSTATUS(c.status) == 130;
  });
  if (all_interrupted) {
    std::fprintf(stderr, "sgflow: interrupted: every partition drained and stopped\n");
    return 130;
  }
  if (first_failure != 0) {
    std::fprintf(stderr, "sgflow: partition '%s' failed (exit %d)\n", failed_partition.c_str(), first_failure);
    return first_failure;
  }
  return 0;
}

int cmd_validate(const std::vector<std::string>& files, const Common& common, bool quiet) {
  int status = 0;
  for (const auto& file : files) {
    auto registry = PluginRegistry::with_defaults(common.plugin_paths);
    try {
      auto pipeline = sgflow::Pipeline::from_file(file, registry, {common.overrides});
      if (!quiet) std::printf("%s: valid (%zu stages)\n", file.c_str(), pipeline->stage_ids().size());
    } catch (const sgflow::ValidationError& e) {
      print_validation_error(e);
      status = 1;
    }
  }
  return status;
}

int cmd_graph(const std::string& file, const Common& common, const std::string& format, const std::string& output) {
  auto pipeline = load(file, common);
  if (!pipeline) return 1;
  std::string text = pipeline->to_dot();
  if (format == "svg") {
    if (std::system("command -v dot >/dev/null 2>&1") != 0) {
      std::fprintf(stderr, "sgflow graph: --format svg needs Graphviz's 'dot' (apt-get install graphviz); use --format dot\n");
      return 1;
    }
    const auto tmp = std::filesystem::temp_directory_path() / ("sgflow-graph-" + std::to_string(::getpid()) + ".dot");
    { std::ofstream(tmp) << text; }
    const std::string command = "dot -Tsvg '" + tmp.string() + "'";
    FILE* pipe = popen(command.c_str(), "r");
    std::string svg;
    char buffer[4096];
    std::size_t n = 0;
    while (pipe && (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) svg.append(buffer, n);
    const int rc = pipe ? pclose(pipe) : -1;
    std::filesystem::remove(tmp);
    if (rc != 0) {
      std::fprintf(stderr, "sgflow graph: dot failed (exit %d)\n", rc);
      return 1;
    }
    text = svg;
  }
  if (output.empty() || output == "-") {
    std::fwrite(text.data(), 1, text.size(), stdout);
  } else {
    std::ofstream out(output);
    if (!out) {
      std::fprintf(stderr, "sgflow graph: cannot write %s\n", output.c_str());
      return 1;
    }
    out << text;
  }
  return 0;
}

nlohmann::json param_json(const sgflow::ParamValue& v) {
  return std::visit([](const auto& x) { return nlohmann::json(x); }, v);
}

nlohmann::json type_json(const sgflow::StageTypeInfo& t) {
  nlohmann::json j;
  j["type"] = t.type;
  j["plugin"] = t.plugin;
  j["origin"] = t.origin;
  j["doc"] = t.contract.doc;
  j["reentrant"] = t.contract.reentrant;
  for (const auto* ports : {&t.contract.inputs, &t.contract.outputs}) {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& p : *ports) {
      nlohmann::json pj{{"name", p.name}, {"type", p.type}, {"doc", p.doc}};
      if (ports == &t.contract.inputs) pj["optional"] = p.optional;
      if (!p.type_from.empty()) pj["type_from"] = p.type_from;
      arr.push_back(pj);
    }
    j[ports == &t.contract.inputs ? "inputs" : "outputs"] = arr;
  }
  nlohmann::json params = nlohmann::json::array();
  for (const auto& p : t.contract.params) {
    nlohmann::json pj{{"name", p.name}, {"type", std::string(sgflow::param_type_name(p.type))}, {"doc", p.doc}, {"required", p.required()}};
    if (p.default_value) pj["default"] = param_json(*p.default_value);
    if (p.min) pj["min"] = *p.min;
    if (p.max) pj["max"] = *p.max;
    if (!p.choices.empty()) pj["choices"] = p.choices;
    params.push_back(pj);
  }
  j["params"] = params;
  return j;
}

void print_type(const sgflow::StageTypeInfo& t) {
  std::printf("%s  (plugin %s, %s)\n  %s\n", t.type.c_str(), t.plugin.c_str(), t.origin.c_str(), t.contract.doc.c_str());
  if (t.contract.reentrant) std::printf("  reentrant: several firings may run at once\n");
  for (const auto& p : t.contract.inputs) {
    std::printf("  in   %-14s %-22s %s%s\n", p.name.c_str(), p.type.c_str(), p.optional ? "(optional) " : "", p.doc.c_str());
  }
  for (const auto& p : t.contract.outputs) {
    const std::string type = p.type_from.empty() ? p.type : "<type of " + p.type_from + ">";
    std::printf("  out  %-14s %-22s %s\n", p.name.c_str(), type.c_str(), p.doc.c_str());
  }
  for (const auto& p : t.contract.params) {
    std::string bounds;
    if (p.min || p.max) {
      bounds = " in [" + (p.min ? sgflow::format_param(*p.min) : std::string("-inf")) + ", " +
               (p.max ? sgflow::format_param(*p.max) : std::string("inf")) + "]";
    }
    if (!p.choices.empty()) {
      bounds = " one of";
      for (const auto& c : p.choices) bounds += " " + c;
    }
    const std::string def = p.default_value ? " = " + sgflow::format_param(*p.default_value) : " (required)";
    std::printf("  param %-13s %s%s%s  %s\n", p.name.c_str(), std::string(sgflow::param_type_name(p.type)).c_str(), def.c_str(),
                bounds.c_str(), p.doc.c_str());
  }
}

// `sgflow plugins [TYPE] [--json]`: every stage type on the search path, or one type's contract.
int cmd_plugins(const Common& common, bool json, const std::string& only) {
  auto registry = PluginRegistry::with_defaults(common.plugin_paths);
  if (!only.empty()) {
    // The provider that the search path picks (the first one), as `run` would use it.
    const auto info = registry->describe(only);
    if (!info) {
      const auto close = registry->closest(only);
      std::fprintf(stderr, "sgflow plugins: unknown stage type '%s'%s; searched: %s. Add its plugin with --plugin-path or SGFLOW_PLUGIN_PATH\n",
                   only.c_str(), close.empty() ? "" : ("; closest known types: " + join_names(close)).c_str(),
                   join_names(registry->search_path()).c_str());
      return sgflow::exit_code::kFailed;
    }
    if (json) std::printf("%s\n", type_json(*info).dump(2).c_str());
    else print_type(*info);
    return sgflow::exit_code::kOk;
  }
  const auto types = registry->list_all();
  if (json) {
    nlohmann::json out = nlohmann::json::object();
    out["search_path"] = registry->search_path();
    out["refused"] = registry->load_errors();
    nlohmann::json list = nlohmann::json::array();
    for (const auto& t : types) list.push_back(type_json(t));
    out["stage_types"] = list;
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  std::printf("search path:\n");
  for (const auto& p : registry->search_path()) std::printf("  %s\n", p.c_str());
  for (const auto& e : registry->load_errors()) std::printf("refused: %s\n", e.c_str());
  for (const auto& t : types) {
    std::printf("\n");
    print_type(t);
  }
  return 0;
}


/// Commands that stage families add: `sgflow NAME ...` runs the executable `sgflow-NAME` installed beside
/// this one (the simulators' render tools, evaluations, trainers), so the engine command stays free of
/// their dependencies. Returns the names found, sorted.
std::filesystem::path self_dir() {
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path{} : exe.parent_path();
}

std::vector<std::string> external_commands() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(self_dir(), ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("sgflow-", 0) == 0 && f.size() > 7 && ::access(e.path().c_str(), X_OK) == 0) names.push_back(f.substr(7));
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace

namespace {

int run_command(int argc, char** argv) {
  if (argc >= 2 && argv[1][0] != '-') {
    const std::string name = argv[1];
    const auto tool = self_dir() / ("sgflow-" + name);
    if (name.find('/') == std::string::npos && ::access(tool.c_str(), X_OK) == 0) {
      std::vector<char*> args;
      std::string shown = "sgflow " + name;
      args.push_back(shown.data());
      for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
      args.push_back(nullptr);
      ::execv(tool.c_str(), args.data());
      std::fprintf(stderr, "sgflow: cannot run %s: %s\n", tool.c_str(), std::strerror(errno));
      return sgflow::exit_code::kFailed;
    }
  }
  // `sgflow bench ...` hands the rest of the command line to Google Benchmark.
  if (argc >= 2 && std::string(argv[1]) == "bench") {
    std::vector<char*> args{argv[0]};
    for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
    for (int i = 2; i < argc; ++i) {
      if (std::string(argv[i]) == "--help" || std::string(argv[i]) == "-h") {
        std::printf(
            "Usage: sgflow bench [--benchmark_filter=REGEX] [--benchmark_format=console|json] [...]\n\n"
            "Engine benchmarks (Google Benchmark): hop latency p50/p99 through chains of 2 and 10 stages for 8 B and\n"
            "4 MiB payloads, small-message throughput through a 2-stage chain, load+validate of a generated\n"
            "200-stage graph; each beside a hand-written std::thread + mutex/condition-variable baseline doing the\n"
            "same work. Recording (Frames: MCAP writes beside write(2)); replay (Replay: core.replay at rate max\n"
            "beside an in-memory source). DDS (Dds: two processes over shared memory): a ping-pong at 64 B, 64 KiB,\n"
            "1 MiB and 4 MiB and a stream of 1 MiB frames, each beside raw Fast DDS with the same QoS;\n"
            "DdsInterleaved runs them as sgflow, raw, sgflow, raw, ... and prints each round's p50/p99 (or\n"
            "frames/s) and their median [min, max] over the rounds, with the ratio sgflow/raw, on stderr.\n"
            "Every Google Benchmark flag is accepted; see --benchmark_list_tests.\n\n"
            "  --sgflow_dds_rounds=N  rounds of the DdsInterleaved benchmarks (1-1000, default 5)\n"
            "  --sgflow_dds_warmup=N  round trips of every DDS ping-pong before the 1000 measured ones, sgflow\n"
            "                         and raw alike (1-10000, default 300)\n"
            "  --sgflow_dds_workers=N workers of each sgflow partition in the DDS benchmarks (1-16, default 1:\n"
            "                         one, as the raw peers use one application thread)\n\n%s\n",
            sgflow::exit_code::kHelpFooter);
        return 0;
      }
    }
    int n = static_cast<int>(args.size());
    return run_engine_benchmarks(n, args.data());
  }

  CLI::App app{"sgflow: a typed-DAG dataflow engine for robot perception-and-planning pipelines built on scene graphs.\n"
               "Stages are loaded from plugin .so files and connected by bounded queues, as a YAML graph file says."};
  app.name("sgflow");  // the usage line shows the command, not the path it was started from
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("sgflow ") + SGFLOW_VERSION_STRING);

  Common common;
  sgflow::RunOptions options;
  std::string file;
  bool no_stats = false;
  double progress_s = 5.0;

  auto* run = app.add_subcommand("run", "Validate a graph file, then run it to completion and print per-stage statistics");
  // No CLI::ExistingFile check: a missing graph file is invalid input (exit 1, as for validate), reported
  // by the loader, not a usage error.
  run->add_option("file", file, "Graph file (YAML)")->required();
  add_common(run, common, true);
  run->add_option("--threads,-j", options.threads, "Worker threads (default: the number of cores)")->check(CLI::NonNegativeNumber);
  run->add_flag("--deterministic", options.deterministic,
                "One worker, stable order, source delays skipped: identical outputs run after run");
  run->add_option("--trace", options.trace_path, "Write Chrome trace events (open in Perfetto or chrome://tracing)");
  run->add_flag("--quiet,-q", options.quiet, "No log or progress lines");
  run->add_flag("--no-stats", no_stats, "Do not print the per-stage statistics table");
  run->add_option("--progress", progress_s, "Seconds between progress lines on stderr (0: none)")->capture_default_str()->check(CLI::NonNegativeNumber);
  auto* partition_opt = run->add_option("--partition", options.partition,
                                        "Run only this partition; its edges to other partitions go over Fast DDS (see the graph's dds: section)");
  bool all_partitions = false;
  run->add_flag("--all-partitions", all_partitions, "Run every partition as its own process on this host and wait for them all")
      ->excludes(partition_opt);
  run->add_option("--dds-domain", options.dds_domain, "DDS domain of a partition run (default: the graph's dds.domain, else 0)")
      ->check(CLI::Range(0, 232));
  run->add_option("--run-id", options.run_id,
                  "Names this run in the DDS topics; every partition of one run needs the same id (--all-partitions picks one)")
      ->capture_default_str();

  std::string record_edges;
  run->add_option("--record", options.record_path, "Record the run's messages to this MCAP file (see README: Recording and replaying)");
  run->add_option("--record-edges", record_edges,
                  "Comma-separated stage.port outputs to record (default: every output port that has a consumer)");
  run->add_option("--record-compression", options.record_compression, "Chunk compression: zstd, lz4 or none")
      ->capture_default_str()->check(CLI::IsMember({"zstd", "lz4", "none"}));
  run->add_option("--record-policy", options.record_policy,
                  "When a worker's queue to the recorder is full: block (the emitting stage waits; lossless) or drop (counted)")
      ->capture_default_str()->check(CLI::IsMember({"block", "drop"}));
  run->add_option("--record-queue", options.record_queue, "Messages each worker's queue to the recorder holds")->capture_default_str()->check(CLI::PositiveNumber);
  run->add_option("--record-chunk-bytes", options.record_chunk_bytes, "Uncompressed bytes per chunk (a killed run keeps its complete chunks)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  run->add_option("--record-viewer", options.record_viewer,
                  "foxglove: image edges also as foxglove::CompressedImage channels (JPEG), which Foxglove shows")
      ->check(CLI::IsMember({"foxglove", ""}));
  bool no_record = false;
  run->add_flag("--no-record", no_record, "Do not record, whatever the graph file's record: section says")->excludes("--record");

  std::string replay_from;
  auto* replay_opt = run->add_option("--replay", options.replay_path,
                                     "Replay this recording into the stages --from names (and those downstream of them) instead of "
                                     "running the stages upstream of them (see README: Recording and replaying)");
  run->add_option("--from", replay_from,
                  "With --replay: comma-separated stages where the replay enters (default: every stage that consumes a recorded edge)")
      ->needs(replay_opt);
  run->add_option("--replay-rate", options.replay_rate, "With --replay: recorded (the recorded pace), max, or a factor of the recorded pace")
      ->capture_default_str()
      ->needs(replay_opt);

  std::string check_file, check_graph, check_keep, check_from;
  bool check_deterministic = false, check_quiet = false;
  int check_threads = 0;
  auto* replay = app.add_subcommand("replay", "Regression check: replay a recording into a graph's cut and compare every recorded edge downstream of it");
  replay->add_option("--check", check_file, "The recording (made with sgflow run G --record FILE)")->required();
  replay->add_option("graph", check_graph, "Graph file (YAML)")->required();
  replay->add_option("--from", check_from, "Comma-separated stages where the replay enters (default: every stage that consumes a recorded edge)");
  replay->add_flag("--deterministic", check_deterministic,
                   "One worker, stable order: compare message by message and byte for byte (else matched by sequence, by value)");
  replay->add_option("--threads,-j", check_threads, "Worker threads (default: the number of cores)")->check(CLI::NonNegativeNumber);
  replay->add_option("--keep", check_keep, "Keep the replay's own recording in this file");
  replay->add_flag("--quiet,-q", check_quiet, "No log lines from the stages");
  add_common(replay, common, true);

  std::string record_file, record_channel;
  long long record_limit = -1;
  bool record_full = false;
  auto* record = app.add_subcommand("record", "Read recordings made with sgflow run --record");
  record->require_subcommand(1);
  auto* record_info = record->add_subcommand("info", "Channels, types, message counts, time ranges, bytes and compression of a recording");
  record_info->add_option("file", record_file, "MCAP file")->required();
  auto* record_cat = record->add_subcommand("cat", "Print a channel's messages as JSON lines (header, then the message; long arrays summarised)");
  record_cat->add_option("file", record_file, "MCAP file")->required();
  record_cat->add_option("--channel", record_channel, "Topic: stage.port")->required();
  record_cat->add_option("--limit", record_limit, "At most this many messages (default: all)");
  record_cat->add_flag("--full", record_full, "Every element of every array (default: arrays longer than 64 elements as {\"size\": N})");

  std::vector<std::string> files;
  bool quiet_validate = false;
  auto* validate = app.add_subcommand("validate", "Check graph files without running them: exit 0 when valid, else list every problem as FILE:LINE:COL");
  validate->add_option("files", files, "Graph files (YAML)")->required();
  add_common(validate, common, true);
  validate->add_flag("--quiet,-q", quiet_validate, "Print nothing when valid");

  std::string format = "dot";
  std::string output;
  auto* graph = app.add_subcommand("graph", "Print the graph as Graphviz DOT (or SVG through Graphviz's dot)");
  graph->add_option("file", file, "Graph file (YAML)")->required();
  graph->add_option("--format", format, "dot or svg")->capture_default_str()->check(CLI::IsMember({"dot", "svg"}));
  graph->add_option("--output,-o", output, "Write here instead of stdout");
  add_common(graph, common, true);

  bool json = false;
  std::string only_type;
  auto* plugins = app.add_subcommand("plugins", "List every stage type on the plugin search path with its ports, parameters, defaults and "
                                                "docs; with TYPE, that type's contract alone");
  plugins->add_option("type", only_type, "One stage type (core.counter): its provider, ports, parameters, defaults, ranges and docs");
  plugins->add_flag("--json", json, "Machine-readable output (with TYPE: that type's object alone)");
  add_common(plugins, common, false);

  app.add_subcommand("bench", "Run the engine benchmarks (Google Benchmark flags follow; see sgflow bench --help)");

  const auto externals = external_commands();
  if (!externals.empty()) app.footer("More commands, from the stage families (sgflow NAME --help): " + join_names(externals));
  sgflow::state_exit_codes(app);
  if (sgflow::unknown_command(app, argc, argv, "sgflow", externals)) return sgflow::exit_code::kUsage;

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return sgflow::usage_exit(app, e);
  }
  auto split_commas = [](const std::string& text) {
    std::vector<std::string> parts;
    for (std::size_t at = 0; !text.empty() && at <= text.size();) {
      const std::size_t comma = std::min(text.find(',', at), text.size());
      if (comma > at) parts.push_back(text.substr(at, comma - at));
      at = comma + 1;
    }
    return parts;
  };
  if (*replay) {
    auto pipeline = load(check_graph, common);
    if (!pipeline) return sgflow::exit_code::kFailed;
    sgflow::RunOptions check;
    check.replay_from = split_commas(check_from);
    check.deterministic = check_deterministic;
    check.threads = check_threads;
    check.quiet = check_quiet;
    // SIGINT/SIGTERM stop the replay at once (queued messages abandoned, see SignalWatcher) and the
    // check reports the interruption (exit 130) instead of comparing a partial replay.
    SignalWatcher watcher(*pipeline, true);
    return sgflow::cli::replay_check(*pipeline, check_graph, common.plugin_paths, common.overrides, check_file, check, check_keep,
                                     [&watcher] { return watcher.count() > 0; });
  }
  if (*record) {
    if (*record_info) return sgflow::cli::record_info(record_file);
    return sgflow::cli::record_cat(record_file, record_channel, record_limit, record_full);
  }
  if (*run) {
    for (std::size_t at = 0; !record_edges.empty() && at <= record_edges.size();) {
      const std::size_t comma = std::min(record_edges.find(',', at), record_edges.size());
      if (comma > at) options.record_edges.push_back(record_edges.substr(at, comma - at));
      at = comma + 1;
    }
    options.replay_from = split_commas(replay_from);
    options.progress_period = std::chrono::milliseconds(static_cast<long>(progress_s * 1000));
    if (!options.replay_path.empty() && (all_partitions || !options.partition.empty())) {
      std::fprintf(stderr, "sgflow: error: --replay runs the graph in one process: not with --partition or --all-partitions\n");
      return sgflow::exit_code::kUsage;
    }
    if (all_partitions && !options.record_path.empty()) {
      std::fprintf(stderr, "sgflow: error: --record records one process: use it with --partition (one file per partition), not --all-partitions\n");
      return sgflow::exit_code::kUsage;
    }
    if (all_partitions) {
      std::vector<std::string> passthrough;
      for (const auto& p : common.plugin_paths) passthrough.insert(passthrough.end(), {"--plugin-path", p});
      for (const auto& o : common.overrides) passthrough.insert(passthrough.end(), {"--set", o});
      if (options.threads > 0) passthrough.insert(passthrough.end(), {"--threads", std::to_string(options.threads)});
      if (options.deterministic) passthrough.push_back("--deterministic");
      if (options.quiet) passthrough.push_back("--quiet");
      if (no_stats) passthrough.push_back("--no-stats");
      if (no_record) passthrough.push_back("--no-record");
      passthrough.insert(passthrough.end(), {"--progress", std::to_string(progress_s)});
      return cmd_run_all_partitions(file, common, options, passthrough);
    }
    RecordFlags given;
    given.path = run->count("--record") > 0;
    given.edges = run->count("--record-edges") > 0;
    given.compression = run->count("--record-compression") > 0;
    given.policy = run->count("--record-policy") > 0;
    given.queue = run->count("--record-queue") > 0;
    given.chunk_bytes = run->count("--record-chunk-bytes") > 0;
    given.viewer = run->count("--record-viewer") > 0;
    given.no_record = no_record;
    return cmd_run(file, common, options, !no_stats, given);
  }
  if (*validate) return cmd_validate(files, common, quiet_validate);
  if (*graph) return cmd_graph(file, common, format, output);
  if (*plugins) return cmd_plugins(common, json, only_type);
  return 0;
}

}  // namespace

namespace sgflow::detail {
const TypeInfo* find_message_type(std::string_view name);  // generated: msg_types.cpp
}

int main(int argc, char** argv) {
  // core.replay types its ports by the recording: every schema type, by name.
  sgflow::detail::set_message_type_lookup(&sgflow::detail::find_message_type);
  // Every command reports its own errors; this is the net under them: an exception that still escapes
  // is a bug, reported with exit 1 rather than std::terminate's abort.
  try {
    return run_command(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sgflow: error: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "sgflow: error: an unknown exception escaped\n");
  }
  return 1;
}
