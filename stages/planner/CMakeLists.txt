# Planning of paper 000's closed loop (Sec. III-C):
#  - sgflow_planning: the tabletop instruction grammar, planning over G* (uses the object catalog) and the
#    LLM planner's prompts and reply parser (through the shared chat client, stages/llm);
#  - plugin sgflow_planner: planner.symbolic, planner.llm and the sequencer.
# The PDDL core is stages/pddl; the task planners of papers 001-003 are stages/building, stages/functional
# and stages/atomic.
add_library(sgflow_planning STATIC symbolic.cpp llm_planner.cpp)
target_include_directories(sgflow_planning PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_planning PUBLIC sgflow_pddl sgflow_llm PRIVATE sgflow_tabletop_catalog nlohmann_json::nlohmann_json)
set_target_properties(sgflow_planning PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

sgflow_add_plugin(sgflow_planner planner_stages.cpp)
target_link_libraries(sgflow_planner PRIVATE sgflow_planning)
install(TARGETS sgflow_planner LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_planner SOURCES test_planner.cpp LIBS sgflow_planning sgflow_tabletop sgflow_llm_testing sgflow::sdk PLUGINS sgflow_planner LABEL planner)
