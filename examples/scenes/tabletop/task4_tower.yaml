# Tabletop task 4: a three-block tower. Needs `on` and `under`.
world: tabletop
task:
  id: task4_tower
  title: Build a red-green-yellow tower
  instructions:
    - build a tower with the red block at the bottom, then the green block, then the yellow block
    - stack the green block on the red block and the yellow block on the green block
    - make a tower of red, green and yellow blocks with red at the bottom and yellow on top
  goal:
    - [green_block_1, on, red_block_1]
    - [yellow_block_1, on, green_block_1]
    - [red_block_1, under, green_block_1]
    - [green_block_1, under, yellow_block_1]
    - [red_block_1, under, yellow_block_1]
objects:
  - {class: block, color: red, at: [0.52, -0.10]}
  - {class: block, color: green, at: [0.40, 0.22], yaw_deg: 25}
  - {class: block, color: yellow, at: [0.68, 0.26], yaw_deg: -15}
  - {class: block, color: blue, at: [0.72, -0.30]}
  - {class: cylinder, color: purple, at: [0.30, -0.28]}
single_view:
  eye: [0.05, 0.02, 0.22]
  look_at: [0.55, -0.05, 0.04]
  occluders:
    - {class: cereal_box, at: [0.34, -0.07], yaw_deg: 0}
