# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
#   world --truth------> truth_log
#         --instruction-> instruction_log
#         --frames-------> (the perception stages, in the graphs that have them)
#
# The tabletop world of task 3 (kiwi into the microwave): one sweep of the end-effector camera, its
# ground-truth scene graph and the instruction, written as JSON lines. Swap the scene, the number of
# views or mode: single_view with --set world.mode=single_view.
name: tabletop_sweep
plugins: [sgflow_core, sgflow_sim_tabletop]
stages:
  world:
    type: sim.tabletop
    params:
      scene: ../examples/scenes/tabletop/task3_microwave.yaml
      views: 8
      rgb_noise: 2.0
      depth_noise: 0.002
  truth_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_truth.jsonl}
    inputs:
      in: world.truth
  instruction_log:
    type: core.jsonl_writer
    params: {path: out/tabletop_instruction.jsonl}
    inputs:
      in: world.instruction
