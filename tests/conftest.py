import subprocess
import sys
from pathlib import Path

import pytest
import torch
from omegaconf import DictConfig

from rmsprl import CONF_DIR as CONF
from rmsprl import schema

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
# The schemas conf/ extends, for the tests that compose configs with Hydra's API themselves.
schema.register_configs()


@pytest.fixture
def compose_config():
    def _compose(*overrides: str) -> DictConfig:
        return schema.compose_config(overrides)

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
