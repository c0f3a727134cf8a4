#!/bin/sh
# sgflow eval tracker's association-only figure on the shared DanceTrack ground truth: perfect boxes, so
# DetA stays near 100 (only each track's first min_hits - 1 frames are lost) and AssA is below it (the
# tracker's own identity confusions), and the same seeds give the same table twice.
# Skips (exit 77) where the shared data is absent, as on a user's clone.
eval_cli="$1"
gt="../shared/data/dancetrack"
if [ ! -d "$gt" ]; then echo "skipped: $gt is absent (the shared data is not in a user's clone)"; exit 77; fi
out=$("$eval_cli" tracker --episodes 1 --actions 1 --views 3 --noise-seeds 3) || exit 1
echo "$out"
block=$(echo "$out" | sed -n '/^Association only/,/^$/p')
[ -n "$block" ] || { echo "no association-only table"; exit 1; }
row=$(echo "$block" | grep -E '^  combined ') || { echo "no combined row"; exit 1; }
# combined HOTA±sd DetA±sd AssA±sd ...: DetA >= 95, AssA < DetA.
echo "$row" | awk '{ split($3, d, "±"); split($4, a, "±"); if (d[1] < 95 || a[1] >= d[1]) exit 1 }' || { echo "association only: DetA < 95 or AssA >= DetA: $row"; exit 1; }
again=$("$eval_cli" tracker --episodes 1 --actions 1 --views 3 --noise-seeds 3 | sed -n '/^Association only/,/^$/p')
[ "$again" = "$block" ] || { echo "the same seeds gave another table"; exit 1; }
echo "association only: DetA near 100, AssA below it, reproducible"
