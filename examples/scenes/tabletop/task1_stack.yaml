# Tabletop task 1 (single instance): stack one block on another. Needs `on`.
# Positions are bottom centres in the robot base frame (metres, x away from the robot, z up from the table top).
world: tabletop
task:
  id: task1_stack
  title: Put the red block on the blue block
  instructions:
    - put the red block on the blue block
    - stack the red block on top of the blue block
    - place the red block onto the blue one
  goal:
    - [red_block_1, on, blue_block_1]
objects:
  - {class: block, color: red, at: [0.42, 0.18], yaw_deg: 10}
  - {class: block, color: blue, at: [0.56, -0.14], yaw_deg: -20}
  - {class: block, color: green, at: [0.70, 0.26]}
  - {class: bowl, at: [0.74, -0.32]}
single_view:
  eye: [0.05, 0.0, 0.32]
  look_at: [0.55, 0.0, 0.03]
