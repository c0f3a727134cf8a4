# Tabletop task 2 (multi-instance): two kiwis into the bowl, with an apple that stays out.
world: tabletop
task:
  id: task2_fruit_bowl_multi
  title: Put the kiwis in the bowl
  instructions:
    - put the kiwis in the bowl
    - place both kiwis into the bowl
    - put every kiwi in the bowl
  goal:
    - [kiwi_1, in, bowl_1]
    - [kiwi_2, in, bowl_1]
objects:
  - {class: bowl, at: [0.64, 0.0]}
  - {class: kiwi, at: [0.38, 0.22], yaw_deg: 30}
  - {class: kiwi, at: [0.46, -0.28], yaw_deg: -60}
  - {class: apple, at: [0.80, 0.30]}
  - {class: lemon, at: [0.36, -0.02], yaw_deg: 90}
single_view:
  eye: [0.05, 0.0, 0.32]
  look_at: [0.55, 0.0, 0.03]
