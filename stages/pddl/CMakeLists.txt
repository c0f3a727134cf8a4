# The shared planning core (papers 000-003): PDDL parser, grounding by reachability, FF-heuristic search,
# plan validator (static library sgflow_pddl), and `sgflow plan`. Depends on no world and no stage.
add_library(sgflow_pddl STATIC pddl.cpp search.cpp)
target_include_directories(sgflow_pddl PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(sgflow_pddl PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_executable(sgflow_plan_cli plan_cli.cpp)
set_target_properties(sgflow_plan_cli PROPERTIES OUTPUT_NAME sgflow-plan)
target_link_libraries(sgflow_plan_cli PRIVATE sgflow_pddl CLI11::CLI11)
install(TARGETS sgflow_plan_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

sgflow_stage_test(test_pddl SOURCES test_pddl.cpp LIBS sgflow_pddl LABEL pddl)

if(SGFLOW_BUILD_TESTS)
  # sgflow plan's exit statuses: 0 plan found, 1 unsolvable or bad input (with file:line), 2 usage.
  set(d ${PROJECT_SOURCE_DIR}/examples/domains/tabletop.pddl)
  set(t ${CMAKE_CURRENT_SOURCE_DIR}/testdata)
  add_test(NAME plan.solves COMMAND sgflow_plan_cli -d ${d} -p ${t}/task3_microwave.pddl --check)
  set_tests_properties(plan.solves PROPERTIES PASS_REGULAR_EXPRESSION "^\\(open microwave_1\\)\n\\(pick_and_place_in_door_from_on kiwi_1 table microwave_1\\)\n$")
  # The same plan with the huge-page heap turned off (plan_cli.cpp's prefer_huge_pages changes time only).
  add_test(NAME plan.solves_small_pages COMMAND sgflow_plan_cli -d ${d} -p ${t}/task3_microwave.pddl --check)
  set_tests_properties(plan.solves_small_pages PROPERTIES ENVIRONMENT SGFLOW_PLAN_SMALL_PAGES=1
    PASS_REGULAR_EXPRESSION "^\\(open microwave_1\\)\n\\(pick_and_place_in_door_from_on kiwi_1 table microwave_1\\)\n$")
  add_test(NAME plan.unsolvable_exits_1 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/impossible.pddl 2>&1; echo exit status $?")
  set_tests_properties(plan.unsolvable_exits_1 PROPERTIES PASS_REGULAR_EXPRESSION "impossible.pddl: unsolvable: goal \\(in microwave_1 bowl_1\\) can never hold.*exit status 1\n$")
  add_test(NAME plan.bad_input_exits_1 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/malformed.pddl 2>&1; echo exit status $?")
  set_tests_properties(plan.bad_input_exits_1 PROPERTIES PASS_REGULAR_EXPRESSION "malformed.pddl:1:1: '\\(' is never closed.*exit status 1\n$")
  add_test(NAME plan.missing_file_exits_1 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p /nonexistent/p.pddl 2>&1; echo exit status $?")
  set_tests_properties(plan.missing_file_exits_1 PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/p.pddl: cannot open file.*exit status 1\n$")
  add_test(NAME plan.validate_refuses_a_broken_plan COMMAND sh -c "printf '(pick_and_place_in_door_from_on kiwi_1 table microwave_1)\\n' > ${CMAKE_CURRENT_BINARY_DIR}/broken.plan && $<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/task3_microwave.pddl --validate ${CMAKE_CURRENT_BINARY_DIR}/broken.plan; echo exit status $?")
  set_tests_properties(plan.validate_refuses_a_broken_plan PROPERTIES PASS_REGULAR_EXPRESSION "invalid: step 1 .*precondition \\(opened microwave_1\\) does not hold.*exit status 1\n$")
  add_test(NAME plan.usage_exits_2 COMMAND sh -c "$<TARGET_FILE:sgflow_plan_cli> -d ${d} -p ${t}/task3_microwave.pddl --no-such-option 2>&1; echo exit status $?")
  set_tests_properties(plan.usage_exits_2 PROPERTIES PASS_REGULAR_EXPRESSION "no-such-option.*exit status 2\n$")
  set_tests_properties(plan.solves plan.solves_small_pages plan.unsolvable_exits_1 plan.usage_exits_2 plan.bad_input_exits_1 plan.missing_file_exits_1 plan.validate_refuses_a_broken_plan PROPERTIES LABELS "stages;stages-pddl")
endif()
