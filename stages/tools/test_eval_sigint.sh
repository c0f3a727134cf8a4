#!/bin/sh
# A long command interrupted by SIGINT once its first progress line is out: it finishes the unit of work
# under way, prints the table of what was measured marked as partial (or says what it kept), and exits
# 130. The command runs in the background of this non-interactive shell, that is with SIGINT ignored, as
# scripts start their jobs: it must be interruptible all the same. Prints the command's stdout, its
# stderr, then "exit status N".
#   test_eval_sigint.sh PROGRESS_PATTERN COMMAND [ARGS...]
# e.g. test_eval_sigint.sh "episodes: 1/500" sgflow-eval detector --episodes 500 --actions 1 --views 3
pattern=$1
shift
dir=$(mktemp -d)
"$@" >"$dir/out" 2>"$dir/err" &
pid=$!
# The first progress line (in a log: after the first unit of work) says the command is under way.
i=0
until grep -q "$pattern" "$dir/err" 2>/dev/null; do
  i=$((i + 1))
  if [ $i -gt 1200 ] || ! kill -0 $pid 2>/dev/null; then
    echo "no progress line '$pattern' within 120 s"
    cat "$dir/out" "$dir/err"
    kill -9 $pid 2>/dev/null
    rm -rf "$dir"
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
