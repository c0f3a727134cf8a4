# The scenes of the atomic planner's instruction sets (instructions.yaml, independent.yaml): every
# instruction of a set is planned from each scene it names (all three when it names none), the plan is
# executed in the simulator, and the judge (judge/atomic_judge.cpp) checks the instruction's goal
# predicates on the final state. Every catalogue object is in every scene; what differs is where things
# are, what holds water, what is clean, what the gripper holds and what stands in front of what.
# Containers and fruits are dirty unless `clean: true`. `on` is what a thing stands on or is in; a held
# thing has none. in_front: [obstacle, target]: the target is reached only after the obstacle is pushed.
scenes:
  a:
    things:
      - {id: plate, x: -0.50, color: white, on: table}
      - {id: bowl, x: -0.38, color: blue, on: table}
      - {id: cup, x: -0.26, color: red, on: table}
      - {id: kettle, x: -0.14, color: silver, on: table, content: water}
      - {id: sponge, x: -0.02, color: yellow, on: table}
      - {id: lid, x: 0.06, color: silver, on: kettle}
      - {id: banana, x: 0.18, color: yellow, on: table}
      - {id: apple, x: 0.28, color: green, on: plate}
      - {id: orange, x: 0.38, color: orange, on: table}
      - {id: pear, x: 0.46, color: green, on: table}
      - {id: lime, x: 0.55, color: green, on: bowl}
    in_front: [[cup, kettle]]
  b:
    things:
      - {id: plate, x: 0.40, color: white, on: table}
      - {id: bowl, x: -0.45, color: blue, on: table}
      - {id: cup, x: 0.05, color: red, on: table, content: water}
      - {id: kettle, x: 0.55, color: silver, on: table}
      - {id: sponge, x: -0.30, color: yellow, on: table}
      - {id: lid, x: 0.25, color: silver, on: table}
      - {id: banana, x: -0.44, color: yellow, on: bowl}
      - {id: apple, x: -0.15, color: red, on: table}
      - {id: orange, x: 0.41, color: orange, on: plate}
      - {id: pear, x: 0.39, color: green, on: plate}
      - {id: lime, x: 0.15, color: green, on: table}
    in_front: [[sponge, bowl]]
  c:
    things:
      - {id: plate, x: -0.05, color: white, on: table}
      - {id: bowl, x: 0.30, color: blue, on: table, clean: true}
      - {id: cup, x: -0.40, color: red, on: table, content: water}
      - {id: kettle, x: 0.50, color: silver, on: table, content: water}
      - {id: sponge, x: 0.10, color: yellow, on: table}
      - {id: lid, x: -0.25, color: silver, on: table}
      - {id: banana, x: -0.55, color: yellow, on: table}
      - {id: apple, x: 0.20, color: green, on: table}
      - {id: orange, x: 0.00, color: orange}
      - {id: pear, x: 0.40, color: green, on: table}
      - {id: lime, x: -0.15, color: green, on: table}
    holding: orange
