import subprocess
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from rmsprl import CONF_DIR as CONF

REPO = CONF.parent

# A budget far below `quick`: a few hundred env steps, for smoke runs of the whole app.
TINY = [
    "runner.n_step=200",
    "runner.iterations=3",
    "runner.eval_every=2",
    "runner.progress_bar=false",
    "evaluation.episodes=4",
    "learner.learning_starts=100",
    "case.self_paced.k_offset=1",
    "case.self_paced.k_alpha=1",
]

torch.set_num_threads(1)


@pytest.fixture
def compose_config():
    def _compose(*overrides: str) -> DictConfig:
        with initialize_config_dir(config_dir=str(CONF), version_base=None):
            return compose("config", overrides=list(overrides))

    return _compose


def run_app(*overrides: str, run_dir: Path) -> subprocess.CompletedProcess:
    """``python -m rmsprl <overrides>`` in a subprocess, its run directory ``run_dir``."""
    return subprocess.run(
        [sys.executable, "-m", "rmsprl", f"hydra.run.dir={run_dir}", *overrides],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
