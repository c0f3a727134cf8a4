// Python stages (README "Writing a stage in Python"): the loader of `py:FILE` entries, the Stage that
// calls a Python class, the Context and Params a Python stage sees, and the message type table.
//
// Threads and the GIL: the engine fires stages on its workers; a Python stage's open(), process() and
// close() take the GIL for the call and give it back when the call returns, so Python stages of one
// process run one at a time, while C++ stages run beside them. Native code that releases the GIL itself
// (numpy, OpenCV) lets other Python firings proceed meanwhile; a stage declared reentrant may then run
// several firings at once.
#include "python_stages.hpp"

#include <sgflow/engine.hpp>

#include <algorithm>
#include <chrono>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <stdexcept>
#include <string>
#include <utility>

namespace sgflow::python {

namespace {

// The message table. Never destroyed: it holds Python objects, which must not be released after the
// interpreter has finalised (static destructors run after that in a Python process).
struct TypeTable {
  std::mutex mutex;
  std::map<std::string, PyType, std::less<>> by_name;
  std::map<PyObject*, const PyType*> by_class;
};
TypeTable& types() {
  static TypeTable* table = new TypeTable;
  return *table;
}

bool python_alive() { return Py_IsInitialized() != 0 && _Py_IsFinalizing() == 0; }

// A Python object that C++ owns from threads that may not hold the GIL: released under the GIL, or
// leaked when the interpreter is already gone.
struct GilObjectDeleter {
  void operator()(py::object* o) const {
    if (python_alive()) {
      py::gil_scoped_acquire gil;
      delete o;
    } else {
      o->release();
      delete o;
    }
  }
};
// The GIL for one call from an engine worker. A thread's first call gives it a Python thread state it
// keeps until it exits (PyGILState_Ensure without a matching Release), so each later call only takes
// and gives back the GIL: creating and deleting a thread state per call cost about 25 us a firing.
class WorkerGil {
 public:
  WorkerGil() {
    thread_state();
    state_ = PyGILState_Ensure();
  }
  ~WorkerGil() { PyGILState_Release(state_); }
  WorkerGil(const WorkerGil&) = delete;
  WorkerGil& operator=(const WorkerGil&) = delete;

 private:
  struct Kept {
    bool made = false;
    Kept() {
      if (PyGILState_GetThisThreadState() == nullptr) {
        PyGILState_Ensure();  // a thread state for this thread, kept: no Release here
        PyEval_SaveThread();
        made = true;
      }
    }
    ~Kept() {
      if (!made || !python_alive()) return;
      if (PyThreadState* t = PyGILState_GetThisThreadState()) {  // the thread ends: its thread state goes with it
        PyEval_RestoreThread(t);
        PyThreadState_Clear(t);
        PyThreadState_DeleteCurrent();
      }
    }
  };
  static void thread_state() { thread_local Kept kept; }
  PyGILState_STATE state_;
};

// Python calls in progress, watched so that a stop reaches a call that never returns (a loop that does
// not look at ctx.stop_requested()): once the run has been asked to stop, a call still running 2 s later
// gets KeyboardInterrupt raised in its thread (PyThreadState_SetAsyncExc; Python delivers signals to
// its main thread only, and the engine's workers are not it). The call then fails with the traceback.
class CallWatch {
 public:
  struct Call {
    const Context* ctx;
    unsigned long thread;
    std::chrono::steady_clock::time_point stop_seen{};
    bool interrupted = false;
  };
  static CallWatch& instance() {
    static CallWatch* watch = new CallWatch;  // never destroyed: its thread may outlive static destruction
    return *watch;
  }
  std::list<Call>::iterator enter(const Context* ctx) {
    std::lock_guard lock(mutex_);
    if (!started_) {
      started_ = true;
      std::thread([this] { loop(); }).detach();
    }
    return calls_.insert(calls_.end(), Call{ctx, PyThread_get_thread_ident()});
  }
  void leave(std::list<Call>::iterator it) {
    std::lock_guard lock(mutex_);
    calls_.erase(it);
  }

