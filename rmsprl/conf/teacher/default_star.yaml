# @package _global_
# Default*: no curriculum, contexts drawn from the target distribution, on the product MDP.
defaults:
  - /schema/teacher/default@teacher
  - _self_

env:
  product: true
teacher:
  target: ${case.target}
