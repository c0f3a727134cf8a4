# Grounding instructions for `sgflow eval vtr-ground`: ten per linguistic category of paper 004's
# Table I, phrased freely (not the sentences the grammar's tests use), with what each means on the
# evaluation's teach map (rows 0 and 1: Lines 1 to 3, Rows 0 and 1). The expected keyframes are
# computed from the scene graph, as the paper scored them:
#   plant: [line, n]     Plant n of that line (n: a number, or first / middle / last)
#   line: l              the first and last plants' keyframes of Line l
#   row: r               the first and last keyframes driven in Row r
#   fail: true           a refusal
categories:
  DSGC:  # direct scene graph concepts
    - {text: "Inspect the third plant in line 1.", expect: [{plant: [1, 2]}]}
    - {text: "Go to plant 4 in line 2", expect: [{plant: [2, 4]}]}
    - {text: "Please check plant number 7 of line 3.", expect: [{plant: [3, 7]}]}
    - {text: "navigate to the fifth plant on line two", expect: [{plant: [2, 4]}]}
    - {text: "Take a look at plant 10 in planting line 1", expect: [{plant: [1, 10]}]}
    - {text: "Drive to line 3, plant 2.", expect: [{plant: [3, 2]}]}
    - {text: "I need you at the 2nd plant of line 1", expect: [{plant: [1, 1]}]}
    - {text: "Visit plant #12 in line 2", expect: [{plant: [2, 12]}]}
    - {text: "inspect plant twelve of the first line", expect: [{plant: [1, 12]}]}
    - {text: "Head over to the eighth plant in the third line", expect: [{plant: [3, 7]}]}
  CSGC:  # combination of scene graph concepts
    - {text: "Inspect plant 1 in line 1 and plant 5 in line 3", expect: [{plant: [1, 1]}, {plant: [3, 5]}]}
    - {text: "Go to plant 3 in line 2, then plant 9 in line 3.", expect: [{plant: [2, 3]}, {plant: [3, 9]}]}
    - {text: "check the second plant of line 1 followed by the sixth plant of line 2", expect: [{plant: [1, 1]}, {plant: [2, 5]}]}
    - {text: "Visit plants 2 and 6 in line 3", expect: [{plant: [3, 2]}, {plant: [3, 6]}]}
    - {text: "inspect plant 4 of line 1, plant 8 of line 2 and plant 12 of line 3", expect: [{plant: [1, 4]}, {plant: [2, 8]}, {plant: [3, 12]}]}
    - {text: "First look at plant 0 in line 2 and afterwards plant 10 in line 1", expect: [{plant: [2, 0]}, {plant: [1, 10]}]}
    - {text: "Take samples from plant 3 in line 3 and from plant 4 in line 1.", expect: [{plant: [3, 3]}, {plant: [1, 4]}]}
    - {text: "Move to Plant 0 in line 1 and then Plant 4 in line 3", expect: [{plant: [1, 0]}, {plant: [3, 4]}]}
    - {text: "inspect the first plant in line 2 plus the third plant in line 3", expect: [{plant: [2, 0]}, {plant: [3, 2]}]}
    - {text: "go see plant 11 in line 2; after that plant 2 in line 1", expect: [{plant: [2, 11]}, {plant: [1, 2]}]}
  SNI:  # same numerical iteration
    - {text: "Inspect plant 1 in line 1 and plant 1 in line 3", expect: [{plant: [1, 1]}, {plant: [3, 1]}]}
    - {text: "Check plant 5 of line 2 and plant 5 of line 1", expect: [{plant: [2, 5]}, {plant: [1, 5]}]}
    - {text: "go to plant 3 in line 1, then plant 3 in line 2, then plant 3 in line 3", expect: [{plant: [1, 3]}, {plant: [2, 3]}, {plant: [3, 3]}]}
    - {text: "visit the fourth plant in line 3 and the fourth plant in line 2", expect: [{plant: [3, 3]}, {plant: [2, 3]}]}
    - {text: "inspect plant 0 in line 2 and plant 0 in line 3", expect: [{plant: [2, 0]}, {plant: [3, 0]}]}
    - {text: "Look at plant 9 in line 1 and plant 9 in line 3.", expect: [{plant: [1, 9]}, {plant: [3, 9]}]}
    - {text: "check the tenth plant of line 2 and the tenth plant of line 1", expect: [{plant: [2, 9]}, {plant: [1, 9]}]}
    - {text: "inspect plant 6 in line 3 and also plant 6 in line 1", expect: [{plant: [3, 6]}, {plant: [1, 6]}]}
    - {text: "Plant 2 in line 2 and plant 2 in line 1, please", expect: [{plant: [2, 2]}, {plant: [1, 2]}]}
    - {text: "drive to plant 8 of line one and plant 8 of line three", expect: [{plant: [1, 8]}, {plant: [3, 8]}]}
  CR:  # co-reference resolution (first, middle, last)
    - {text: "Inspect the last plant in line 1.", expect: [{plant: [1, last]}]}
    - {text: "Go to the first plant in line 3", expect: [{plant: [3, first]}]}
    - {text: "check the middle plant of line 2", expect: [{plant: [2, middle]}]}
    - {text: "visit the final plant of line 3", expect: [{plant: [3, last]}]}
    - {text: "inspect the plant at the end of line 2", expect: [{plant: [2, last]}]}
    - {text: "Take a look at the plant in the middle of line 1", expect: [{plant: [1, middle]}]}
    - {text: "go to the first and the last plant of line 2", expect: [{plant: [2, first]}, {plant: [2, last]}]}
    - {text: "Inspect the very last plant on the second line", expect: [{plant: [2, last]}]}
    - {text: "navigate to the central plant of line three", expect: [{plant: [3, middle]}]}
    - {text: "check the plant at the start of line 1", expect: [{plant: [1, first]}]}
  SR:  # spatial relation
    - {text: "Inspect line 1.", expect: [{line: 1}]}
    - {text: "check line 3", expect: [{line: 3}]}
    - {text: "Survey the whole of planting line 2", expect: [{line: 2}]}
    - {text: "inspect row 0", expect: [{row: 0}]}
    - {text: "drive down row 1", expect: [{row: 1}]}
    - {text: "Inspect the second line", expect: [{line: 2}]}
    - {text: "go along the first row", expect: [{row: 0}]}
    - {text: "inspect row 0 and the 1 rows following it", expect: [{row: 0}, {row: 1}]}
    - {text: "Monitor line 1 and line 3", expect: [{line: 1}, {line: 3}]}
    - {text: "scan the last line", expect: [{line: 3}]}
  DCWC:  # direct scene graph concept with context
    - {text: "Carry berries to the first plant in line 1", expect: [{plant: [1, 0]}]}
    - {text: "Bring the water can to plant 6 in line 2", expect: [{plant: [2, 6]}]}
    - {text: "Take a soil sample next to plant 3 of line 3", expect: [{plant: [3, 3]}]}
    - {text: "Spray fertiliser on the last plant in line 2", expect: [{plant: [2, last]}]}
    - {text: "Deliver the empty crate to plant 9 in line 1", expect: [{plant: [1, 9]}]}
    - {text: "photograph the leaves of plant 5 in line 3 for disease", expect: [{plant: [3, 5]}]}
    - {text: "Pick the ripe fruit from the second plant in line 2", expect: [{plant: [2, 1]}]}
    - {text: "Measure the height of plant 11 in line 1", expect: [{plant: [1, 11]}]}
    - {text: "Check for pests on the middle plant of line 3", expect: [{plant: [3, middle]}]}
    - {text: "Take the harvest basket to plant 0 in line 3", expect: [{plant: [3, 0]}]}
  FAIL:  # failure
    - {text: "Jump into the sea.", expect: fail}
    - {text: "Make me a cup of coffee", expect: fail}
    - {text: "inspect plant 99 in line 1", expect: fail}
    - {text: "go to line 7", expect: fail}
    - {text: "inspect row 5", expect: fail}
    - {text: "Inspect plant 3", expect: fail}
    - {text: "fly to the moon and back", expect: fail}
    - {text: "check plant 2 in row 1", expect: fail}
    - {text: "Sing a song", expect: fail}
    - {text: "drive to the barn", expect: fail}
