# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
#   numbers --> double --> every_third --> write (out/counter_chain.jsonl)
#
# The smallest useful pipeline: a source, a transform, a filter and a sink.
name: counter_chain
plugins: [sgflow_core]
stages:
  numbers:
    type: core.counter
    params: {count: 30, start: 1}
  double:
    type: core.affine
    params: {scale: 2}
    inputs:
      in: numbers.out
  every_third:
    type: core.throttle
    params: {keep_every: 3}
    inputs:
      in: double.out
  write:
    type: core.jsonl_writer
    params: {path: out/counter_chain.jsonl}
    inputs:
      in: every_third.out
