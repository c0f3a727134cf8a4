// Plugin loading: one C entry point per .so, ABI checked before the table is touched, lazy search along
// an ordered path, libraries closed only after every descriptor copied from them is gone.
//
// Lazy within a directory too: a plugin built with SGFLOW_PLUGIN carries its type list as text in an
// ELF section (.sgflow_types, see plugin.hpp), read here from the file without dlopen. Looking up a type
// walks the directory's files in name order and dlopens only those whose list names the type, or that
// have no list this reader trusts (no section, another format, a type not given as a string literal):
// a test of core.throttle maps libsgflow_core.so, not the OpenCV or Embree plugins. The list only ever
// skips files; what a loaded file provides is read from its table as before, and every file of an entry
// ranks by its place in the name order, so the provider of a type is the one a full scan would pick.
#include "graph_model.hpp"
#include "replay.hpp"

#include <dlfcn.h>
#include <elf.h>

#include <algorithm>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <tuple>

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

using Rank = std::tuple<int, std::size_t, std::size_t>;  // (tier, order of the entry, file within a directory): lower wins

struct Provider {
  StageDescriptor descriptor;
  std::string origin;
  std::string plugin;
  Rank rank;
  std::shared_ptr<Library> library;  // keeps the code of `descriptor` loaded
};

struct Entry {
  std::string path;
  PluginRegistry::Tier tier;
  std::size_t order;
  bool loaded = false;              // every file of it loaded (or refused)
  bool listed = false;              // a directory: `files` read
  std::vector<std::string> files;   // a directory's *.so, in name order
  std::vector<bool> file_done;      // loaded (or refused)
  Rank rank(std::size_t file = 0) const { return {static_cast<int>(tier), order, file}; }
};

// The section's text: "sgflow-types 1\n" then the SGFLOW_PLUGIN macro's descriptor arguments as written
// (#__VA_ARGS__). Trusted only when every argument is sgflow::stage_type<...>("literal"), which makes a
// descriptor of exactly that type; anything else (a type built at run time, a macro, a helper) gives no
// list, and the file is loaded.
std::optional<std::set<std::string>> parse_type_list(const std::string& text) {
  static const std::string kHeader = "sgflow-types 1\n";
  if (text.compare(0, kHeader.size(), kHeader) != 0) return std::nullopt;
  std::vector<std::string> items;
  std::string item;
  int depth = 0;
  bool quoted = false;
  for (std::size_t k = kHeader.size(); k < text.size(); ++k) {
    const char c = text[k];
    if (quoted) {
      if (c == '\\') return std::nullopt;  // escapes: not a plain type name
      if (c == '"') quoted = false;
    } else if (c == '"') {
      quoted = true;
    } else if (c == '(' || c == '<' || c == '[' || c == '{') {
      ++depth;
    } else if (c == ')' || c == '>' || c == ']' || c == '}') {
      if (--depth < 0) return std::nullopt;
    } else if (c == ',' && depth == 0) {
      items.push_back(item);
      item.clear();
      continue;
    }
    item += c;
  }
  if (quoted || depth != 0) return std::nullopt;
  items.push_back(item);
  static const std::regex kItem(R"re(^\s*(::\s*)?(sgflow\s*::\s*)?stage_type\s*<[^"]*>\s*\(\s*"([a-z0-9_.]+)"\s*\)\s*$)re");
  std::set<std::string> types;
  for (const auto& i : items) {
    std::smatch m;
    if (!std::regex_match(i, m, kItem)) return std::nullopt;
    types.insert(m[3].str());
  }
  return types;
}

