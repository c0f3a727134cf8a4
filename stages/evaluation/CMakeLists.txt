# Shared by the families' evaluation commands (sgflow eval NAME runs sgflow-eval-NAME): project file
# locations and small statistics. Header only; depends on no family.
add_library(sgflow_evaluation INTERFACE)
target_include_directories(sgflow_evaluation INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(sgflow_evaluation INTERFACE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# sgflow_family_eval(NAME SOURCES ... LIBS ...): the executable sgflow-eval-NAME, installed beside sgflow.
function(sgflow_family_eval name)
  cmake_parse_arguments(E "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(sgflow_eval_${name} ${E_SOURCES})
  set_target_properties(sgflow_eval_${name} PROPERTIES OUTPUT_NAME sgflow-eval-${name})
  target_link_libraries(sgflow_eval_${name} PRIVATE ${E_LIBS} sgflow_evaluation CLI11::CLI11)
  install(TARGETS sgflow_eval_${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()
