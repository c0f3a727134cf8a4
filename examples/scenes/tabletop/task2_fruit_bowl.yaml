# Tabletop task 2 (single instance): fruit into a bowl. Needs `in`.
world: tabletop
task:
  id: task2_fruit_bowl
  title: Put the kiwi and the apple in the bowl
  instructions:
    - put the kiwi and the apple in the bowl
    - place the kiwi and the apple into the bowl
    - move the apple and the kiwi to the bowl
  goal:
    - [kiwi_1, in, bowl_1]
    - [apple_1, in, bowl_1]
objects:
  - {class: bowl, at: [0.64, 0.0]}
  - {class: kiwi, at: [0.40, 0.24], yaw_deg: 30}
  - {class: apple, at: [0.44, -0.26]}
  - {class: orange, at: [0.80, 0.32]}
  - {class: block, color: yellow, at: [0.78, -0.30]}
single_view:
  eye: [0.05, 0.0, 0.32]
  look_at: [0.55, 0.0, 0.03]
