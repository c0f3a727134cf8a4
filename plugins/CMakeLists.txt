# The SDK's CMake package, for the build tree and for installs. The template plugin project beside this
# file is built against the build tree's package by a test (tests/CMakeLists.txt).
include(CMakePackageConfigHelpers)
set(SGFLOW_CONFIG_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/sgflow)

install(EXPORT sgflowTargets NAMESPACE sgflow:: DESTINATION ${SGFLOW_CONFIG_INSTALL_DIR})
set(SGFLOW_CONFIG_PLUGIN_DIR ${SGFLOW_PLUGIN_INSTALL_DIR})
configure_package_config_file(cmake/sgflowConfig.cmake.in ${PROJECT_BINARY_DIR}/install-config/sgflowConfig.cmake
  INSTALL_DESTINATION ${SGFLOW_CONFIG_INSTALL_DIR} PATH_VARS SGFLOW_CONFIG_PLUGIN_DIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/sgflowConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/install-config/sgflowConfig.cmake ${PROJECT_BINARY_DIR}/sgflowConfigVersion.cmake
  cmake/SgflowPlugin.cmake DESTINATION ${SGFLOW_CONFIG_INSTALL_DIR})

# Build-tree package: -Dsgflow_DIR=<build dir>/sdk
export(EXPORT sgflowTargets NAMESPACE sgflow:: FILE ${PROJECT_BINARY_DIR}/sdk/sgflowTargets.cmake)
set(SGFLOW_CONFIG_PLUGIN_DIR ${SGFLOW_PLUGIN_OUTPUT_DIR})
configure_package_config_file(cmake/sgflowConfig.cmake.in ${PROJECT_BINARY_DIR}/sdk/sgflowConfig.cmake
  INSTALL_DESTINATION ${PROJECT_BINARY_DIR}/sdk PATH_VARS SGFLOW_CONFIG_PLUGIN_DIR INSTALL_PREFIX ${PROJECT_BINARY_DIR})
configure_file(cmake/SgflowPlugin.cmake ${PROJECT_BINARY_DIR}/sdk/SgflowPlugin.cmake COPYONLY)
configure_file(${PROJECT_BINARY_DIR}/sgflowConfigVersion.cmake ${PROJECT_BINARY_DIR}/sdk/sgflowConfigVersion.cmake COPYONLY)

# For users of an installed SDK (<prefix>/share/sgflow): the template plugin project to copy, and the
# editor schema of graph files. The installed graph.yaml points at the schema beside the template.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/template/graph.yaml SGFLOW_TEMPLATE_GRAPH)
string(REPLACE "../../schemas/pipeline.schema.json" "../pipeline.schema.json" SGFLOW_TEMPLATE_GRAPH "${SGFLOW_TEMPLATE_GRAPH}")
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/install-template/graph.yaml CONTENT "${SGFLOW_TEMPLATE_GRAPH}")
install(DIRECTORY template/ DESTINATION ${CMAKE_INSTALL_DATADIR}/sgflow/template
  PATTERN graph.yaml EXCLUDE PATTERN build EXCLUDE PATTERN out EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/install-template/graph.yaml DESTINATION ${CMAKE_INSTALL_DATADIR}/sgflow/template)
install(FILES ${PROJECT_SOURCE_DIR}/schemas/pipeline.schema.json DESTINATION ${CMAKE_INSTALL_DATADIR}/sgflow)
