# Tools that cross stage families: simulated perception episodes (world + detector + tracker with ground
# truth), `sgflow eval` and `sgflow train`.
add_library(sgflow_episodes STATIC episodes.cpp)
target_include_directories(sgflow_episodes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_episodes PUBLIC sgflow_tabletop sgflow_detectors sgflow_tracking sgflow_relations)
set_target_properties(sgflow_episodes PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_executable(sgflow_eval_cli eval_cli.cpp)
set_target_properties(sgflow_eval_cli PROPERTIES OUTPUT_NAME sgflow-eval)
target_link_libraries(sgflow_eval_cli PRIVATE sgflow_episodes CLI11::CLI11)
target_compile_definitions(sgflow_eval_cli PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(TARGETS sgflow_eval_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(sgflow_train_cli train_cli.cpp)
set_target_properties(sgflow_train_cli PROPERTIES OUTPUT_NAME sgflow-train)
target_link_libraries(sgflow_train_cli PRIVATE sgflow_episodes CLI11::CLI11)
target_compile_definitions(sgflow_train_cli PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(TARGETS sgflow_train_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(SGFLOW_BUILD_TESTS)
  # The commands end to end on small runs: they exit 0 and print their tables; bad input exits 1 with
  # a message naming the file.
  set(tiny --episodes 1 --actions 1 --views 3)
  add_test(NAME tools.eval_detector COMMAND sgflow_eval_cli detector ${tiny})
  set_tests_properties(tools.eval_detector PROPERTIES PASS_REGULAR_EXPRESSION "mAP@0.5 [0-9.]+")
  add_test(NAME tools.eval_tracker COMMAND sgflow_eval_cli tracker ${tiny})
  set_tests_properties(tools.eval_tracker PROPERTIES PASS_REGULAR_EXPRESSION "tabletop sweeps +[0-9.]+")
  add_test(NAME tools.eval_sgg2d COMMAND sgflow_eval_cli sgg2d ${tiny})
  set_tests_properties(tools.eval_sgg2d PROPERTIES PASS_REGULAR_EXPRESSION "next_to +[0-9]+ \\|")
  add_test(NAME tools.eval_latency COMMAND sgflow_eval_cli latency --views 2 --width 320 --height 240)
  set_tests_properties(tools.eval_latency PROPERTIES PASS_REGULAR_EXPRESSION "detector.segment +[0-9.]+ ms")
  add_test(NAME tools.train_sgg2d COMMAND sh -c "$<TARGET_FILE:sgflow_train_cli> sgg2d --episodes 2 --actions 1 --views 3 --trees 5 --out ${CMAKE_CURRENT_BINARY_DIR}/tiny_sgg2d.yml.gz && $<TARGET_FILE:sgflow_eval_cli> sgg2d --episodes 1 --views 3 --model ${CMAKE_CURRENT_BINARY_DIR}/tiny_sgg2d.yml.gz")
  set_tests_properties(tools.train_sgg2d PROPERTIES PASS_REGULAR_EXPRESSION "under +[0-9]+ \\|")
  add_test(NAME tools.eval_missing_model COMMAND sgflow_eval_cli sgg2d --episodes 1 --model /nonexistent/sgg2d.yml.gz)
  set_tests_properties(tools.eval_missing_model PROPERTIES WILL_FAIL TRUE)
  add_test(NAME tools.eval_missing_model_message COMMAND sh -c "$<TARGET_FILE:sgflow_eval_cli> sgg2d --episodes 1 --model /nonexistent/sgg2d.yml.gz 2>&1; true")
  set_tests_properties(tools.eval_missing_model_message PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/sgg2d.yml.gz: sgg2d model file not found")
  set_tests_properties(tools.eval_detector tools.eval_tracker tools.eval_sgg2d tools.eval_latency tools.train_sgg2d tools.eval_missing_model
                       tools.eval_missing_model_message PROPERTIES LABELS "stages;tools" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
