study: two_door, rm_sprl, budget=quick, protocol=published
runs:
- /work/scratch/eq_quick
- /work/scratch/eq_quick_batched
made_with: 'Made with `python -m rmsprl -m case=two_door teacher=rm_sprl budget=quick
  learner=sac ''seed=range(1,6)''` and the same with `learner=batched_sac hydra/launcher=seed_groups`,
  from the working tree of this issue''s change (the runs'' provenance: `f8f6199 (with
  uncommitted changes)` for SB3, `05d7e88 (with uncommitted changes)` for the group;
  what changed after their start up to bfb9a98 touches no code path of an uninterrupted run). **The quick budget (60 iterations of 2048
  steps) shows the plumbing and the early learning, not the paper''s result: evaluation
  success stays near 0 % for both learners.**'
