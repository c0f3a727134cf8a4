# Functional scene graphs (paper 002): the graph, the kitchen world, the state-aware update and
# graph-then-plan (sgflow_functional_core); plugin sgflow_functional: planner.functional.
add_library(sgflow_functional_core STATIC functional.cpp)
target_include_directories(sgflow_functional_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_functional_core PUBLIC sgflow::msgs PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_functional_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_functional functional_stages.cpp)
target_link_libraries(sgflow_functional PRIVATE sgflow_functional_core)
install(TARGETS sgflow_functional LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_functional SOURCES test_functional.cpp LIBS sgflow_functional_core sgflow::sdk PLUGINS sgflow_functional LABEL functional)

# sgflow eval functional (sgflow-eval-functional): this family's evaluation.
sgflow_family_eval(functional SOURCES eval_functional.cpp LIBS sgflow_functional_core)

if(SGFLOW_BUILD_TESTS)
  # The evaluation end to end on a small run (it prints its table; bad input exits 1 naming the file).
  add_test(NAME functional.eval COMMAND sgflow_eval_functional --kitchens 12)
  set_tests_properties(functional.eval PROPERTIES PASS_REGULAR_EXPRESSION "tasks with functional prerequisites +100.0%")
  set_tests_properties(functional.eval PROPERTIES LABELS "stages;stages-functional;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
