# The farm world of paper 004: crop rows of plants in lines, the terrain, four lighting conditions and
# a noisy ground robot, rendered through the shared Embree ray tracer (sgflow_farm). VT&R
# (stages/vtr) teaches and repeats in it.
add_library(sgflow_farm STATIC farm.cpp)
target_include_directories(sgflow_farm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_farm PUBLIC sgflow_world)
set_target_properties(sgflow_farm PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
