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
    from rmsprl.app import jobs  # noqa: F401  (registers the resolvers and the schemas)
except ImportError:  # a commit before the subpackages
    from rmsprl import jobs  # noqa: F401

GROUPS = ("case", "teacher", "learner", "protocol", "budget", "mapping")


def main(out: str) -> None:
    options = {g: sorted(p.stem for p in (rmsprl.CONF_DIR / g).glob("*.yaml")) for g in GROUPS}
    resolved: dict[str, object] = {}
    with initialize_config_dir(str(rmsprl.CONF_DIR), version_base=None):
        for combo in itertools.product(*options.values()):
            overrides = [f"{g}={v}" for g, v in zip(options, combo, strict=True)]
            try:
                cfg = compose("config", overrides=overrides)
                value = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
            except Exception as err:  # a combination that does not compose is recorded as such
                value = f"ERROR {type(err).__name__}: {str(err).splitlines()[0]}"
            resolved[" ".join(overrides)] = value
    with open(out, "w") as f:
        json.dump(resolved, f, sort_keys=True, default=str)
    errors = sum(isinstance(v, str) for v in resolved.values())
    sys.stdout.write(f"{len(resolved)} combinations, {errors} that do not compose\n")


if __name__ == "__main__":
    main(sys.argv[1])
