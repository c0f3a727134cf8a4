sgflow_add_plugin(sgflow_core core_stages.cpp)
install(TARGETS sgflow_core LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

if(SGFLOW_BUILD_TESTS)
  add_executable(test_core_stages test_core_stages.cpp)
  target_link_libraries(test_core_stages PRIVATE sgflow::sdk sgflow::msgs GTest::gtest_main)
  # The heavy plugins beside it: the harness test checks that they are not loaded for a core stage.
  add_dependencies(test_core_stages sgflow_core sgflow_vision_stages sgflow_sim_tabletop sgflow_detector)
  gtest_discover_tests(test_core_stages DISCOVERY_TIMEOUT 30 PROPERTIES LABELS "stages;engine")
endif()
