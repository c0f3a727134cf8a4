# Tools that cross stage families: simulated perception episodes (world + detector + tracker with ground
# truth), `sgflow eval` and `sgflow train`.
add_library(sgflow_episodes STATIC episodes.cpp)
target_include_directories(sgflow_episodes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_episodes PUBLIC sgflow_tabletop sgflow_detectors sgflow_tracking sgflow_relations)
set_target_properties(sgflow_episodes PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_executable(sgflow_eval_cli eval_cli.cpp)
set_target_properties(sgflow_eval_cli PROPERTIES OUTPUT_NAME sgflow-eval)
target_link_libraries(sgflow_eval_cli PRIVATE sgflow_episodes CLI11::CLI11)
target_compile_definitions(sgflow_eval_cli PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(TARGETS sgflow_eval_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(sgflow_train_cli train_cli.cpp)
set_target_properties(sgflow_train_cli PROPERTIES OUTPUT_NAME sgflow-train)
target_link_libraries(sgflow_train_cli PRIVATE sgflow_episodes CLI11::CLI11)
target_compile_definitions(sgflow_train_cli PRIVATE SGFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
install(TARGETS sgflow_train_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
