# libFuzzer harnesses (-DSGFLOW_FUZZ=ON, clang): one executable per parser of outside input, run by
# tests/fuzz/run_fuzz.sh over its seed corpus (corpus/<harness>/) and then for a bounded time. Only these
# targets (and the libraries they link) are built in the fuzz build.
set(SGFLOW_FUZZ_HARNESSES "")
function(sgflow_fuzz_harness name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(SGFLOW_FUZZ_HARNESSES ${SGFLOW_FUZZ_HARNESSES} ${name} PARENT_SCOPE)
endfunction()

sgflow_fuzz_harness(fuzz_graph_loader SOURCES fuzz_graph_loader.cpp LIBS sgflow::sdk)
sgflow_fuzz_harness(fuzz_set_overrides SOURCES fuzz_set_overrides.cpp LIBS sgflow::sdk)
foreach(h fuzz_graph_loader fuzz_set_overrides)
  target_compile_definitions(${h} PRIVATE SGFLOW_FUZZ_CORE_PLUGIN="$<TARGET_FILE:sgflow_core>")
  add_dependencies(${h} sgflow_core)
endforeach()
sgflow_fuzz_harness(fuzz_pddl SOURCES fuzz_pddl.cpp LIBS sgflow_pddl)
# The engine's private headers (engine/src) and the generated name -> TypeInfo table of every schema type
# (written by the custom command of sgflow_sdk, which both link).
set(SGFLOW_MSG_TYPES_CPP ${PROJECT_BINARY_DIR}/generated/engine/msg_types.cpp)
set_source_files_properties(${SGFLOW_MSG_TYPES_CPP} PROPERTIES GENERATED TRUE)
sgflow_fuzz_harness(fuzz_dds_sample SOURCES fuzz_dds_sample.cpp ${SGFLOW_MSG_TYPES_CPP} LIBS sgflow::sdk sgflow::msgs)
sgflow_fuzz_harness(fuzz_mcap SOURCES fuzz_mcap.cpp ${SGFLOW_MSG_TYPES_CPP} LIBS sgflow::sdk sgflow::msgs)
foreach(h fuzz_dds_sample fuzz_mcap)
  target_include_directories(${h} PRIVATE ${PROJECT_SOURCE_DIR}/engine/src)
endforeach()
sgflow_fuzz_harness(fuzz_scene_json SOURCES fuzz_scene_json.cpp
  LIBS sgflow_building_core sgflow_functional_core sgflow_atomic_core)
sgflow_fuzz_harness(fuzz_taskography SOURCES fuzz_taskography.cpp LIBS sgflow_building_core)
# The model files a stage reads: the detector's palette, the E-RGCN model and the 2DSGG random trees.
sgflow_fuzz_harness(fuzz_palette SOURCES fuzz_palette.cpp LIBS sgflow_detectors)
sgflow_fuzz_harness(fuzz_ergcn_model SOURCES fuzz_ergcn_model.cpp LIBS sgflow_ergcn_core)
sgflow_fuzz_harness(fuzz_sgg2d_model SOURCES fuzz_sgg2d_model.cpp LIBS sgflow_relations)

add_custom_target(sgflow_fuzz DEPENDS ${SGFLOW_FUZZ_HARNESSES})
