# The detector family: detector.segment (simulated worlds), detector.darknet and detector.onnx (OpenCV DNN).
add_library(sgflow_detectors STATIC segment.cpp parts.cpp dnn.cpp evaluate.cpp coco_eval.cpp)
target_include_directories(sgflow_detectors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_detectors PUBLIC sgflow_vision PRIVATE yaml-cpp nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_dnn)
set_target_properties(sgflow_detectors PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# detector.segment as it was before issue 21's speed-up: only for the equivalence test and
# `sgflow eval segment-bench`, never in the stage.
add_library(sgflow_segment_reference STATIC segment_reference.cpp)
target_link_libraries(sgflow_segment_reference PUBLIC sgflow_detectors)
set_target_properties(sgflow_segment_reference PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_detector detector_stages.cpp)
target_link_libraries(sgflow_detector PRIVATE sgflow_detectors)
install(TARGETS sgflow_detector LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_detector SOURCES test_detector.cpp LIBS sgflow_detectors sgflow_segment_reference sgflow_tabletop opencv_core opencv_imgcodecs
                  PLUGINS sgflow_detector sgflow_vision_stages LABEL detector)
sgflow_stage_test(test_coco_eval SOURCES test_coco_eval.cpp LIBS sgflow_detectors LABEL detector)
# The segmenter against its reference on the frames `sgflow eval detector` scores (the episodes run
# through the stages, as there) and on 640x480 and noisy frames.
sgflow_stage_test(test_segment_equivalence SOURCES test_segment_equivalence.cpp LIBS sgflow_segment_reference sgflow_episodes sgflow_tabletop
                  PLUGINS sgflow_detector sgflow_tracker LABEL detector)
