# The tabletop object catalog (data: kinds, shapes, sizes, colours, affordances), shared by the tabletop
# world and paper 000's planner without the simulator.
add_library(sgflow_tabletop_catalog STATIC catalog.cpp)
target_include_directories(sgflow_tabletop_catalog PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_tabletop_catalog PUBLIC Eigen3::Eigen)
set_target_properties(sgflow_tabletop_catalog PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
