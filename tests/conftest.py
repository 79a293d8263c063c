import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import DictConfig

from rmsprl import CONF_DIR as CONF  # noqa: F401  (the tests import it from here)
from rmsprl import schema

REPO = Path(__file__).resolve().parent.parent
SWEEPS = REPO / "sweeps"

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


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_basetemp(tmp_path_factory):
    """SB3 gives a learner made without a logger a folder of its own, by default a new
    ``SB3-<date>`` in /tmp that nothing deletes; the tests' (and the subprocesses they start)
    go under pytest's basetemp instead."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))
    yield
    mp.undo()


def compose_overrides(*overrides: str) -> DictConfig:
    """The app's config composed with ``overrides``, as ``python -m rmsprl`` would."""
    return schema.compose_config(overrides)


@pytest.fixture
def compose_config():
    return compose_overrides


def two_door_teacher(cls, **arguments):
    """A ``cls`` teacher on the two-door case's context space (in float64) and mapping F, with
    seed 0; ``arguments`` are its hyperparameters, and may replace those."""
    import gymnasium as gym

    from rmsprl.envs.two_door import TWO_DOOR_MAPPING

    space = gym.spaces.Box(-4.0, 4.0, (2,), np.float64)
    return cls(**{"context_space": space, "mapping": TWO_DOOR_MAPPING, "seed": 0, **arguments})


def resumable(iterations: int) -> list[str]:
    """TINY with ``iterations`` iterations of 203 steps. 203 is not a multiple of SAC's
    train_freq (5), like the paper's 16384: iteration boundaries fall inside SB3 rollouts."""
    return [o for o in TINY if not o.startswith("runner.")] + [
        "runner.n_step=203",
        f"runner.iterations={iterations}",
        "runner.eval_every=2",
        "runner.progress_bar=false",
    ]


def metrics_rows(run_dir: Path) -> list[dict]:
    """``run_dir``'s metrics.csv rows, without the wall-clock columns (never the same twice)."""
    from rmsprl.rundir.layout import TIMING_COLUMNS

    with (run_dir / "metrics.csv").open() as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]


def interrupt_after(iteration: int, fault=KeyboardInterrupt):
    """Row writers that raise ``fault`` right after iteration ``iteration``'s row is written
    (``runner.run(writers=...)``), before its checkpoint."""

    def interrupt(row):
        if row["iteration"] == iteration:
            raise fault

    return [interrupt]


def resumed_after_interruption(overrides: list[str], run_dir: Path, iteration: int) -> list[dict]:
    """Run the app's config with ``overrides`` on ``run_dir``, interrupt it after iteration
    ``iteration``'s row, start it again; returns the resumed run's rows."""
    from rmsprl.app.build import build_runner

    runner = build_runner(compose_overrides(*overrides), run_dir)
    with pytest.raises(KeyboardInterrupt):
        runner.run(writers=interrupt_after(iteration))
    return build_runner(compose_overrides(*overrides), run_dir).run()


def sweep_command(sweep_dir: Path, *overrides: str, name: str = "two_door_rm_sprl") -> list[str]:
    """``python -m rmsprl -m`` of ``sweeps/<name>.yaml`` into ``sweep_dir``."""
    return [
        sys.executable,
        "-m",
        "rmsprl",
        "-m",
        "--config-dir",
        str(SWEEPS),
        "--config-name",
        name,
        f"hydra.sweep.dir={sweep_dir}",
        *overrides,
    ]


def run_sweep(
    sweep_dir: Path, *overrides: str, name: str = "two_door_rm_sprl", timeout: float = 600
) -> subprocess.CompletedProcess:
    """The sweep of :func:`sweep_command`, to its end."""
    return subprocess.run(
        sweep_command(sweep_dir, *overrides, name=name),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_app(*overrides: str, run_dir: Path) -> subprocess.CompletedProcess:
    """``python -m rmsprl <overrides>`` in a subprocess, its run directory ``run_dir``."""
    return subprocess.run(
        [sys.executable, "-m", "rmsprl", f"hydra.run.dir={run_dir}", *overrides],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )


def teleport(env, x: float, initial_pose: bool = False) -> None:
    """Put a MuJoCo env's body at rest with its torso at ``x``: in its shape as it is, or in
    its initial pose."""
    inner = env.unwrapped.inner
    qpos = (inner.init_qpos if initial_pose else inner.data.qpos).copy()
    qpos[0] = x
    inner.set_state(qpos, np.zeros(inner.model.nv))


STRACE = shutil.which("strace")
NO_STRACE = "the fault-injection tests need strace (apt-get install strace, as .ci/run does)"


def strace(syscall: str, action: str, *paths: Path) -> tuple[str, ...]:
    """Run under strace, ``action`` (``error=ENOSPC``, ``signal=KILL``) injected into every
    ``syscall`` on one of ``paths`` (strace's -P: the path or a descriptor open on it)."""
    assert STRACE is not None, NO_STRACE
    return (
        STRACE,
        "-f",
        "-qq",
        "-o",
        os.devnull,
        "-e",
        f"trace={syscall}",
        "-e",
        f"inject={syscall}:{action}",
        *(f"-P{p}" for p in paths),
    )
