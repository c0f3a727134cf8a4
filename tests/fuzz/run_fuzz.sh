#!/usr/bin/env bash
# The libFuzzer harnesses (README "Reliability"): builds them (clang, ASan+UBSan, only their targets),
# replays every seed corpus, then fuzzes each harness for a bounded time and prints per harness its
# executions, executions per second, coverage (libFuzzer's cov: edges and ft: features) and crashes.
# Exits non-zero when any input crashes, hangs (-timeout) or runs out of memory (-rss_limit_mb).
#   bash tests/fuzz/run_fuzz.sh                  build + replay + about 60 s of fuzzing in all
#   SGFLOW_FUZZ_SECONDS=600 bash tests/fuzz/run_fuzz.sh   a longer run (seconds in all, split evenly)
#   SGFLOW_FUZZ_ONLY="fuzz_pddl" ...             some harnesses only
# New inputs that add coverage go to build-fuzz/fuzz/work/<harness> (not to the committed corpus);
# crashing inputs are kept under build-fuzz/fuzz/crashes/<harness>/.
set -euo pipefail
cd "$(dirname "$0")/../.."
build_dir=${SGFLOW_FUZZ_BUILD_DIR:-build-fuzz}
total_seconds=${SGFLOW_FUZZ_SECONDS:-60}
jobs=$(nproc)
harnesses=(${SGFLOW_FUZZ_ONLY:-fuzz_graph_loader fuzz_set_overrides fuzz_pddl fuzz_dds_sample fuzz_mcap fuzz_scene_json fuzz_taskography
  fuzz_palette fuzz_ergcn_model fuzz_sgg2d_model})

start=$(date +%s)
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" -DSGFLOW_FUZZ=ON -DSGFLOW_BUILD_TESTS=OFF > /tmp/sgflow-fuzz-configure.log 2>&1 ||
  { cat /tmp/sgflow-fuzz-configure.log; exit 1; }
targets=()
for h in "${harnesses[@]}"; do targets+=(--target "$h"); done
cmake --build "$build_dir" -j "$jobs" "${targets[@]}"
echo "sgflow fuzz: built ${#harnesses[@]} harnesses in $(( $(date +%s) - start )) s"

per=$(( total_seconds / ${#harnesses[@]} ))
(( per >= 1 )) || per=1
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
limits=(-rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10)
failed=()
printf '%-20s %8s %10s %8s %8s %8s %s\n' harness seeds execs exec/s cov ft result > "$build_dir/fuzz/summary.txt"
for h in "${harnesses[@]}"; do
  exe=$build_dir/fuzz/$h
  corpus=tests/fuzz/corpus/$h
  work=$build_dir/fuzz/work/$h
  crashes=$build_dir/fuzz/crashes/$h
  mkdir -p "$work" "$crashes"
  max_len=65536
  [[ $h == fuzz_mcap ]] && max_len=131072
  log=$build_dir/fuzz/$h.log
  result=ok
  seeds=$(find "$corpus" -type f | wc -l)
  # 1. Replay: every committed seed once (-runs=0 over the corpus directory).
  if ! "$exe" "${limits[@]}" -max_len=$max_len -runs=0 "$corpus" > "$log.replay" 2>&1; then
    result=crash-in-corpus
    tail -40 "$log.replay"
  fi
  # 2. Fuzz for $per seconds from the seeds (and what earlier runs here found).
  if [[ $result == ok ]]; then
    if ! "$exe" "${limits[@]}" -max_len=$max_len -max_total_time="$per" -print_final_stats=1 \
         -artifact_prefix="$crashes/" "$work" "$corpus" > "$log" 2>&1; then
      result=crash
      grep -E 'ERROR|SUMMARY|==[0-9]+==|Test unit written|#0 |#1 |#2 |#3 |#4 ' "$log" | head -30 || true
    fi
  fi
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" 2>/dev/null | grep -oE '[0-9]+$' || true)
  rate=$(grep -oE 'stat::average_exec_per_sec: *[0-9]+' "$log" 2>/dev/null | grep -oE '[0-9]+$' || true)
  last=$(grep -E '^#[0-9]+.*cov: ' "$log" 2>/dev/null | tail -1 || true)
  cov=$(grep -oE 'cov: [0-9]+' <<<"$last" | grep -oE '[0-9]+' || true)
  ft=$(grep -oE 'ft: [0-9]+' <<<"$last" | grep -oE '[0-9]+' || true)
  printf '%-20s %8s %10s %8s %8s %8s %s\n' "$h" "$seeds" "${execs:--}" "${rate:--}" "${cov:--}" "${ft:--}" "$result" >> "$build_dir/fuzz/summary.txt"
  [[ $result == ok ]] || failed+=("$h")
done
cat "$build_dir/fuzz/summary.txt"
if ((${#failed[@]})); then
  echo "sgflow fuzz: FAILED: ${failed[*]} (inputs under $build_dir/fuzz/crashes/, logs $build_dir/fuzz/*.log)"
  exit 1
fi
echo "sgflow fuzz: ${#harnesses[@]} harnesses, no crash, $(( $(date +%s) - start )) s in all"
