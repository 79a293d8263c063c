"""``hydra/launcher=seed_groups_slurm``: each seed group of a multirun is one Slurm job.

The jobs are grouped as ``hydra/launcher=seed_groups`` groups them (the seeds of a setting
together, ``learner=batched_sac``); each group is then submitted through submitit's Slurm
executor, one array task per group, with the resources of ``conf/hydra/launcher/
seed_groups_slurm.yaml``. The submitted callable has submitit's ``checkpoint`` hook, so a group
preempted or near its time limit is requeued as it was submitted and its seeds resume from
their checkpoints, as a ``hydra/launcher=slurm`` job does.
"""

# No `from __future__ import annotations`: Hydra loads plugin modules without sys.modules.

import logging
from pathlib import Path
from typing import Any

from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn
from omegaconf import DictConfig, OmegaConf

from hydra_plugins.rmsprl_seed_groups.seed_groups_launcher import SeedGroupsLauncher

log = logging.getLogger(__name__)


class SeedGroupsSlurmLauncher(SeedGroupsLauncher):
    name = "seed_groups_slurm"

    def __init__(
        self,
        submitit_folder: str,
        max_seeds: int = 10,
        max_num_timeout: int = 3,
        **slurm: Any,
    ) -> None:
        """``slurm``: submitit's Slurm parameters (``timeout_min``, ``partition``, ``mem_gb``,
        ``cpus_per_task``, ``signal_delay_s``, …) without their ``slurm_`` prefix."""
        super().__init__(n_jobs=1, max_seeds=max_seeds, pin_cores=False)
        self.submitit_folder = submitit_folder
        self.max_num_timeout = max_num_timeout
        self.slurm = {
            k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
            for k, v in slurm.items()
        }

    def _run_groups(self, groups: list[list[DictConfig]]) -> list[list[JobReturn]]:
        import submitit

        assert self.config is not None
        executor = submitit.AutoExecutor(
            folder=self.submitit_folder, cluster="slurm", slurm_max_num_timeout=self.max_num_timeout
        )
        executor.update_parameters(**{f"slurm_{k}": v for k, v in self.slurm.items()})
        Path(self.submitit_folder).parent.mkdir(parents=True, exist_ok=True)
        state = Singleton.get_state()
        jobs = executor.map_array(self, groups, [state] * len(groups))
        for job, group in zip(jobs, groups, strict=True):
            log.info("\tSlurm job %s: seeds %s", job.job_id, ", ".join(str(c.seed) for c in group))
        return [job.results()[0] for job in jobs]

    def __call__(
        self, configs: list[DictConfig], singleton_state: dict[Any, Any]
    ) -> list[JobReturn]:
        """One group, inside its Slurm job."""
        return self._run(configs, singleton_state)

    def checkpoint(self, *args: Any, **kwargs: Any) -> Any:
        """submitit's hook before a requeue: the same group again; its seeds resume from their
        checkpoints (a run directory resumes whoever starts it)."""
        import submitit

        return submitit.helpers.DelayedSubmission(self, *args, **kwargs)
