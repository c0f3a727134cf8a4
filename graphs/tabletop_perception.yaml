# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
#   world --frames--> detect --detections--> track --tracks--> relate --graph--> unify --unified--> unified_log
#     |                  \________________________\______________\__________\___> draw (PNG views)
#     +--truth--> truth_log                                                \--> relations_log
#
# Paper 000's perception on the tabletop world (task 3, kiwi and microwave): every view is segmented
# into detections, tracked across the sweep (tracks carry the feature f_i = [id, class, t_start,
# t_end, p]) and turned into a local scene graph; E-RGCN merges the track ids of one object into the
# unified scene graph G*. The views are written with boxes, track ids and relations drawn
# (out/perception/); the per-frame relations, G* and the ground truth as JSON lines. To compare with
# the rule-based baseline, copy the file and give relate the type sgg2d.geometric (and drop its model
# parameter).
name: tabletop_perception
plugins: [sgflow_core, sgflow_sim_tabletop, sgflow_detector, sgflow_tracker, sgflow_sgg2d, sgflow_ergcn, sgflow_vision_stages]
stages:
  world:
    type: sim.tabletop
    params:
      scene: ../examples/scenes/tabletop/task3_microwave.yaml
      views: 8
  detect:
    type: detector.segment
    # workspace: the table (centre [0.55, 0], 0.8 x 1.2 m) and 5 cm around it, base frame.
    params: {palette: ../examples/models/tabletop_palette.yaml, workspace: [0.10, 1.00, -0.65, 0.65]}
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
  unified_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_unified.jsonl}
    inputs:
      in: unify.unified
  draw:
    type: vision.annotate
    params: {out: out/perception}
    inputs:
      frames: world.frames
      tracks: track.tracks
      graph: relate.graph
  relations_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_relations.jsonl}
    inputs:
      in: relate.graph
  truth_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_perception_truth.jsonl}
    inputs:
      in: world.truth
