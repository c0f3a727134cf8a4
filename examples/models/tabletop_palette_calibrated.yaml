# detector.segment classes calibrated from rendered training episodes (928 frames):
# sgflow train palette --episodes 40 --out examples/models/tabletop_palette_calibrated.yaml
# colours and sizes measured on the labelled instances; names, top kinds, parts and colour counts from examples/models/tabletop_palette.yaml
# left out (seen in fewer than 3 frames, or never whole): purple_block white_block black_block pink_block cyan_block red_cylinder green_cylinder blue_cylinder yellow_cylinder white_cylinder black_cylinder pink_cylinder cyan_cylinder red_ball blue_ball yellow_ball purple_ball white_ball black_ball pink_ball cyan_ball cereal_box
classes:
  - {name: red_block, colors: [[0.801, 0.097, 0.094]], size: [0.050, 0.050, 0.050], top: flat}
  - {name: green_block, colors: [[0.100, 0.637, 0.190]], size: [0.050, 0.050, 0.050], top: flat}
  - {name: blue_block, colors: [[0.099, 0.242, 0.755]], size: [0.050, 0.050, 0.050], top: flat}
  - {name: yellow_block, colors: [[0.949, 0.834, 0.094]], size: [0.050, 0.050, 0.050], top: flat}
  - {name: purple_cylinder, colors: [[0.496, 0.194, 0.611]], size: [0.060, 0.056, 0.070], top: flat}
  - {name: green_ball, colors: [[0.102, 0.649, 0.193]], size: [0.066, 0.057, 0.051], top: round}
  - {name: kiwi, colors: [[0.468, 0.337, 0.167], [0.283, 0.202, 0.097]], mix: [0.643, 0.357], size: [0.070, 0.056, 0.043], top: round}
  - {name: apple, colors: [[0.793, 0.100, 0.077], [0.873, 0.655, 0.195]], mix: [0.876, 0.124], size: [0.076, 0.067, 0.054], top: round}
  - {name: orange, colors: [[0.983, 0.517, 0.047], [0.405, 0.215, 0.020]], mix: [0.754, 0.246], size: [0.071, 0.064, 0.052], top: round}
  - {name: lemon, colors: [[0.987, 0.886, 0.142], [0.439, 0.399, 0.065]], mix: [0.757, 0.243], size: [0.078, 0.057, 0.043], top: round}
  - {name: bowl, colors: [[0.898, 0.883, 0.797]], size: [0.241, 0.239, 0.070], top: any}
  - {name: box, colors: [[0.620, 0.453, 0.270]], size: [0.193, 0.160, 0.080], top: any}
  - {name: microwave, colors: [[0.818, 0.801, 0.792], [0.409, 0.402, 0.402], [0.242, 0.241, 0.253]], size: [0.397, 0.317, 0.247], top: flat, parts: [{name: door, size: [0.300, 0.020, 0.252], state: open}]}
