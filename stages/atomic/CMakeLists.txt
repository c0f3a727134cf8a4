# Atomic actions (paper 003): the semantic network, the tabletop simulator of the eight operations, the
# decomposition planner and the dataset generator (sgflow_atomic_core); plugin sgflow_atomic: planner.atomic.
add_library(sgflow_atomic_core STATIC atomic.cpp)
target_include_directories(sgflow_atomic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_atomic_core PUBLIC sgflow::msgs PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_atomic_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_atomic atomic_stages.cpp)
target_link_libraries(sgflow_atomic PRIVATE sgflow_atomic_core)
install(TARGETS sgflow_atomic LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_atomic SOURCES test_atomic.cpp LIBS sgflow_atomic_core sgflow::sdk PLUGINS sgflow_atomic LABEL atomic)

# sgflow eval atomic (sgflow-eval-atomic): this family's evaluation.
sgflow_family_eval(atomic SOURCES eval_atomic.cpp LIBS sgflow_atomic_core)

if(SGFLOW_BUILD_TESTS)
  # The evaluation end to end on a small run (it prints its table; bad input exits 1 naming the file).
  add_test(NAME atomic.eval COMMAND sgflow_eval_atomic --samples 20)
  set_tests_properties(atomic.eval PROPERTIES PASS_REGULAR_EXPRESSION "Overall T#1-6 \\(Table III\\) +240 +100.0%")
  set_tests_properties(atomic.eval PROPERTIES LABELS "stages;stages-atomic;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
