// Plugin loading: one C entry point per .so, ABI checked before the table is touched, lazy search along
// an ordered path, libraries closed only after every descriptor copied from them is gone.
#include "graph_model.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

namespace sgflow {

namespace fs = std::filesystem;

namespace {

// A loaded plugin. It is opened with RTLD_NODELETE: its code stays mapped for the life of the process,
// because a message made by plugin code (and its shared_ptr deleter) may outlive every pipeline and
// registry that used the plugin. Stage instances are still destroyed before the last reference goes.
struct Library {
  std::string path;
  void* handle = nullptr;
  ~Library() {
    if (handle != nullptr) dlclose(handle);
  }
};

struct Provider {
  StageDescriptor descriptor;
  std::string origin;
  std::string plugin;
  std::pair<int, std::size_t> rank;  // (tier, order): lower wins
  std::shared_ptr<Library> library;  // keeps the code of `descriptor` loaded
};

struct Entry {
  std::string path;
  PluginRegistry::Tier tier;
  std::size_t order;
  bool loaded = false;
  std::pair<int, std::size_t> rank() const { return {static_cast<int>(tier), order}; }
};

}  // namespace

struct PluginRegistry::Impl {
  std::recursive_mutex mutex;
  // Declared before `providers` so libraries are closed after the descriptors copied from them die.
  std::vector<std::shared_ptr<Library>> libraries;
  std::map<std::string, Provider, std::less<>> providers;
  std::vector<Entry> entries;  // kept sorted by rank
  std::vector<std::string> errors;
  std::set<std::string> loaded_files;
  std::size_t next_order = 0;

  void add_entry(const std::string& path, Tier tier, bool loaded) {
    Entry e{path, tier, next_order++, loaded};
    auto at = std::upper_bound(entries.begin(), entries.end(), e, [](const Entry& a, const Entry& b) { return a.rank() < b.rank(); });
    entries.insert(at, e);
  }

  void offer(const StageDescriptor& d, const std::string& origin, const std::string& plugin, std::pair<int, std::size_t> rank,
             std::shared_ptr<Library> library) {
    auto it = providers.find(d.type);
    if (it != providers.end() && it->second.rank <= rank) return;  // an earlier entry provides it
    providers.insert_or_assign(d.type, Provider{d, origin, plugin, rank, std::move(library)});
  }

  std::string load_file(const std::string& path, std::pair<int, std::size_t> rank) {
    std::error_code ec;
    const std::string canonical = fs::weakly_canonical(path, ec).string();
    if (!fs::exists(path)) return path + ": plugin file not found";
    if (loaded_files.count(canonical)) return {};
    dlerror();
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (handle == nullptr) {
      const char* why = dlerror();
      return path + ": cannot be loaded as a shared object: " + (why ? why : "unknown error");
    }
    auto library = std::make_shared<Library>();
    library->path = path;
    library->handle = handle;
    using Entry = const sgflow_plugin_info* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(handle, SGFLOW_PLUGIN_ENTRY_SYMBOL));
    if (entry == nullptr) {
      return path + ": not an sgflow plugin (it exports no '" SGFLOW_PLUGIN_ENTRY_SYMBOL "' entry point)";
    }
    const sgflow_plugin_info* info = entry();
    if (info == nullptr) return path + ": its plugin entry point returned nothing";
    if (info->abi_version != SGFLOW_ABI_VERSION) {
      return path + ": plugin ABI version " + std::to_string(info->abi_version) + " does not match this sgflow's ABI version " +
             std::to_string(SGFLOW_ABI_VERSION) + " (built against SDK " + (info->sdk_version ? info->sdk_version : "?") +
             ", this is " SGFLOW_VERSION_STRING "); rebuild the plugin against this SDK";
    }
    if (info->table == nullptr) return path + ": its plugin table is empty";
    loaded_files.insert(canonical);
    libraries.push_back(library);
    for (const auto& d : info->table->stages) offer(d, path, info->table->name, rank, library);
    return {};
  }

  void load_entry(Entry& e) {
    e.loaded = true;
    if (fs::is_directory(e.path)) {
      std::vector<std::string> files;
      std::error_code ec;
      for (const auto& f : fs::directory_iterator(e.path, ec)) {
        if (f.path().extension() == ".so") files.push_back(f.path().string());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        if (std::string why = load_file(f, e.rank()); !why.empty()) errors.push_back(why);
      }
    } else if (fs::exists(e.path)) {
      if (std::string why = load_file(e.path, e.rank()); !why.empty()) errors.push_back(why);
    }
  }

  void load_all() {
    for (auto& e : entries) {
      if (!e.loaded) load_entry(e);
    }
  }
};

PluginRegistry::PluginRegistry() : impl_(std::make_unique<Impl>()) {}
PluginRegistry::~PluginRegistry() = default;

