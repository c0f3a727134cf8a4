# Sourced by the netns tests: two network namespaces joined by a veth pair, removed on exit.
# netns_pair NAME SUBNET creates sgflow-NAME-robot-PID and sgflow-NAME-server-PID (ns_r, ns_s) with
# SUBNET.1 and SUBNET.2 on veth-r and veth-s, a work folder (work) and a list of background pids (pids)
# that the exit trap kills. The caller defines skip(), which exits 77 with its message.
netns_pair() {
  local name=$1 subnet=$2
  ns_r=sgflow-$name-robot-$$
  ns_s=sgflow-$name-server-$$
  work=$(mktemp -d "/tmp/sgflow-$name.XXXXXX")
  pids=()
  trap netns_cleanup EXIT
  trap 'exit 130' INT TERM
  ip netns add "$ns_r" 2>"$work/err" || skip "cannot create a network namespace: $(cat "$work/err")"
  ip netns add "$ns_s" || skip "cannot create a second network namespace"
  # The pair is created inside the robot's namespace, its peer moved straight into the server's.
  ip -n "$ns_r" link add veth-r type veth peer name veth-s netns "$ns_s" || skip "cannot create a veth pair"
  ip -n "$ns_r" addr add "$subnet.1/24" dev veth-r
  ip -n "$ns_s" addr add "$subnet.2/24" dev veth-s
  for ns in "$ns_r" "$ns_s"; do ip -n "$ns" link set lo up; done
  ip -n "$ns_r" link set veth-r up
  ip -n "$ns_s" link set veth-s up
  ip -n "$ns_r" route get "$subnet.2" >/dev/null || { echo "FAIL: no route over the veth link"; exit 1; }
}

netns_cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
  ip netns del "$ns_r" 2>/dev/null
  ip netns del "$ns_s" 2>/dev/null
  [[ -n ${SGFLOW_NETNS_KEEP:-} ]] && echo "kept $work" || rm -rf "$work"
}
