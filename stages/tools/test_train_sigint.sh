#!/bin/sh
# sgflow dataset ergcn and sgflow train ergcn interrupted by SIGINT (through test_eval_sigint.sh): the
# dataset keeps the graphs of its finished episodes, the training the model after its finished epochs;
# each file is whole (nothing half-written is left beside it) and the exit status is 130.
#   test_train_sigint.sh SGFLOW_DATASET SGFLOW_TRAIN
here=$(dirname "$0")
dir=$(mktemp -d)
out=$(sh "$here/test_eval_sigint.sh" "episodes: 1/" "$1" ergcn --scenes examples/scenes/tabletop/task1_stack_multi.yaml --episodes 500 --actions 1 \
      --views 3 --out "$dir/data")
echo "$out"
echo "$out" | grep -q "exit status 130$" || { echo "FAIL: dataset: not 130"; exit 1; }
graphs=$(echo "$out" | sed -n 's/.*kept the \([0-9]*\) graphs of the \([0-9]*\) finished episodes.*/\1/p')
[ -n "$graphs" ] && [ "$graphs" -gt 0 ] || { echo "FAIL: dataset: no 'kept the N graphs' line"; exit 1; }
lines=$(wc -l <"$dir/data/graphs.jsonl")
[ "$lines" -eq "$graphs" ] || { echo "FAIL: dataset: graphs.jsonl has $lines lines, not $graphs"; exit 1; }
out=$(sh "$here/test_eval_sigint.sh" "epoch    1 " "$2" ergcn --data "$dir/data" --out "$dir/model" --hidden 8 --epochs 100000)
echo "$out"
echo "$out" | grep -q "exit status 130$" || { echo "FAIL: train: not 130"; exit 1; }
echo "$out" | grep -q "kept the model after [0-9]* of 100000 epochs in $dir/model" || { echo "FAIL: train: no 'kept the model' line"; exit 1; }
head -c 5 "$dir/model" | grep -q . || { echo "FAIL: train: no model"; exit 1; }
left=$(ls -A "$dir" "$dir/data" | grep -c partial)
[ "$left" -eq 0 ] || { echo "FAIL: a .partial file was left"; ls -A "$dir" "$dir/data"; exit 1; }
rm -rf "$dir"
echo "dataset and train: kept whole files, exit 130"
