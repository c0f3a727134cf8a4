# Engine tests: loader/validation, scheduler (across 1..8 workers), plugins, CLI; plus every graph in
# graphs/ validated and run, and the out-of-tree template plugin built against this build tree.

set(SGFLOW_TEST_PLUGIN_DIR ${PROJECT_BINARY_DIR}/test-plugins)
function(sgflow_test_plugin name dir)
  add_library(${name} SHARED ${ARGN})
  target_link_libraries(${name} PRIVATE sgflow::sdk sgflow::msgs)
  set_target_properties(${name} PROPERTIES CXX_VISIBILITY_PRESET hidden PREFIX "lib"
    LIBRARY_OUTPUT_DIRECTORY ${SGFLOW_TEST_PLUGIN_DIR}/${dir})
endfunction()
sgflow_test_plugin(sgflow_test_bad_abi bad plugins/bad_abi.cpp)
sgflow_test_plugin(sgflow_test_not_a_plugin bad plugins/not_a_plugin.cpp)
sgflow_test_plugin(sgflow_test_alt alt plugins/alt_stages.cpp)

add_executable(test_engine
  engine/test_graph_loader.cpp
  engine/test_scheduler.cpp
  engine/test_plugins.cpp
  engine/test_params.cpp
  engine/test_cli.cpp
  engine/test_record.cpp
  engine/test_record_queue.cpp
  engine/test_replay.cpp)
