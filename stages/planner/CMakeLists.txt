# Planning (paper 000 Sec. III-C, and the planner backends of papers 001-003):
#  - sgflow_pddl: the PDDL core (parser, grounding by reachability, FF-heuristic search, plan validator);
#  - sgflow_planning: the tabletop instruction grammar and planning over G* (uses the object catalog);
#  - plugin sgflow_planner: planner.symbolic and the sequencer of the closed loop;
#  - `sgflow plan`.
add_library(sgflow_pddl STATIC pddl.cpp search.cpp)
target_include_directories(sgflow_pddl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(sgflow_pddl PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_library(sgflow_planning STATIC symbolic.cpp llm.cpp)
target_include_directories(sgflow_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_planning PUBLIC sgflow_pddl PRIVATE sgflow_tabletop nlohmann_json::nlohmann_json)
set_target_properties(sgflow_planning PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_planner planner_stages.cpp)
target_link_libraries(sgflow_planner PRIVATE sgflow_planning)
install(TARGETS sgflow_planner LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

add_executable(sgflow_plan_cli plan_cli.cpp)
set_target_properties(sgflow_plan_cli PROPERTIES OUTPUT_NAME sgflow-plan)
target_link_libraries(sgflow_plan_cli PRIVATE sgflow_pddl CLI11::CLI11)
install(TARGETS sgflow_plan_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

sgflow_stage_test(test_planner SOURCES test_planner.cpp LIBS sgflow_planning sgflow_tabletop sgflow::sdk PLUGINS sgflow_planner LABEL planner)
