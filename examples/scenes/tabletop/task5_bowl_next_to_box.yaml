# Tabletop task 5: the orange into the bowl that stands next to the box. Needs `in` and `next_to`
# (the instruction picks one of two bowls by where it stands, and that must stay true).
world: tabletop
task:
  id: task5_bowl_next_to_box
  title: Put the orange in the bowl next to the box
  instructions:
    - put the orange in the bowl next to the box
    - place the orange into the bowl that is beside the box
    - the orange goes in the bowl by the box
  goal:
    - [orange_1, in, bowl_1]
    - [bowl_1, next_to, box_1]
objects:
  - {class: box, at: [0.72, 0.27]}
  - {class: bowl, at: [0.72, 0.0]}
  - {class: bowl, at: [0.44, -0.32]}
  - {class: orange, at: [0.40, 0.22]}
  - {class: ball, color: green, at: [0.30, -0.04]}
randomize:
  fixed: [box_1, bowl_1, bowl_2]
single_view:
  eye: [0.05, -0.30, 0.28]
  look_at: [0.65, 0.12, 0.04]
  occluders:
    - {class: cereal_box, at: [0.50, -0.06], yaw_deg: -30}
