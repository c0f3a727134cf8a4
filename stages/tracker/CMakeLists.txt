# The tracker family: tracker.ocsort, and the MOT metrics (MOTA, IDF1, HOTA) of `sgflow eval tracker`.
add_library(sgflow_tracking STATIC ocsort.cpp mot_metrics.cpp)
target_include_directories(sgflow_tracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_tracking PUBLIC sgflow_vision)
set_target_properties(sgflow_tracking PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_tracker tracker_stage.cpp)
target_link_libraries(sgflow_tracker PRIVATE sgflow_tracking)
install(TARGETS sgflow_tracker LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

if(SGFLOW_BUILD_TESTS)
  add_executable(test_tracker test_tracker.cpp)
  target_link_libraries(test_tracker PRIVATE sgflow_tracking sgflow_detectors sgflow_tabletop sgflow::msgs GTest::gtest_main)
  target_compile_definitions(test_tracker PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_tracker sgflow_tracker sgflow_detector sgflow_sim_tabletop)
  gtest_discover_tests(test_tracker DISCOVERY_TIMEOUT 30 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES LABELS "stages;tracker")
endif()
