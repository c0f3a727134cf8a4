# The 2DSGG family: sgg2d.learned (OpenCV random trees), sgg2d.geometric (rules), sgg2d.onnx (a user's model).
add_library(sgflow_relations STATIC relations.cpp)
target_include_directories(sgflow_relations PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_relations PUBLIC sgflow::msgs PRIVATE opencv_core opencv_ml opencv_dnn)
set_target_properties(sgflow_relations PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_sgg2d sgg2d_stages.cpp)
target_link_libraries(sgflow_sgg2d PRIVATE sgflow_relations)
install(TARGETS sgflow_sgg2d LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

if(SGFLOW_BUILD_TESTS)
  add_executable(test_sgg2d test_sgg2d.cpp)
  target_link_libraries(test_sgg2d PRIVATE sgflow_relations sgflow_vision sgflow::msgs Eigen3::Eigen GTest::gtest_main)
  target_compile_definitions(test_sgg2d PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_sgg2d sgflow_sgg2d)
  gtest_discover_tests(test_sgg2d DISCOVERY_TIMEOUT 30 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES LABELS "stages;sgg2d")
endif()
