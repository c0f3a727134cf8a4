#!/usr/bin/env bash
# Two hosts on one machine (issue 23 item 2; README "Reliability"): two network namespaces joined by a
# veth pair with private addresses (10.231.0.1 robot, 10.231.0.2 server), each running one partition of
# graphs/split_robot_server.yaml over UDP (`transport: udp`, the namespace's address as interface and
# the other's as initial peer). Nothing is created outside the namespaces (the veth pair is made inside
# them), so no traffic reaches a real interface, and discovery's multicast stays on the veth.
#   1. a clean link: the robot's output is byte-identical to a single-process run;
#   2. netem on both ends (5 % loss, 20 ms +- 5 ms delay, 10 % reordering): the block edges lose
#      nothing and end correctly (identical output again), the best_effort edge (a monitor added to the
#      graph) counts its losses; per edge: sent, received, lost. Where the kernel has no netem, the same
#      impairments come from tests/netns/link_emulator.cpp (LINK_EMULATOR) between a TUN device in each
#      namespace (10.231.4.1, 10.231.4.2), which must report packets dropped, held and reordered.
# Exit 77 (ctest SKIP_RETURN_CODE) with a message where namespaces cannot be made (not root, no ip).
#   bash tests/netns/two_hosts.sh BUILD_DIR/bin/sgflow [BUILD_DIR/bin/sgflow_link_emulator]
set -uo pipefail
sgflow=$(readlink -f "${1:?usage: two_hosts.sh SGFLOW_BINARY [LINK_EMULATOR]}")
emulator=${2:+$(readlink -f "$2")}
src=$(cd "$(dirname "$0")/../.." && pwd)
skip() { echo "SKIP netns: $*"; exit 77; }
[[ $(id -u) -eq 0 ]] || skip "needs root (ip netns add)"
command -v ip >/dev/null || skip "no 'ip' program (iproute2)"
command -v tc >/dev/null || skip "no 'tc' program (iproute2)"

# shellcheck source=common.sh
source "$src/tests/netns/common.sh"
netns_pair netns 10.231.0

# The graph for each host: UDP over its own address, the other's as initial peer; a best_effort
# monitor of sense.out on the server (an edge that may lose messages and must count them).
graph_for() {  # interface peer monitor(0/1) > file
  python3 - "$src/graphs/split_robot_server.yaml" "$1" "$2" "$3" <<'PY'
import sys, yaml
g = yaml.safe_load(open(sys.argv[1]))
g["dds"].update({"transport": "udp", "interfaces": [sys.argv[2]], "initial_peers": [sys.argv[3]], "peer_timeout_s": 20})
if sys.argv[4] == "1":
    g["stages"]["monitor"] = {"type": "core.jsonl_writer", "partition": "server", "params": {"path": "out/monitor.jsonl"},
                              "inputs": {"in": {"from": "sense.out", "policy": "drop_oldest", "depth": 64, "reliability": "best_effort"}}}
print(yaml.safe_dump(g, sort_keys=False))
PY
}

# Per edge, from both partitions' statistics tables: what its dds.writer sent, what its dds.reader
# received and (best_effort) counted as lost (dds_dropped). Fails unless every block edge received all
# it was sent and every best_effort edge received or counted each message.
edge_report() {  # robot.err server.err
  python3 - "$@" <<'PY'
import re, sys
sent, received, lost = {}, {}, {}
row = re.compile(r"^dds_(reader|writer)\[(.+?)\]\s+dds\.\w+\s+(\d+)\s+(\d+)\s+(\d+)")
counter = re.compile(r"^\s+dds_reader\[(.+?)\]\.dds_dropped = (\d+)")
for path in sys.argv[1:]:
    for line in open(path, errors="replace"):
        if m := row.match(line):
            kind, edge, fired, n_in, n_out = m.group(1), m.group(2), *map(int, m.groups()[2:])
            (sent if kind == "writer" else received)[edge] = n_in if kind == "writer" else n_out
        elif m := counter.match(line):
            lost[m.group(1)] = int(m.group(2))
bad = False
for edge in sorted(set(sent) | set(received)):
    s, r, l = sent.get(edge, 0), received.get(edge, 0), lost.get(edge, 0)
    ok = s == r + l
    bad |= not ok
    print(f"    {edge:28s} sent {s:4d}  received {r:4d}  lost {l:3d}  {'ok' if ok else 'MISMATCH'}")
sys.exit(1 if bad or not sent else 0)
PY
}