 private:
  void loop() {
    for (;;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      std::vector<unsigned long> to_interrupt;
      {
        std::lock_guard lock(mutex_);
        const auto now = std::chrono::steady_clock::now();
        for (auto& c : calls_) {
          if (c.interrupted || !c.ctx->stop_requested()) continue;
          if (c.stop_seen == std::chrono::steady_clock::time_point{}) c.stop_seen = now;
          if (now - c.stop_seen >= std::chrono::seconds(2)) {
            c.interrupted = true;
            to_interrupt.push_back(c.thread);
          }
        }
      }
      if (to_interrupt.empty() || !python_alive()) continue;
      PyGILState_STATE state = PyGILState_Ensure();
      {
        // With the GIL held no watched call can return, and one that returned before left the list
        // (it leaves before it gives the GIL back): raise only in calls still running.
        std::lock_guard lock(mutex_);
        for (const auto& c : calls_) {
          if (c.interrupted && std::find(to_interrupt.begin(), to_interrupt.end(), c.thread) != to_interrupt.end()) {
            PyThreadState_SetAsyncExc(c.thread, PyExc_KeyboardInterrupt);
          }
        }
      }
      PyGILState_Release(state);
    }
  }
  std::mutex mutex_;
  std::list<Call> calls_;
  bool started_ = false;
};

using SharedObject = std::shared_ptr<py::object>;
SharedObject share(py::object o) { return SharedObject(new py::object(std::move(o)), GilObjectDeleter{}); }

ParamType param_type_named(const std::string& name) {
  static const std::map<std::string, ParamType, std::less<>> kTypes{
      {"bool", ParamType::kBool},         {"int", ParamType::kInt},           {"real", ParamType::kReal},
      {"string", ParamType::kString},     {"int[]", ParamType::kIntList},     {"real[]", ParamType::kRealList},
      {"string[]", ParamType::kStringList}};
  auto it = kTypes.find(name);
  if (it == kTypes.end()) throw std::runtime_error("unknown parameter type '" + name + "'");
  return it->second;
}

ParamValue param_value(ParamType type, py::handle v) {
  switch (type) {
    case ParamType::kBool: return v.cast<bool>();
    case ParamType::kInt: return v.cast<std::int64_t>();
    case ParamType::kReal: return v.cast<double>();
    case ParamType::kString: return v.cast<std::string>();
    case ParamType::kIntList: return v.cast<std::vector<std::int64_t>>();
    case ParamType::kRealList: return v.cast<std::vector<double>>();
    case ParamType::kStringList: return v.cast<std::vector<std::string>>();
  }
  throw std::logic_error("parameter type");
}

const TypeInfo* port_info(const std::string& type) {
  if (type == kAnyType) return nullptr;
  const PyType* t = find_type(type);
  if (t == nullptr) throw std::runtime_error("message type '" + type + "' has no Python binding");
  return t->info;
}

// The contract a Python class declared (sgflow/_contract.py contract_of()), as the engine's Contract.
Contract build_contract(const py::dict& spec) {
  Contract c(spec["doc"].cast<std::string>());
  c.set_reentrant(spec["reentrant"].cast<bool>());
  for (auto item : spec["inputs"]) {
    auto p = item.cast<py::dict>();
    const auto type = p["type"].cast<std::string>();
    c.inputs.push_back(PortSpec{p["name"].cast<std::string>(), type, p["doc"].cast<std::string>(), p["optional"].cast<bool>(), {}, port_info(type)});
  }
  for (auto item : spec["outputs"]) {
    auto p = item.cast<py::dict>();
    const auto type = p["type"].cast<std::string>();
    c.outputs.push_back(PortSpec{p["name"].cast<std::string>(), type, p["doc"].cast<std::string>(), false, p["like"].cast<std::string>(), port_info(type)});
  }
  for (auto item : spec["params"]) {
    auto p = item.cast<py::dict>();
    ParamSpec s;
    s.name = p["name"].cast<std::string>();
    s.type = param_type_named(p["type"].cast<std::string>());
    if (!p["default"].is_none()) s.default_value = param_value(s.type, p["default"]);
    if (!p["min"].is_none()) s.min = p["min"].cast<double>();
    if (!p["max"].is_none()) s.max = p["max"].cast<double>();
    s.choices = p["choices"].cast<std::vector<std::string>>();
    s.doc = p["doc"].cast<std::string>();
    detail::push_param(c.params, std::move(s));
  }
  return c;
}

// What a stage's Python code sees of one firing. Valid during the call only: a context kept by the stage
// and used later raises.
struct PyContext {
  Context* ctx = nullptr;
  const Contract* contract = nullptr;

