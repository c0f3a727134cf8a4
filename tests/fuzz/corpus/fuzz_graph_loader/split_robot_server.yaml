# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# A pipeline split across two processes (or machines): sensing and acting on the robot, the stateful
# decision on a server. Edges between partitions go over Fast DDS; everything else is in-process.
#
#   robot:   ticks --> sense ==DDS==> server:  plan (running sum, b fed back) --> command
#   robot:   act <==DDS======================================================== command
#
#   sgflow run graphs/split_robot_server.yaml                   # one process, in-process edges
#   sgflow run graphs/split_robot_server.yaml --all-partitions  # two processes on this host
#   sgflow run graphs/split_robot_server.yaml --partition robot --run-id r1    # on the robot, and
#   sgflow run graphs/split_robot_server.yaml --partition server --run-id r1   # on the server
name: split_robot_server
dds:
  transport: shm            # this host only; for two machines: udp, with their addresses below
  interfaces: [127.0.0.1]
  initial_peers: [127.0.0.1]
  peer_timeout_s: 10
  on_peer_lost: stop
stages:
  ticks:
    type: core.counter
    partition: robot
    params: {count: 100, start: 1, rate_hz: 200}
  sense:
    type: core.affine
    partition: robot
    params: {scale: 2}
    inputs: {in: ticks.out}
  plan:
    type: core.sum
    partition: server
    inputs:
      a: sense.out
      b: {from: plan.out, feedback: true}
  command:
    type: core.throttle
    partition: server
    params: {keep_every: 10}
    inputs: {in: plan.out}
  act:
    type: core.jsonl_writer
    partition: robot
    params: {path: out/split_robot_server.jsonl}
    inputs:
      in: {from: command.out, policy: block, depth: 8}
