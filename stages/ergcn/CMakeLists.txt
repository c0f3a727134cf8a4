# E-RGCN (paper 000, Sec. III-E/F): the model with its gradients and Adam (Eigen), the unified scene
# graph G*, the ergcn stage.
add_library(sgflow_ergcn STATIC ergcn.cpp)
target_include_directories(sgflow_ergcn PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_ergcn PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_ergcn PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_stage_test(test_ergcn SOURCES test_ergcn.cpp LIBS sgflow_ergcn LABEL ergcn)
