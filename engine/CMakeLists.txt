# libsgflow: the SDK headers a stage author includes plus the executor. Heavy dependencies stay private:
# the public headers include only the standard library.
add_library(sgflow_sdk SHARED
  src/core_types.cpp
  src/dds_transport.cpp
  src/graph_loader.cpp
  src/pipeline.cpp
  src/plugin_registry.cpp
  src/scheduler.cpp
  src/testing.cpp
  src/testing_graphs.cpp)
add_library(sgflow::sdk ALIAS sgflow_sdk)
set_target_properties(sgflow_sdk PROPERTIES OUTPUT_NAME sgflow EXPORT_NAME sdk VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(sgflow_sdk PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(sgflow_sdk PUBLIC SGFLOW_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(sgflow_sdk PUBLIC Threads::Threads PRIVATE yaml-cpp fastrtps fastcdr ${CMAKE_DL_LIBS})

add_executable(sgflow_cli cli/main.cpp bench/engine_bench.cpp bench/dds_bench.cpp)
set_target_properties(sgflow_cli PROPERTIES OUTPUT_NAME sgflow)
target_link_libraries(sgflow_cli PRIVATE sgflow_sdk sgflow_msgs CLI11::CLI11 nlohmann_json::nlohmann_json benchmark::benchmark yaml-cpp
  sgflow_fastddsgen_ref fastrtps fastcdr)

install(TARGETS sgflow_sdk EXPORT sgflowTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS sgflow_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/sgflow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
