# One folder per stage family; each builds one or more plugins into lib/sgflow/plugins.

# sgflow_stage_test(<name> SOURCES ... LIBS ... PLUGINS ... LABEL <family>): a family's GoogleTest
# executable, run from the source root (tests read examples/ and ../shared/data), labelled
# stages-<family> (ctest -L takes a regular expression: -L stages runs every family, -L detector one),
# built after the plugins its harness tests load.
function(sgflow_stage_test name)
  cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS;PLUGINS" ${ARGN})
  if(NOT SGFLOW_BUILD_TESTS)
    return()
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} sgflow::msgs GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(T_PLUGINS)
    add_dependencies(${name} ${T_PLUGINS})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES LABELS stages-${T_LABEL})
endfunction()

add_subdirectory(evaluation)
add_subdirectory(core)
add_subdirectory(sim)
add_subdirectory(vision)
add_subdirectory(detector)
add_subdirectory(tracker)
add_subdirectory(sgg2d)
add_subdirectory(ergcn)
add_subdirectory(pddl)
add_subdirectory(llm)
add_subdirectory(planner)
add_subdirectory(building)
add_subdirectory(functional)
add_subdirectory(atomic)
add_subdirectory(diff)
add_subdirectory(vtr)
add_subdirectory(tools)
