"""Cases 2 and 3 end to end: every teacher runs on the Swimmer and the HalfCheetah."""

import csv

import pytest
from conftest import CONF, TINY

from rmsprl.app.build import build_runner
from rmsprl.rundir.layout import metric_columns

TEACHERS = sorted(p.stem for p in (CONF / "teacher").glob("*.yaml"))
CASES = {"swimmer": 2, "halfcheetah": 3}
SMALL_EPISODES = ["env.max_episode_steps=80"]  # several episodes per 200-step iteration


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("teacher", TEACHERS)
def test_smoke_run_of_every_teacher(compose_config, tmp_path, case, teacher):
    runner = build_runner(
        compose_config(f"case={case}", f"teacher={teacher}", *TINY, *SMALL_EPISODES), tmp_path
    )
    rows = runner.run()
    assert [r["iteration"] for r in rows] == [1, 2, 3]
    with (tmp_path / "metrics.csv").open() as f:
        header = next(csv.reader(f))
    assert header[: len(metric_columns(CASES[case]))] == metric_columns(CASES[case])
    assert all(r["n_episodes"] >= 2 for r in rows)
    assert (tmp_path / "policy.zip").exists()


def test_headline_command_composes_the_paper_case(compose_config, tmp_path):
    """`python -m rmsprl case=halfcheetah teacher=rm_sprl` (the quick budget by default)."""
    runner = build_runner(compose_config("case=halfcheetah", "teacher=rm_sprl"), tmp_path)
    assert runner.teacher.estimator == "rm" and runner.teacher.context_dim == 3
    assert runner.learner.observation_space.shape == (9 + 9 + 5 + 3,)
    assert runner.learner.gamma == 0.99 and runner.learner.batch_size == 256


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("teacher", TEACHERS)
def test_quick_budget_of_every_teacher(compose_config, tmp_path, case, teacher):
    runner = build_runner(
        compose_config(f"case={case}", f"teacher={teacher}", "runner.progress_bar=false"), tmp_path
    )
    rows = runner.run()
    assert len(rows) == runner.iterations
    assert "eval_success" in rows[-1]


@pytest.mark.parametrize("case", ["two_door", *sorted(CASES)])
def test_a_quick_run_is_quiet_and_writes_nothing_outside_its_run_directory(tmp_path, case):
    """No deprecation warning (MuJoCo's ``settotalmass`` included), no OpenGL chatter, and no
    MUJOCO_LOG.TXT or other file in the working directory: a run writes into its own directory
    only."""
    import subprocess
    import sys

    cwd, run_dir = tmp_path / "cwd", tmp_path / "run"
    cwd.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "rmsprl", f"case={case}", f"hydra.run.dir={run_dir}", *TINY,
         *(SMALL_EPISODES if case in CASES else [])],
        cwd=cwd, capture_output=True, text=True, timeout=300,
        env={**__import__("os").environ, "PYTHONWARNINGS": "default"},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    output = done.stdout + done.stderr
    for noise in ("settotalmass", "DeprecationWarning", "OpenGL_accelerate", "WARNING: "):
        assert noise not in output, output[-3000:]
    assert sorted(p.name for p in cwd.iterdir()) == []
