# A crowded table (16 objects, stacks and containers) for the perception benchmarks: per-frame latency
# of detector, tracker and 2DSGG with 10-20 objects in view. Not one of the five tasks.
world: tabletop
name: crowded
objects:
  - {class: bowl, at: [0.62, -0.30]}
  - {class: kiwi, in: bowl_1}
  - {class: box, at: [0.70, 0.30], yaw_deg: 15}
  - {class: lemon, in: box_1}
  - {class: block, color: red, at: [0.36, -0.10]}
  - {class: block, color: green, on: red_block_1}
  - {class: block, color: blue, at: [0.36, 0.06], yaw_deg: 30}
  - {class: cylinder, color: yellow, at: [0.48, 0.12]}
  - {class: cylinder, color: purple, at: [0.30, 0.24]}
  - {class: ball, color: cyan, at: [0.46, -0.03]}
  - {class: apple, at: [0.30, -0.30]}
  - {class: orange, at: [0.86, -0.05]}
  - {class: block, color: white, at: [0.56, 0.02], yaw_deg: 45}
  - {class: block, color: black, at: [0.82, 0.12]}
  - {class: ball, color: pink, at: [0.26, 0.46]}
  - {class: cylinder, color: red, at: [0.86, -0.45]}
