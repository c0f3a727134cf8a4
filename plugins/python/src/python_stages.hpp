// The Python plugin's internals (plugins/python): shared by the extension module sgflow._sgflow and the
// embedding library libsgflow_python.so, which both link libsgflow_pycore.so.
#pragma once

#include "pymsg.hpp"

#include <sgflow/plugin.hpp>

#include <string>

namespace sgflow::python {

/// The loader of `py:FILE` entries: imports FILE and returns a descriptor per stage class.
SGFLOW_EXPORT SourceStages load_python_file(const std::string& path);
/// Binds Context and Params into `m`.
void bind_runtime(py::module_& m);
/// Everything of sgflow._sgflow: the message classes (submodule msg), Context, Params, StageHarness,
/// run(), plugins(); registers the "py" source loader.
SGFLOW_EXPORT void init_module(py::module_& m);

}  // namespace sgflow::python
