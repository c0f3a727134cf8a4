#!/usr/bin/env bash
# A 10-second link outage between two hosts (issue 23 item 2; README "Reliability"). Two network
# namespaces joined by a veth pair (10.231.1.1 robot, 10.231.1.2 server), one partition of
# graphs/split_robot_server.yaml in each over UDP, ticks slowed to 20 Hz so the run lasts about 5 s, and
# a best_effort monitor of sense.out on the server. Mid-run, nftables drops every packet on the veth in
# both namespaces for 10 s, then the rule is removed. Three runs:
#   1. on_peer_lost: wait, peer_timeout_s: 20 (the outage is tolerated): both partitions end with exit 0,
#      act's output is byte-identical to a single-process run (the block edges lost nothing), the
#      best_effort edge counts what it lost;
#   2. on_peer_lost: wait, peer_timeout_s: 5 (the outage outlasts it): both partitions fail, each naming
#      the edge and the partition that did not come back;
#   3. on_peer_lost: stop: both fail once the participant lease (2 s) runs out, naming the edge.
# Per edge it prints sent, received, lost and duplicates dropped; and the outage's measured length.
# Exit 77 (ctest SKIP_RETURN_CODE) with a message where namespaces or nftables cannot be used.
#   bash tests/netns/link_outage.sh BUILD_DIR/bin/sgflow
#   bash tests/netns/link_outage.sh BUILD_DIR/bin/sgflow --hold-matched-status BUILD_DIR/tests/libsgflow_hold_matched_status.so
# The second form runs only the tolerated outage, with the robot's Fast DDS holding each writer's
# matched-status update 300 ms after a reader's removal (tests/netns/hold_matched_status.cpp): what a
# loaded machine does now and then, every time.
set -uo pipefail
sgflow=$(readlink -f "${1:?usage: link_outage.sh SGFLOW_BINARY [--hold-matched-status PRELOAD_LIBRARY]}")
hold=
if [[ ${2:-} == --hold-matched-status ]]; then hold=$(readlink -f "${3:?--hold-matched-status needs the library}"); fi
src=$(cd "$(dirname "$0")/../.." && pwd)
outage_s=${SGFLOW_OUTAGE_S:-10}
skip() { echo "SKIP netns link outage: $*"; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "needs root (ip netns add)"
command -v ip >/dev/null || skip "no 'ip' program (iproute2)"
command -v nft >/dev/null || skip "no 'nft' program (nftables cuts the link)"

# shellcheck source=common.sh
source "$src/tests/netns/common.sh"
netns_pair outage 10.231.1
# A table that accepts everything proves nftables works here before anything depends on it.
ip netns exec "$ns_r" nft add table inet sgflow_probe 2>"$work/err" || skip "nftables refused a table (a kernel without nf_tables?): $(cat "$work/err")"
ip netns exec "$ns_r" nft delete table inet sgflow_probe

cut_link() {
  for pair in "$ns_r veth-r" "$ns_s veth-s"; do
    set -- $pair
    ip netns exec "$1" nft -f - <<NFT || { echo "FAIL: nftables refused the outage rule"; return 1; }
table inet sgflow_outage {
  chain in { type filter hook input priority 0; policy accept; iifname "$2" counter drop; }
  chain out { type filter hook output priority 0; policy accept; oifname "$2" counter drop; }
}
NFT
  done
}
restore_link() {  # prints what the rules dropped, then removes them
  local ns dropped
  for ns in "$ns_r" "$ns_s"; do
    dropped=$(ip netns exec "$ns" nft list table inet sgflow_outage 2>/dev/null | grep -o 'packets [0-9]*' | awk '{s += $2} END {print s + 0}')
    ip netns exec "$ns" nft delete table inet sgflow_outage 2>/dev/null
    echo "    ${ns%-$$}: $dropped packets dropped during the outage"
  done
}

graph_for() {  # interface peer on_peer_lost peer_timeout_s > file
  python3 - "$src/graphs/split_robot_server.yaml" "$@" <<'PY'
import sys, yaml
g = yaml.safe_load(open(sys.argv[1]))
g["dds"].update({"transport": "udp", "interfaces": [sys.argv[2]], "initial_peers": [sys.argv[3]],
                 "on_peer_lost": sys.argv[4], "peer_timeout_s": float(sys.argv[5])})
g["stages"]["ticks"]["params"]["rate_hz"] = 20
g["stages"]["monitor"] = {"type": "core.jsonl_writer", "partition": "server", "params": {"path": "out/monitor.jsonl", "flush_every": 1},
                          "inputs": {"in": {"from": "sense.out", "policy": "drop_oldest", "depth": 64, "reliability": "best_effort"}}}
print(yaml.safe_dump(g, sort_keys=False))
PY
}

# Per edge, from both partitions' statistics: what its dds.writer sent, what its dds.reader passed on,
# counted lost (dds_dropped) and dropped as already delivered (dds_duplicates). Exit 1 unless every block
# edge received all it was sent and every other edge received or counted each message.
edge_report() {  # robot.err server.err
  python3 - "$@" <<'PY'
import re, sys
sent, received, lost, dups = {}, {}, {}, {}
row = re.compile(r"^dds_(reader|writer)\[(.+?)\]\s+dds\.\w+\s+(\d+)\s+(\d+)\s+(\d+)")
counter = re.compile(r"^\s+dds_reader\[(.+?)\]\.dds_(dropped|duplicates) = (\d+)")
for path in sys.argv[1:]:
    for line in open(path, errors="replace"):
        if m := row.match(line):
            kind, edge, n_in, n_out = m.group(1), m.group(2), int(m.group(4)), int(m.group(5))
            (sent if kind == "writer" else received)[edge] = n_in if kind == "writer" else n_out
        elif m := counter.match(line):
            (lost if m.group(2) == "dropped" else dups)[m.group(1)] = int(m.group(3))
bad = False
for edge in sorted(set(sent) | set(received)):
    s, r, l, d = sent.get(edge, 0), received.get(edge, 0), lost.get(edge, 0), dups.get(edge, 0)
    ok = s == r + l
    bad |= not ok
    print(f"    {edge:28s} sent {s:4d}  received {r:4d}  lost {l:3d}  duplicates dropped {d:3d}  {'ok' if ok else 'MISMATCH'}")
sys.exit(1 if bad or not sent else 0)
PY
}

# Starts both partitions, cuts the link 1.5 s in for $outage_s seconds, waits for both to end.
run_pair() {  # label on_peer_lost peer_timeout_s
  local label=$1 d=$work/$1
  mkdir -p "$d/robot/out" "$d/server/out"
  graph_for 10.231.1.1 10.231.1.2 "$2" "$3" > "$d/robot/graph.yaml"
  graph_for 10.231.1.2 10.231.1.1 "$2" "$3" > "$d/server/graph.yaml"
  local t0=$(date +%s.%N)
  (cd "$d/server" && exec ip netns exec "$ns_s" timeout -k 5 45 "$sgflow" run graph.yaml --partition server --run-id "$label" > out.txt 2> err.txt) &
  local ps=$!
  (cd "$d/robot" && exec ip netns exec "$ns_r" env ${hold:+LD_PRELOAD=$hold} timeout -k 5 45 "$sgflow" run graph.yaml --partition robot --run-id "$label" > out.txt 2> err.txt) &
  local pr=$!
  pids=("$ps" "$pr")
  sleep 1.5
  local before=$(wc -l < "$d/server/out/monitor.jsonl" 2>/dev/null || echo 0)
  cut_link || return 1
  local c0=$(date +%s.%N)
  sleep "$outage_s"
  local c1=$(date +%s.%N)
  printf '%s: link cut %.1f s after the start, for %.2f s (the monitor had %d of 100 messages)\n' "$label" "$(echo "$c0 - $t0" | bc)" "$(echo "$c1 - $c0" | bc)" "$before"
  restore_link
  wait "$pr"; rc_r=$?
  wait "$ps"; rc_s=$?
  pids=()
  printf '%s: robot exit %d, server exit %d, %.1f s in all\n' "$label" "$rc_r" "$rc_s" "$(echo "$(date +%s.%N) - $t0" | bc)"
}

failed=0
mkdir -p "$work/single/out"
(cd "$work/single" && "$sgflow" run "$src/graphs/split_robot_server.yaml" --quiet --no-stats) || { echo "FAIL: the single-process run"; exit 1; }
reference=$work/single/out/split_robot_server.jsonl
echo "single process: $(wc -l < "$reference") lines of act's output; outage ${outage_s} s"

# 1. Tolerated.
run_pair tolerated wait 20
if ((rc_r != 0 || rc_s != 0)); then
  echo "FAIL tolerated: a partition failed"; echo "--- robot"; tail -5 "$work/tolerated/robot/err.txt"; echo "--- server"; tail -5 "$work/tolerated/server/err.txt"; failed=1
fi
edge_report "$work/tolerated/robot/err.txt" "$work/tolerated/server/err.txt" || { echo "FAIL tolerated: messages unaccounted for"; failed=1; }
if cmp -s "$reference" "$work/tolerated/robot/out/split_robot_server.jsonl"; then
  echo "tolerated: block edges lost nothing (act's output byte-identical to the single-process run)"
else
  echo "FAIL tolerated: act's output differs from the single-process run"; failed=1
fi
lost=$(grep -o 'dds_reader\[sense.out -> monitor.in\].dds_dropped = [0-9]*' "$work/tolerated/server/err.txt" | grep -o '[0-9]*$')
if [[ -n $lost && $lost -gt 0 ]]; then
  echo "tolerated: the best_effort monitor wrote $(wc -l < "$work/tolerated/server/out/monitor.jsonl") of 100 messages and counted $lost lost"
else
  echo "FAIL tolerated: the best_effort edge counted no loss over a ${outage_s} s outage"; failed=1
fi
if [[ -n $hold ]]; then
  held=$(grep -c '^hold_matched_status: holding' "$work/tolerated/robot/err.txt")
  if ((held == 0)); then
    ((failed == 0)) && skip "the matched-status update was never held (not Fast DDS 2.9's DataWriterImpl?)"
  else
    echo "tolerated: the robot's matched-status updates were held $held times"
  fi
  ((failed == 0)) && echo "netns link outage, matched status held: passed" || echo "netns link outage, matched status held: FAILED"
  exit "$failed"
fi

# 2. and 3. Not tolerated: each partition fails naming the edge it lost.
expect_failure() {  # label pattern-robot pattern-server
  local label=$1
  if ((rc_r == 0 || rc_s == 0)); then echo "FAIL $label: a partition ended with exit 0 after a ${outage_s} s outage"; failed=1; fi
  local side pattern
  for side in robot server; do
    [[ $side == robot ]] && pattern=$2 || pattern=$3
    local line=$(grep -m1 -F "$pattern" "$work/$label/$side/err.txt")
    if [[ -n $line ]]; then
      echo "    $side: ${line#*error: }"
    else
      echo "FAIL $label: $side did not report '$pattern'"; tail -5 "$work/$label/$side/err.txt" | sed 's/^/      /'; failed=1
    fi
  done
}
run_pair beyond wait 5
expect_failure beyond "in partition 'server' went away and did not come back within 5 s (dds.peer_timeout_s)" \
                      "in partition 'robot' went away and did not come back within 5 s (dds.peer_timeout_s)"
run_pair stop stop 20
expect_failure stop "in partition 'server' went away before end of stream" "in partition 'robot' went away before end of stream"

((failed == 0)) && echo "netns link outage: passed" || echo "netns link outage: FAILED"
exit "$failed"
