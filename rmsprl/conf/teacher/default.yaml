# @package _global_
# Default: no curriculum, contexts drawn from the target distribution, on the plain MDP.
defaults:
  - /schema/teacher/default@teacher
  - _self_

env:
  product: false
teacher:
  target: ${case.target}
