#!/usr/bin/env bash
# Two hosts on one machine (issue 23 item 2; README "Reliability"): two network namespaces joined by a
# veth pair with private addresses (10.231.0.1 robot, 10.231.0.2 server), each running one partition of
# graphs/split_robot_server.yaml over UDP (`transport: udp`, the namespace's address as interface and
# the other's as initial peer). Nothing is created outside the namespaces (the veth pair is made inside
# them), so no traffic reaches a real interface, and discovery's multicast stays on the veth.
#   1. a clean link: the robot's output is byte-identical to a single-process run;
#   2. netem on both ends (5 % loss, 20 ms +- 5 ms delay, 10 % reordering): the block edges lose
#      nothing and end correctly (identical output again), the best_effort edge (a monitor added to the
#      graph) counts its losses; per edge: sent, received, lost.
# Exit 77 (ctest SKIP_RETURN_CODE) with a message where namespaces cannot be made (not root, no ip).
#   bash tests/netns/two_hosts.sh BUILD_DIR/bin/sgflow
set -uo pipefail
sgflow=$(readlink -f "${1:?usage: two_hosts.sh SGFLOW_BINARY}")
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

link_packets() {  # packets the veth pair carried since the last call
  local tx rx
  tx=$(ip netns exec "$ns_r" cat /sys/class/net/veth-r/statistics/tx_packets)
  rx=$(ip netns exec "$ns_r" cat /sys/class/net/veth-r/statistics/rx_packets)
  echo "    veth: robot sent $((tx - ${last_tx:-0})) packets, received $((rx - ${last_rx:-0}))"
  last_tx=$tx last_rx=$rx
}

run_pair() {  # label monitor(0/1)
  local label=$1 monitor=$2 d=$work/$1
  mkdir -p "$d/robot/out" "$d/server/out"
  graph_for 10.231.0.1 10.231.0.2 "$monitor" > "$d/robot/graph.yaml"
  graph_for 10.231.0.2 10.231.0.1 "$monitor" > "$d/server/graph.yaml"
  local t0=$(date +%s.%N)
  (cd "$d/server" && exec ip netns exec "$ns_s" timeout 300 "$sgflow" run graph.yaml --partition server --run-id "$label" > out.txt 2> err.txt) &
  local ps=$!
  (cd "$d/robot" && exec ip netns exec "$ns_r" timeout 300 "$sgflow" run graph.yaml --partition robot --run-id "$label" > out.txt 2> err.txt) &
  local pr=$!
  pids=("$ps" "$pr")
  wait "$pr"; local rc_r=$?
  wait "$ps"; local rc_s=$?
  pids=()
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

# The impaired link: netem where the kernel has it; else (a kernel built without sch_netem, as this
# sandbox's) random loss with nftables, and the delay, jitter and reordering are said to be left out.
netem=(loss 5% delay 20ms 5ms reorder 10%)
if ip netns exec "$ns_r" tc qdisc add dev veth-r root netem "${netem[@]}" 2>"$work/err" &&
   ip netns exec "$ns_s" tc qdisc add dev veth-s root netem "${netem[@]}"; then
  echo "impaired link: netem on both ends: ${netem[*]}"
elif command -v nft >/dev/null; then
  echo "impaired link: this kernel has no netem ($(head -1 "$work/err")): 5 % random loss on both ends with nftables; no delay, jitter or reordering"
  for pair in "$ns_r veth-r" "$ns_s veth-s"; do
    set -- $pair
    # A kernel without nf_tables refuses the rule: the impaired link is then skipped, said, not failed.
    ip netns exec "$1" nft -f - <<NFT || { echo "SKIP impaired link: nftables refused the loss rule (a kernel without nf_tables?)"; ((failed == 0)) && echo "netns two hosts: passed (clean link only)"; exit "$failed"; }
table inet sgflow_impair {
  chain out {
    type filter hook output priority 0; policy accept;
    oifname "$2" meta l4proto udp numgen random mod 100 < 5 counter drop
  }
}
NFT
  done
else
  echo "SKIP impaired link: this kernel has no netem and nft is not installed"
  ((failed == 0)) && echo "netns two hosts: passed (clean link only)"
  exit "$failed"
fi
if run_pair impaired 1; then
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
  ip netns exec "$ns" nft list ruleset 2>/dev/null | grep -o 'counter packets [0-9]* bytes [0-9]* drop' | sed "s/^/    $ns: nftables dropped: /"
done
((failed == 0)) && echo "netns two hosts: passed" || echo "netns two hosts: FAILED"
exit "$failed"
