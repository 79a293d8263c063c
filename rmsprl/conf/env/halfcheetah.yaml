# The customised HalfCheetah of SPEC §3; the keys: rmsprl/schema.py, EnvConfig.
defaults:
  - /schema/env/gymnasium@_here_
  - _self_

id: rmsprl/HalfCheetah-v0
