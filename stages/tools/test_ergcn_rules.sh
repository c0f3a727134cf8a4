#!/bin/sh
# The rule baselines of sgflow eval ergcn on a hand-made dataset whose figures are worked out by hand.
# Every graph holds three same-class pairs: (1, 2) one object seen twice (disjoint intervals, 1 cm apart),
# (3, 4) two objects seen together (overlapping intervals, 50 cm apart), (5, 6) two objects seen one after
# the other (disjoint intervals, 80 cm apart). So: never merge 2/3 right, F1 0; disjoint intervals merges
# (1, 2) and (5, 6): 2/3 right, F1 = 2 * 1 / (1 + 2) = 0.667; a distance threshold fitted anywhere in
# (0.01, 0.5) is always right (1.0, F1 1.0), and so is disjoint + distance.
eval_cli="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
node() { printf '{"class":"cup","id":%s,"position":[%s,0,0],"t_start":%s,"t_end":%s,"truth":"%s"}' "$1" "$2" "$3" "$4" "$5"; }
for g in 1 2 3 4 5 6; do
  printf '{"source":"hand-made %s","edges":[],"nodes":[%s,%s,%s,%s,%s,%s],"pairs":[{"s":1,"o":2,"y":1},{"s":3,"o":4,"y":0},{"s":5,"o":6,"y":0}]}\n' "$g" \
    "$(node 1 0.00 0 1 a)" "$(node 2 0.01 2 3 a)" "$(node 3 1.00 0 3 b)" "$(node 4 1.50 1 2 c)" "$(node 5 3.00 0 1 d)" "$(node 6 3.80 2 3 e)"
done > "$dir/graphs.jsonl"
table=$("$eval_cli" ergcn --data "$dir" --folds 3 --seeds 2 --rules-only) || exit 1
echo "$table"
check() { echo "$table" | grep -Eq "$1" || { echo "expected a line matching: $1"; exit 1; }; }
check '^  never merge +\| +0\.6667 0\.000 +0\.6667 0\.000 *$'
check '^  distance < fitted threshold +\| +1\.0000 1\.000 +1\.0000 1\.000 *$'
check '^  disjoint intervals +\| +0\.6667 0\.667 +0\.6667 0\.667 *$'
check '^  disjoint intervals \+ distance +\| +1\.0000 1\.000 +1\.0000 1\.000 *$'
check 'fitted thresholds \(mean\): distance 0\.255 m, disjoint \+ distance 0\.405 m'
echo "eval ergcn: the rule baselines match the hand-worked figures"
