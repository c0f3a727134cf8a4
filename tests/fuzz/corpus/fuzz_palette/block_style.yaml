classes:
  - name: kiwi
    colors:
      - [0.45, 0.33, 0.15]
    size: [0.06, 0.05, 0.05]
    top: round
  - name: box
    colors: [[0.6, 0.45, 0.3], [0.2, 0.2, 0.2]]
    mix: [0.9, 0.1]
    size: [0.2, 0.15, 0.1]
    top: flat
