# The 2DSGG family: sgg2d.learned (OpenCV random trees), sgg2d.geometric (rules), sgg2d.onnx (a user's model).
add_library(sgflow_relations STATIC relations.cpp interior.cpp)
target_include_directories(sgflow_relations PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(ZLIB REQUIRED)
target_link_libraries(sgflow_relations PUBLIC sgflow::msgs PRIVATE opencv_core opencv_ml opencv_dnn ZLIB::ZLIB yaml-cpp)
set_target_properties(sgflow_relations PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# Relation datasets (JSON images with annotated triples) and their per-relation scores, for
# `sgflow eval sgg2d --relations`.
add_library(sgflow_relation_dataset STATIC relation_dataset.cpp)
target_include_directories(sgflow_relation_dataset PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_relation_dataset PUBLIC sgflow_relations PRIVATE nlohmann_json::nlohmann_json yaml-cpp)
set_target_properties(sgflow_relation_dataset PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_sgg2d sgg2d_stages.cpp)
target_link_libraries(sgflow_sgg2d PRIVATE sgflow_relations)
install(TARGETS sgflow_sgg2d LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_sgg2d SOURCES test_sgg2d.cpp LIBS sgflow_relations sgflow_vision Eigen3::Eigen ZLIB::ZLIB PLUGINS sgflow_sgg2d LABEL sgg2d)
sgflow_stage_test(test_relation_dataset SOURCES test_relation_dataset.cpp LIBS sgflow_relation_dataset sgflow_vision LABEL sgg2d)
