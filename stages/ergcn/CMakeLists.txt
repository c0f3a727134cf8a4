# E-RGCN (paper 000, Sec. III-E/F): the model with its gradients and Adam (Eigen), the unified scene
# graph G* (static library sgflow_ergcn_core), and the ergcn stage (plugin sgflow_ergcn).
# Inference's dense products go through OpenBLAS (libopenblas-dev: its kernels are picked for the CPU at run
# time, where Eigen in this build targets generic x86-64).
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
add_library(sgflow_ergcn_core STATIC ergcn.cpp unify.cpp)
target_include_directories(sgflow_ergcn_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_ergcn_core PUBLIC Eigen3::Eigen sgflow::msgs PRIVATE nlohmann_json::nlohmann_json PkgConfig::OPENBLAS yaml-cpp)
set_target_properties(sgflow_ergcn_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_ergcn ergcn_stage.cpp)
target_link_libraries(sgflow_ergcn PRIVATE sgflow_ergcn_core)
install(TARGETS sgflow_ergcn LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_ergcn SOURCES test_ergcn.cpp LIBS sgflow_ergcn_core PLUGINS sgflow_ergcn LABEL ergcn)
