// The extension module sgflow._sgflow (imported by the package sgflow, in a Python process or in the
// interpreter libsgflow_python.so embeds).
#include "python_stages.hpp"

PYBIND11_MODULE(_sgflow, m) { sgflow::python::init_module(m); }
