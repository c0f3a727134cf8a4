# The tracker family: tracker.ocsort, and the MOT metrics (MOTA, IDF1, HOTA) of `sgflow eval tracker`.
add_library(sgflow_tracking STATIC ocsort.cpp mot_metrics.cpp mot_files.cpp)
target_include_directories(sgflow_tracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_tracking PUBLIC sgflow_vision)
set_target_properties(sgflow_tracking PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_tracker tracker_stage.cpp)
target_link_libraries(sgflow_tracker PRIVATE sgflow_tracking opencv_core opencv_imgcodecs opencv_imgproc)
install(TARGETS sgflow_tracker LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_tracker SOURCES test_tracker.cpp LIBS sgflow_tracking sgflow_tabletop opencv_core opencv_imgcodecs
                  PLUGINS sgflow_tracker sgflow_detector LABEL tracker)
