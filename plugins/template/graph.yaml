# yaml-language-server: $schema=../../schemas/pipeline.schema.json
# The core counter through this plugin's stage:  sgflow run graph.yaml --plugin-path build
name: clamp_demo
stages:
  numbers:
    type: core.counter
    params: {count: 20, start: -5, step: 1}
  clamp:
    type: mylab.clamp
    params: {low: 0, high: 9}
    inputs: {in: numbers.out}
  write:
    type: core.jsonl_writer
    params: {path: out/clamp_demo.jsonl}
    inputs: {in: clamp.out}
