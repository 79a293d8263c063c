"""``hydra/launcher=seed_groups``: a multirun's seeds of one setting trained in one process.

The jobs of a multirun that differ only in ``seed`` run as one seed group
(:mod:`rmsprl.loop.seed_group`) when their learner trains seeds in lockstep
(``learner=batched_sac``); any other job runs alone, as Hydra's basic launcher runs it. ``n_jobs``
groups run at once, each in its own process (joblib's loky backend, as Hydra's joblib launcher),
each process pinned to a core of its own while it runs a group (``pin_cores``,
:func:`rmsprl.app.cores.claimed_core`: side by side, unpinned groups get in each other's way);
``n_jobs=1`` runs them one after another in this process. What a group does is
:mod:`rmsprl.app.seed_group_jobs`'s.
"""

# No `from __future__ import annotations`: Hydra loads plugin modules without sys.modules,
# where dataclasses cannot resolve string annotations.

import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, configure_log, filter_overrides, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, open_dict

from rmsprl.errors import ConfigError

log = logging.getLogger(__name__)


@dataclass
class SeedGroupsLauncherConf:
    _target_: str = "hydra_plugins.rmsprl_seed_groups.seed_groups_launcher.SeedGroupsLauncher"
    # Groups (or single jobs) at once, each in its own process; 1: one after another, here.
    n_jobs: int = 1
    # Seeds per group at most; a setting with more seeds runs as several groups.
    max_seeds: int = 10
    # With n_jobs > 1: each group's process on a core of its own (where one is free).
    pin_cores: bool = True


ConfigStore.instance().store(
    group="hydra/launcher", name="seed_groups", node=SeedGroupsLauncherConf, provider="rmsprl"
)


class SeedGroupsLauncher(Launcher):
    name = "seed_groups"

    def __init__(self, n_jobs: int = 1, max_seeds: int = 10, pin_cores: bool = True) -> None:
        for name, value in (("n_jobs", n_jobs), ("max_seeds", max_seeds)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(
                    f"hydra.launcher.{name}", f"must be an integer >= 1, got {value!r}"
                )
        if not isinstance(pin_cores, bool):
            raise ConfigError(
                "hydra.launcher.pin_cores", f"must be true or false, got {pin_cores!r}"
            )
        self.n_jobs = n_jobs
        self.max_seeds = max_seeds
        self.pin_cores = pin_cores
        self.config: DictConfig | None = None
        self.task_function: TaskFunction | None = None
        self.hydra_context: HydraContext | None = None

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config = config
        self.task_function = task_function
        self.hydra_context = hydra_context

    def launch(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> Sequence[JobReturn]:
        configs, groups = self._groups(job_overrides, initial_job_idx)
        args = [[configs[i] for i in group] for group in groups]
        results = self._run_groups(args)
        returns: list[Any] = [None] * len(configs)
        for group, group_returns in zip(groups, results, strict=True):
            for i, ret in zip(group, group_returns, strict=True):
                returns[i] = ret
        return returns

    def _groups(
        self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int
    ) -> tuple[list[DictConfig], list[list[int]]]:
        """The jobs' sweep configs, and the groups they run in (indices into the configs)."""
        from rmsprl.app import seed_group_jobs

        assert self.config is not None and self.hydra_context is not None
        setup_globals()
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        configs = []
        for idx, overrides in enumerate(job_overrides, start=initial_job_idx):
            cfg = self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))
            with open_dict(cfg):
                cfg.hydra.job.id = f"{cfg.hydra.job.name}_{idx}"
                cfg.hydra.job.num = idx
            configs.append(cfg)
        groups = seed_group_jobs.group_jobs(configs, self.max_seeds)
        log.info("%s is launching %d jobs as %d groups", self.name, len(configs), len(groups))
        for group in groups:
            seeds = [str(configs[i].seed) for i in group]
            first = " ".join(filter_overrides(job_overrides[group[0]]))
            log.info("\t%s : seeds %s", first, ", ".join(seeds))
        return configs, groups

    def _run_groups(self, groups: list[list[DictConfig]]) -> list[list[JobReturn]]:
        """Run each group (its jobs' configs); each group's job returns, in order."""
        if self.n_jobs == 1:
            return [self._run(g, Singleton.get_state()) for g in groups]
        from joblib import Parallel, delayed

        state = Singleton.get_state()
        return Parallel(n_jobs=self.n_jobs, backend="loky")(
            delayed(self._run)(g, state, self.pin_cores, os.getpid()) for g in groups
        )

    def _run(
        self,
        configs: list[DictConfig],
        singleton_state: dict[Any, Any],
        pin: bool = False,
        launched_by: int | None = None,
    ) -> list[JobReturn]:
        import contextlib

        from rmsprl.app import jobs, seed_group_jobs
        from rmsprl.app.cores import claimed_core

        if launched_by is not None and launched_by != os.getpid():  # a worker process
            jobs.end_with(launched_by)
        setup_globals()
        Singleton.set_state(singleton_state)
        assert self.hydra_context is not None and self.task_function is not None
        with claimed_core() if pin else contextlib.nullcontext():
            return seed_group_jobs.run_group(configs, self.hydra_context, self.task_function)
