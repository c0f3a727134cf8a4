# libsgflow: the SDK headers a stage author includes plus the executor. Heavy dependencies stay private:
# the public headers include only the standard library.
# The MCAP schema of every message type (schemas/idl) for the recorder: generated next to the engine.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(SGFLOW_SCHEMA_IDL "")
foreach(name core geometry perception scene_graph planning navigation)
  list(APPEND SGFLOW_SCHEMA_IDL ${PROJECT_SOURCE_DIR}/schemas/idl/${name}.idl)
endforeach()
set(SGFLOW_IDL_SCHEMAS_CPP ${PROJECT_BINARY_DIR}/generated/engine/idl_schemas.cpp)
set(SGFLOW_MSG_TYPES_CPP ${PROJECT_BINARY_DIR}/generated/engine/msg_types.cpp)  # name -> TypeInfo (the CLI's record cat)
add_custom_command(OUTPUT ${SGFLOW_IDL_SCHEMAS_CPP} ${SGFLOW_MSG_TYPES_CPP}
  COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/schemas/sgflow_idl_schemas.py --out ${SGFLOW_IDL_SCHEMAS_CPP}
          --types-out ${SGFLOW_MSG_TYPES_CPP} ${SGFLOW_SCHEMA_IDL}
  DEPENDS ${SGFLOW_SCHEMA_IDL} ${PROJECT_SOURCE_DIR}/schemas/sgflow_idl_schemas.py ${PROJECT_SOURCE_DIR}/schemas/sgflow_idlc.py
  COMMENT "MCAP schemas from schemas/idl" VERBATIM)

add_library(sgflow_sdk SHARED
  ${SGFLOW_IDL_SCHEMAS_CPP}
  src/mcap.cpp
  src/recorder.cpp
  src/replay.cpp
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
set_source_files_properties(${SGFLOW_IDL_SCHEMAS_CPP} PROPERTIES INCLUDE_DIRECTORIES ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(sgflow_sdk PUBLIC Threads::Threads PRIVATE yaml-cpp fastrtps fastcdr zstd::libzstd_shared PkgConfig::LZ4 PkgConfig::ISAL ${CMAKE_DL_LIBS})

add_executable(sgflow_cli cli/main.cpp cli/record.cpp cli/replay.cpp ${SGFLOW_MSG_TYPES_CPP} bench/engine_bench.cpp bench/dds_bench.cpp bench/record_bench.cpp)
target_include_directories(sgflow_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
set_target_properties(sgflow_cli PROPERTIES OUTPUT_NAME sgflow)
target_link_libraries(sgflow_cli PRIVATE sgflow_sdk sgflow_msgs CLI11::CLI11 nlohmann_json::nlohmann_json benchmark::benchmark yaml-cpp
  sgflow_fastddsgen_ref fastrtps fastcdr)

install(TARGETS sgflow_sdk EXPORT sgflowTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS sgflow_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/sgflow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
