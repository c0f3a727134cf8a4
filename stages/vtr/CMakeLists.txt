# Teach and repeat in the farm (paper 004):
#  - sgflow_vtr_core: the farm world, ORB features and planar alignment, the CHOLMOD pose graph, teach and
#    the hierarchical scene graph, grounding, repeat, the plot;
#  - plugin sgflow_vtr: vtr.teach, vtr.ground, vtr.repeat, vtr.instructions.
add_library(sgflow_vtr_core STATIC farm.cpp features.cpp posegraph.cpp teach.cpp ground.cpp repeat.cpp plot.cpp convert.cpp instruction_set.cpp)
target_include_directories(sgflow_vtr_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_vtr_core PUBLIC sgflow_world sgflow::msgs sgflow_llm PRIVATE yaml-cpp SuiteSparse::CHOLMOD ${OpenCV_LIBS})
set_target_properties(sgflow_vtr_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_vtr vtr_stages.cpp)
target_link_libraries(sgflow_vtr PRIVATE sgflow_vtr_core)
install(TARGETS sgflow_vtr LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_vtr SOURCES test_vtr.cpp LIBS sgflow_vtr_core sgflow::sdk ${OpenCV_LIBS} PLUGINS sgflow_vtr LABEL vtr)
