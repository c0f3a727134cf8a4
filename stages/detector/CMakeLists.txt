# The detector family: detector.segment (simulated worlds), detector.darknet and detector.onnx (OpenCV DNN).
add_library(sgflow_detectors STATIC segment.cpp dnn.cpp evaluate.cpp coco_eval.cpp)
target_include_directories(sgflow_detectors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_detectors PUBLIC sgflow_vision PRIVATE yaml-cpp nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_dnn)
set_target_properties(sgflow_detectors PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_detector detector_stages.cpp)
target_link_libraries(sgflow_detector PRIVATE sgflow_detectors)
install(TARGETS sgflow_detector LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_detector SOURCES test_detector.cpp LIBS sgflow_detectors sgflow_tabletop opencv_core opencv_imgcodecs
                  PLUGINS sgflow_detector sgflow_vision_stages LABEL detector)
sgflow_stage_test(test_coco_eval SOURCES test_coco_eval.cpp LIBS sgflow_detectors LABEL detector)
