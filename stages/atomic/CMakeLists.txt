# Atomic actions (paper 003): the semantic network, the tabletop simulator of the eight operations, the
# decomposition planner and the dataset generator (sgflow_atomic_core); plugin sgflow_atomic: planner.atomic.
add_library(sgflow_atomic_core STATIC atomic.cpp)
target_include_directories(sgflow_atomic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_atomic_core PUBLIC sgflow::msgs PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_atomic_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_atomic atomic_stages.cpp)
target_link_libraries(sgflow_atomic PRIVATE sgflow_atomic_core)
install(TARGETS sgflow_atomic LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_atomic SOURCES test_atomic.cpp LIBS sgflow_atomic_core sgflow::sdk PLUGINS sgflow_atomic LABEL atomic)
