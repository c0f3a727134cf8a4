# The detector family: detector.segment (simulated worlds), detector.darknet and detector.onnx (OpenCV DNN).
add_library(sgflow_detectors STATIC segment.cpp dnn.cpp evaluate.cpp)
target_include_directories(sgflow_detectors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_detectors PUBLIC sgflow_vision PRIVATE yaml-cpp opencv_core opencv_imgproc opencv_dnn)
set_target_properties(sgflow_detectors PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_detector detector_stages.cpp)
target_link_libraries(sgflow_detector PRIVATE sgflow_detectors)
install(TARGETS sgflow_detector LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

if(SGFLOW_BUILD_TESTS)
  add_executable(test_detector test_detector.cpp)
  target_link_libraries(test_detector PRIVATE sgflow_detectors sgflow_tabletop sgflow::msgs opencv_core opencv_imgcodecs GTest::gtest_main)
  target_compile_definitions(test_detector PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(test_detector sgflow_detector sgflow_vision_stages)
  gtest_discover_tests(test_detector DISCOVERY_TIMEOUT 30 WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTIES LABELS "stages;detector")
endif()
