# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# Paper 004 end to end on the simulated farm: teach, instructions, grounding, repeat.
#
#   teach --graph--> ground --route--> repeat --result--> results.jsonl
#     |                ^                  ^
#     +----------------|------graph-------+
#   instructions ------+
#
# vtr.teach drives rows 0 and 1 of the farm in the sunny midday (and back into row 0, so that loop
# closures join the ends), builds the robot layer and its pose graph (optimized with CHOLMOD), the plants,
# planting lines, rows and section, and keeps a second teach run in the cloudy afternoon as an
# experience. vtr.ground turns each instruction into keyframes and a forward route; vtr.repeat drives it
# in the sunny afternoon (long shadows), localizing against both experiences, and plots every run.
# Output: the log on the console, out/agri_vtr/results.jsonl (one RepeatResult per instruction) and
# out/agri_vtr/repeat.png (teach path, plants, repeat paths, targets).
name: agri_vtr
plugins: [sgflow_core, sgflow_vtr]
stages:
  teach:
    type: vtr.teach
    params:
      farm_seed: 1
      rows: [0, 1]
      condition: sunny_midday
      experiences: [cloudy_afternoon]
  instructions:
    type: vtr.instructions
    params:
      instructions:
        - inspect plant 4 in line 2
        - inspect the last plant in line 1 and then plant 3 in line 3
        - inspect row 1
        - inspect plant 40 in line 2
        - jump into the sea
  ground:
    type: vtr.ground
    sync: any
    inputs:
      graph: teach.graph
      instruction: instructions.instructions
  repeat:
    type: vtr.repeat
    sync: any
    params:
      farm_seed: 1
      condition: sunny_afternoon
      plot: out/agri_vtr/repeat.png
    inputs:
      graph: teach.graph
      route: ground.route
  results:
    type: core.jsonl_writer
    params: {path: out/agri_vtr/results.jsonl}
    inputs:
      in: repeat.result
