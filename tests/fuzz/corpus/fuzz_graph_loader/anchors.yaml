name: &n anchors
dds: {domain: 3, transport: udp, interfaces: [127.0.0.1], on_peer_lost: wait}
stages:
  a: &stage {type: core.counter, params: {count: 3}, partition: robot}
  b:
    <<: *stage
    partition: server
  s:
    type: core.sum
    inputs: {a: a.out, b: {from: b.out, policy: latest}}
    sync: {policy: all}
