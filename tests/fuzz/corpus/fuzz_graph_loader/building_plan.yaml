# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Paper 001 on a building's 3D scene graph: tasks planned over the pruned graph, then executed step by
# step on the scene-graph simulator and validated against their goals.
#
#   world --graph--------------------+------------------+
#     |                              v                  v
#     +--instruction--> planner --plan--> execute --outcome--> results.jsonl
#
# building.world reads examples/buildings/house.json (two floors, eleven rooms; swap `source: generate`
# for a procedural building, or `source: taskography` with `path:` a Taskography problem). The planner is
# the symbolic backend (the graph compiled to PDDL, the shared search core); set `backend: llm` and `url:`
# for an OpenAI-compatible endpoint, `iterative: true` to replan from the simulator's feedback.
# Output: the log, and out/building_plan/results.jsonl (one StepOutcome per task).
name: building_plan
plugins: [sgflow_core, sgflow_building]
stages:
  world:
    type: building.world
    params:
      source: json
      path: ../examples/buildings/house.json
      instructions:
        - Please move tv_39 to couch_28 in living_room_12.
        - Please bring a book to table_2 in kitchen_11, and apple_25 to dining_table_19 in dining_room_9.
        - Put bottle_26 in microwave_17 in kitchen_11, and then turn on sink_18.
        - Please bring a teddy bear to bed_4 in bedroom_5.
        - Please bring a book to couch_28 in living_room_99.
  planner:
    type: planner.building
    sync: any
    params:
      backend: symbolic
      pruned: true
    inputs:
      graph: world.graph
      instruction: world.instruction
  execute:
    type: building.execute
    sync: any
    inputs:
      graph: world.graph
      plan: planner.plan
  results:
    type: core.jsonl_writer
    params: {path: out/building_plan/results.jsonl}
    inputs:
      in: execute.outcome
