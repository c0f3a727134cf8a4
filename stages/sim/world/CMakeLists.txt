# sgflow_world: what every simulated world shares. A static library (position-independent, linked into
# each world's plugin and tools); Embree and OMPL headers stay inside its .cpp files.
add_library(sgflow_world STATIC mesh.cpp raytracer.cpp motion.cpp)
target_include_directories(sgflow_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(sgflow_world SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
# OMPL_LIBRARIES also names Boost libraries Debian does not install; libompl.so is its first entry.
list(GET OMPL_LIBRARIES 0 SGFLOW_OMPL_LIBRARY)
target_link_libraries(sgflow_world PUBLIC Eigen3::Eigen PRIVATE embree ${SGFLOW_OMPL_LIBRARY})
set_target_properties(sgflow_world PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
