#!/bin/sh
# sgflow eval mot on the shared DanceTrack ground truth against itself: HOTA 100 on every sequence.
# Skips (exit 77) where the shared data is absent, as on a user's clone.
eval_cli="$1"
gt="../shared/data/dancetrack"
if [ ! -d "$gt" ]; then echo "skipped: $gt is absent (the shared data is not in a user's clone)"; exit 77; fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for seq in "$gt"/*/; do
  name=$(basename "$seq")
  [ -f "$seq/gt/gt.txt" ] && cp "$seq/gt/gt.txt" "$out/$name.txt"
done
table=$("$eval_cli" mot --gt "$gt" --results "$out") || exit 1
echo "$table"
echo "$table" | grep -Eq 'COMBINED +100.00 +100.00 +100.00 +100.00 +100.00 +100.00 +100.00' || { echo "not 100 against itself"; exit 1; }
"$eval_cli" mot --gt "$gt" --results "$out" --json | grep -q '"combined": {"sequence": "COMBINED", "frames": [0-9]*, "HOTA": 100.000000' || { echo "--json: not 100"; exit 1; }
echo "eval mot: DanceTrack against itself scores 100" 
