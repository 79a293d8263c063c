# `rmsprl --help` (and `python -m rmsprl --help`): the groups, their options and the stable
# override names, written by rmsprl/app/cli_help.py from the configs and the schemas.
app_name: rmsprl
header: |-
  rmsprl: reward-machine-guided, self-paced reinforcement learning (Koprulu & Topcu, UAI 2023).

  One curriculum run:   rmsprl case=two_door teacher=rm_sprl budget=quick seed=1
  Several (multirun):   rmsprl -m teacher=rm_sprl,spdl 'seed=range(1,6)' budget=quick
  A grid search:        rmsprl -m -cn two_door_rm_sprl budget=quick
  Its run directory:    outputs/<case>/<teacher>/<budget>/seed<seed>[/<other overrides>];
                        running the same command again resumes it, or finds it finished.
footer: |-
  The composed config: rmsprl <overrides> --cfg job.  Hydra's own flags: rmsprl --hydra-help.
  Watch a trained policy: rmsprl-play <run dir>.  The README says more.
template: |-
  ${hydra.help.header}

  ${rmsprl_help:}

  ${hydra.help.footer}
