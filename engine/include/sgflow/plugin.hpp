// sgflow/plugin.hpp: how a shared object exports stage types.
//
// Each plugin .so exports exactly one C entry point, `sgflow_plugin_entry`, returning an ABI version and
// the table of stage types it provides. Write it with the macro:
//
//   SGFLOW_PLUGIN("my_plugin", sgflow::stage_type<Doubler>("my.doubler"),
//                              sgflow::stage_type<Printer>("my.printer"));
//
// The loader checks the ABI version before it touches the table, so a plugin built against another
// SDK version is refused with its path and both versions. Nothing relies on static initialisers.
//
// The macro also keeps its descriptor arguments, as written, in an ELF section (.sgflow_types) that the
// registry reads from the file without loading it: a search for one type dlopens only the plugins of a
// directory that list it, or that have no list it can trust (see plugin_registry.cpp). Write each type as
// a string literal, sgflow::stage_type<S>("family.name"), for the list to count; a type made at run time
// still works, its plugin is then simply loaded whenever its directory is searched.
#pragma once

#include <sgflow/stage.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

/// Bumped whenever Stage, Context, Contract, Packet or the plugin table change layout.
#define SGFLOW_ABI_VERSION 1u

#if defined(__GNUC__)
#define SGFLOW_EXPORT __attribute__((visibility("default")))
#else
#define SGFLOW_EXPORT
#endif

namespace sgflow {

struct StageDescriptor {
  std::string type;  ///< dotted lower_snake, e.g. "tracker.ocsort"
  std::function<Contract()> contract;
  std::function<std::unique_ptr<Stage>()> create;
};

template <class S>
StageDescriptor stage_type(std::string type) {
  return StageDescriptor{std::move(type), &S::contract, []() -> std::unique_ptr<Stage> { return std::make_unique<S>(); }};
}

struct PluginTable {
  std::string name;
  std::vector<StageDescriptor> stages;
};

/// What a loader of stage source files returns (see register_source_loader).
struct SourceStages {
  std::string error;   ///< empty on success, else why, starting "FILE:LINE: " where the problem has a line
  std::string plugin;  ///< the plugin name `sgflow plugins` shows ("python")
  std::vector<StageDescriptor> stages;
};
using SourceLoader = std::function<SourceStages(const std::string& path)>;

/// Registers, for this process, the loader of search-path and `plugins:` entries written
/// `<scheme>:<path>` (the Python plugin registers "py": `plugins: [py:my_stages.py]`). When an entry's
/// scheme has no loader yet, the registry loads the engine's own provider of it first (for "py",
/// <libdir>/sgflow/python/libsgflow_python.so, which embeds Python). Thread-safe.
SGFLOW_EXPORT void register_source_loader(const std::string& scheme, SourceLoader loader);

}  // namespace sgflow

extern "C" {
/// What `sgflow_plugin_entry` returns. The first member is read before anything else.
struct sgflow_plugin_info {
  std::uint32_t abi_version;
  const char* sdk_version;
  const sgflow::PluginTable* table;
};
}

#define SGFLOW_PLUGIN_ENTRY_SYMBOL "sgflow_plugin_entry"

#if defined(__GNUC__) && defined(__ELF__)
#define SGFLOW_PLUGIN_TYPE_LIST(...) \
  [[gnu::used, gnu::section(".sgflow_types")]] static const char sgflow_plugin_type_list[] = "sgflow-types 1\n" #__VA_ARGS__;
#else
#define SGFLOW_PLUGIN_TYPE_LIST(...)
#endif

#define SGFLOW_PLUGIN(plugin_name, ...)                                                   \
  SGFLOW_PLUGIN_TYPE_LIST(__VA_ARGS__)                                                    \
  extern "C" SGFLOW_EXPORT const sgflow_plugin_info* sgflow_plugin_entry() {              \
    static const sgflow::PluginTable table{plugin_name, {__VA_ARGS__}};                   \
    static const sgflow_plugin_info info{SGFLOW_ABI_VERSION, SGFLOW_VERSION_STRING, &table}; \
    return &info;                                                                         \
  }

#ifndef SGFLOW_VERSION_STRING
#define SGFLOW_VERSION_STRING "0.1.0"
#endif