  Context& live() const {
    if (ctx == nullptr) throw py::value_error("this sgflow.Context belongs to a process() call that has returned");
    return *ctx;
  }
};

py::object packet_to_python(const Packet& p) {
  const PyType* t = find_type(p.type_name());
  if (t == nullptr) {
    throw py::type_error("message type '" + std::string(p.type_name()) + "' has no Python binding (only schemas/idl types have one)");
  }
  return t->to_python(p);
}

void emit(PyContext& pc, const std::string& port, py::handle message) {
  Context& ctx = pc.live();
  const PortSpec* spec = pc.contract->find_output(port);
  if (spec == nullptr) {
    std::string names;
    for (const auto& o : pc.contract->outputs) names += (names.empty() ? "" : ", ") + o.name;
    throw py::key_error("emit: no output port '" + port + "' (outputs: " + (names.empty() ? "none" : names) + ")");
  }
  const PyType* t = type_of(message);
  if (t == nullptr) {
    throw py::type_error("emit('" + port + "'): " + std::string(py::str(py::type::of(message).attr("__name__"))) +
                         " is not a message (use a class of sgflow.msg)");
  }
  if (spec->type != kAnyType && spec->type != t->name) {
    throw py::type_error("emit('" + port + "'): the port carries " + spec->type + ", not " + t->name);
  }
  ctx.emit_packet(port, Packet{ctx.default_header(), t->from_python(message), t->info});
}

std::string python_error_text(py::error_already_set& e, const char* method) {
  std::string text = std::string("Python exception in ") + method + "():\n";
  try {
    py::list lines = py::module_::import("traceback").attr("format_exception")(e.type(), e.value(), e.trace());
    for (auto line : lines) text += line.cast<std::string>();
  } catch (const std::exception&) {
    text += e.what();
  }
  while (!text.empty() && text.back() == '\n') text.pop_back();
  return text;
}

class PyStage : public Stage {
 public:
  PyStage(SharedObject cls, std::shared_ptr<const Contract> contract) : cls_(std::move(cls)), contract_(std::move(contract)) {}
  ~PyStage() override {
    if (!instance_) return;
    if (python_alive()) {
      WorkerGil gil;
      process_ = py::object();
      instance_ = py::object();
    } else {
      process_.release();
      instance_.release();
    }
  }

  Status open(const Params& params) override {
    WorkerGil gil;
    try {
      instance_ = (*cls_)();
    } catch (py::error_already_set& e) {
      return Status::error(python_error_text(e, "the constructor, __init__"));
    }
    try {
      process_ = instance_.attr("process");
      stop_ = py::module_::import("sgflow").attr("STOP");
      wait_ = py::module_::import("sgflow").attr("WAIT");
      if (py::hasattr(instance_, "open")) instance_.attr("open")(params);
    } catch (py::error_already_set& e) {
      return Status::error(python_error_text(e, "open"));
    }
    return Status::ok();
  }

