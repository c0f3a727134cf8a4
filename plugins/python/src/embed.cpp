// libsgflow_python.so: Python inside an sgflow process. The plugin registry loads it the first time a
// graph names a `py:` entry (plugin_registry.cpp) and calls sgflow_python_install, which starts Debian's
// Python 3 and imports the package sgflow from beside this library; importing it registers the loader of
// `py:` entries. Python installs no signal handlers: SIGINT stays the engine's (the first stops the
// sources, the second abandons queued messages). The interpreter is never finalised: messages and stage
// classes it made may be referenced until the process exits.
#include <sgflow/plugin.hpp>

#include <Python.h>

#include <mutex>
#include <string>

namespace {

std::string g_error;

std::string fetch_python_error() {
  PyObject *type = nullptr, *value = nullptr, *trace = nullptr;
  PyErr_Fetch(&type, &value, &trace);
  PyErr_NormalizeException(&type, &value, &trace);
  std::string text = "importing the Python package sgflow failed";
  if (value != nullptr) {
    if (PyObject* s = PyObject_Str(value)) {
      if (const char* c = PyUnicode_AsUTF8(s)) text += std::string(": ") + c;
      Py_DECREF(s);
    }
  }
  Py_XDECREF(type);
  Py_XDECREF(value);
  Py_XDECREF(trace);
  PyErr_Clear();
  return text;
}

// With the GIL held: puts `package_dir` first on sys.path and imports sgflow.
void import_package(const char* package_dir) {
  PyObject* sys_path = PySys_GetObject("path");  // borrowed
  PyObject* dir = PyUnicode_FromString(package_dir);
  if (sys_path == nullptr || dir == nullptr || PyList_Insert(sys_path, 0, dir) != 0) {
    Py_XDECREF(dir);
    g_error = fetch_python_error();
    return;
  }
  Py_DECREF(dir);
  PyObject* module = PyImport_ImportModule("sgflow");
  if (module == nullptr) {
    g_error = fetch_python_error();
    return;
  }
  Py_DECREF(module);
}

}  // namespace

extern "C" SGFLOW_EXPORT const char* sgflow_python_install(const char* package_dir) {
  static std::once_flag once;
  std::call_once(once, [&] {
    if (Py_IsInitialized() != 0) {
      PyGILState_STATE state = PyGILState_Ensure();
      import_package(package_dir);
      PyGILState_Release(state);
      return;
    }
#if defined(__SANITIZE_ADDRESS__)
    // Under AddressSanitizer, Python allocates with malloc: its small-object allocator keeps objects in
    // mmap'ed arenas LeakSanitizer does not scan, which makes every object reachable only from Python
    // look leaked (README "Reliability").
    PyPreConfig pre;
    PyPreConfig_InitPythonConfig(&pre);
    pre.allocator = PYMEM_ALLOCATOR_MALLOC;
    if (PyStatus pre_status = Py_PreInitialize(&pre); PyStatus_Exception(pre_status) != 0) {
      g_error = std::string("Python did not start: ") + (pre_status.err_msg ? pre_status.err_msg : "unknown error");
      return;
    }
#endif
    PyConfig config;
    PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0;
    config.parse_argv = 0;
    // The interpreter the build found (Debian's /usr/bin/python3): its prefix, standard library and
    // dist-packages (numpy, cv2), whatever python3 comes first on PATH; also sys.executable.
    PyStatus status = PyConfig_SetBytesString(&config, &config.program_name, SGFLOW_PYTHON_EXECUTABLE);
    if (PyStatus_Exception(status) == 0) status = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(status) != 0) {
      g_error = std::string("Python did not start: ") + (status.err_msg ? status.err_msg : "unknown error");
      return;
    }
    import_package(package_dir);
    PyEval_SaveThread();  // the workers take the GIL for each call into Python
  });
  return g_error.c_str();
}
