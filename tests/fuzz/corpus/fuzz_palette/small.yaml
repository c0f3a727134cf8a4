# A few classes of the tabletop palette's kinds: one colour, two colours with a mix, a part.
classes:
  - {name: red_block, colors: [[0.800, 0.100, 0.100]], size: [0.050, 0.050, 0.050], top: flat}
  - {name: red_ball, colors: [[0.800, 0.100, 0.100]], size: [0.070, 0.070, 0.070], top: round}
  - {name: apple, colors: [[0.780, 0.100, 0.080], [0.850, 0.650, 0.200]], mix: [0.875, 0.125], size: [0.080, 0.080, 0.075], top: round}
  - {name: microwave, colors: [[0.820, 0.820, 0.840], [0.150, 0.150, 0.170]], size: [0.320, 0.400, 0.260], top: flat, parts: [{name: door, size: [0.300, 0.020, 0.252], state: open}]}
  - {name: bowl, colors: [[0.930, 0.930, 0.930]], size: [0.160, 0.160, 0.060]}
