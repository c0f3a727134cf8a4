# Buildings (paper 001): the 3D scene graph, Taskography import, the generator, the simulator, the instruction
# grammar, pruning and the symbolic and LLM planners (sgflow_building_core); plugin sgflow_building:
# building.world, planner.building, building.execute.
add_library(sgflow_building_core STATIC world.cpp tasks.cpp planner.cpp language.cpp)
target_include_directories(sgflow_building_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_building_core PUBLIC sgflow::msgs sgflow_llm PRIVATE sgflow_pddl nlohmann_json::nlohmann_json)
set_target_properties(sgflow_building_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# The judge of the instruction set (judge/judge.cpp, with the task-file reader judge/tasks.cpp): links
# nothing of sgflow_building_core (world, simulator, front ends, planners).
add_library(sgflow_building_judge STATIC judge/judge.cpp judge/tasks.cpp)
target_include_directories(sgflow_building_judge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/judge)
target_link_libraries(sgflow_building_judge PRIVATE yaml-cpp)
set_target_properties(sgflow_building_judge PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_building building_stages.cpp)
target_link_libraries(sgflow_building PRIVATE sgflow_building_core)
install(TARGETS sgflow_building LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_building SOURCES test_building.cpp LIBS sgflow_building_core sgflow_building_judge sgflow::sdk sgflow_llm sgflow_llm_testing PLUGINS sgflow_building LABEL building)

# sgflow eval building (sgflow-eval-building): this family's evaluation.
sgflow_family_eval(building SOURCES eval_building.cpp LIBS sgflow_building_core sgflow_building_judge sgflow_pddl sgflow_llm)

if(SGFLOW_BUILD_TESTS)
  # The evaluation end to end on a small run (the instruction set's dev split with the judge named, then the
  # table per source; bad input exits 1 naming the file).
  add_test(NAME building.eval COMMAND sgflow_eval_building --buildings 2 --tasks 4 --taskography-limit 2 --split dev --backends symbolic llm)
  set_tests_properties(building.eval PROPERTIES PASS_REGULAR_EXPRESSION
                       "dev +language, iterative, pruned .*judge/judge.cpp.*symbolic +iterative, pruned +generated +all +100.0%.*judge/judge.cpp.*llm +\\(all four\\) +not run: no --url")
  set_tests_properties(building.eval PROPERTIES LABELS "stages;stages-building;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
