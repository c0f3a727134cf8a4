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

# fastddsgen's own code for the same IDL, with the module renamed to fastddsgen_ref so both can live in
# one binary: the reference of the wire-format test, and the raw Fast DDS baseline of `sgflow bench`.
find_program(FASTDDSGEN fastddsgen REQUIRED)
set(ref_dir ${PROJECT_BINARY_DIR}/generated/fastddsgen_ref)
set(ref_sources "")
set(ref_idl "")
foreach(name core geometry perception)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/idl/${name}.idl text)
  string(REPLACE "module sgflow" "module fastddsgen_ref" text "${text}")
  file(WRITE ${ref_dir}/idl/${name}.idl.in "${text}")
  configure_file(${ref_dir}/idl/${name}.idl.in ${ref_dir}/idl/${name}.idl COPYONLY)
  list(APPEND ref_idl ${ref_dir}/idl/${name}.idl)
  list(APPEND ref_sources ${ref_dir}/${name}.cxx ${ref_dir}/${name}PubSubTypes.cxx)
endforeach()
add_custom_command(OUTPUT ${ref_sources}
  COMMAND ${FASTDDSGEN} -replace -d ${ref_dir} -I ${ref_dir}/idl ${ref_idl} > ${ref_dir}/fastddsgen.log 2>&1
  DEPENDS ${ref_idl} COMMENT "fastddsgen: reference types for schemas/idl" VERBATIM)
add_library(sgflow_fastddsgen_ref STATIC ${ref_sources})
set_target_properties(sgflow_fastddsgen_ref PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(sgflow_fastddsgen_ref PUBLIC ${ref_dir})
target_link_libraries(sgflow_fastddsgen_ref PUBLIC fastrtps fastcdr)
target_compile_options(sgflow_fastddsgen_ref PRIVATE -w)  # fastddsgen's code, not ours to fix
