# Tabletop task 3: the kiwi into the microwave. Needs `in`, and the door opened first.
world: tabletop
task:
  id: task3_microwave
  title: Put the kiwi in the microwave
  instructions:
    - put the kiwi in the microwave
    - place the kiwi inside the microwave
    - heat up the kiwi in the microwave
  goal:
    - [kiwi_1, in, microwave_1]
objects:
  - {class: microwave, at: [0.78, -0.20], door: closed}
  - {class: kiwi, at: [0.36, 0.24], yaw_deg: 20}
  - {class: lemon, at: [0.52, 0.36], yaw_deg: -40}
  - {class: block, color: red, at: [0.30, -0.10]}
randomize:
  fixed: [microwave_1]
# The harsh single-view setting: a fixed camera with a cereal box hiding the microwave's opening.
single_view:
  eye: [0.10, 0.35, 0.30]
  look_at: [0.62, -0.12, 0.06]
  occluders:
    - {class: cereal_box, at: [0.46, 0.0], yaw_deg: 30}
