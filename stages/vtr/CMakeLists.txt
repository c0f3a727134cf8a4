# Teach and repeat in the farm (paper 004):
#  - sgflow_vtr_core (on the farm world of stages/sim/farm): ORB features and planar alignment, the CHOLMOD pose graph, teach and
#    the hierarchical scene graph, grounding, repeat, the plot;
#  - plugin sgflow_vtr: vtr.teach, vtr.ground, vtr.repeat, vtr.instructions.
add_library(sgflow_vtr_core STATIC features.cpp posegraph.cpp teach.cpp ground.cpp repeat.cpp plot.cpp convert.cpp instruction_set.cpp)
target_include_directories(sgflow_vtr_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_vtr_core PUBLIC sgflow_farm sgflow_world sgflow::msgs sgflow_llm PRIVATE yaml-cpp SuiteSparse::CHOLMOD ${OpenCV_LIBS})
set_target_properties(sgflow_vtr_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_vtr vtr_stages.cpp)
target_link_libraries(sgflow_vtr PRIVATE sgflow_vtr_core)
install(TARGETS sgflow_vtr LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_vtr SOURCES test_vtr.cpp LIBS sgflow_vtr_core sgflow_llm_testing sgflow::sdk ${OpenCV_LIBS} PLUGINS sgflow_vtr LABEL vtr)

# sgflow eval vtr-ground | vtr-repeat (sgflow-eval-vtr ground | repeat): this family's evaluations.
sgflow_family_eval(vtr SOURCES eval_vtr.cpp LIBS sgflow_vtr_core)

if(SGFLOW_BUILD_TESTS)
  # The evaluation end to end on a small run (it prints its table; bad input exits 1 naming the file).
  add_test(NAME vtr.eval_ground COMMAND sgflow_eval_vtr ground --split dev)
  set_tests_properties(vtr.eval_ground PROPERTIES PASS_REGULAR_EXPRESSION "judge: an answer is correct when the set of keyframes.*Total +dev +[0-9]+/86")
  add_test(NAME vtr.eval_repeat COMMAND sgflow_eval_vtr repeat --routes one --teach CMD --repeat SA --no-multi-experience)
  set_tests_properties(vtr.eval_repeat PROPERTIES PASS_REGULAR_EXPRESSION "CMD +[SF] \\([0-9.]+\\)")
  add_test(NAME vtr.eval_bad_instructions COMMAND sh -c "$<TARGET_FILE:sgflow_eval_vtr> ground --instructions /nonexistent/i.yaml 2>&1; echo exit status $?")
  set_tests_properties(vtr.eval_bad_instructions PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/i.yaml: .*exit status 1\n$")
  set_tests_properties(vtr.eval_ground vtr.eval_repeat vtr.eval_bad_instructions PROPERTIES LABELS "stages;stages-vtr;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
