# Identity is hard (issue 18): two red blocks in a stack with a third beside it, red look-alikes (a
# cylinder and a ball), two green cylinders side by side, and blocks near the table's sides that the
# sweep sees only from some of its views. Not one of the five tasks; `sgflow eval fragmentation` measures it.
world: tabletop
name: identity_blocks
objects:
  - {class: block, color: red, at: [0.50, -0.05]}
  - {class: block, color: red, on: red_block_1}
  - {class: block, color: red, at: [0.50, 0.03], yaw_deg: 20}
  - {class: cylinder, color: red, at: [0.58, -0.10]}
  - {class: ball, color: red, at: [0.42, 0.07]}
  - {class: cylinder, color: green, at: [0.70, 0.12]}
  - {class: cylinder, color: green, at: [0.70, 0.20]}
  - {class: block, color: blue, at: [0.36, 0.50], yaw_deg: 35}
  - {class: block, color: blue, at: [0.80, -0.50]}
  - {class: box, at: [0.32, -0.40], yaw_deg: 10}
  - {class: block, color: yellow, in: box_1}
