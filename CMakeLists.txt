cmake_minimum_required(VERSION 3.20)
project(sgflow VERSION 0.1.0 DESCRIPTION "Typed-DAG dataflow engine for robot scene-graph pipelines" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SGFLOW_WERROR "Treat warnings as errors" OFF)
option(SGFLOW_BUILD_TESTS "Build the tests" ON)
set(SGFLOW_SANITIZE "" CACHE STRING "Sanitizers for the whole build: '', 'address,undefined' or 'thread'")
# libFuzzer harnesses of the parsers of outside input (tests/fuzz, README "Reliability"): clang only; the
# whole build is instrumented for coverage and ASan+UBSan, and only the harnesses' targets need building.
option(SGFLOW_FUZZ "Build the libFuzzer harnesses (clang)" OFF)

include(GNUInstallDirs)
# The build tree mirrors the install layout: bin/sgflow, lib/libsgflow.so, lib/sgflow/plugins/*.so,
# so the engine finds its plugins relative to itself in both.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(SGFLOW_PLUGIN_OUTPUT_DIR ${PROJECT_BINARY_DIR}/lib/sgflow/plugins)
set(SGFLOW_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/sgflow/plugins)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")  # bin/ -> <libdir>
# Plugins are installed in <libdir>/sgflow/plugins: <libdir> is two levels up (sgflow_add_plugin).
set(SGFLOW_PLUGIN_INSTALL_RPATH "$ORIGIN/../..")

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow=local -Wnon-virtual-dtor)
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  add_compile_options(-Wno-unknown-warning-option)  # -Wshadow=local is GCC's spelling
endif()
if(SGFLOW_WERROR)
  add_compile_options(-Werror)
endif()
if(SGFLOW_SANITIZE)
  add_compile_options(-fsanitize=${SGFLOW_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  # GCC's instrumentation defeats its own flow analysis: under -fsanitize=thread it reports
  # -Wmaybe-uninitialized inside std::optional<std::variant<...>> moves (the parameter values) that the
  # normal build, which keeps the warning as an error, proves initialised. The sanitizers check the
  # real thing at run time.
  add_compile_options(-Wno-maybe-uninitialized)
  add_link_options(-fsanitize=${SGFLOW_SANITIZE})
endif()

if(SGFLOW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SGFLOW_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(benchmark REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
# Recordings (MCAP chunks): Debian's libzstd-dev ships a CMake config.
find_package(zstd 1.4 REQUIRED)
# ... and lz4 (the LZ4 frame format): Debian's liblz4-dev ships a pkg-config file, no CMake config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4>=1.9)
pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal>=2.30)  # Intel ISA-L: the CRC-32 of MCAP's chunks
# The stage families' own dependencies (never included by the public engine headers).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(embree 3.13 REQUIRED)
find_package(ompl 1.5 REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs dnn ml features2d)
# SuiteSparse ships no CMake config on Debian 12: CHOLMOD as an imported target.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
add_library(SuiteSparse::CHOLMOD INTERFACE IMPORTED)
target_include_directories(SuiteSparse::CHOLMOD SYSTEM INTERFACE ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(SuiteSparse::CHOLMOD INTERFACE ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})

include(plugins/cmake/SgflowPlugin.cmake)

if(SGFLOW_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(engine)
add_subdirectory(schemas)
add_subdirectory(stages)
option(SGFLOW_PYTHON "Python stages (needs python3-dev and pybind11-dev)" ON)
if(SGFLOW_PYTHON)
  add_subdirectory(plugins/python)
endif()
add_subdirectory(plugins/foxglove)
if(SGFLOW_BUILD_TESTS)
  add_subdirectory(tests)
endif()

add_subdirectory(plugins)
if(SGFLOW_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
