# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
# The engine demo: two branches of one source joined by sequence number, a feedback loop, fan-out to a
# slow consumer through a lossy queue, and a rate-limited source.
#
#   ticks --+--> square --a--+
#           |                 +--> join --> total (running sum; b fed back) --> fan --+--> write (all)
#           +--> offset --b--+                                                        +--> slow (drop_oldest, depth 4) --> write_slow
#
name: demo
description: Sync by sequence, a feedback loop, lossless and lossy queues.
plugins: [sgflow_core]
stages:
  ticks:
    type: core.counter
    params: {count: 200, start: 1, rate_hz: 1000}
  square:
    type: core.affine
    params: {scale: 3}
    inputs: {in: ticks.out}
  offset:
    type: core.affine
    params: {offset: 100}
    inputs: {in: ticks.out}
  join:
    type: core.sum
    sync: all
    inputs:
      a: square.out
      b: offset.out
  total:
    type: core.sum
    inputs:
      a: join.out
      b: {from: total.out, feedback: true}
  fan:
    type: core.tee
    inputs: {in: total.out}
  write:
    type: core.jsonl_writer
    params: {path: out/demo_all.jsonl}
    inputs: {in: fan.out}
  slow:
    type: core.delay
    params: {sleep_us: 3000}
    inputs:
      in: {from: fan.out, policy: drop_oldest, depth: 4}
  write_slow:
    type: core.jsonl_writer
    params: {path: out/demo_slow.jsonl}
    inputs: {in: slow.out}
