"""``hydra/sweeper=tpe``: a sweep file's grid searched by an Optuna study, with pruning.

Each trial is one setting drawn by the sampler (TPE) from the grid's values, run for every seed
of the sweep and measured in rungs, where the pruner may stop it; the study is kept in SQLite
and a rerun continues it. What a study does is :mod:`rmsprl.tuning.tuner`'s; this class reads its
settings and hands the trials' jobs to the sweep's launcher.
"""

# No `from __future__ import annotations`: Hydra loads plugin modules without sys.modules,
# where dataclasses cannot resolve string annotations. typing's Optional, Dict and List: the
# structured config's annotations are read by OmegaConf.
# ruff: noqa: UP006, UP035, UP045

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.plugins import Plugins
from hydra.core.utils import JobStatus
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)


@dataclass
class TPESweeperConf:
    _target_: str = "hydra_plugins.rmsprl_tuner.tpe_sweeper.TPESweeper"
    # The grid: a sweep file's (or the command line's) values per dimension; `seed` is the
    # trials' seeds, not a dimension.
    params: Optional[Dict[str, str]] = None
    # The study, in SQLite: the same name and storage continue it.
    study_name: str = "${hydra.job.config_name}"
    storage: str = "sqlite:///${hydra.sweep.dir}/tuning.db"
    # Trials in the study (all states, earlier sweeps' counted); stop sooner once its trials
    # trained max_env_steps env steps (null: no limit).
    n_trials: int = 20
    max_env_steps: Optional[int] = None
    # Trials whose rungs are launched together (a parallel launcher runs their jobs at once).
    n_jobs: int = 1
    # Where a trial is measured (and may be pruned): shares of runner.iterations, rounded up
    # to an evaluation; the full run is the last rung.
    rungs: List[float] = field(default_factory=lambda: [0.25, 0.5])
    # The metrics.csv column whose seed-mean curve (area over env steps / span) is reported.
    metric: str = "eval_return"
    sampler: Any = None  # conf/hydra/sweeper/tpe.yaml: TPESampler
    pruner: Any = None  # hydra/sweeper/pruner=median|successive_halving|none


ConfigStore.instance().store(
    group="hydra/sweeper", name="tpe_base", node=TPESweeperConf, provider="rmsprl"
)


class TPESweeper(Sweeper):
    def __init__(
        self,
        params: Optional[Dict[str, str]],
        study_name: str,
        storage: str,
        n_trials: int,
        max_env_steps: Optional[int],
        n_jobs: int,
        rungs: List[float],
        metric: str,
        sampler: Any,
        pruner: Any,
    ) -> None:
        from rmsprl.tuning.tuner import Budget

        self.params = None if params is None else {str(k): str(v) for k, v in params.items()}
        self.study_name = study_name
        self.storage = storage
        self.budget = Budget(n_trials=n_trials, n_jobs=n_jobs, max_env_steps=max_env_steps)
        self.rung_shares = [float(r) for r in rungs]
        self.metric = metric
        self.sampler = sampler
        self.pruner = pruner
        self.config: Optional[DictConfig] = None
        self.hydra_context: Optional[HydraContext] = None
        self.launcher: Any = None
        self.job_idx = 0
        self._dirs: Dict[tuple, Path] = {}

    def setup(
        self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig
    ) -> None:
        self.config = config
        self.hydra_context = hydra_context
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config
        )

    def sweep(self, arguments: List[str]) -> None:
        from rmsprl.analysis.sweep_report import Criterion
        from rmsprl.tuning import tuner

        assert self.config is not None
        space = tuner.search_space(self.params, arguments)
        given = [] if space.iterations is None else [f"{tuner.ITERATIONS_KEY}={space.iterations}"]
        first = self._job_config(
            [*space.fixed, *(f"{k}={v[0]}" for k, v in space.dimensions.items()), *given]
        )
        rungs = tuner.rung_iterations(
            int(first.runner.iterations), int(first.runner.eval_every), self.rung_shares
        )
        tuner.check_study_settings(
            self.study_name, self.storage, self.metric, _teacher_metrics(first)
        )
        sweep_dir = Path(str(self.config.hydra.sweep.dir))
        with tuner.exclusive_study(sweep_dir, self.study_name):
            OmegaConf.save(self.config, sweep_dir / "multirun.yaml")
            study = tuner.open_study(self.study_name, self.storage, self.sampler, self.pruner)
            log.info("tpe sweeper: study %r in %s", self.study_name, self.storage)
            log.info("tpe sweeper: %s", tuner.describe(space, rungs, self.budget))
            tuner.Tuner(
                study=study,
                space=space,
                rungs=rungs,
                budget=self.budget,
                launch=self._launch,
                run_dir_of=self._run_dir,
                sweep_dir=sweep_dir,
                criterion=Criterion(metric=self.metric),
            ).run()

    def _job_config(self, overrides: List[str]) -> DictConfig:
        assert self.hydra_context is not None and self.config is not None
        return self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))

    def _run_dir(self, overrides: List[str]) -> Path:
        """Where the launcher will put the job with ``overrides`` (runner.iterations aside)."""
        key = tuple(overrides)
        if key not in self._dirs:
            cfg = self._job_config(overrides)
            HydraConfig.instance().set_config(cfg)
            try:
                sweep_dir = str(OmegaConf.select(cfg, "hydra.sweep.dir"))
                subdir = str(OmegaConf.select(cfg, "hydra.sweep.subdir"))
            finally:
                assert self.config is not None
                HydraConfig.instance().set_config(self.config)
            self._dirs[key] = (Path(sweep_dir) / subdir).absolute()
        return self._dirs[key]

    def _launch(self, jobs: List[List[str]]) -> List[Any]:
        from rmsprl.tuning.tuner import Outcome

        returns = self.launcher.launch(jobs, initial_job_idx=self.job_idx)
        self.job_idx += len(jobs)
        outcomes = []
        for ret in returns:
            if ret.status == JobStatus.COMPLETED:
                outcomes.append(Outcome(ok=True))
            else:
                outcomes.append(Outcome(ok=False, error=str(ret._return_value)))
        return outcomes


def _teacher_metrics(cfg: DictConfig) -> tuple:
    """The extra ``metrics.csv`` columns of the job's teacher class (its ``extra_metrics``)."""
    from hydra.utils import get_class

    from rmsprl import targets

    name = OmegaConf.select(cfg, "teacher._target_")
    if not isinstance(name, str) or not targets.is_allowed(name):
        return ()  # the job itself refuses it, in one line
    return tuple(get_class(name).extra_metrics)
