# F derived by probing the env's labelling function. Per RM transition, the context coordinates
# found to decide it (`python -m rmsprl.app.check_mapping` prints it beside the expert's). Seeded
# on its own, so every run seed trains with the same F; case.mapping is ignored.
_target_: rmsprl.reward_machines.derive.derived_mapping
_partial_: true
_convert_: all
probe:
  seed: 0
  base_contexts: 2   # contexts each one-coordinate-at-a-time sweep starts from
  pairs: 32          # random context pairs per agreement set, for the pairwise check
  grid_points: 21    # MuJoCo: sweep values per coordinate (two-door: every door column)
  rollouts: 4        # MuJoCo: short rollouts, alternately random and constant actions
  rollout_steps: 100 # MuJoCo: steps per rollout
  samples: 64        # MuJoCo: further next positions drawn around the context bounds