link_dev=veth-r
link_packets() {  # packets the robot's end of the link ($link_dev) carried since the last call
  local tx rx
  tx=$(ip netns exec "$ns_r" cat /sys/class/net/$link_dev/statistics/tx_packets)
  rx=$(ip netns exec "$ns_r" cat /sys/class/net/$link_dev/statistics/rx_packets)
  echo "    $link_dev: robot sent $((tx - ${last_tx:-0})) packets, received $((rx - ${last_rx:-0}))"
  last_tx=$tx last_rx=$rx
}

run_pair() {  # label monitor(0/1) [robot-address server-address]
  local label=$1 monitor=$2 d=$work/$1 a_r=${3:-10.231.0.1} a_s=${4:-10.231.0.2}
  mkdir -p "$d/robot/out" "$d/server/out"
  graph_for "$a_r" "$a_s" "$monitor" > "$d/robot/graph.yaml"
  graph_for "$a_s" "$a_r" "$monitor" > "$d/server/graph.yaml"
  local t0=$(date +%s.%N)
  (cd "$d/server" && exec ip netns exec "$ns_s" timeout 300 "$sgflow" run graph.yaml --partition server --run-id "$label" > out.txt 2> err.txt) &
  local ps=$!
  (cd "$d/robot" && exec ip netns exec "$ns_r" timeout 300 "$sgflow" run graph.yaml --partition robot --run-id "$label" > out.txt 2> err.txt) &
  local pr=$!
  pids+=("$ps" "$pr")
  wait "$pr"; local rc_r=$?
  wait "$ps"; local rc_s=$?
  pids=(${emulator_pid:-})
  local t1=$(date +%s.%N)
  printf '%s: robot exit %d, server exit %d, %.1f s\n' "$label" "$rc_r" "$rc_s" "$(echo "$t1 - $t0" | bc)"
  link_packets
  edge_report "$d/robot/err.txt" "$d/server/err.txt" || { echo "FAIL $label: messages unaccounted for"; return 1; }
  if ((rc_r != 0 || rc_s != 0)); then
    echo "--- robot stderr"; tail -20 "$d/robot/err.txt"; echo "--- server stderr"; tail -20 "$d/server/err.txt"
    return 1
  fi
}

failed=0
# The reference: one process, in-process edges.
mkdir -p "$work/single/out"
(cd "$work/single" && "$sgflow" run "$src/graphs/split_robot_server.yaml" --quiet --no-stats) || { echo "FAIL: the single-process run"; exit 1; }
reference=$work/single/out/split_robot_server.jsonl
echo "single process: $(wc -l < "$reference") lines of act's output"

if run_pair clean 0; then
  if cmp -s "$reference" "$work/clean/robot/out/split_robot_server.jsonl"; then
    echo "clean link: act's output byte-identical to the single-process run"
  else
    echo "FAIL clean link: act's output differs"; diff "$reference" "$work/clean/robot/out/split_robot_server.jsonl" | head; failed=1
  fi
else
  echo "FAIL clean link: a partition failed"; failed=1
fi

# The impaired link: netem on the veth where the kernel has it; else (a kernel built without sch_netem,
# as this sandbox's) the user-space emulator between a TUN device in each namespace (10.231.4.1 and
# 10.231.4.2, point to point), with the same loss, delay, jitter and reordering, and the partitions
# are told to use those addresses.
netem=(loss 5% delay 20ms 5ms reorder 10%)
impaired_r=10.231.0.1 impaired_s=10.231.0.2 emulator_pid=
if ip netns exec "$ns_r" tc qdisc add dev veth-r root netem "${netem[@]}" 2>"$work/err" &&
   ip netns exec "$ns_s" tc qdisc add dev veth-s root netem "${netem[@]}"; then
  echo "impaired link: netem on both ends: ${netem[*]}"
