# The tabletop world: scene files, relations, the world state with actions, the sim.tabletop stage plugin
# and the `sgflow sim` command.
add_library(sgflow_tabletop STATIC scene.cpp world.cpp to_msg.cpp)
target_include_directories(sgflow_tabletop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_tabletop PUBLIC sgflow_world sgflow::sdk sgflow::msgs PRIVATE yaml-cpp)
set_target_properties(sgflow_tabletop PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_sim_tabletop tabletop_stage.cpp)
target_link_libraries(sgflow_sim_tabletop PRIVATE sgflow_tabletop)
install(TARGETS sgflow_sim_tabletop LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

add_executable(sgflow_sim_cli sim_cli.cpp)
set_target_properties(sgflow_sim_cli PROPERTIES OUTPUT_NAME sgflow-sim)
target_link_libraries(sgflow_sim_cli PRIVATE sgflow_tabletop yaml-cpp CLI11::CLI11 nlohmann_json::nlohmann_json ${OpenCV_LIBS})
install(TARGETS sgflow_sim_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(SGFLOW_BUILD_TESTS)
  add_executable(test_tabletop test_tabletop.cpp)
  target_link_libraries(test_tabletop PRIVATE sgflow_tabletop sgflow::msgs GTest::gtest_main)
  target_compile_definitions(test_tabletop PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_tabletop sgflow_sim_tabletop)
  gtest_discover_tests(test_tabletop DISCOVERY_TIMEOUT 30 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES LABELS "stages;sim")
endif()
