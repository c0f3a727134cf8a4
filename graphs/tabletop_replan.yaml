# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Paper 000's closed loop (Fig. 2) on the tabletop world, the README's main job:
#
#   world --frames--> detect --> track --> relate --> unify --G*--> diff --report--> sequencer --actions--> world
#     |                                                  \                              ^  |  \
#     +--instruction-------------------------------------> planner --plan---------------+  |   +--expected--> diff
#     +--results------------------------------------------------------------------------+  +--replan--> planner
#
# The world renders the multi-view sweep; perception turns it into G*; the planner turns the instruction
# into sub-tasks T_m with expected relations R_m; the sequencer executes one sub-task at a time; diff
# validates each against the next G* and reports wrong results and fail reasons; a failure is planned
# again from the observed state. Failures are injected by the world (p_misplace, p_drop, ...).
# Output: the log on the console and in out/replan/log.jsonl, the outcome, the views with detections
# (out/replan/views/), each G* rendered with Graphviz (out/replan/graphs/).
name: tabletop_replan
plugins: [sgflow_core, sgflow_sim_tabletop, sgflow_detector, sgflow_tracker, sgflow_sgg2d, sgflow_ergcn, sgflow_diff, sgflow_planner, sgflow_vision_stages]
stages:
  world:
    type: sim.tabletop
    params:
      scene: ../examples/scenes/tabletop/task3_microwave.yaml
      views: 8
      width: 480
      height: 360
      seed: 4
      p_misplace: 0.5
      profile: clean      # sensing profile (stages/sim/README.md): --set world.profile=realistic --set world.views=0
    inputs:
      actions: {from: sequencer.actions, feedback: true}
  detect:
    type: detector.segment
    # Colours and sizes measured on rendered training episodes (`sgflow train palette`, stages/detector);
    # the catalogue's own albedos and sizes: ../examples/models/tabletop_palette.yaml. With
    # world.profile=realistic use ../examples/models/tabletop_palette_calibrated_realistic.yaml.
    # workspace: the table of the tabletop scenes (stages/sim: centre [0.55, 0], 0.8 x 1.2 m) and 5 cm
    # around it, in the base frame; what lies beyond (floor, walls) is not an object to name.
    params: {palette: ../examples/models/tabletop_palette_calibrated.yaml, workspace: [0.10, 1.00, -0.65, 0.65]}
    inputs:
      frames: world.frames
  track:
    type: tracker.ocsort
    inputs:
      frames: world.frames
      detections: detect.detections
  relate:
    type: sgg2d.learned
    # interiors: the containers' interior floors from the catalogue; an "in" whose subject stands below
    # the container's floor (put down beside it) becomes next_to (stages/sgg2d/README.md).
    params: {model: ../examples/models/sgg2d_rtrees.yml.gz, min_confidence: 0.5, interiors: ../examples/models/tabletop_palette.yaml}
    inputs:
      tracks: track.tracks
  unify:
    type: ergcn.unify
    # sizes: the catalogue's, so no two tracks farther apart than 1.3 times their class's size merge
    # (two kiwis side by side in a bowl; stages/ergcn/README.md, "G*").
    params: {model: ../examples/models/ergcn.model, sizes: ../examples/models/tabletop_palette.yaml}
    inputs:
      frames: world.frames
      tracks: track.tracks
      graph: relate.graph
  planner:
    type: planner.symbolic
    sync: any
    params: {domain: ../examples/domains/tabletop.pddl, max_replans: 5}
    inputs:
      instruction: world.instruction
      graph: unify.unified
      replan: {from: sequencer.replan, feedback: true}
  diff:
    type: diff.validate
    sync: any
    inputs:
      graph: unify.unified
      expected: {from: sequencer.expected, feedback: true}
  sequencer:
    type: planner.sequencer
    sync: any
    inputs:
      plan: planner.plan
      report: diff.report
      results: world.results
  log:
    type: core.jsonl_writer
    params: {path: out/replan/log.jsonl}
    inputs:
      in: sequencer.log
  reports:
    type: core.jsonl_writer
    params: {path: out/replan/reports.jsonl}
    inputs:
      in: diff.report
  draw:
    type: vision.annotate
    params: {out: out/replan/views}
    inputs:
      frames: world.frames
      tracks: track.tracks
      graph: relate.graph
  graphs:
    type: report.scene_graph
    sync: any
    params: {out: out/replan}
    inputs:
      graph: unify.unified
      report: diff.report
