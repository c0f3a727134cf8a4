# Identity is hard (issue 18): same-class instances close together and look-alike classes. Three apples
# (two in the bowl, one beside it), a red ball the size and colour of an apple, two lemons beside a
# yellow ball, and an orange. Not one of the five tasks; `sgflow eval fragmentation` measures it.
world: tabletop
name: identity_fruit
objects:
  - {class: bowl, at: [0.58, -0.12]}
  - {class: apple, in: bowl_1, at: [0.545, -0.12]}
  - {class: apple, in: bowl_1, at: [0.625, -0.10]}
  - {class: apple, at: [0.44, -0.32]}
  - {class: ball, color: red, at: [0.40, -0.20]}
  - {class: lemon, at: [0.40, 0.16], yaw_deg: 80}
  - {class: lemon, at: [0.50, 0.20], yaw_deg: 10}
  - {class: ball, color: yellow, at: [0.42, 0.28]}
  - {class: orange, at: [0.78, 0.22]}
