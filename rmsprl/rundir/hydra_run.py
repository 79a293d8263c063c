"""What Hydra would write into a run directory, written by the app once a start is accepted.

Hydra writes its per-run metadata (``.hydra/``) and opens the log file before the app runs, so
a start the app then refuses would replace an existing run's ``.hydra/config.yaml`` with the
refused config and append to its log. ``conf/config.yaml`` turns both off
(``hydra.output_subdir: null``, ``hydra/job_logging: console``) and the app writes the same
files here: ``.hydra/config.yaml``, ``hydra.yaml`` and ``overrides.yaml`` as Hydra does
(the reports read them), and ``<job name>.log``.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from rmsprl.rundir import atomic
from rmsprl.rundir.layout import HYDRA_DIR

# The format of Hydra's default job logging (conf/hydra/job_logging/console.yaml).
LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"


def write_metadata(output_dir: Path, cfg: DictConfig) -> None:
    """``.hydra/config.yaml`` (the task's config), ``hydra.yaml`` and ``overrides.yaml``."""
    hydra_cfg = HydraConfig.get()
    metadata = output_dir / HYDRA_DIR
    metadata.mkdir(exist_ok=True)
    atomic.write_text(metadata / "config.yaml", OmegaConf.to_yaml(cfg))
    atomic.write_text(metadata / "hydra.yaml", OmegaConf.to_yaml({"hydra": hydra_cfg}))
    atomic.write_text(metadata / "overrides.yaml", OmegaConf.to_yaml(hydra_cfg.overrides.task))


@contextlib.contextmanager
def log_file(output_dir: Path, seed: int | None = None) -> Iterator[None]:
    """Log to ``<output_dir>/<job name>.log`` (appending) while the block runs.

    With ``seed`` (a seed of a group, :mod:`rmsprl.app.seed_group_jobs`), the records that name
    another seed (``extra={"seed": ...}``) are left out.
    """
    handler = logging.FileHandler(output_dir / f"{HydraConfig.get().job.name}.log")
    handler.setFormatter(logging.Formatter(LOG_FORMAT))
    if seed is not None:
        handler.addFilter(lambda record: getattr(record, "seed", seed) == seed)
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        yield
    finally:
        root.removeHandler(handler)
        handler.close()


# A run's choices as its reports and trackers name them: label → Hydra's config group.
LABEL_GROUPS = {"method": "teacher", "case": "case", "budget": "budget", "protocol": "protocol"}


def run_labels(cfg: DictConfig) -> dict[str, str]:
    """``method``, ``case``, ``budget`` and ``protocol`` of the run: Hydra's choices where Hydra
    composed the config; else what the config itself says (its case's and protocol's names)."""
    if HydraConfig.initialized():
        choices = HydraConfig.get().runtime.choices
        return {label: str(choices[g]) for label, g in LABEL_GROUPS.items() if choices.get(g)}
    named = {
        "case": OmegaConf.select(cfg, "case.name"),
        "protocol": cfg.get("protocol", {}).get("name"),
    }
    return {label: str(value) for label, value in named.items() if value is not None}
