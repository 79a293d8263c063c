study: two-door, protocol=published, paper settings with K_OFFSET 20, to iteration
  200
runs:
- docs/results/learner_equivalence/two_door_paper/sb3_sac
- docs/results/learner_equivalence/two_door_paper/batched_sac
made_with: 'Runs: `python -m rmsprl case=two_door teacher=rm_sprl budget=paper case.self_paced.k_offset=20
  runner.iterations=200 seed=N learner=sac` (SB3) and the seed group of `../README.md`;
  their files in `../sb3_sac/` and `../batched_sac/`.'
until_iteration: 200
left_out: []
