# Atomic actions (paper 003): the semantic network, the tabletop simulator of the eight operations, the
# decomposition planner and the dataset generator (sgflow_atomic_core); plugin sgflow_atomic: planner.atomic.
add_library(sgflow_atomic_core STATIC world.cpp language.cpp planner.cpp dataset.cpp annotator.cpp dt_alita.cpp dt_alita_protocol.cpp)
target_include_directories(sgflow_atomic_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_atomic_core PUBLIC sgflow::msgs PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_atomic_core PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# The judges, in a folder and library of their own: DT-Alita's (it uses the importer's data types only,
# none of the protocol's code) and the generated samples' (the standard library and the JSON reader only).
add_library(sgflow_atomic_judge STATIC judge/dt_alita_judge.cpp judge/atomic_judge.cpp)
target_include_directories(sgflow_atomic_judge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/judge ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_atomic_judge PUBLIC sgflow::msgs PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(sgflow_atomic_judge PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

# The instruction sets' readers and table (tasks/*.yaml), for the evaluation and the tests.
add_library(sgflow_atomic_instructions STATIC eval_instructions.cpp)
target_link_libraries(sgflow_atomic_instructions PUBLIC sgflow_atomic_core sgflow_atomic_judge PRIVATE yaml-cpp sgflow_evaluation)

sgflow_add_plugin(sgflow_atomic atomic_stages.cpp)
target_link_libraries(sgflow_atomic PRIVATE sgflow_atomic_core)
install(TARGETS sgflow_atomic LIBRARY DESTINATION ${SGFLOW_PLUGIN_INSTALL_DIR})

sgflow_stage_test(test_atomic SOURCES test_atomic.cpp test_dt_alita.cpp test_atomic_judge.cpp test_atomic_language.cpp LIBS sgflow_atomic_core sgflow_atomic_judge sgflow_atomic_instructions sgflow::sdk PLUGINS sgflow_atomic LABEL atomic)

# sgflow eval atomic (sgflow-eval-atomic): this family's evaluation.
sgflow_family_eval(atomic SOURCES eval_atomic.cpp LIBS sgflow_atomic_core sgflow_atomic_judge sgflow_atomic_instructions)

if(SGFLOW_BUILD_TESTS)
  # The evaluation end to end on a small run (it prints its table; bad input exits 1 naming the file).
  add_test(NAME atomic.eval COMMAND sgflow_eval_atomic --samples 20 --seeds 1)
  set_tests_properties(atomic.eval PROPERTIES PASS_REGULAR_EXPRESSION "Overall T#1-6 \\(Table III\\) +240 +99.6% \\+- 0.0 +100.0% \\+- 0.0")
  set_tests_properties(atomic.eval PROPERTIES LABELS "stages;stages-atomic;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)

  # paper 003 on a two-scene dataset in DT-Alita's layout (testdata/dt_alita, written for the test): the
  # importer, the protocol, the judge and the table; one scene agrees with its annotation, one does not.
  add_test(NAME atomic.eval_dt_alita COMMAND sgflow_eval_atomic --dataset stages/atomic/testdata/dt_alita)
  set_tests_properties(atomic.eval_dt_alita PROPERTIES
    PASS_REGULAR_EXPRESSION "dev \\(even\\) +1 +100.0% +100.0% +100.0%.*test \\(odd\\) +1 +0.0% +100.0% +100.0%.*all +2 +50.0% +100.0% +100.0%.*step 2: planned <movetogether, sponge>, annotated <place, sponge>"
    LABELS "stages;stages-atomic;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 60)
  # The instruction sets end to end: the author's set at 100 % on both splits (a regression check of the
  # front end), the independent set's table printed, and a set file that cannot be read exits 1.
  add_test(NAME atomic.eval_instructions COMMAND sgflow_eval_atomic --instructions stages/atomic/tasks/instructions.yaml stages/atomic/tasks/independent.yaml)
  set_tests_properties(atomic.eval_instructions PROPERTIES
    PASS_REGULAR_EXPRESSION "dev   language .* 100.0% \\(61\\)  judge.*test  language .* 100.0% \\(62\\)  judge.*independent.yaml \\(60 instructions"
    LABELS "stages;stages-atomic;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 120)
  add_test(NAME atomic.eval_instructions_bad COMMAND sgflow_eval_atomic --instructions stages/atomic/tasks/missing.yaml)
  set_tests_properties(atomic.eval_instructions_bad PROPERTIES PASS_REGULAR_EXPRESSION "missing.yaml: cannot be read" LABELS "stages;stages-atomic;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 60)
  add_test(NAME atomic.eval_dt_alita_bad COMMAND sgflow_eval_atomic --dataset stages/atomic/testdata)
  set_tests_properties(atomic.eval_dt_alita_bad PROPERTIES
    PASS_REGULAR_EXPRESSION "testdata: no task folder" LABELS "stages;stages-atomic;eval" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 60)
endif()
