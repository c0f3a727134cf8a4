name: broken
stages:
  numbers:
    type: core.counter
    params: {count: 10, rate_hz: -1}
  double:
    type: core.affine
    inputs:
      inn: numbers.out
  write:
    type: core.jsonl_writr
    inputs:
      in: {from: double.out, policy: drop_oldest, depth: 0}
