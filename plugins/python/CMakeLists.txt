# Python stages (README "Writing a stage in Python"), built when Debian's Python 3 development files and
# pybind11 are there (python3-dev, pybind11-dev; .ci/setup installs them):
#   lib/libsgflow_pycore.so                   the bindings: message classes (generated from schemas/idl),
#                                            the Python stage adapter, the harness, run(); no libpython
#   lib/sgflow/python/sgflow/                 the package: its .py files and the extension _sgflow*.so
#   lib/sgflow/python/libsgflow_python.so     Python embedded in an sgflow process (links libpython;
#                                            loaded by the plugin registry for the first `py:` entry)
# The extension does not link libpython: Debian's python3 has the runtime linked in statically, and a
# second copy of it in the process would break both.
set(SGFLOW_PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python 3 that runs sgflow's Python stages (Debian's)")
execute_process(
  COMMAND ${SGFLOW_PYTHON_EXECUTABLE} -c "import sysconfig as s; print(s.get_paths()['include']); print(s.get_config_var('EXT_SUFFIX')); print(s.get_config_var('LIBDIR') + '/' + s.get_config_var('INSTSONAME'))"
  OUTPUT_VARIABLE py_info RESULT_VARIABLE py_rc ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
find_path(SGFLOW_PYBIND11_INCLUDE pybind11/pybind11.h)
if(NOT py_rc EQUAL 0 OR NOT SGFLOW_PYBIND11_INCLUDE)
  message(WARNING "Python stages are not built: ${SGFLOW_PYTHON_EXECUTABLE} or pybind11 is missing (apt-get install python3-dev pybind11-dev python3-numpy)")
  return()
endif()
string(REPLACE "\n" ";" py_info "${py_info}")
list(GET py_info 0 py_include)
list(GET py_info 1 py_ext_suffix)
list(GET py_info 2 py_libpython)
if(NOT EXISTS ${py_include}/Python.h OR NOT EXISTS ${py_libpython})
  message(WARNING "Python stages are not built: no Python.h in ${py_include} or no ${py_libpython} (apt-get install python3-dev)")
  return()
endif()
set(SGFLOW_PYTHON_BUILT ON PARENT_SCOPE)
set(SGFLOW_PYTHON_DIR ${PROJECT_BINARY_DIR}/lib/sgflow/python)
set(SGFLOW_PYTHON_DIR ${SGFLOW_PYTHON_DIR} PARENT_SCOPE)

set(py_idl "")
foreach(name core geometry perception scene_graph planning navigation)
  list(APPEND py_idl ${PROJECT_SOURCE_DIR}/schemas/idl/${name}.idl)
endforeach()
set(py_messages_cpp ${PROJECT_BINARY_DIR}/generated/python/py_messages.cpp)
add_custom_command(OUTPUT ${py_messages_cpp}
  COMMAND ${SGFLOW_PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/schemas/sgflow_idlc.py --python ${py_messages_cpp} ${py_idl}
  DEPENDS ${py_idl} ${PROJECT_SOURCE_DIR}/schemas/sgflow_idlc.py
  COMMENT "Python bindings of the message types from schemas/idl" VERBATIM)

add_library(sgflow_pycore SHARED src/python_stages.cpp src/module.cpp ${py_messages_cpp})
target_include_directories(sgflow_pycore PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(sgflow_pycore SYSTEM PRIVATE ${py_include} ${SGFLOW_PYBIND11_INCLUDE})
target_link_libraries(sgflow_pycore PRIVATE sgflow_sdk sgflow_msgs)
# pybind11's own types are hidden; so are ours, but for the two entry points (SGFLOW_EXPORT).
set_target_properties(sgflow_pycore PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
# Generated bindings are long and mechanical: no -Wshadow games, and not optimised for size of code.
set_source_files_properties(${py_messages_cpp} PROPERTIES COMPILE_OPTIONS "-Wno-shadow=local")

add_library(sgflow_pyext MODULE src/extension.cpp)
target_include_directories(sgflow_pyext PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_include_directories(sgflow_pyext SYSTEM PRIVATE ${py_include} ${SGFLOW_PYBIND11_INCLUDE})
target_link_libraries(sgflow_pyext PRIVATE sgflow_pycore sgflow_sdk)
set_target_properties(sgflow_pyext PROPERTIES PREFIX "" OUTPUT_NAME _sgflow SUFFIX ${py_ext_suffix}
  CXX_VISIBILITY_PRESET hidden LIBRARY_OUTPUT_DIRECTORY ${SGFLOW_PYTHON_DIR}/sgflow)

add_library(sgflow_python_embed SHARED src/embed.cpp)
target_include_directories(sgflow_python_embed SYSTEM PRIVATE ${py_include})
target_link_libraries(sgflow_python_embed PRIVATE sgflow_sdk sgflow_pycore ${py_libpython})
target_compile_definitions(sgflow_python_embed PRIVATE SGFLOW_PYTHON_EXECUTABLE="${SGFLOW_PYTHON_EXECUTABLE}")
set_target_properties(sgflow_python_embed PROPERTIES OUTPUT_NAME sgflow_python LIBRARY_OUTPUT_DIRECTORY ${SGFLOW_PYTHON_DIR}
  CXX_VISIBILITY_PRESET hidden)

# The package's Python files, beside the extension.
set(py_files __init__.py _contract.py testing.py)
set(py_outputs "")
foreach(f ${py_files})
  add_custom_command(OUTPUT ${SGFLOW_PYTHON_DIR}/sgflow/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/sgflow/${f} ${SGFLOW_PYTHON_DIR}/sgflow/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sgflow/${f} VERBATIM)
  list(APPEND py_outputs ${SGFLOW_PYTHON_DIR}/sgflow/${f})
endforeach()
add_custom_target(sgflow_python_package ALL DEPENDS ${py_outputs})
add_custom_target(sgflow_python ALL DEPENDS sgflow_pyext sgflow_python_embed sgflow_python_package)

# Installed as in the build tree: <libdir>/libsgflow_pycore.so, <libdir>/sgflow/python/{libsgflow_python.so,sgflow/}.
# A Python process imports the package with PYTHONPATH=<libdir>/sgflow/python.
set(py_install_dir ${CMAKE_INSTALL_LIBDIR}/sgflow/python)
set_target_properties(sgflow_pycore PROPERTIES INSTALL_RPATH "$ORIGIN")
set_target_properties(sgflow_python_embed PROPERTIES INSTALL_RPATH "$ORIGIN/../..")
set_target_properties(sgflow_pyext PROPERTIES INSTALL_RPATH "$ORIGIN/../../..")
install(TARGETS sgflow_pycore LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS sgflow_python_embed LIBRARY DESTINATION ${py_install_dir})
install(TARGETS sgflow_pyext LIBRARY DESTINATION ${py_install_dir}/sgflow)
list(TRANSFORM py_files PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/sgflow/)
install(FILES ${py_files} DESTINATION ${py_install_dir}/sgflow)
