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
  # ---- Issue 17 item 6: 106 new phrasings, written 2026-12-18 14:40-14:50 UTC by the issue-17 grounding
  # session from the farm's meaning (Lines 1-3, Rows 0-1), before the grammar was extended for them.
  # Extra target forms: {plants: [line, from, to]} every plant from..to of that line (first / last
  # allowed), {plants: [line, from, to, step]} every step-th one from `from`, and `except: [n, ...]`
  # beside plants: to leave plants out. Split (all categories): an item's 0-based position in its
  # category, even -> dev, odd -> test (instruction_set.cpp, split_of); assigned by position, never by
  # results.
  CONJ:  # conjunctions of lines and of plants across lines
    - {text: "inspect lines 2 and 3", expect: [{line: 2}, {line: 3}]}
    - {text: "check plant 4 in both line 1 and line 2", expect: [{plant: [1, 4]}, {plant: [2, 4]}]}
    - {text: "survey lines 1 and 2", expect: [{line: 1}, {line: 2}]}
    - {text: "look at plant 6 in lines 1 and 3", expect: [{plant: [1, 6]}, {plant: [3, 6]}]}
    - {text: "drive along lines 1, 2 and 3", expect: [{line: 1}, {line: 2}, {line: 3}]}
    - {text: "inspect plant 2 of both lines 2 and 3", expect: [{plant: [2, 2]}, {plant: [3, 2]}]}
    - {text: "scan line 3 as well as line 1", expect: [{line: 3}, {line: 1}]}
    - {text: "visit plant 9 in each of lines 1, 2 and 3", expect: [{plant: [1, 9]}, {plant: [2, 9]}, {plant: [3, 9]}]}
    - {text: "check lines one and three", expect: [{line: 1}, {line: 3}]}
    - {text: "photograph plant 5 on line 2 and on line 3", expect: [{plant: [2, 5]}, {plant: [3, 5]}]}
    - {text: "Monitor the first and second lines", expect: [{line: 1}, {line: 2}]}
    - {text: "go to the third plant in lines 1 and 2", expect: [{plant: [1, 2]}, {plant: [2, 2]}]}
    - {text: "inspect line 2 and line 3 and line 1", expect: [{line: 2}, {line: 3}, {line: 1}]}
    - {text: "check plants 1 and 7 in line 1 and plant 3 in line 2", expect: [{plant: [1, 1]}, {plant: [1, 7]}, {plant: [2, 3]}]}
    - {text: "walk lines 3 and 2", expect: [{line: 3}, {line: 2}]}
    - {text: "sample plant 0 in both the first and the last line", expect: [{plant: [1, 0]}, {plant: [3, 0]}]}
    - {text: "inspect all three lines", expect: [{line: 1}, {line: 2}, {line: 3}]}
    - {text: "check plant 11 in line 1 and line 2", expect: [{plant: [1, 11]}, {plant: [2, 11]}]}
    - {text: "look over lines 1 and 3, please", expect: [{line: 1}, {line: 3}]}
    - {text: "inspect the last plant of lines 1 and 2", expect: [{plant: [1, last]}, {plant: [2, last]}]}
  RANGE:  # ranges of plants
    - {text: "inspect plants 3 to 6 of line 2", expect: [{plants: [2, 3, 6]}]}
    - {text: "check plants 0 through 4 in line 1", expect: [{plants: [1, 0, 4]}]}
    - {text: "visit plants 5-8 in line 3", expect: [{plants: [3, 5, 8]}]}
    - {text: "look at every plant from plant 2 to plant 5 in line 1", expect: [{plants: [1, 2, 5]}]}
    - {text: "inspect the plants between plant 7 and plant 10 of line 2", expect: [{plants: [2, 7, 10]}]}
    - {text: "survey plants 1 to 3 on line three", expect: [{plants: [3, 1, 3]}]}
    - {text: "go through plants 9 to 12 in the second line", expect: [{plants: [2, 9, 12]}]}
    - {text: "check the first five plants of line 1", expect: [{plants: [1, 0, 4]}]}
    - {text: "inspect plants 10 to 13 of line 3", expect: [{plants: [3, 10, 13]}]}
    - {text: "inspect every plant in line 2", expect: [{plants: [2, first, last]}]}
    - {text: "check all the plants of line 1", expect: [{plants: [1, first, last]}]}
    - {text: "spray plants 4 until 7 in line 3", expect: [{plants: [3, 4, 7]}]}
    - {text: "inspect plants 2 to 4 in line 1 and plants 6 to 8 in line 2", expect: [{plants: [1, 2, 4]}, {plants: [2, 6, 8]}]}
    - {text: "look at each plant on line 3", expect: [{plants: [3, first, last]}]}
    - {text: "check plant 1 to plant 4 of line 2", expect: [{plants: [2, 1, 4]}]}
    - {text: "inspect the first three plants in line 3", expect: [{plants: [3, 0, 2]}]}
    - {text: "visit plants six to nine of line one", expect: [{plants: [1, 6, 9]}]}
    - {text: "inspect plants 3 to 5 in lines 1 and 2", expect: [{plants: [1, 3, 5]}, {plants: [2, 3, 5]}]}
  ALT:  # every other / every n-th plant
    - {text: "inspect every other plant of line 1", expect: [{plants: [1, first, last, 2]}]}
    - {text: "check every second plant in line 2", expect: [{plants: [2, first, last, 2]}]}
    - {text: "visit every third plant of line 3", expect: [{plants: [3, first, last, 3]}]}
    - {text: "inspect every other plant from plant 3 to plant 9 in line 2", expect: [{plants: [2, 3, 9, 2]}]}
    - {text: "sample alternate plants along line 1", expect: [{plants: [1, first, last, 2]}]}
    - {text: "look at every other plant in line 3", expect: [{plants: [3, first, last, 2]}]}
    - {text: "check every 4th plant of line 1", expect: [{plants: [1, first, last, 4]}]}
    - {text: "inspect every second plant of line 2 between plants 2 and 10", expect: [{plants: [2, 2, 10, 2]}]}
    - {text: "inspect every other plant in lines 1 and 2", expect: [{plants: [1, first, last, 2]}, {plants: [2, first, last, 2]}]}
    - {text: "photograph every third plant on the second line", expect: [{plants: [2, first, last, 3]}]}
    - {text: "check every other plant of line 3 starting at plant 1", expect: [{plants: [3, 1, last, 2]}]}
    - {text: "visit every fifth plant in line 1", expect: [{plants: [1, first, last, 5]}]}
    - {text: "go to every other plant among plants 0 to 6 of line 3", expect: [{plants: [3, 0, 6, 2]}]}
    - {text: "water every second plant in line three", expect: [{plants: [3, first, last, 2]}]}
  EXCL:  # exclusions
    - {text: "inspect all of line 3 except plant 2", expect: [{plants: [3, first, last], except: [2]}]}
    - {text: "check every plant in line 1 except plant 0", expect: [{plants: [1, first, last], except: [0]}]}
    - {text: "visit all plants of line 2 but plant 5", expect: [{plants: [2, first, last], except: [5]}]}
    - {text: "inspect plants 2 to 8 of line 1 except plant 4", expect: [{plants: [1, 2, 8], except: [4]}]}
    - {text: "check all of line 2 apart from plants 3 and 7", expect: [{plants: [2, first, last], except: [3, 7]}]}
    - {text: "look at every plant on line 3 excluding plant 10", expect: [{plants: [3, first, last], except: [10]}]}
    - {text: "inspect lines 1 and 2 but not line 3", expect: [{line: 1}, {line: 2}]}
    - {text: "survey plants 0 to 5 in line 3 other than plant 1", expect: [{plants: [3, 0, 5], except: [1]}]}
    - {text: "inspect all lines except line 2", expect: [{line: 1}, {line: 3}]}
    - {text: "check all of line 1 except the first plant", expect: [{plants: [1, first, last], except: [first]}]}
    - {text: "visit plants 4 to 9 of line 2, skipping plant 6", expect: [{plants: [2, 4, 9], except: [6]}]}
    - {text: "inspect every plant of line 2 except plants 0, 1 and 2", expect: [{plants: [2, first, last], except: [0, 1, 2]}]}
    - {text: "check plants 1 to 6 of line 3 without plant 3", expect: [{plants: [3, 1, 6], except: [3]}]}
    - {text: "inspect the whole of line 1 except the last plant", expect: [{plants: [1, first, last], except: [last]}]}
    - {text: "inspect all plants in line 3 except plants 4 to 6", expect: [{plants: [3, first, last], except: [4, 5, 6]}]}
    - {text: "check every line except the first", expect: [{line: 2}, {line: 3}]}
  PARA:  # paraphrases of single and combined targets
    - {text: "could you have a look at the sixth plant along line 3?", expect: [{plant: [3, 5]}]}
    - {text: "line 2, plant 7: inspect it", expect: [{plant: [2, 7]}]}
    - {text: "I'd like the robot at plant eleven on line one", expect: [{plant: [1, 11]}]}
    - {text: "head to plant 3 on the middle line", expect: [{plant: [2, 3]}]}
    - {text: "your next stop is plant 8 of line 3", expect: [{plant: [3, 8]}]}
    - {text: "inspect the plant numbered 6 in line 1", expect: [{plant: [1, 6]}]}
    - {text: "please survey row 1", expect: [{row: 1}]}
    - {text: "travel along the second row", expect: [{row: 1}]}
    - {text: "examine the last plant of the last line", expect: [{plant: [3, last]}]}
    - {text: "check on plant 2 within line 2", expect: [{plant: [2, 2]}]}
    - {text: "go and see plant 10 of line 3 and then plant 1 of line 1", expect: [{plant: [3, 10]}, {plant: [1, 1]}]}
    - {text: "first plant 5 on line 1, next plant 7 on line 2", expect: [{plant: [1, 5]}, {plant: [2, 7]}]}
    - {text: "the middle plant of the first line needs checking", expect: [{plant: [1, middle]}]}
    - {text: "inspect rows 0 and 1", expect: [{row: 0}, {row: 1}]}
    - {text: "inspect the 4th plant of line 2 and the 9th of line 3", expect: [{plant: [2, 3]}, {plant: [3, 8]}]}
    - {text: "drive through both rows", expect: [{row: 0}, {row: 1}]}
    - {text: "check line 1's plant 3", expect: [{plant: [1, 3]}]}
    - {text: "move on to plant 12 in line 2 once you are done with plant 4 in line 2", expect: [{plant: [2, 4]}, {plant: [2, 12]}]}
  REFUSE:  # should be refused
    - {text: "inspect lines 2 and 5", expect: fail}
    - {text: "check every other plant", expect: fail}
    - {text: "inspect plants 3 to 6", expect: fail}
    - {text: "inspect plants 10 to 60 of line 1", expect: fail}
    - {text: "check plant 4 in both line 1 and line 9", expect: fail}
    - {text: "inspect all of row 1 except plant 2", expect: fail}
    - {text: "visit plant 7 of line 0", expect: fail}
    - {text: "inspect every other plant of line 6", expect: fail}
    - {text: "paint the greenhouse", expect: fail}
    - {text: "check plants 2 and 50 in line 3", expect: fail}
    - {text: "inspect plant 3 in rows 0 and 1", expect: fail}
    - {text: "go to row 3 and the 2 rows following it", expect: fail}
    - {text: "check the 80th plant of line 2", expect: fail}
    - {text: "mow the lawn and water the tomatoes", expect: fail}
    - {text: "inspect the fourth line", expect: fail}
    - {text: "count the clouds", expect: fail}
