# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
#   ticks --> to_real --> metres --> write (out/real_chain.jsonl)
#
# Reals: a wheel encoder's tick counts (0, 12, 24, ...; 8 ticks per metre) as the distance in metres from
# a dock the robot started 1.5 m away from (1.5, 3, 4.5, ...).
name: real_chain
plugins: [sgflow_core]
stages:
  ticks:
    type: core.counter
    params: {count: 5, start: 0, step: 12}
  to_real:
    type: core.to_real
    inputs:
      in: ticks.out
  metres:
    type: core.affine_real
    params: {scale: 0.125, offset: 1.5}
    inputs:
      in: to_real.out
  write:
    type: core.jsonl_writer
    params: {path: out/real_chain.jsonl}
    inputs:
      in: metres.out