// The types a plugin file lists in its .sgflow_types section, read from the file (64-bit ELF of this
// machine's byte order); nullopt when it has no such list or the file cannot be read as one.
std::optional<std::set<std::string>> read_type_list(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  Elf64_Ehdr eh{};
  if (!f.read(reinterpret_cast<char*>(&eh), sizeof eh)) return std::nullopt;
  if (std::memcmp(eh.e_ident, ELFMAG, SELFMAG) != 0 || eh.e_ident[EI_CLASS] != ELFCLASS64) return std::nullopt;
  const bool little = eh.e_ident[EI_DATA] == ELFDATA2LSB;
  if (little != (std::endian::native == std::endian::little)) return std::nullopt;
  if (eh.e_shentsize != sizeof(Elf64_Shdr) || eh.e_shnum == 0 || eh.e_shstrndx >= eh.e_shnum) return std::nullopt;
  std::vector<Elf64_Shdr> sections(eh.e_shnum);
  f.seekg(static_cast<std::streamoff>(eh.e_shoff));
  if (!f.read(reinterpret_cast<char*>(sections.data()), static_cast<std::streamsize>(sections.size() * sizeof(Elf64_Shdr)))) return std::nullopt;
  auto read = [&](const Elf64_Shdr& sh, std::size_t limit) -> std::optional<std::string> {
    if (sh.sh_type == SHT_NOBITS || sh.sh_size > limit) return std::nullopt;
    std::string bytes(sh.sh_size, '\0');
    f.seekg(static_cast<std::streamoff>(sh.sh_offset));
    if (!f.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) return std::nullopt;
    return bytes;
  };
  const auto names = read(sections[eh.e_shstrndx], 1 << 20);
  if (!names) return std::nullopt;
  for (const auto& sh : sections) {
    if (sh.sh_name >= names->size() || std::strcmp(names->c_str() + sh.sh_name, ".sgflow_types") != 0) continue;
    auto text = read(sh, 1 << 20);
    if (!text) return std::nullopt;
    // One NUL-terminated text: more than one (objects of two SGFLOW_PLUGINs) is not a list to trust.
    const auto end = text->find('\0');
    if (end == std::string::npos || text->find_first_not_of('\0', end) != std::string::npos) return std::nullopt;
    text->resize(end);
    return parse_type_list(*text);
  }
  return std::nullopt;
}

// Loaders of `scheme:path` entries (register_source_loader), process-wide like the loaded libraries.
struct SourceLoaders {
  std::mutex mutex;
  std::map<std::string, SourceLoader, std::less<>> by_scheme;
};
SourceLoaders& source_loaders() {
  static SourceLoaders* loaders = new SourceLoaders;  // never destroyed: loaders may run during exit
  return *loaders;
}

// "py:stages/x.py" -> {"py", "stages/x.py"}; an entry with no scheme (a path or a directory) -> nullopt.
// A scheme is two or more lowercase letters, so "C:/..." style paths and plain names never match.
std::optional<std::pair<std::string, std::string>> split_scheme(const std::string& entry) {
  const auto colon = entry.find(':');
  if (colon == std::string::npos || colon < 2) return std::nullopt;
  for (std::size_t k = 0; k < colon; ++k) {
    if (entry[k] < 'a' || entry[k] > 'z') return std::nullopt;
  }
  return std::make_pair(entry.substr(0, colon), entry.substr(colon + 1));
}

std::optional<SourceLoader> find_source_loader(const std::string& scheme) {
  auto& l = source_loaders();
  std::lock_guard lock(l.mutex);
  auto it = l.by_scheme.find(scheme);
  if (it == l.by_scheme.end()) return std::nullopt;
  return it->second;
}

// The engine's own provider of a scheme: a library beside the plugin directory that registers the
// loader when its install function is called. Opened RTLD_GLOBAL: the Python runtime it links must be
// visible to the extension modules Python itself loads (numpy, cv2), which do not link it.
std::string load_scheme_provider(const std::string& scheme) {
  if (scheme != "py") return "no loader for '" + scheme + ":' entries (known: py)";
  const auto dir = fs::path(PluginRegistry::default_plugin_dir()).parent_path() / "python";
  const std::string lib = (dir / "libsgflow_python.so").string();
  if (!fs::exists(lib)) {
    return "Python stages need the Python plugin, which this build does not have (" + lib +
           " is missing: install pybind11-dev and python3-dev and rebuild; see README \"Writing a stage in Python\")";
  }
  dlerror();
  void* handle = dlopen(lib.c_str(), RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
  if (handle == nullptr) {
    const char* why = dlerror();
    return lib + ": cannot be loaded: " + (why ? why : "unknown error");
  }
  using Install = const char* (*)(const char* package_dir);
  auto install = reinterpret_cast<Install>(dlsym(handle, "sgflow_python_install"));
  if (install == nullptr) return lib + ": exports no sgflow_python_install";
  if (const char* why = install(dir.string().c_str()); why != nullptr && *why != '\0') return lib + ": " + why;
  return {};
}

}  // namespace