  Status process(Context& ctx) override {
    WorkerGil gil;
    auto pc = std::make_shared<PyContext>(PyContext{&ctx, contract_.get()});
    struct Watched {
      std::list<CallWatch::Call>::iterator it;
      explicit Watched(const Context* c) : it(CallWatch::instance().enter(c)) {}
      ~Watched() { CallWatch::instance().leave(it); }
      Watched(const Watched&) = delete;
      Watched& operator=(const Watched&) = delete;
    } watched(&ctx);
    try {
      py::object result = process_(pc);
      pc->ctx = nullptr;
      if (result.is_none()) return Status::ok();
      if (result.is(stop_)) return Status::stop();
      if (result.is(wait_)) return Status::wait();
      return Status::error("process() returned " + std::string(py::repr(result)) + "; return None, sgflow.STOP or sgflow.WAIT");
    } catch (py::error_already_set& e) {
      pc->ctx = nullptr;
      return Status::error(python_error_text(e, "process"));
    }
  }

  void close() override {
    if (!instance_) return;
    WorkerGil gil;
    try {
      if (py::hasattr(instance_, "close")) instance_.attr("close")();
    } catch (py::error_already_set& e) {
      // close() has no status to return: the text goes to stderr, like a C++ stage's log line.
      py::print(python_error_text(e, "close"), py::arg("file") = py::module_::import("sys").attr("stderr"));
    }
    process_ = py::object();
    instance_ = py::object();
  }

