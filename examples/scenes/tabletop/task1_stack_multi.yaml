# Tabletop task 1 (multi-instance): several blocks per colour, each red block onto its blue block.
world: tabletop
task:
  id: task1_stack_multi
  title: Put each red block on a blue block
  instructions:
    - put each red block on a blue block
    - stack the red blocks on the blue blocks
    - place every red block on top of a blue one
  goal:
    - [red_block_1, on, blue_block_1]
    - [red_block_2, on, blue_block_2]
objects:
  - {class: block, color: red, at: [0.40, 0.20], yaw_deg: 15}
  - {class: block, color: red, at: [0.63, 0.30], yaw_deg: -5}
  - {class: block, color: blue, at: [0.50, -0.12]}
  - {class: block, color: blue, at: [0.72, -0.26], yaw_deg: 30}
  - {class: block, color: green, at: [0.34, -0.30]}
  - {class: block, color: green, at: [0.80, 0.05], yaw_deg: 40}
single_view:
  eye: [0.05, 0.0, 0.32]
  look_at: [0.55, 0.0, 0.03]
