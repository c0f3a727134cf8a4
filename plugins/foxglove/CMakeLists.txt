# The Foxglove view of recordings (README "Recording and replaying", record viewer foxglove):
#   lib/sgflow/viewers/libsgflow_foxglove.so   JPEG images of the RGB-D frames of recorded edges, for the
#                                             foxglove::CompressedImage channels the recorder adds.
# A library of its own, opened by the recorder only when a run asks for the view, so the engine links
# no OpenCV.
add_library(sgflow_foxglove_view SHARED foxglove_view.cpp)
target_link_libraries(sgflow_foxglove_view PRIVATE sgflow_sdk sgflow_msgs opencv_core opencv_imgcodecs)
target_include_directories(sgflow_foxglove_view SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
set_target_properties(sgflow_foxglove_view PROPERTIES OUTPUT_NAME sgflow_foxglove
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/sgflow/viewers CXX_VISIBILITY_PRESET hidden
  INSTALL_RPATH "$ORIGIN/../..")
install(TARGETS sgflow_foxglove_view LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/sgflow/viewers)
