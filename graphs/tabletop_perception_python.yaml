# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# graphs/tabletop_perception.yaml with its detector written in Python: py.palette_segment
# (examples/python/tabletop_detector.py, numpy and OpenCV) takes the place of detector.segment, with the
# same ports, so the rest of the graph is unchanged. README "Writing a stage in Python".
name: tabletop_perception_python
plugins: [py:../examples/python/tabletop_detector.py, sgflow_core, sgflow_sim_tabletop, sgflow_tracker, sgflow_sgg2d, sgflow_ergcn, sgflow_vision_stages]
stages:
  world:
    type: sim.tabletop
    params:
      scene: ../examples/scenes/tabletop/task3_microwave.yaml
      views: 8
  detect:
    type: py.palette_segment
    params: {palette: ../examples/models/tabletop_palette.yaml}
    inputs:
      frames: world.frames
  track:
    type: tracker.ocsort
    inputs:
      frames: world.frames
      detections: detect.detections
  relate:
    type: sgg2d.learned
    params: {model: ../examples/models/sgg2d_rtrees.yml.gz, min_confidence: 0.5}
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
    params: {path: out/tabletop_python_unified.jsonl}
    inputs:
      in: unify.unified
  draw:
    type: vision.annotate
    params: {out: out/perception_python}
    inputs:
      frames: world.frames
      tracks: track.tracks
      graph: relate.graph
  relations_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_python_relations.jsonl}
    inputs:
      in: relate.graph
  truth_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_python_truth.jsonl}
    inputs:
      in: world.truth
