# F as the expert wrote it: case.mapping when set, else the env's own (the supplement's, SPEC §3).
_target_: rmsprl.reward_machines.derive.expert_mapping
_partial_: true
_convert_: all
entries: ${case.mapping}