 private:
  SharedObject cls_;
  std::shared_ptr<const Contract> contract_;
  py::object instance_, process_, stop_, wait_;
};

}  // namespace

[[noreturn]] void raise_read_only(std::string_view type_name) {
  throw py::attribute_error(std::string(type_name) +
                            " is read-only: a message a stage received or emitted is shared with the graph; "
                            "change a copy (m.copy()) and emit that");
}

[[noreturn]] void raise_unknown_field(std::string_view type_name, std::string_view field, std::string_view fields) {
  throw py::type_error(std::string(type_name) + " has no field '" + std::string(field) + "' (fields: " + std::string(fields) + ")");
}

void register_type(PyType type) {
  auto& t = types();
  std::lock_guard lock(t.mutex);
  PyObject* cls = type.cls.ptr();
  auto [it, inserted] = t.by_name.emplace(type.name, std::move(type));
  if (inserted) t.by_class[cls] = &it->second;
}

const PyType* find_type(std::string_view name) {
  auto& t = types();
  std::lock_guard lock(t.mutex);
  auto it = t.by_name.find(name);
  return it == t.by_name.end() ? nullptr : &it->second;
}

const PyType* type_of(py::handle v) {
  auto& t = types();
  std::lock_guard lock(t.mutex);
  auto it = t.by_class.find(reinterpret_cast<PyObject*>(Py_TYPE(v.ptr())));
  return it == t.by_class.end() ? nullptr : it->second;
}

SourceStages load_python_file(const std::string& path) {
  SourceStages out;
  out.plugin = "python";
  if (!python_alive()) {
    out.error = path + ": the Python interpreter is not running";
    return out;
  }
  py::gil_scoped_acquire gil;
  try {
    py::module_ contract = py::module_::import("sgflow._contract");
    py::list found = contract.attr("load_file")(path);
    for (auto item : found) {
      auto pair = item.cast<py::tuple>();
      auto spec = pair[0].cast<py::dict>();
      auto c = std::make_shared<const Contract>(build_contract(spec));
      SharedObject cls = share(py::reinterpret_borrow<py::object>(pair[1]));
      out.stages.push_back(StageDescriptor{spec["type"].cast<std::string>(), [c] { return *c; },
                                           [cls, c]() -> std::unique_ptr<Stage> { return std::make_unique<PyStage>(cls, c); }});
    }
  } catch (py::error_already_set& e) {
    py::object load_error = py::module_::import("sgflow._contract").attr("LoadError");
    if (e.matches(load_error)) {
      out.error = py::str(e.value()).cast<std::string>();
    } else {
      out.error = path + ": " + python_error_text(e, "load");
    }
    out.stages.clear();
  } catch (const std::exception& e) {
    out.error = path + ": " + e.what();
    out.stages.clear();
  }
  return out;
}

void bind_runtime(py::module_& m) {
  py::class_<PyContext, std::shared_ptr<PyContext>>(m, "Context", "What process() sees of one firing (valid during the call only).")
      .def("get", [](const PyContext& pc, const std::string& port) -> py::object {
        const Packet* p = pc.live().packet(port);
        if (p == nullptr) {
          if (pc.contract->find_input(port) == nullptr) throw py::key_error("get: no input port '" + port + "'");
          return py::none();
        }
        return packet_to_python(*p);
      }, py::arg("port"), "The message on input `port` in this firing (read-only), or None.")
      .def("has", [](const PyContext& pc, const std::string& port) { return pc.live().has(port); }, py::arg("port"))
      .def("fresh", [](const PyContext& pc, const std::string& port) { return pc.live().fresh(port); }, py::arg("port"),
           "Under sync: latest, whether the message on `port` arrived for this firing.")
      .def("header", [](const PyContext& pc, const std::string& port) -> py::object {
        const Packet* p = pc.live().packet(port);
        if (p == nullptr) return py::none();
        py::dict h;
        h["sequence"] = p->header.sequence;
        h["stamp_ns"] = p->header.stamp_ns;
        h["episode"] = p->header.episode;
        h["origin"] = pc.live().stage_name(p->header.origin);
        return h;
      }, py::arg("port"), "The header of the message on `port`: sequence, stamp_ns, episode, origin (a stage id).")
      .def("emit", &emit, py::arg("port"), py::arg("message"),
           "Emits `message` on output `port` (it is frozen from then on; emitting a received message forwards it without a copy).")
      .def_property_readonly("sequence", [](const PyContext& pc) { return pc.live().sequence(); })
      .def_property_readonly("episode", [](const PyContext& pc) { return pc.live().default_header().episode; })
      .def_property_readonly("stage_id", [](const PyContext& pc) { return pc.live().stage_id(); })
      .def_property_readonly("deterministic", [](const PyContext& pc) { return pc.live().deterministic(); })
      .def("log_info", [](const PyContext& pc, const std::string& text) { pc.live().log_info(text); })
      .def("log_warn", [](const PyContext& pc, const std::string& text) { pc.live().log_warn(text); })
      .def("count", [](const PyContext& pc, const std::string& name, std::int64_t delta) { pc.live().count(name, delta); },
           py::arg("counter"), py::arg("delta") = 1, "Adds to a counter shown in the run's statistics.")
      .def("stop_requested", [](const PyContext& pc) { return pc.live().stop_requested(); })
      .def("fire_again_after", [](const PyContext& pc, double seconds) {
        pc.live().fire_again_after(std::chrono::nanoseconds(static_cast<std::int64_t>(seconds * 1e9)));
      }, py::arg("seconds"), "Sources: do not fire again before `seconds` have passed.");

  py::class_<Params>(m, "Params", "A stage's validated parameters (every declared one, defaults filled in).")
      .def("__getitem__", [](const Params& p, const std::string& name) -> py::object {
        if (!p.has(name)) throw py::key_error("no parameter '" + name + "'");
        return std::visit([](const auto& v) { return py::cast(v); }, p.value(name));
      })
      .def("__contains__", [](const Params& p, const std::string& name) { return p.has(name); })
      .def("keys", [](const Params& p) {
        std::vector<std::string> names;
        for (const auto& [k, v] : p.values()) names.push_back(k);
        return names;
      })
      .def("input_path", [](const Params& p, const std::string& name) { return p.input_path(name); }, py::arg("name"),
           "A file parameter resolved beside the graph file that set it.")
      .def_property_readonly("base_dir", &Params::base_dir);
}

}  // namespace sgflow::python
