#!/bin/sh
# The golden recording (tests/data/tabletop_replan_gstar.mcap, made as README.md "Replaying" says)
# replayed into diff and the planner of graphs/tabletop_replan.yaml: what they and the sequencer emit
# must be, byte for byte, what they emitted when it was recorded. Then the check must be able to fail:
# the same replay with a changed planner must report a difference naming the edge.
# Usage: replay_golden_test.sh SGFLOW SOURCE_DIR (run in a scratch directory: the graph writes out/).
set -u
sgflow=$1
src=$2
golden=$src/tests/data/tabletop_replan_gstar.mcap
graph=$src/graphs/tabletop_replan.yaml
fail() { echo "FAIL: $*"; exit 1; }

out=$("$sgflow" replay --check "$golden" "$graph" --from planner,diff --deterministic --quiet 2>&1)
code=$?
echo "$out"
[ "$code" -eq 0 ] || fail "the golden recording no longer replays identically (exit $code)"
for edge in planner.plan diff.report sequencer.actions; do
  echo "$out" | grep -q "^same  $edge " || fail "edge $edge was not compared"
done
echo "$out" | grep -q "replay --check: .* identical to .* (byte for byte)" || fail "no summary line"

out=$("$sgflow" replay --check "$golden" "$graph" --from planner,diff --deterministic --quiet --set planner.max_replans=0 2>&1)
code=$?
echo "$out"
[ "$code" -eq 1 ] || fail "a changed planner passed the check (exit $code)"
echo "$out" | grep -q "^DIFF  edge planner.plan, message " || fail "the difference does not name planner.plan"
echo "PASS"
