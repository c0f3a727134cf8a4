# Buildings (paper 001): the 3D scene graph, Taskography import, the generator, the simulator, the instruction
# grammar, pruning and the symbolic and LLM planners (sgflow_building_core); plugin sgflow_building:
# building.world, planner.building, building.execute.
add_library(sgflow_building_core STATIC building.cpp)
target_include_directories(sgflow_building_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_building_core PUBLIC sgflow::msgs sgflow_llm PRIVATE sgflow_pddl nlohmann_json::nlohmann_json)
set_target_properties(sgflow_building_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_building building_stages.cpp)
target_link_libraries(sgflow_building PRIVATE sgflow_building_core)
install(TARGETS sgflow_building LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_building SOURCES test_building.cpp LIBS sgflow_building_core sgflow::sdk sgflow_llm PLUGINS sgflow_building LABEL building)