void register_source_loader(const std::string& scheme, SourceLoader loader) {
  auto& l = source_loaders();
  std::lock_guard lock(l.mutex);
  l.by_scheme.insert_or_assign(scheme, std::move(loader));
}

struct PluginRegistry::Impl {
  std::recursive_mutex mutex;
  // Declared before `providers` so libraries are closed after the descriptors copied from them die.
  std::vector<std::shared_ptr<Library>> libraries;
  std::map<std::string, Provider, std::less<>> providers;
  std::vector<Entry> entries;  // kept sorted by rank
  std::vector<std::string> errors;
  std::set<std::string> loaded_files;
  std::vector<std::string> loaded_paths;  // in the order they were opened
  std::map<std::string, std::optional<std::set<std::string>>> type_lists;  // by path
  std::size_t next_order = 0;

  void add_entry(const std::string& path, Tier tier, bool loaded) {
    Entry e{path, tier, next_order++, loaded, false, {}, {}};
    auto at = std::upper_bound(entries.begin(), entries.end(), e, [](const Entry& a, const Entry& b) { return a.rank() < b.rank(); });
    entries.insert(at, e);
  }

  void offer(const StageDescriptor& d, const std::string& origin, const std::string& plugin, Rank rank, std::shared_ptr<Library> library) {
    auto it = providers.find(d.type);
    if (it != providers.end() && it->second.rank <= rank) return;  // an earlier entry (or file of it) provides it
    providers.insert_or_assign(d.type, Provider{d, origin, plugin, rank, std::move(library)});
  }

  std::string load_file(const std::string& path, Rank rank) {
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
    loaded_paths.push_back(path);
    libraries.push_back(library);
    for (const auto& d : info->table->stages) offer(d, path, info->table->name, rank, library);
    return {};
  }

  // A `scheme:path` entry: the scheme's loader reads the file (the Python plugin imports it) and
  // returns its stage types, offered like a plugin's.
  std::string load_source(const std::string& entry, Rank rank) {
    const auto parts = split_scheme(entry);
    if (!parts) return entry + ": not a scheme:path entry";
    const auto& [scheme, file] = *parts;
    if (!fs::exists(file)) return entry + ": file not found";
    std::error_code ec;
    const std::string canonical = entry + "#" + fs::weakly_canonical(file, ec).string();
    auto loader = find_source_loader(scheme);
    if (!loader) {
      if (std::string why = load_scheme_provider(scheme); !why.empty()) return entry + ": " + why;
      loader = find_source_loader(scheme);
      if (!loader) return entry + ": the provider of '" + scheme + ":' entries registered no loader";
    }
    SourceStages got;
    try {
      got = (*loader)(file);
    } catch (const std::exception& e) {
      return entry + ": " + e.what();
    }
    if (!got.error.empty()) return got.error;
    if (!loaded_files.count(canonical)) {
      loaded_files.insert(canonical);
      loaded_paths.push_back(entry);
    }
    for (const auto& d : got.stages) offer(d, file, got.plugin, rank, nullptr);
    return {};
  }

  // The entry of a file loaded now (load_plugin, load_source). A graph that names a plugin already
  // loaded (the same graph loaded again, in a test or an evaluation) adds no second entry: the search
  // path would grow with every load.
  const Entry& loaded_entry(const std::string& path, Tier tier) {
    auto named = [&](const Entry& e) { return e.path == path && e.loaded; };
    auto it = std::find_if(entries.begin(), entries.end(), named);
    if (it == entries.end()) {
      add_entry(path, tier, true);
      it = std::find_if(entries.begin(), entries.end(), named);
    }
    return *it;
  }

  void list_files(Entry& e) {
    if (e.listed) return;
    e.listed = true;
    std::error_code ec;
    for (const auto& f : fs::directory_iterator(e.path, ec)) {
      if (f.path().extension() == ".so") e.files.push_back(f.path().string());
    }
    std::sort(e.files.begin(), e.files.end());
    e.file_done.assign(e.files.size(), false);
  }

