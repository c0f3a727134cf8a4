# Message types: schemas/idl/*.idl is the one source of truth. sgflow_idlc.py turns each file into plain
# C++ structs (what in-process edges carry) with Fast CDR serialization (what DDS edges carry), JSON
# writers and definition hashes; the library sgflow_msgs (target sgflow::msgs) holds them.
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# In dependency order: a file comes after the files it includes.
set(SGFLOW_IDL core geometry perception scene_graph planning navigation)
set(SGFLOW_MSGS_GEN_DIR ${PROJECT_BINARY_DIR}/generated/msgs)
set(idl_files "")
set(gen_headers "")
set(gen_sources "")
foreach(name ${SGFLOW_IDL})
  list(APPEND idl_files ${CMAKE_CURRENT_SOURCE_DIR}/idl/${name}.idl)
  list(APPEND gen_headers ${SGFLOW_MSGS_GEN_DIR}/include/sgflow/msg/${name}.hpp)
  list(APPEND gen_sources ${SGFLOW_MSGS_GEN_DIR}/src/${name}.cpp)
endforeach()
add_custom_command(
  OUTPUT ${gen_headers} ${gen_sources} ${SGFLOW_MSGS_GEN_DIR}/include/sgflow/messages.hpp
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/sgflow_idlc.py --out ${SGFLOW_MSGS_GEN_DIR} ${idl_files}
  DEPENDS ${idl_files} ${CMAKE_CURRENT_SOURCE_DIR}/sgflow_idlc.py
  COMMENT "Generating message types from schemas/idl"
  VERBATIM)

add_library(sgflow_msgs SHARED ${gen_sources} ${gen_headers})
add_library(sgflow::msgs ALIAS sgflow_msgs)
set_target_properties(sgflow_msgs PROPERTIES EXPORT_NAME msgs VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(sgflow_msgs PUBLIC
  $<BUILD_INTERFACE:${SGFLOW_MSGS_GEN_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(sgflow_msgs PUBLIC sgflow_sdk PRIVATE fastcdr)
# Generated code is not held to the project's extra warnings beyond -Wall -Wextra.
target_compile_options(sgflow_msgs PRIVATE -Wno-shadow=local)

install(TARGETS sgflow_msgs EXPORT sgflowTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${SGFLOW_MSGS_GEN_DIR}/include/sgflow DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY idl DESTINATION ${CMAKE_INSTALL_DATADIR}/sgflow)
