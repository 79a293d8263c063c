"""Every option combination composed and resolved, as JSON (issue 38: before/after a move).

``python bench/resolved_configs.py out.json`` here and in a worktree of another commit
(``PYTHONPATH=<worktree>``), then compare with ``rmsprl.rundir.layout.with_current_targets``
applied to the older one. Not part of ``make bench``.
"""

import itertools
import json
import sys

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import rmsprl

try:
    from rmsprl.app import jobs  # registers resolvers and schemas
except ImportError:
    import rmsprl.__main__  # noqa
    from rmsprl import jobs  # noqa
conf = rmsprl.CONF_DIR
groups = {
    g: sorted(p.stem for p in (conf / g).glob("*.yaml"))
    for g in ("case", "teacher", "learner", "protocol", "budget", "mapping")
}
out = {}
with initialize_config_dir(str(conf), version_base=None):
    for combo in itertools.product(*groups.values()):
        overrides = [f"{g}={v}" for g, v in zip(groups, combo)]
        try:
            cfg = compose("config", overrides=overrides)
            out[" ".join(overrides)] = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
        except Exception as e:
            out[" ".join(overrides)] = f"ERROR {type(e).__name__}: {str(e).splitlines()[0]}"
json.dump(out, open(sys.argv[1], "w"), sort_keys=True, default=str)
print(len(out), sum(isinstance(v, str) for v in out.values()))
