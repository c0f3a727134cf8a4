# Functional scene graphs (paper 002). Three separate parts: the world (functional.cpp: graph, kitchen,
# state-aware update, alignment), the solver (language.cpp: instruction -> goal predicates; planner.cpp:
# search over actions derived from the graph, with stages/pddl) in sgflow_functional_core, and the judge
# (judge.cpp, with the task data loader tasks.cpp) in sgflow_functional_judge, which links nothing of the
# other two. Plugin sgflow_functional: planner.functional.
add_library(sgflow_functional_core STATIC functional.cpp language.cpp planner.cpp)
target_include_directories(sgflow_functional_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_functional_core PUBLIC sgflow::msgs PRIVATE sgflow_pddl nlohmann_json::nlohmann_json)
set_target_properties(sgflow_functional_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_library(sgflow_functional_judge STATIC judge.cpp tasks.cpp)
target_include_directories(sgflow_functional_judge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_functional_judge PRIVATE yaml-cpp)
set_target_properties(sgflow_functional_judge PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_functional functional_stages.cpp)
target_link_libraries(sgflow_functional PRIVATE sgflow_functional_core)
install(TARGETS sgflow_functional LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_functional SOURCES test_functional.cpp LIBS sgflow_functional_core sgflow_functional_judge sgflow::sdk PLUGINS sgflow_functional LABEL functional)

# sgflow eval functional (sgflow-eval-functional): this family's evaluation.
sgflow_family_eval(functional SOURCES eval_functional.cpp LIBS sgflow_functional_core sgflow_functional_judge)

if(SGFLOW_BUILD_TESTS)
  # The evaluation end to end on a small run (both splits, the judge named beside each figure).
  add_test(NAME functional.eval COMMAND sgflow_eval_functional --seeds 2)
  set_tests_properties(functional.eval PROPERTIES PASS_REGULAR_EXPRESSION "test +planner: language \\+ search \\+ tests .*judge.cpp"
                       LABELS "stages;stages-functional;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