# The recording and replay tests read files with the engine's own (private) MCAP reader.
set_source_files_properties(engine/test_record.cpp engine/test_record_queue.cpp engine/test_replay.cpp PROPERTIES INCLUDE_DIRECTORIES ${PROJECT_SOURCE_DIR}/engine/src)
target_link_libraries(test_engine PRIVATE sgflow::sdk sgflow::msgs GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(test_engine PRIVATE
  SGFLOW_TEST_PLUGIN_DIR="${SGFLOW_TEST_PLUGIN_DIR}"
  SGFLOW_BINARY="$<TARGET_FILE:sgflow_cli>"
  SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_engine sgflow_core sgflow_cli sgflow_test_bad_abi sgflow_test_not_a_plugin sgflow_test_alt)
gtest_discover_tests(test_engine DISCOVERY_TIMEOUT 30 PROPERTIES LABELS engine TIMEOUT 120)

# Python stages in a C++ process: the embedded interpreter across repeated loads and runs (under ASan
# too: label engine). Needs Debian's python3-numpy at run time.
if(SGFLOW_PYTHON_BUILT)
  add_executable(test_python_embed engine/test_python_embed.cpp)
  target_link_libraries(test_python_embed PRIVATE sgflow::sdk sgflow::msgs GTest::gtest_main)
  add_dependencies(test_python_embed sgflow_core sgflow_python)
  # Under ASan, the tests that import numpy run without leak detection: numpy's import leaves about
  # 5.7 KB in 76 objects that the never-finalised interpreter still holds at exit from memory
  # LeakSanitizer does not see (numpy.random's Cython modules, and pure-Python parts of numpy whose
  # allocations carry only interpreter frames, so no suppression could single them out). The same
  # graph without numpy, run three times, runs with leak detection and no suppression.
  set(numpy_env "")
  if(SGFLOW_SANITIZE MATCHES "address")
    set(numpy_env ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
  endif()
  gtest_discover_tests(test_python_embed TEST_FILTER "*Numpy*" DISCOVERY_TIMEOUT 30 PROPERTIES LABELS engine TIMEOUT 300 ${numpy_env})
  gtest_discover_tests(test_python_embed TEST_FILTER "-*Numpy*" DISCOVERY_TIMEOUT 30 PROPERTIES LABELS engine TIMEOUT 300)
endif()

# The exit-code scheme across sgflow and every sgflow-NAME tool (built first), and the README's table.
add_executable(test_exit_codes engine/test_exit_codes.cpp)
target_link_libraries(test_exit_codes PRIVATE sgflow::sdk GTest::gtest_main)
target_compile_definitions(test_exit_codes PRIVATE SGFLOW_BINARY="$<TARGET_FILE:sgflow_cli>" SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_exit_codes sgflow_cli sgflow_core)
foreach(tool sgflow_eval_cli sgflow_sim_cli sgflow_train_cli sgflow_dataset_cli sgflow_plan_cli sgflow_track_cli)
  if(TARGET ${tool})
    add_dependencies(test_exit_codes ${tool})
  endif()
endforeach()
gtest_discover_tests(test_exit_codes DISCOVERY_TIMEOUT 30 PROPERTIES LABELS cli TIMEOUT 300)

# Every shipped graph validates and runs (outputs go to a scratch directory).
file(GLOB SGFLOW_GRAPHS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/graphs/*.yaml)
set(SGFLOW_GRAPH_RUN_DIR ${PROJECT_BINARY_DIR}/graph-runs)
file(MAKE_DIRECTORY ${SGFLOW_GRAPH_RUN_DIR})
foreach(graph ${SGFLOW_GRAPHS})
  get_filename_component(name ${graph} NAME_WE)
  file(READ ${graph} text)
  if(text MATCHES "py:" AND NOT SGFLOW_PYTHON_BUILT)
    continue()  # a graph with Python stages, in a build without the Python plugin
  endif()
  add_test(NAME graph.validate.${name} COMMAND sgflow_cli validate ${graph})
  add_test(NAME graph.run.${name} COMMAND sgflow_cli run ${graph} --quiet WORKING_DIRECTORY ${SGFLOW_GRAPH_RUN_DIR})
  set_tests_properties(graph.validate.${name} graph.run.${name} PROPERTIES LABELS graphs TIMEOUT 300)
  if(text MATCHES "partition:")
    # A split graph also runs as one process per partition, over DDS (shared memory only).
    add_test(NAME graph.run_split.${name} COMMAND sgflow_cli run ${graph} --all-partitions --quiet WORKING_DIRECTORY ${SGFLOW_GRAPH_RUN_DIR})
    set_tests_properties(graph.run_split.${name} PROPERTIES LABELS "graphs;dds" TIMEOUT 300 RUN_SERIAL TRUE)
  endif()
endforeach()

# Python stages (plugins/python, README "Writing a stage in Python"): pytest through the engine, the
# Python package of the build tree on PYTHONPATH. Not under the sanitizers: Debian's python3 does not load
# an instrumented extension.
if(SGFLOW_PYTHON_BUILT AND NOT SGFLOW_SANITIZE)
  foreach(suite tests/python examples/python)
    string(REPLACE "/" "_" suite_name ${suite})
    add_test(NAME python.${suite_name} COMMAND ${SGFLOW_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/${suite})
    set_tests_properties(python.${suite_name} PROPERTIES LABELS python TIMEOUT 300
      ENVIRONMENT "PYTHONPATH=${SGFLOW_PYTHON_DIR};SGFLOW_BIN=$<TARGET_FILE:sgflow_cli>;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()

# Two hosts over a veth pair between two network namespaces (tests/netns/two_hosts.sh, README
# "Reliability"): the split graph over UDP, byte-identical to one process, then over a lossy link. Skipped
# (exit 77) where namespaces cannot be created; label netns (ctest -L netns, or -LE netns to leave it out).
# The impaired link is netem where the kernel has it, else the user-space emulator between two TUN devices
# (tests/netns/link_emulator.cpp: loss, delay with jitter, reordering).
add_executable(sgflow_link_emulator netns/link_emulator.cpp)
add_test(NAME netns.two_hosts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/two_hosts.sh $<TARGET_FILE:sgflow_cli> $<TARGET_FILE:sgflow_link_emulator>)
set_tests_properties(netns.two_hosts PROPERTIES LABELS "netns;dds" TIMEOUT 600 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
# A 10 s outage of that link mid-run (tests/netns/link_outage.sh): tolerated with on_peer_lost: wait, and
# reported by edge when it outlasts peer_timeout_s or with on_peer_lost: stop. About 40 s.
add_test(NAME netns.link_outage COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/link_outage.sh $<TARGET_FILE:sgflow_cli>)
set_tests_properties(netns.link_outage PROPERTIES LABELS "netns;dds" TIMEOUT 120 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
# The tolerated outage again with the robot's Fast DDS holding each writer's matched-status update 300 ms
# after a reader's removal (tests/netns/hold_matched_status.cpp, LD_PRELOAD): the window in which a writer
# that trusted wait_for_acknowledgments dropped messages its reader never had (issue 23). About 20 s.
add_library(sgflow_hold_matched_status MODULE netns/hold_matched_status.cpp)
target_link_libraries(sgflow_hold_matched_status PRIVATE ${CMAKE_DL_LIBS})
add_test(NAME netns.link_outage_held_status
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/link_outage.sh $<TARGET_FILE:sgflow_cli> --hold-matched-status $<TARGET_FILE:sgflow_hold_matched_status>)
set_tests_properties(netns.link_outage_held_status PROPERTIES LABELS "netns;dds" TIMEOUT 120 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)

# The golden recording of the main job (tests/data/tabletop_replan_gstar.mcap) replayed into diff and the
# planner: identical byte for byte, and a changed planner must fail the check.
add_test(NAME replay.golden_tabletop COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/replay_golden_test.sh $<TARGET_FILE:sgflow_cli> ${PROJECT_SOURCE_DIR}
         WORKING_DIRECTORY ${SGFLOW_GRAPH_RUN_DIR})
set_tests_properties(replay.golden_tabletop PROPERTIES LABELS "graphs;replay" TIMEOUT 300)

# The Foxglove view of a recording: foxglove::CompressedImage channels beside the image edges.
add_test(NAME record.foxglove_view COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/record_viewer_test.sh $<TARGET_FILE:sgflow_cli> ${PROJECT_SOURCE_DIR}
         WORKING_DIRECTORY ${SGFLOW_GRAPH_RUN_DIR})
set_tests_properties(record.foxglove_view PROPERTIES LABELS "graphs;replay" TIMEOUT 300)

# Recordings read by the reference TypeScript MCAP reader and Foxglove's OMG IDL/CDR decoder, and a file
# written by @mcap/core read back by sgflow (tests/oracle/mcap/README.md). Skipped (77) without Node.js
# or its npm packages, which .ci/setup installs.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME oracle.mcap COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/oracle/mcap/mcap_oracle_test.py
         $<TARGET_FILE:sgflow_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/oracle_mcap)
set_tests_properties(oracle.mcap PROPERTIES LABELS "oracle;replay" TIMEOUT 300 SKIP_RETURN_CODE 77)

# The template plugin project, configured and built out of tree against this build tree's package,
# then its own harness test, then a graph that swaps a core stage for the template's stage.
# The in-process engine benchmarks run (their graphs load and complete); the figures are not checked. Label
# `bench`, not `engine`: the sanitizer builds leave it out (90 s under ASan, measuring nothing).
add_test(NAME engine.bench_runs COMMAND sgflow_cli bench --benchmark_filter=BM_Sgflow_)
set_tests_properties(engine.bench_runs PROPERTIES LABELS bench TIMEOUT 300 RUN_SERIAL TRUE
                     PASS_REGULAR_EXPRESSION "BM_Sgflow_HopLatency/stages:10/bytes:4194304[^\n]*hop_p50_us=.*BM_Sgflow_LoadValidate200")

# The DDS ping-pongs take their warm-up from --sgflow_dds_warmup (both sides), and refuse a bad one.
add_test(NAME engine.bench_dds_warmup COMMAND sgflow_cli bench "--benchmark_filter=BM_(Sgflow|Raw)Dds_PingPong/bytes:64/" --sgflow_dds_warmup=5)
set_tests_properties(engine.bench_dds_warmup PROPERTIES LABELS bench TIMEOUT 120 RUN_SERIAL TRUE
                     PASS_REGULAR_EXPRESSION "BM_SgflowDds_PingPong/bytes:64/[^\n]*rtt_p99_us=.*BM_RawDds_PingPong/bytes:64/[^\n]*rtt_p99_us="
                     FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
add_test(NAME engine.bench_dds_warmup_refused COMMAND sgflow_cli bench --sgflow_dds_warmup=0)
set_tests_properties(engine.bench_dds_warmup_refused PROPERTIES LABELS bench WILL_FAIL TRUE)
add_test(NAME engine.bench_dds_warmup_message COMMAND sgflow_cli bench --sgflow_dds_warmup=abc)
set_tests_properties(engine.bench_dds_warmup_message PROPERTIES LABELS bench
                     PASS_REGULAR_EXPRESSION "--sgflow_dds_warmup wants a number from 1 to 10000, not 'abc'")
# --sgflow_dds_workers runs each sgflow partition with that many workers (the interleaved ping-pong says so).
add_test(NAME engine.bench_dds_workers COMMAND sgflow_cli bench "--benchmark_filter=BM_DdsInterleaved_PingPong/bytes:64/" --sgflow_dds_rounds=1
                                                 --sgflow_dds_warmup=5 --sgflow_dds_workers=2)
set_tests_properties(engine.bench_dds_workers PROPERTIES LABELS bench TIMEOUT 120 RUN_SERIAL TRUE
                     PASS_REGULAR_EXPRESSION "64 B, 2 sgflow worker\\(s\\)\\] over 1 rounds.*workers=2"
                     FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
add_test(NAME engine.bench_dds_workers_refused COMMAND sgflow_cli bench --sgflow_dds_workers=17)
set_tests_properties(engine.bench_dds_workers_refused PROPERTIES LABELS bench
                     PASS_REGULAR_EXPRESSION "--sgflow_dds_workers wants a number from 1 to 16, not '17'")

if(SGFLOW_PYTHON_BUILT AND NOT SGFLOW_SANITIZE)
  add_test(NAME python.bench_runs COMMAND sgflow_cli bench --benchmark_filter=BM_Python_)
  set_tests_properties(python.bench_runs PROPERTIES LABELS bench TIMEOUT 300 RUN_SERIAL TRUE
                       PASS_REGULAR_EXPRESSION "relay:2/bytes:4194304[^\n]*hop_p50_us=[^\n]*bench.py_numpy.*ImageThroughput/relay:1[^\n]*bench.py_image"
                       FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
endif()

add_test(NAME plugin_template.build_and_run
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR}/plugins/template
    -DBUILD_DIR=${PROJECT_BINARY_DIR}/plugin-template-build
    -DSGFLOW_DIR=${PROJECT_BINARY_DIR}/sdk
    -DSGFLOW_BINARY=$<TARGET_FILE:sgflow_cli>
    -DGENERATOR=${CMAKE_GENERATOR}
    -DSANITIZE=${SGFLOW_SANITIZE}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/plugin_template_test.cmake)
set_tests_properties(plugin_template.build_and_run PROPERTIES LABELS "engine;plugins" TIMEOUT 600)

# Graph files against the editor schema (skipped where python3-jsonschema is missing).
add_test(NAME schema.graphs COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_graph_schema.py)
set_tests_properties(schema.graphs PROPERTIES LABELS graphs SKIP_RETURN_CODE 77)

# Split pipelines over Fast DDS (shared memory and loopback only).
add_executable(test_dds dds/test_dds.cpp)
set_source_files_properties(dds/test_dds.cpp PROPERTIES INCLUDE_DIRECTORIES ${PROJECT_SOURCE_DIR}/engine/src)  # decode_dds_sample
target_link_libraries(test_dds PRIVATE sgflow::sdk sgflow::msgs GTest::gtest_main fastrtps fastcdr)
target_compile_definitions(test_dds PRIVATE SGFLOW_BINARY="$<TARGET_FILE:sgflow_cli>" SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_dds sgflow_core sgflow_cli)
gtest_discover_tests(test_dds DISCOVERY_TIMEOUT 30 PROPERTIES LABELS dds TIMEOUT 120 RUN_SERIAL TRUE)

if(TARGET sgflow_fastddsgen_ref)
  add_executable(test_schemas schemas/test_wire_format.cpp)
  target_link_libraries(test_schemas PRIVATE sgflow::msgs sgflow_fastddsgen_ref GTest::gtest_main)
  gtest_discover_tests(test_schemas DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "engine;schemas")
endif()

# Every planner backend of every family through the stage harness (conformance across families, so it
# lives here rather than in one family's folder).
add_executable(test_planner_conformance planners/test_conformance.cpp)
target_link_libraries(test_planner_conformance PRIVATE sgflow_building_core sgflow_functional_core sgflow_atomic_core sgflow_llm sgflow_llm_testing sgflow::sdk sgflow::msgs GTest::gtest_main)
target_compile_definitions(test_planner_conformance PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_planner_conformance sgflow_planner sgflow_building sgflow_functional sgflow_atomic)
gtest_discover_tests(test_planner_conformance DISCOVERY_TIMEOUT 30 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES LABELS "stages;stages-conformance")

# The installed SDK: `cmake --install --strip` into a scratch prefix, ldd of every installed program,
# library and plugin, then the template copied from <prefix>/share/sgflow built against the installed
# package, its test, and its graph through the installed sgflow (tests/install_check.sh; .ci/run runs
# the same script as its own step).
add_test(NAME install.strip_template COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_check.sh ${PROJECT_BINARY_DIR} ${PROJECT_BINARY_DIR}/install-check)
set_tests_properties(install.strip_template PROPERTIES LABELS install TIMEOUT 900 RUN_SERIAL TRUE)

# Bounded soaks: graphs run again and again in one process; memory, open files and message counts flat.
add_executable(test_soak soak/test_soak.cpp)
target_link_libraries(test_soak PRIVATE sgflow::sdk GTest::gtest_main)
target_compile_definitions(test_soak PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_soak sgflow_core)
gtest_discover_tests(test_soak DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "soak" TIMEOUT 600 RUN_SERIAL TRUE)
