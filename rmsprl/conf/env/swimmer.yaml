# The customised Swimmer of SPEC §3; the keys: rmsprl/schema.py, EnvConfig.
defaults:
  - /schema/env/gymnasium@_here_
  - _self_

id: rmsprl/Swimmer-v0
