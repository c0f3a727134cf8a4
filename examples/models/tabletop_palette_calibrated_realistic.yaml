# detector.segment classes calibrated from rendered training episodes (580 frames):
# sgflow train palette --episodes 40 --profile realistic --denoise --fit-plane --out examples/models/tabletop_palette_calibrated_realistic.yaml
# colours and sizes measured on the labelled instances; names, top kinds, parts and colour counts from examples/models/tabletop_palette.yaml
# left out (seen in fewer than 3 frames, or never whole): purple_block white_block black_block pink_block cyan_block red_cylinder green_cylinder blue_cylinder yellow_cylinder white_cylinder black_cylinder pink_cylinder cyan_cylinder red_ball blue_ball yellow_ball purple_ball white_ball black_ball pink_ball cyan_ball cereal_box
classes:
  - {name: red_block, colors: [[0.860, 0.110, 0.105]], size: [0.085, 0.070, 0.051], top: flat}
  - {name: green_block, colors: [[0.114, 0.687, 0.210]], size: [0.081, 0.071, 0.051], top: flat}
  - {name: blue_block, colors: [[0.114, 0.269, 0.814]], size: [0.083, 0.069, 0.051], top: flat}
  - {name: yellow_block, colors: [[0.991, 0.873, 0.104]], size: [0.079, 0.066, 0.051], top: flat}
  - {name: purple_cylinder, colors: [[0.522, 0.206, 0.637]], size: [0.077, 0.067, 0.071], top: flat}
  - {name: green_ball, colors: [[0.111, 0.687, 0.207]], size: [0.090, 0.071, 0.062], top: round}
  - {name: kiwi, colors: [[0.489, 0.350, 0.174], [0.270, 0.195, 0.097]], mix: [0.697, 0.303], size: [0.090, 0.070, 0.060], top: round}
  - {name: apple, colors: [[0.822, 0.108, 0.085], [0.852, 0.601, 0.187]], mix: [0.926, 0.074], size: [0.095, 0.083, 0.068], top: round}
  - {name: orange, colors: [[1.000, 0.534, 0.050], [0.417, 0.228, 0.025]], mix: [0.751, 0.249], size: [0.097, 0.079, 0.070], top: round}
  - {name: lemon, colors: [[1.000, 0.900, 0.148], [0.417, 0.378, 0.069]], mix: [0.781, 0.219], size: [0.089, 0.075, 0.060], top: round}
  - {name: bowl, colors: [[0.974, 0.957, 0.867]], size: [0.256, 0.246, 0.070], top: any}
  - {name: box, colors: [[0.641, 0.469, 0.281]], size: [0.240, 0.227, 0.080], top: any}
  - {name: microwave, colors: [[0.940, 0.921, 0.911], [0.447, 0.440, 0.439], [0.212, 0.211, 0.223]], size: [0.420, 0.369, 0.248], top: flat, parts: [{name: door, size: [0.300, 0.020, 0.252], state: open}]}
