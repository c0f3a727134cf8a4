# The diff of paper 000 (Sec. III-C/D): expected against observed relations (static library sgflow_diff_core)
# and the diff stage (plugin sgflow_diff).
add_library(sgflow_diff_core STATIC diff.cpp)
target_include_directories(sgflow_diff_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_diff_core PUBLIC sgflow::msgs PRIVATE sgflow_vision)
set_target_properties(sgflow_diff_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_diff diff_stage.cpp)
target_link_libraries(sgflow_diff PRIVATE sgflow_diff_core)
install(TARGETS sgflow_diff LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_diff SOURCES test_diff.cpp LIBS sgflow_diff_core sgflow::sdk PLUGINS sgflow_diff LABEL diff)