  void load_entry_file(Entry& e, std::size_t k) {
    e.file_done[k] = true;
    if (std::string why = load_file(e.files[k], e.rank(k)); !why.empty()) errors.push_back(why);
  }

  void load_entry(Entry& e) {
    if (e.loaded) return;
    e.loaded = true;
    if (split_scheme(e.path)) {
      if (std::string why = load_source(e.path, e.rank()); !why.empty()) errors.push_back(why);
    } else if (fs::is_directory(e.path)) {
      list_files(e);
      for (std::size_t k = 0; k < e.files.size(); ++k) {
        if (!e.file_done[k]) load_entry_file(e, k);
      }
    } else if (fs::exists(e.path)) {
      if (std::string why = load_file(e.path, e.rank()); !why.empty()) errors.push_back(why);
    }
  }

  // Loads what of entry `e` may provide `type`: a file entry whole; in a directory, the files in name
  // order up to the first that provides it, skipping those whose type list leaves it out.
  void load_for(Entry& e, std::string_view type) {
    if (e.loaded) return;
    if (split_scheme(e.path) || !fs::is_directory(e.path)) {
      load_entry(e);
      return;
    }
    list_files(e);
    for (std::size_t k = 0; k < e.files.size(); ++k) {
      auto it = providers.find(type);
      if (it != providers.end() && it->second.rank < e.rank(k)) return;  // an earlier file provides it
      if (e.file_done[k]) continue;
      auto list = type_lists.find(e.files[k]);
      if (list == type_lists.end()) list = type_lists.emplace(e.files[k], read_type_list(e.files[k])).first;
      if (list->second && list->second->count(std::string(type)) == 0) continue;
      load_entry_file(e, k);
    }
    e.loaded = std::all_of(e.file_done.begin(), e.file_done.end(), [](bool done) { return done; });
  }

  void load_all() {
    for (auto& e : entries) load_entry(e);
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
  registry->add_stage(detail::replay_stage_type());  // engine builtin: it needs the engine's MCAP reader (replay.hpp)
  for (const auto& p : extra_paths) registry->add_search_path(p, Tier::kCommandLine);
  if (const char* env = std::getenv("SGFLOW_PLUGIN_PATH")) {
    std::string all(env);
    std::size_t start = 0;
    while (start <= all.size()) {
      const std::size_t colon = all.find(':', start);
      std::string part = all.substr(start, colon == std::string::npos ? std::string::npos : colon - start);
      std::size_t next = colon == std::string::npos ? std::string::npos : colon + 1;
      if (part == "py" && next != std::string::npos) {
        // py:FILE (Python stages): the colon after the scheme is not a separator.
        const std::size_t end = all.find(':', next);
        part += ":" + all.substr(next, end == std::string::npos ? std::string::npos : end - next);
        next = end == std::string::npos ? std::string::npos : end + 1;
      }
      if (!part.empty()) registry->add_search_path(part, Tier::kEnvironment);
      if (next == std::string::npos) break;
      start = next;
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
  impl_->offer(descriptor, "<builtin>", "<builtin>", {static_cast<int>(Tier::kBuiltin), impl_->next_order++, 0}, nullptr);
}

std::string PluginRegistry::load_plugin(const std::string& path, Tier tier) {
  std::lock_guard lock(impl_->mutex);
  return impl_->load_file(path, impl_->loaded_entry(path, tier).rank());
}

std::string PluginRegistry::load_source(const std::string& entry, Tier tier) {
  std::lock_guard lock(impl_->mutex);
  return impl_->load_source(entry, impl_->loaded_entry(entry, tier).rank());
}

const StageDescriptor* PluginRegistry::find(std::string_view type) {
  std::lock_guard lock(impl_->mutex);
  for (auto& e : impl_->entries) {
    auto it = impl_->providers.find(type);
    if (it != impl_->providers.end() && it->second.rank < e.rank()) return &it->second.descriptor;  // before this entry
    impl_->load_for(e, type);
  }
  auto it = impl_->providers.find(type);
  return it == impl_->providers.end() ? nullptr : &it->second.descriptor;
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

std::vector<std::string> PluginRegistry::loaded_plugins() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->loaded_paths;
}

std::vector<std::string> PluginRegistry::load_errors() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->errors;
}

}  // namespace sgflow
