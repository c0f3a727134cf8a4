# Planning (paper 000 Sec. III-C, and the planner backends of papers 001-003):
#  - sgflow_pddl: the PDDL core (parser, grounding by reachability, FF-heuristic search, plan validator);
#  - sgflow_planning: the tabletop instruction grammar and planning over G* (uses the object catalog);
#  - plugin sgflow_planner: planner.symbolic and the sequencer of the closed loop;
#  - sgflow_task_planning: buildings (001), functional scene graphs (002), atomic actions (003);
#  - plugin sgflow_task_planners: their stages;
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

# building.cpp uses the LLM client of llm.cpp and the PDDL core.
add_library(sgflow_task_planning STATIC building.cpp atomic.cpp functional.cpp)
target_include_directories(sgflow_task_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_task_planning PUBLIC sgflow_planning PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_task_planning PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_task_planners task_planner_stages.cpp)
target_link_libraries(sgflow_task_planners PRIVATE sgflow_task_planning)
install(TARGETS sgflow_task_planners LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

add_executable(sgflow_plan_cli plan_cli.cpp)
set_target_properties(sgflow_plan_cli PROPERTIES OUTPUT_NAME sgflow-plan)
target_link_libraries(sgflow_plan_cli PRIVATE sgflow_pddl CLI11::CLI11)
install(TARGETS sgflow_plan_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

sgflow_stage_test(test_planner SOURCES test_planner.cpp LIBS sgflow_planning sgflow_tabletop sgflow::sdk PLUGINS sgflow_planner LABEL planner)
sgflow_stage_test(test_building SOURCES test_building.cpp LIBS sgflow_task_planning sgflow::sdk PLUGINS sgflow_task_planners LABEL planner)
sgflow_stage_test(test_atomic SOURCES test_atomic.cpp LIBS sgflow_task_planning sgflow::sdk PLUGINS sgflow_task_planners LABEL planner)
sgflow_stage_test(test_functional SOURCES test_functional.cpp LIBS sgflow_task_planning sgflow::sdk PLUGINS sgflow_task_planners LABEL planner)
sgflow_stage_test(test_conformance SOURCES test_conformance.cpp LIBS sgflow_task_planning sgflow::sdk PLUGINS sgflow_planner sgflow_task_planners LABEL planner)

if(SGFLOW_BUILD_TESTS)
  # sgflow plan's exit statuses: 0 plan found, 1 unsolvable, 2 bad input (with file:line).
  set(d ${PROJECT_SOURCE_DIR}/examples/domains/tabletop.pddl)
  set(t ${CMAKE_CURRENT_SOURCE_DIR}/testdata)
  add_test(NAME plan.solves COMMAND sgflow_plan_cli -d ${d} -p ${t}/task3_microwave.pddl --check)
  set_tests_properties(plan.solves PROPERTIES PASS_REGULAR_EXPRESSION "^\\(open microwave_1\\)\n\\(pick_and_place_in_door_from_on kiwi_1 table microwave_1\\)\n$")
  add_test(NAME plan.unsolvable_exits_1 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/impossible.pddl 2>&1; test $? -eq 1")
  set_tests_properties(plan.unsolvable_exits_1 PROPERTIES PASS_REGULAR_EXPRESSION "impossible.pddl: unsolvable: goal \\(in microwave_1 bowl_1\\) can never hold")
  add_test(NAME plan.bad_input_exits_2 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/malformed.pddl 2>&1; test $? -eq 2")
  set_tests_properties(plan.bad_input_exits_2 PROPERTIES PASS_REGULAR_EXPRESSION "malformed.pddl:1:1: '\\(' is never closed")
  add_test(NAME plan.missing_file_exits_2 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p /nonexistent/p.pddl 2>&1; test $? -eq 2")
  set_tests_properties(plan.missing_file_exits_2 PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/p.pddl: cannot open file")
  add_test(NAME plan.validate_refuses_a_broken_plan COMMAND sh -c "printf '(pick_and_place_in_door_from_on kiwi_1 table microwave_1)\\n' > ${CMAKE_CURRENT_BINARY_DIR}/broken.plan && $<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/task3_microwave.pddl --validate ${CMAKE_CURRENT_BINARY_DIR}/broken.plan; test $? -eq 1")
  set_tests_properties(plan.validate_refuses_a_broken_plan PROPERTIES PASS_REGULAR_EXPRESSION "invalid: step 1 .*precondition \\(opened microwave_1\\) does not hold")
  set_tests_properties(plan.solves plan.unsolvable_exits_1 plan.bad_input_exits_2 plan.missing_file_exits_2 plan.validate_refuses_a_broken_plan PROPERTIES LABELS "stages;stages-planner")
endif()
