#!/bin/sh
# sgflow eval sgg2d --relations on files written here.
#   usage: test_eval_relations.sh SGFLOW_EVAL
# 1. The hand-made set of stages/sgg2d/test_relation_dataset.cpp (whose comments work out the geometric
#    verdicts from the rules) with its mapping file: sgg2d.geometric per relation as computed by hand
#    there (on P 2/3 R 2/3; next_to P 3/5 R 1, F1 0.75; in and under 1; micro P 0.7 R 0.875 F1 0.778),
#    the baselines, and a row per relation for sgg2d.learned (the shipped model; its figures are what
#    it gives, not worked out by hand).
# 2. --json, --stage, --unmapped ignore.
# 3. Bad input: exit 1 with the file and the JSON path or predicate named; usage errors exit 2.
eval_cli="$1"
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

cat > "$d/relations.json" <<'EOF'
{"images": [
 {"id": "stack", "width": 640, "height": 480, "objects": [
   {"id": 1, "class": "red_block", "box": [297.7, 338.2, 44.6, 44.6], "centroid": [0.5, 0, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 2, "class": "blue_block", "box": [297.7, 293.6, 44.6, 44.6], "centroid": [0.5, 0, 0.09375], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 3, "class": "green_block", "box": [208.4, 338.2, 44.6, 44.6], "centroid": [0.5, 0.125, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 4, "class": "lemon", "box": [538.0, 304.0, 29.1, 29.1], "centroid": [0.875, -0.5, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 1.075}],
  "relations": [{"subject": 2, "predicate": "on top of", "object": 1}, {"subject": 1, "predicate": "below", "object": 2},
                {"subject": 3, "predicate": "beside", "object": 1}, {"subject": 4, "predicate": "left of", "object": 1}]},
 {"id": "bowl", "width": 640, "height": 480, "objects": [
   {"id": 10, "class": "bowl", "box": [230.7, 338.2, 178.6, 44.6], "centroid": [0.5, 0, 0.03125], "extent": [0.25, 0.25, 0.0625], "depth": 0.7},
   {"id": 11, "class": "kiwi", "box": [297.7, 327.1, 44.6, 44.6], "centroid": [0.5, 0, 0.046875], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7},
   {"id": 12, "class": "apple", "box": [119.1, 338.2, 44.6, 44.6], "centroid": [0.5, 0.25, 0.03125], "extent": [0.0625, 0.0625, 0.0625], "depth": 0.7}],
  "relations": [{"subject": 11, "predicate": "inside", "object": 10}, {"subject": 11, "predicate": "on top of", "object": 10},
                {"subject": 12, "predicate": "beside", "object": 10}, {"subject": 10, "predicate": "beside", "object": 12}]},
 {"id": "photo", "objects": [
   {"id": 1, "class": "cup", "box": [140, 100, 40, 50]},
   {"id": 2, "class": "table", "box": [40, 150, 400, 200]}],
  "relations": [{"subject": 1, "predicate": "on top of", "object": 2}]}]}
EOF
cat > "$d/predicates.yaml" <<'EOF'
# the dataset's predicate: the stages' relation (on, next_to, in, under) or ignore
on top of: on
below: under
beside: next_to
inside: in
left of: ignore
EOF

table=$("$eval_cli" sgg2d --relations "$d/relations.json" --mapping "$d/predicates.yaml") || fail "exit $?"
echo "$table"
row() {  # row CLASSIFIER RELATION REST (a regular expression for the numbers)
  echo "$table" | grep -Eq "^  $1 +$2 +$3\$" || fail "no row '$1 $2 $3'"
}
echo "$table" | grep -q "3 images, 9 objects, 20 ordered pairs; 8 annotated relations (on 3, next_to 3, in 1, under 1) on 7 pairs" || fail "header"
row sgg2d.geometric on "3 +3 +2 +0.667 +0.667 +0.667"
row sgg2d.geometric next_to "3 +5 +3 +0.600 +1.000 +0.750"
row sgg2d.geometric in "1 +1 +1 +1.000 +1.000 +1.000"
row sgg2d.geometric under "1 +1 +1 +1.000 +1.000 +1.000"
row sgg2d.geometric "all \(micro\)" "8 +10 +7 +0.700 +0.875 +0.778"
row "never \(baseline\)" "all \(micro\)" "8 +0 +0 +- +0.000 +0.000"
row "always on \(baseline\)" on "3 +20 +3 +0.150 +1.000 +0.261"
row "always on \(baseline\)" "all \(micro\)" "8 +20 +3 +0.150 +0.375 +0.214"
for r in on next_to in under; do row sgg2d.learned "$r" "[0-9]+ +[0-9]+ +[0-9]+ +[-0-9.]+ +[-0-9.]+ +[-0-9.]+"; done
row sgg2d.learned "all \(micro\)" "8 +[0-9]+ +[0-9]+ +[-0-9.]+ +[0-9.]+ +[0-9.]+"
echo "$table" | grep -q "2 of 20 pairs lack a centroid on one or both objects" || fail "the pairs without 3D are not reported"
echo "$table" | grep -q "pairs with several relations: 1 " || fail "the pair with two relations is not reported"

json=$("$eval_cli" sgg2d --relations "$d/relations.json" --mapping "$d/predicates.yaml" --stage geometric --json) || fail "--json: exit $?"
echo "$json" | grep -q '"classifier":"sgg2d.geometric","relations":{"on":{"support":3,"predicted":3,"tp":2,' || fail "--json: geometric on"
echo "$json" | grep -q '"micro":{"support":8,"predicted":10,"tp":7,"precision":0.7,"recall":0.875,"f1":0.7777' || fail "--json: geometric micro"
echo "$json" | grep -q 'sgg2d.learned' && fail "--stage geometric also ran sgg2d.learned"

# Without "inside" in the mapping: an error naming it, or with --unmapped ignore, counted and left out.
grep -v inside "$d/predicates.yaml" > "$d/partial.yaml"
ignored=$("$eval_cli" sgg2d --relations "$d/relations.json" --mapping "$d/partial.yaml" --unmapped ignore --stage geometric) || fail "--unmapped ignore: exit $?"
echo "$ignored" | grep -q "left out unmapped (--unmapped ignore): 'inside' 1" || fail "--unmapped ignore: the count"
echo "$ignored" | grep -Eq "^  sgg2d.geometric +in +0 +1 +0 +0.000 +- +0.000$" || fail "--unmapped ignore: the in row"

expect_error() {  # expect_error STATUS PATTERN ARGS...
  status="$1"; pattern="$2"; shift 2
  msg=$("$eval_cli" sgg2d "$@" 2>&1); rc=$?
  [ "$rc" -eq "$status" ] || fail "exit $rc, not $status, for: $msg"
  echo "$msg" | grep -q -- "$pattern" || fail "expected '$pattern' in: $msg"
  echo "bad input ($rc): $msg"
}
expect_error 1 "relations.json: images\[1\].relations\[0\]: predicate 'inside' is not in the mapping file $d/partial.yaml" \
  --relations "$d/relations.json" --mapping "$d/partial.yaml"
expect_error 1 "relations.json: images\[0\].relations\[0\]: predicate 'on top of' is not a relation of the stages (on, next_to, in, under); map" \
  --relations "$d/relations.json"
sed 's/"box": \[208.4, 338.2, 44.6, 44.6\]/"box": [208.4, 338.2, 44.6]/' "$d/relations.json" > "$d/bad.json"
expect_error 1 "bad.json: images\[0\].objects\[2\].box: expected 4 numbers \[x, y, width, height\] (pixels)" --relations "$d/bad.json" --mapping "$d/predicates.yaml"
sed 's/"object": 12}/"object": 13}/' "$d/relations.json" > "$d/bad_id.json"
expect_error 1 "bad_id.json: images\[1\].relations\[3\].object: no object with id 13 in images\[1\]" --relations "$d/bad_id.json" --mapping "$d/predicates.yaml"
echo "beside: nextto" > "$d/bad_map.yaml"
expect_error 1 "bad_map.yaml:1: 'beside': 'nextto' is not on, next_to, in, under or ignore" --relations "$d/relations.json" --mapping "$d/bad_map.yaml"
expect_error 1 "/nonexistent/relations.json: cannot read" --relations /nonexistent/relations.json
expect_error 1 "/nonexistent/sgg2d.yml.gz: sgg2d model file not found" --relations "$d/relations.json" --mapping "$d/predicates.yaml" --model /nonexistent/sgg2d.yml.gz
expect_error 1 "/nonexistent/rel.onnx: ONNX relation model not found" --relations "$d/relations.json" --mapping "$d/predicates.yaml" --onnx-model /nonexistent/rel.onnx
expect_error 2 "--stage onnx needs --onnx-model FILE" --relations "$d/relations.json" --stage onnx
expect_error 2 "relations excludes --episodes\|episodes excludes --relations" --relations "$d/relations.json" --episodes 2
expect_error 2 "requires --relations" --mapping "$d/predicates.yaml"
echo "eval sgg2d --relations: hand-computed figures, bad input named"
