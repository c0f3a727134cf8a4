# yaml-language-server: $schema=../schemas/pipeline.schema.json
#
#   numbers --a--> sum --out--> write
#                  ^  |
#                  +--+ b (feedback: the previous sum)
#
# A loop closed by a feedback edge: sum adds each new number to its own previous output.
name: running_sum
plugins: [sgflow_core]
stages:
  numbers:
    type: core.counter
    params: {count: 100, start: 1}
  sum:
    type: core.sum
    inputs:
      a: numbers.out
      b: {from: sum.out, feedback: true}
  write:
    type: core.jsonl_writer
    params: {path: out/running_sum.jsonl}
    inputs:
      in: sum.out
