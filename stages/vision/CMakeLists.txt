# sgflow_vision: what the perception stages share (frame checks and camera geometry, minimum-cost
# assignment). A static library; Eigen only.
add_library(sgflow_vision STATIC frame.cpp assignment.cpp)
target_include_directories(sgflow_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_vision PUBLIC sgflow::msgs Eigen3::Eigen)
set_target_properties(sgflow_vision PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# The vision plugin: vision.images (an image folder as frames), vision.tum_rgbd and vision.rgbd_folder
# (RGB-D recordings as frames, rgbd.cpp) and vision.annotate (PNG views with what
# perception found drawn on them).
sgflow_add_plugin(sgflow_vision_stages vision_stages.cpp rgbd.cpp)
target_link_libraries(sgflow_vision_stages PRIVATE sgflow_vision opencv_core opencv_imgproc opencv_imgcodecs)
install(TARGETS sgflow_vision_stages LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_rgbd SOURCES test_rgbd.cpp LIBS sgflow_vision opencv_core opencv_imgcodecs PLUGINS sgflow_vision_stages LABEL vision)