std::string PluginRegistry::default_plugin_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&PluginRegistry::default_plugin_dir), &info) == 0 || info.dli_fname == nullptr) return {};
  return (fs::path(info.dli_fname).parent_path() / "sgflow" / "plugins").lexically_normal().string();
}

std::shared_ptr<PluginRegistry> PluginRegistry::with_defaults(const std::vector<std::string>& extra_paths) {
  auto registry = std::make_shared<PluginRegistry>();
  for (const auto& p : extra_paths) registry->add_search_path(p, Tier::kCommandLine);
  if (const char* env = std::getenv("SGFLOW_PLUGIN_PATH")) {
    std::string all(env);
    std::size_t start = 0;
    while (start <= all.size()) {
      const std::size_t colon = all.find(':', start);
      const std::string part = all.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
      if (!part.empty()) registry->add_search_path(part, Tier::kEnvironment);
      if (colon == std::string::npos) break;
      start = colon + 1;
    }
  }
  if (const std::string dir = default_plugin_dir(); !dir.empty()) registry->add_search_path(dir, Tier::kDefault);
  return registry;
}

void PluginRegistry::add_search_path(const std::string& path, Tier tier) {
  std::lock_guard lock(impl_->mutex);
  for (const auto& e : impl_->entries) {
    if (e.path == path) return;
  }
  impl_->add_entry(path, tier, false);
}

void PluginRegistry::add_stage(StageDescriptor descriptor) {
  std::lock_guard lock(impl_->mutex);
  impl_->offer(descriptor, "<builtin>", "<builtin>", {static_cast<int>(Tier::kBuiltin), impl_->next_order++}, nullptr);
}

std::string PluginRegistry::load_plugin(const std::string& path, Tier tier) {
  std::lock_guard lock(impl_->mutex);
  // A graph that names a plugin already loaded (the same graph loaded again, in a test or an evaluation)
  // adds no second entry: the search path would grow with every load.
  auto it = std::find_if(impl_->entries.begin(), impl_->entries.end(), [&](const Entry& e) { return e.path == path && e.loaded; });
  if (it == impl_->entries.end()) {
    impl_->add_entry(path, tier, true);
    it = std::find_if(impl_->entries.begin(), impl_->entries.end(), [&](const Entry& e) { return e.path == path && e.loaded; });
  }
  return impl_->load_file(path, it->rank());
}

const StageDescriptor* PluginRegistry::find(std::string_view type) {
  std::lock_guard lock(impl_->mutex);
  for (;;) {
    auto it = impl_->providers.find(type);
    auto next = std::find_if(impl_->entries.begin(), impl_->entries.end(), [](const Entry& e) { return !e.loaded; });
    if (it != impl_->providers.end() && (next == impl_->entries.end() || it->second.rank < next->rank())) {
      return &it->second.descriptor;
    }
    if (next == impl_->entries.end()) return nullptr;
    impl_->load_entry(*next);
  }
}

std::vector<StageTypeInfo> PluginRegistry::list_all() {
  std::lock_guard lock(impl_->mutex);
  impl_->load_all();
  std::vector<StageTypeInfo> out;
  for (const auto& [type, p] : impl_->providers) {
    StageTypeInfo info{type, p.origin, p.plugin, {}};
    try {
      info.contract = p.descriptor.contract();
    } catch (const std::exception& e) {
      info.contract.doc = std::string("(contract threw: ") + e.what() + ")";
    }
    out.push_back(std::move(info));
  }
  return out;
}

std::optional<StageTypeInfo> PluginRegistry::describe(std::string_view type) {
  if (find(type) == nullptr) return std::nullopt;
  std::lock_guard lock(impl_->mutex);
  auto it = impl_->providers.find(type);
  if (it == impl_->providers.end()) return std::nullopt;
  StageTypeInfo info{std::string(type), it->second.origin, it->second.plugin, {}};
  try {
    info.contract = it->second.descriptor.contract();
  } catch (const std::exception& e) {
    info.contract.doc = std::string("(contract threw: ") + e.what() + ")";
  }
  return info;
}

std::vector<std::string> PluginRegistry::closest(std::string_view type, std::size_t max_count) {
  std::lock_guard lock(impl_->mutex);
  impl_->load_all();
  std::vector<std::pair<std::size_t, std::string>> scored;
  for (const auto& [known, p] : impl_->providers) scored.emplace_back(detail::edit_distance(type, known), known);
  std::sort(scored.begin(), scored.end());
  std::vector<std::string> out;
  for (const auto& [distance, name] : scored) {
    if (out.size() == max_count || distance > std::max<std::size_t>(3, type.size() / 2)) break;
    out.push_back(name);
  }
  return out;
}

std::vector<std::string> PluginRegistry::search_path() const {
  std::lock_guard lock(impl_->mutex);
  std::vector<std::string> out;
  for (const auto& e : impl_->entries) out.push_back(e.path);
  return out;
}

std::vector<std::string> PluginRegistry::load_errors() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->errors;
}

}  // namespace sgflow
