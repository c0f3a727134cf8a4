#!/bin/sh
# sgflow eval detector, interrupted by SIGINT after its first episode: it finishes the sweep under way,
# prints the table of what was measured marked as partial, and exits 130. The command runs in the
# background of this non-interactive shell, that is with SIGINT ignored, as scripts start their jobs:
# it must be interruptible all the same.
#   test_eval_sigint.sh SGFLOW_EVAL
eval_bin=$1
dir=$(mktemp -d)
"$eval_bin" detector --episodes 500 --actions 1 --views 3 >"$dir/out" 2>"$dir/err" &
pid=$!
# The first progress line (in a log: after the first episode) says the evaluation is under way.
i=0
until grep -q "episodes: 1/500" "$dir/err" 2>/dev/null; do
  i=$((i + 1))
  if [ $i -gt 1200 ] || ! kill -0 $pid 2>/dev/null; then
    echo "no progress line within 120 s"
    cat "$dir/err"
    kill -9 $pid 2>/dev/null
    exit 1
  fi
  sleep 0.1
done
kill -INT $pid
wait $pid
rc=$?
cat "$dir/out" "$dir/err"
rm -rf "$dir"
echo "exit status $rc"