elif [[ -x $emulator ]]; then
  echo "impaired link: this kernel has no netem ($(head -1 "$work/err")); the user-space emulator between two TUN devices instead"
  "$emulator" --ns "$ns_r" --dev tun-r --ns "$ns_s" --dev tun-s --loss 5 --delay-ms 20 --jitter-ms 5 --reorder 10 --seed 23 \
    > "$work/emulator.txt" 2> "$work/emulator.err" &
  emulator_pid=$!
  pids+=("$emulator_pid")
  for _ in $(seq 50); do grep -q '^ready' "$work/emulator.txt" 2>/dev/null && break; kill -0 "$emulator_pid" 2>/dev/null || break; sleep 0.1; done
  if ! grep -q '^ready' "$work/emulator.txt" 2>/dev/null; then
    echo "SKIP impaired link: this kernel has no netem and the emulator could not start: $(cat "$work/emulator.err")"
    ((failed == 0)) && echo "netns two hosts: passed (clean link only)"
    exit "$failed"
  fi
  echo "    $(cat "$work/emulator.txt")"
  ip -n "$ns_r" addr add 10.231.4.1 peer 10.231.4.2 dev tun-r
  ip -n "$ns_s" addr add 10.231.4.2 peer 10.231.4.1 dev tun-s
  ip -n "$ns_r" link set tun-r up multicast on
  ip -n "$ns_s" link set tun-s up multicast on
  ip -n "$ns_r" route get 10.231.4.2 | grep -q 'dev tun-r' || { echo "FAIL: no route over the emulated link"; exit 1; }
  impaired_r=10.231.4.1 impaired_s=10.231.4.2 link_dev=tun-r last_tx=0 last_rx=0
else
  echo "SKIP impaired link: this kernel has no netem and no emulator was given"
  ((failed == 0)) && echo "netns two hosts: passed (clean link only)"
  exit "$failed"
fi
if run_pair impaired 1 "$impaired_r" "$impaired_s"; then
  if cmp -s "$reference" "$work/impaired/robot/out/split_robot_server.jsonl"; then
    echo "impaired link: block edges lost nothing (act's output byte-identical to the single-process run)"
  else
    echo "FAIL impaired link: act's output differs"; diff "$reference" "$work/impaired/robot/out/split_robot_server.jsonl" | head; failed=1
  fi
  echo "impaired link: the best_effort monitor wrote $(wc -l < "$work/impaired/server/out/monitor.jsonl") of 100 messages"
else
  echo "FAIL impaired link: a partition failed"; failed=1
fi
for ns in "$ns_r" "$ns_s"; do
  ip netns exec "$ns" tc -s qdisc show 2>/dev/null | grep -A1 netem | sed 's/^/    /'
done
if [[ -n $emulator_pid ]]; then
  kill -TERM "$emulator_pid"; wait "$emulator_pid"
  echo "    emulator, per direction:"; grep -v '^ready' "$work/emulator.txt" | sed 's/^/      /'
  # The impairments must have happened for the check above to mean anything.
  python3 - "$work/emulator.txt" <<'PY' || failed=1
import re, sys
rows = [l for l in open(sys.argv[1]) if "->" in l and not l.startswith("ready")]
total = {k: 0 for k in ("read", "dropped", "reordered")}
for l in rows:
    for k in total:
        total[k] += int(re.search(k + r" (\d+)", l).group(1))
hold = [float(x) for x in re.findall(r"mean hold ([0-9.]+) ms", "".join(rows))]
ok = total["read"] > 100 and total["dropped"] > 0 and total["reordered"] > 0 and all(h > 10 for h in hold)
if not ok:
    print(f"FAIL: the emulated link was not impaired as asked: {total}, mean holds {hold}")
sys.exit(0 if ok else 1)
PY
fi
((failed == 0)) && echo "netns two hosts: passed" || echo "netns two hosts: FAILED"
exit "$failed"
