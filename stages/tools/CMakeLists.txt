# Tools that cross stage families: simulated perception episodes (world + detector + tracker with ground
# truth), `sgflow eval` and `sgflow train`.
add_library(sgflow_episodes STATIC episodes.cpp ergcn_tools.cpp palette_calibration.cpp goal_check.cpp failure_check.cpp)
target_include_directories(sgflow_episodes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sgflow_episodes PUBLIC sgflow::sdk sgflow_tabletop sgflow_detectors sgflow_tracking sgflow_relations sgflow_ergcn_core sgflow_evaluation Threads::Threads)
set_target_properties(sgflow_episodes PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_executable(sgflow_eval_cli eval_cli.cpp eval_planning.cpp eval_throughput.cpp)
set_target_properties(sgflow_eval_cli PROPERTIES OUTPUT_NAME sgflow-eval)
target_link_libraries(sgflow_eval_cli PRIVATE sgflow_episodes sgflow_relation_dataset sgflow_segment_reference sgflow_pddl sgflow_planning sgflow_diff_core sgflow::sdk CLI11::CLI11 yaml-cpp opencv_core opencv_imgcodecs opencv_imgproc)
# The families' evaluations it dispatches to (sgflow eval building runs sgflow-eval-building).
add_dependencies(sgflow_eval_cli sgflow_detector sgflow_planner sgflow_diff sgflow_eval_building sgflow_eval_functional sgflow_eval_atomic sgflow_eval_vtr)
install(TARGETS sgflow_eval_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# sgflow track: tracker.ocsort on MOTChallenge public detections (tracker.mot_detections -> tracker.ocsort ->
# tracker.mot_results, per sequence, through the engine).
add_executable(sgflow_track_cli track_cli.cpp)
set_target_properties(sgflow_track_cli PROPERTIES OUTPUT_NAME sgflow-track)
target_link_libraries(sgflow_track_cli PRIVATE sgflow_tracking sgflow::sdk CLI11::CLI11)
add_dependencies(sgflow_track_cli sgflow_tracker)
install(TARGETS sgflow_track_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(sgflow_dataset_cli dataset_cli.cpp)
set_target_properties(sgflow_dataset_cli PROPERTIES OUTPUT_NAME sgflow-dataset)
target_link_libraries(sgflow_dataset_cli PRIVATE sgflow_episodes CLI11::CLI11)
install(TARGETS sgflow_dataset_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(sgflow_train_cli train_cli.cpp)
set_target_properties(sgflow_train_cli PROPERTIES OUTPUT_NAME sgflow-train)
target_link_libraries(sgflow_train_cli PRIVATE sgflow_episodes CLI11::CLI11)
install(TARGETS sgflow_train_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(SGFLOW_BUILD_TESTS)
  sgflow_stage_test(test_palette_calibration SOURCES test_palette_calibration.cpp LIBS sgflow_episodes LABEL tools)
  sgflow_stage_test(test_goal_check SOURCES test_goal_check.cpp LIBS sgflow_episodes LABEL tools)
  sgflow_stage_test(test_failure_check SOURCES test_failure_check.cpp LIBS sgflow_episodes LABEL tools)
  # The commands end to end on small runs: they exit 0 and print their tables; bad input exits 1 with
  # a message naming the file.
  set(tiny --episodes 1 --actions 1 --views 3)
  add_test(NAME tools.eval_detector COMMAND sgflow_eval_cli detector ${tiny})
  set_tests_properties(tools.eval_detector PROPERTIES PASS_REGULAR_EXPRESSION "mAP@0.5 [0-9.]+")
  add_test(NAME tools.eval_tracker COMMAND sgflow_eval_cli tracker ${tiny})
  set_tests_properties(tools.eval_tracker PROPERTIES PASS_REGULAR_EXPRESSION "tabletop sweeps +[0-9.]+")
  add_test(NAME tools.eval_sgg2d COMMAND sgflow_eval_cli sgg2d ${tiny})
  set_tests_properties(tools.eval_sgg2d PROPERTIES PASS_REGULAR_EXPRESSION "next_to +[0-9]+ \\|")
  add_test(NAME tools.eval_latency COMMAND sgflow_eval_cli latency --views 2 --width 320 --height 240)
  add_test(NAME tools.eval_throughput COMMAND sgflow_eval_cli throughput --views 4 --width 320 --height 240 --rounds 1)
  set_tests_properties(tools.eval_throughput PROPERTIES PASS_REGULAR_EXPRESSION "vs 1 worker.*\n +2 +[0-9.]+ [^ ]+ [0-9.]+ +[0-9.]+x")
  set_tests_properties(tools.eval_latency PROPERTIES PASS_REGULAR_EXPRESSION "detector.segment \\(\\+ parts\\) +[0-9.]+ ms")
  add_test(NAME tools.eval_segment_bench COMMAND sgflow_eval_cli segment-bench --views 2 --width 320 --height 240 --rounds 1)
  set_tests_properties(tools.eval_segment_bench PROPERTIES PASS_REGULAR_EXPRESSION "speed-up [0-9.]+x .*outputs identical on 2 of 2 frames")
  add_test(NAME tools.train_sgg2d COMMAND sh -c "$<TARGET_FILE:sgflow_train_cli> sgg2d --episodes 2 --actions 1 --views 3 --trees 5 --out ${CMAKE_CURRENT_BINARY_DIR}/tiny_sgg2d.yml.gz && $<TARGET_FILE:sgflow_eval_cli> sgg2d --episodes 1 --views 3 --model ${CMAKE_CURRENT_BINARY_DIR}/tiny_sgg2d.yml.gz")
  set_tests_properties(tools.train_sgg2d PROPERTIES PASS_REGULAR_EXPRESSION "under +[0-9]+ \\|")
  add_test(NAME tools.eval_missing_model COMMAND sgflow_eval_cli sgg2d --episodes 1 --model /nonexistent/sgg2d.yml.gz)
  set_tests_properties(tools.eval_missing_model PROPERTIES WILL_FAIL TRUE)
  add_test(NAME tools.eval_missing_model_message COMMAND sh -c "$<TARGET_FILE:sgflow_eval_cli> sgg2d --episodes 1 --model /nonexistent/sgg2d.yml.gz 2>&1; true")
  set_tests_properties(tools.eval_missing_model_message PROPERTIES PASS_REGULAR_EXPRESSION "/nonexistent/sgg2d.yml.gz: sgg2d model file not found")
  # SIGINT: the partial table and 130, also when started with SIGINT ignored (a script's background job).
  add_test(NAME tools.eval_sigint_partial_table COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_sigint.sh "episodes: 1/500"
           $<TARGET_FILE:sgflow_eval_cli> detector --episodes 500 --actions 1 --views 3)
  set_tests_properties(tools.eval_sigint_partial_table PROPERTIES
    PASS_REGULAR_EXPRESSION "mAP@0.5 [0-9.]+\n\\(interrupted: the figures above cover only the part that ran\\).*SIGINT received.*exit status 130\n$")
  set(multi "--scenes examples/scenes/tabletop/task1_stack_multi.yaml examples/scenes/tabletop/task2_fruit_bowl_multi.yaml --episodes 2 --actions 1 --views 3")
  set(e ${CMAKE_CURRENT_BINARY_DIR}/tiny_ergcn)
  add_test(NAME tools.ergcn_dataset_train_eval COMMAND sh -c "$<TARGET_FILE:sgflow_dataset_cli> ergcn ${multi} --out ${e} && $<TARGET_FILE:sgflow_train_cli> ergcn --data ${e} --out ${e}/model --hidden 8 --epochs 5 && $<TARGET_FILE:sgflow_eval_cli> ergcn --data ${e} --folds 2 --seeds 1 --epochs 3 --hidden 8 --sizes 0 8 --plot ${e}/fig5.png && $<TARGET_FILE:sgflow_eval_cli> ergcn-bench --model ${e}/model --data ${e}")
  set_tests_properties(tools.ergcn_dataset_train_eval PROPERTIES PASS_REGULAR_EXPRESSION "E-RGCN +x +x +x +x .*1000 +[0-9]+ +[0-9]+")
  # sgflow train palette end to end: a palette calibrated on two episodes is read by sgflow eval detector.
  set(pal ${CMAKE_CURRENT_BINARY_DIR}/tiny_palette.yaml)
  add_test(NAME tools.train_palette_eval COMMAND sh -c "$<TARGET_FILE:sgflow_train_cli> palette --episodes 2 --actions 1 --views 3 --out ${pal} && $<TARGET_FILE:sgflow_eval_cli> detector --episodes 1 --actions 1 --views 3 --palette ${pal}")
  set_tests_properties(tools.train_palette_eval PROPERTIES PASS_REGULAR_EXPRESSION "classes calibrated.*all +[0-9]+ +[0-9]+ +[0-9]+ +[01]\\.[0-9]+")
  # The rule baselines beside Table II, on a hand-made dataset worked out by hand.
  add_test(NAME tools.eval_ergcn_rules COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_ergcn_rules.sh $<TARGET_FILE:sgflow_eval_cli>)
  set_tests_properties(tools.eval_ergcn_rules PROPERTIES PASS_REGULAR_EXPRESSION "the rule baselines match the hand-worked figures")
  # sgflow dataset and sgflow train interrupted: whole files kept, 130.
  add_test(NAME tools.train_dataset_sigint_keep_whole_files COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_train_sigint.sh
           $<TARGET_FILE:sgflow_dataset_cli> $<TARGET_FILE:sgflow_train_cli>)
  set_tests_properties(tools.train_dataset_sigint_keep_whole_files PROPERTIES PASS_REGULAR_EXPRESSION "dataset and train: kept whole files, exit 130")
  # A user's MOTChallenge files: the shared DanceTrack ground truth against itself scores 100.
  add_test(NAME tools.eval_mot_dancetrack_self COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_mot_self.sh $<TARGET_FILE:sgflow_eval_cli>)
  set_tests_properties(tools.eval_mot_dancetrack_self PROPERTIES SKIP_RETURN_CODE 77)
  # sgflow eval tracker's association-only figure (perfect boxes) on the shared DanceTrack ground truth.
  add_test(NAME tools.eval_tracker_association_only COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_association_only.sh $<TARGET_FILE:sgflow_eval_cli>)
  set_tests_properties(tools.eval_tracker_association_only PROPERTIES SKIP_RETURN_CODE 77)
  # sgflow track on a tiny sequence the script writes, scored by sgflow eval mot (figures by hand); bad input.
  add_test(NAME tools.track_public_detections COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_track_public_detections.sh $<TARGET_FILE:sgflow_cli>)
  set_tests_properties(tools.track_public_detections PROPERTIES PASS_REGULAR_EXPRESSION "sgflow track: public detections tracked")
  # sgflow eval detector --coco on the hand-made set of test_coco_eval (figures by hand), bad input, and
  # detector.darknet on the shared photos where they are.
  add_test(NAME tools.eval_detector_coco COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_coco.sh $<TARGET_FILE:sgflow_eval_cli>)
  set_tests_properties(tools.eval_detector_coco PROPERTIES PASS_REGULAR_EXPRESSION "eval detector --coco: hand-computed figures")
  # sgflow eval sgg2d --relations on the hand-made set of test_relation_dataset (figures by hand), bad input.
  add_test(NAME tools.eval_sgg2d_relations COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_relations.sh $<TARGET_FILE:sgflow_eval_cli>)
  set_tests_properties(tools.eval_sgg2d_relations PROPERTIES PASS_REGULAR_EXPRESSION "eval sgg2d --relations: hand-computed figures")
  set_tests_properties(tools.eval_sgg2d_relations tools.eval_throughput tools.eval_ergcn_rules tools.eval_mot_dancetrack_self tools.eval_tracker_association_only tools.track_public_detections tools.eval_detector_coco tools.eval_detector tools.eval_sigint_partial_table tools.train_dataset_sigint_keep_whole_files tools.eval_tracker tools.ergcn_dataset_train_eval tools.eval_sgg2d tools.eval_latency tools.train_sgg2d tools.eval_missing_model
                       tools.eval_missing_model_message PROPERTIES LABELS "stages;tools" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()

if(SGFLOW_BUILD_TESTS)
  # The planning evaluations end to end on small runs.
  set(small --views 3 --width 320 --height 240)
  add_test(NAME tools.eval_replan COMMAND sgflow_eval_cli replan --trials 1 --max-episodes 2 --scenes examples/scenes/tabletop/task3_microwave.yaml ${small})
  set_tests_properties(tools.eval_replan PROPERTIES PASS_REGULAR_EXPRESSION "task3_microwave +[0-9]+/1 ")
  add_test(NAME tools.eval_failures COMMAND sgflow_eval_cli failures --trials 1 --max-episodes 2 --no-single-view --no-ablation --scenes examples/scenes/tabletop/task1_stack.yaml ${small})
  set_tests_properties(tools.eval_failures PROPERTIES PASS_REGULAR_EXPRESSION "task1_stack +[0-9]+ ")
  # A loop that cannot run (here an empty palette path) ends the evaluation at once, naming the stage,
  # with exit 1; before, Table III printed 0 scenarios for every task and exited 0.
  add_test(NAME tools.eval_failures_when_the_loop_cannot_run
           COMMAND sh -c "$<TARGET_FILE:sgflow_eval_cli> failures --trials 1 --no-single-view --no-ablation --scenes examples/scenes/tabletop/task1_stack.yaml --set detect.palette= ; echo \"exit $?\"")
  set_tests_properties(tools.eval_failures_when_the_loop_cannot_run PROPERTIES
    PASS_REGULAR_EXPRESSION "the closed loop does not run: stage 'detect' \\(detector.segment\\): open failed.*exit 1")
  add_test(NAME tools.eval_diff_bench COMMAND sgflow_eval_cli diff-bench)
  set_tests_properties(tools.eval_diff_bench PROPERTIES PASS_REGULAR_EXPRESSION "10000 +12498 +200 +200 +100 +[0-9.]+")
  # sgflow eval dispatches a family's evaluation to its own command (sgflow eval atomic runs sgflow-eval-atomic).
  add_test(NAME tools.eval_dispatches_to_the_family COMMAND sgflow_eval_cli atomic --samples 2 --seeds 1)
  set_tests_properties(tools.eval_dispatches_to_the_family PROPERTIES PASS_REGULAR_EXPRESSION "Overall T#1-6 \\(Table III\\) +24 ")
  add_test(NAME tools.eval_lists_the_families COMMAND sgflow_eval_cli --help)
  set_tests_properties(tools.eval_lists_the_families PROPERTIES PASS_REGULAR_EXPRESSION "evaluations \\(sgflow eval NAME --help\\): atomic, building, functional, vtr-ground, vtr-repeat")
  # SIGINT after the first progress line: the rows so far, marked partial, 130; for sgflow eval replan and
  # for a family's evaluation reached through sgflow eval (sgflow-eval-building, through run_main).
  set(partial "\\(interrupted: the figures above cover only the part that ran\\).*SIGINT received.*exit status 130\n$")
  add_test(NAME tools.eval_replan_sigint_partial_table COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_sigint.sh "planning trials: 1/100"
           $<TARGET_FILE:sgflow_eval_cli> replan --trials 100 --scenes examples/scenes/tabletop/task3_microwave.yaml ${small})
  set_tests_properties(tools.eval_replan_sigint_partial_table PROPERTIES
    PASS_REGULAR_EXPRESSION "task3_microwave +[0-9]+/[0-9]+ +0/0 .*all: [0-9]+/[0-9]+ .*${partial}")
  add_test(NAME tools.eval_family_sigint_partial_table COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/test_eval_sigint.sh "tasks: 1/"
           $<TARGET_FILE:sgflow_eval_cli> building --buildings 200 --taskography none)
  set_tests_properties(tools.eval_family_sigint_partial_table PROPERTIES
    PASS_REGULAR_EXPRESSION "symbolic +single-shot, full +generated +all +[0-9.]+%.*Paper 001 Table 1.*${partial}")
  set(tools_planning_tests tools.eval_failures_when_the_loop_cannot_run tools.eval_replan_sigint_partial_table tools.eval_family_sigint_partial_table tools.eval_replan tools.eval_failures tools.eval_diff_bench tools.eval_dispatches_to_the_family tools.eval_lists_the_families)
  if(EXISTS ${PROJECT_SOURCE_DIR}/../shared/data/taskography)
    add_test(NAME tools.eval_taskography COMMAND sgflow_eval_cli taskography --sets tiny1 --limit 3)
    set_tests_properties(tools.eval_taskography PROPERTIES PASS_REGULAR_EXPRESSION "tiny1 +3 +100% +100%")
    list(APPEND tools_planning_tests tools.eval_taskography)
  else()
    message(STATUS "../shared/data/taskography is absent: tools.eval_taskography is not added")
  endif()
  set_tests_properties(${tools_planning_tests} PROPERTIES LABELS "stages;tools" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} TIMEOUT 300)
endif()
