# The tabletop world: scene files, relations, the world state with actions, the sim.tabletop stage plugin
# and the `sgflow sim` command.
add_library(sgflow_tabletop STATIC scene.cpp world.cpp to_msg.cpp)
target_include_directories(sgflow_tabletop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_tabletop PUBLIC sgflow_tabletop_catalog sgflow_world sgflow::sdk sgflow::msgs PRIVATE sgflow_vision yaml-cpp)
set_target_properties(sgflow_tabletop PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_sim_tabletop tabletop_stage.cpp)
target_link_libraries(sgflow_sim_tabletop PRIVATE sgflow_tabletop)
install(TARGETS sgflow_sim_tabletop LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

add_executable(sgflow_sim_cli sim_cli.cpp)
set_target_properties(sgflow_sim_cli PROPERTIES OUTPUT_NAME sgflow-sim)
target_link_libraries(sgflow_sim_cli PRIVATE sgflow_tabletop yaml-cpp CLI11::CLI11 nlohmann_json::nlohmann_json ${OpenCV_LIBS})
install(TARGETS sgflow_sim_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The concurrency tests run the perception and the closed-loop graphs' plugins and compare messages' wire bytes.
sgflow_stage_test(test_tabletop SOURCES test_tabletop.cpp LIBS sgflow_tabletop yaml-cpp fastcdr
                  PLUGINS sgflow_sim_tabletop sgflow_core sgflow_detector sgflow_tracker sgflow_sgg2d sgflow_ergcn sgflow_diff sgflow_planner LABEL sim)
