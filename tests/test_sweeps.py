"""Grid searches (sweeps/): each sweep file holds the supplement's grid; a tiny grid runs through
Hydra's basic sweeper, Optuna's grid sampler and the submitit launcher; a failing job is
reported as failed while the others are ranked; the ranking picks the right setting."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import CONF, REPO, SWEEPS, TINY, run_sweep
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from rmsprl.analysis.stats import normalized_area, settled_at
from rmsprl.analysis.sweep_report import Criterion, load_sweep, main, rank_settings
from rmsprl.rundir.layout import write_marker

# Supplement B.1 (SPEC §4): the self-paced grid every case shares, K_OFFSET and ζ per case,
# and the GoalGAN and ALP-GMM grids.
SELF_PACED = {
    "teacher.k_alpha": [0, 5, 10],
    "runner.n_step": [8192, 16384],
    "teacher.kl_lb": [8000, 10000],
    "teacher.epsilon": [0.05, 0.1],
}
PER_CASE = {
    "two_door": {"teacher.k_offset": [60, 70], "teacher.zeta": [0.96, 0.98, 1.0, 1.2]},
    "swimmer": {"teacher.k_offset": [5, 10], "teacher.zeta": [1, 2, 3, 4]},
    "halfcheetah": {"teacher.k_offset": [70, 80], "teacher.zeta": [1, 2, 3, 4]},
}
GOAL_GAN = {
    "teacher.noise": [0.05, 0.1],
    "teacher.n_rollout": [50, 100],
    "teacher.p_success": [0.2, 0.3],
}
ALP_GMM = {
    "teacher.p_rand": [0.2, 0.3],
    "teacher.n_rollout": [100, 200],
    "teacher.buffer_size": [1000, 2000],
}


def expected_grid(case: str, teacher: str) -> dict[str, list]:
    grid = {"seed": [1, 2, 3]}
    if teacher in ("rm_sprl", "intermediate_sprl"):
        return grid | SELF_PACED | PER_CASE[case]
    return grid | (GOAL_GAN if teacher == "goal_gan" else ALP_GMM)


SWEEP_FILES = [
    (case, teacher)
    for case in PER_CASE
    for teacher in ("rm_sprl", "intermediate_sprl", "goal_gan", "alp_gmm")
]


def test_there_is_one_sweep_file_per_grid_search():
    assert sorted(p.stem for p in SWEEPS.glob("*.yaml")) == sorted(
        f"{c}_{t}" for c, t in SWEEP_FILES
    )


def compose_sweep(name: str, *overrides: str):
    with initialize_config_dir(config_dir=str(SWEEPS), version_base=None):
        return compose(
            name,
            overrides=[f"hydra.searchpath=[file://{CONF}]", *overrides],
            return_hydra_config=True,
        )


def parse_values(text: str) -> list:
    if text.startswith("range("):
        start, stop = map(int, text[len("range(") : -1].split(","))
        return list(range(start, stop))
    return [float(v) if "." in v else int(v) for v in text.split(",")]


@pytest.mark.parametrize("budget", ["paper", "quick"])
@pytest.mark.parametrize(("case", "teacher"), SWEEP_FILES)
def test_each_sweep_holds_the_supplements_grid_and_its_values_win(case, teacher, budget):
    name = f"{case}_{teacher}"
    cfg = compose_sweep(name, f"budget={budget}")
    assert (cfg.case.name, cfg.hydra.runtime.choices.teacher) == (case, teacher)
    params = {k: parse_values(v) for k, v in cfg.hydra.sweeper.params.items()}
    assert params == expected_grid(case, teacher)
    HydraConfig.instance().set_config(cfg)  # resolves ${hydra:…} as in a multirun
    try:
        assert cfg.hydra.sweep.dir == f"multirun/{name}/{budget}"
    finally:
        HydraConfig.instance().cfg = None
    assert OmegaConf.to_container(cfg.hydra.sweep)["subdir"] == "${hydra.job.override_dirname}"
    # A job of the grid gets the grid's values, whatever the budget says (`quick` sets its own
    # K_OFFSET and K_α through the case; the grid's overrides win).
    for pick in (0, -1):
        point = {k: v[pick] for k, v in params.items()}
        job = compose_sweep(name, f"budget={budget}", *(f"{k}={v}" for k, v in point.items()))
        for key, value in point.items():
            assert OmegaConf.select(job, key) == value, key


def test_slurm_launcher_takes_partition_time_cpus_and_memory():
    cfg = compose_sweep(
        "two_door_rm_sprl",
        "hydra/launcher=slurm",
        "hydra.launcher.partition=cpu",
        "hydra.launcher.timeout_min=300",
        "hydra.launcher.cpus_per_task=2",
        "hydra.launcher.mem_gb=8",
    )
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert (launcher.partition, launcher.timeout_min, launcher.cpus_per_task, launcher.mem_gb) == (
        "cpu",
        300,
        2,
        8,
    )
    assert launcher.max_num_timeout > 0  # a run that times out is requeued and resumes


# --- A tiny grid through each sweeper and launcher -------------------------------------------

# The two-door RM-guided SPRL sweep cut down to 2 x 2 settings x 2 seeds, each a run of 2
# iterations of 200 steps (TINY, one iteration less). The file's other dimensions are fixed to
# one value each as one-value sweeps (`choice(v)`): under the Optuna sweeper a plain `key=v`
# does not remove `key` from the file's grid.
GRID = {"teacher.epsilon": ["0.05", "0.1"], "teacher.zeta": ["0.96", "1.2"], "seed": ["1", "2"]}
ONE_VALUE = {"teacher.k_alpha": "0", "teacher.k_offset": "1", "teacher.kl_lb": "8000"}
SMALL = [
    *(o for o in TINY if not o.startswith(("runner.iterations", "runner.eval_every", "case."))),
    "runner.iterations=2",
    "runner.eval_every=1",
]
TINY_GRID = [
    *(f"{k}={','.join(v)}" for k, v in GRID.items()),
    *(f"{k}=choice({v})" for k, v in ONE_VALUE.items()),
    *(o.replace("=", "=choice(", 1) + ")" for o in SMALL if o.startswith("runner.n_step")),
    *(o for o in SMALL if not o.startswith("runner.n_step")),
]


def job_names(grid: dict[str, list[str]], fixed: dict[str, str]) -> set[str]:
    """The job directories Hydra names after each job's overrides (override_dirname)."""
    fixed = fixed | {
        k: v
        for k, v in (o.split("=", 1) for o in SMALL)
        if k not in ("runner.progress_bar", "runner.iterations")  # not in a job's directory
    }
    names = [fixed]
    for key, values in grid.items():
        names = [n | {key: v} for n in names for v in values]
    return {",".join(sorted(f"{k}={v}" for k, v in n.items())) for n in names}


def check_report(sweep_dir: Path, capsys, finished: int = 8) -> pd.DataFrame:
    """Run the sweep report on ``sweep_dir``; check its files; return the ranking."""
    assert main([str(sweep_dir)]) == 0
    out = capsys.readouterr().out
    assert f"{finished} finished, 0 failed, 0 incomplete" in out
    report = sweep_dir / "report"
    ranking = pd.read_csv(report / "ranking.csv")
    assert len(ranking) == 4 and ranking["rank"].tolist() == [1, 2, 3, 4]
    assert ranking.seeds.tolist() == [2, 2, 2, 2]
    assert {"teacher.epsilon", "teacher.zeta"} <= set(ranking.columns)
    assert (report / "ranking.md").read_text().startswith("# Sweep report")
    jobs = pd.read_csv(report / "jobs.csv")
    assert len(jobs) == finished and set(jobs.status) == {"finished"}
    metrics = pd.read_csv(report / "metrics.csv")
    assert len(metrics) == 2 * finished and {"job", "seed", "setting", "eval_return"} <= set(
        metrics
    )
    # The best setting, as a config its case can use.
    best = ranking.iloc[0]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose(
            "config",
            overrides=[f"hydra.searchpath=[file://{report}]", "teacher=rm_sprl", "+tuned=best"],
        )
    assert cfg.teacher.epsilon == best["teacher.epsilon"]
    assert cfg.teacher.zeta == best["teacher.zeta"]
    assert (cfg.runner.n_step, cfg.runner.iterations, cfg.teacher.k_offset) == (200, 2, 1)
    return ranking


def test_tiny_grid_through_the_basic_sweeper_then_again(tmp_path, capsys):
    sweep_dir = tmp_path / "sweep"
    first = run_sweep(sweep_dir, *TINY_GRID)
    assert first.returncode == 0, first.stderr[-3000:]
    names = job_names(GRID, ONE_VALUE)
    assert {p.name for p in sweep_dir.iterdir() if p.is_dir()} == names
    check_report(sweep_dir, capsys)
    # The report's command line, as a user runs it.
    result = subprocess.run(
        [sys.executable, "-m", "rmsprl.analysis.sweep_report", str(sweep_dir)],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "best: " in result.stdout and "rank" in result.stdout
    # Running the sweep again finds every run finished and changes nothing.
    stamps = {n: (sweep_dir / n / "metrics.csv").stat().st_mtime_ns for n in names}
    again = run_sweep(sweep_dir, *TINY_GRID)
    assert again.returncode == 0, again.stderr[-3000:]
    assert (again.stdout + again.stderr).count("already holds this finished run") == 8
    assert {n: (sweep_dir / n / "metrics.csv").stat().st_mtime_ns for n in names} == stamps


def test_tiny_grid_through_optunas_grid_sampler(tmp_path, capsys):
    sweep_dir = tmp_path / "sweep"
    result = run_sweep(sweep_dir, "hydra/sweeper=optuna_grid", *TINY_GRID)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "GridSampler" in result.stdout + result.stderr
    assert {p.name for p in sweep_dir.iterdir() if p.is_dir()} == job_names(GRID, ONE_VALUE)
    assert (sweep_dir / "optuna.db").exists()
    check_report(sweep_dir, capsys)


def test_tiny_grid_through_submitit_local(tmp_path, capsys):
    sweep_dir = tmp_path / "sweep"
    result = run_sweep(sweep_dir, "hydra/launcher=submitit_local", *TINY_GRID)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (sweep_dir / ".submitit").is_dir()  # one process per job
    assert {p.name for p in sweep_dir.iterdir() if p.is_dir() and p.name != ".submitit"} == (
        job_names(GRID, ONE_VALUE)
    )
    check_report(sweep_dir, capsys)


@pytest.mark.parametrize("launcher", ["basic", "submitit_local"])
def test_a_failing_job_is_reported_and_the_others_finish(tmp_path, capsys, launcher):
    sweep_dir = tmp_path / "sweep"
    # ε = 0 is refused when the job builds its teacher; the job beside it runs.
    grid = {"teacher.epsilon": ["0", "0.05"]}
    fixed = ONE_VALUE | {"teacher.zeta": "0.96", "seed": "1"}
    result = run_sweep(
        sweep_dir,
        f"hydra/launcher={launcher}",
        "teacher.epsilon=0,0.05",
        *(f"{k}=choice({v})" for k, v in fixed.items()),
        *(o.replace("=", "=choice(", 1) + ")" for o in SMALL if o.startswith("runner.n_step")),
        *(o for o in SMALL if not o.startswith("runner.n_step")),
    )
    assert result.returncode == 1  # Hydra reports the failure once every job has run
    assert "teacher.epsilon: must be a finite number > 0, got 0" in result.stdout + result.stderr
    names = job_names(grid, fixed)
    failed = next(n for n in names if "teacher.epsilon=0," in n)
    record = json.loads((sweep_dir / failed / "failure.json").read_text())
    assert record["exit_code"] == 2 and "teacher.epsilon" in record["error"]
    assert main([str(sweep_dir)]) == 0
    out = capsys.readouterr().out
    assert "2 jobs, 1 finished, 1 failed, 0 incomplete" in out
    refusal = "invalid config: teacher.epsilon: must be a finite number > 0"
    assert f"failed: {failed} (exit 2: {refusal}" in out
    ranking = pd.read_csv(sweep_dir / "report" / "ranking.csv")
    ranked = ranking[ranking["rank"].notna()]
    assert ranked["teacher.epsilon"].tolist() == [0.05]
    unranked = ranking[ranking["rank"].isna()].iloc[0]
    assert (unranked["teacher.epsilon"], unranked.seeds, unranked.not_finished) == (0, 0, 1)
    jobs = pd.read_csv(sweep_dir / "report" / "jobs.csv").set_index("job")
    assert jobs.loc[failed, "status"] == "failed"


# --- The ranking, on synthetic metrics -------------------------------------------------------

# Mean over two seeds of eval_return at each evaluation (five per run). The best final value
# is B's, 10, so a setting converges once its mean stays at or above 9.5.
SYNTHETIC = {
    # setting: (epsilon, n_step, mean curve)
    "A": (0.01, 100, [2.0, 9.6, 9.8, 9.7, 9.9]),  # there at 200 steps and stays
    "E": (0.02, 100, [1.0, 9.55, 9.6, 9.6, 9.6]),  # there at 200 steps too, smaller area
    "B": (0.03, 200, [1.0, 3.0, 5.0, 9.6, 10.0]),  # there at iteration 4 = 800 steps
    "C": (0.04, 50, [10.0, 10.0, 2.0, 3.0, 9.7]),  # touches early, stays from 250 steps
    "D": (0.05, 100, [8.0, 9.0, 9.4, 9.4, 9.4]),  # the largest area but never within 5 %
    "F": (0.06, 100, [0.0, 0.0, 0.0, 0.0, 0.0]),  # seed 2 incomplete: ranked on seed 1
    "G": (0.07, 100, None),  # both seeds failed: listed, not ranked
}


def write_job(root: Path, epsilon: float, n_step: int, seed: int, values, status: str) -> Path:
    overrides = [f"seed={seed}", f"teacher.epsilon={epsilon}", f"runner.n_step={n_step}"]
    job = root / ",".join(sorted(overrides))
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(OmegaConf.to_yaml(overrides))
    choices = {"case": "two_door", "teacher": "rm_sprl", "budget": "paper"}
    (job / ".hydra" / "hydra.yaml").write_text(
        OmegaConf.to_yaml({"hydra": {"runtime": {"choices": choices}}})
    )
    (job / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml({"runner": {"iterations": 5}}))
    if status == "failed":
        (job / "failure.json").write_text(json.dumps({"exit_code": 3, "error": "run stopped: x"}))
        return job
    rows = values if status == "finished" else values[:2]
    with (job / "metrics.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["iteration", "env_steps", "eval_return", "eval_success"])
        for i, value in enumerate(rows, start=1):
            writer.writerow([i, i * n_step, value, ""])
    if status == "finished":
        (job / "policy.zip").write_bytes(b"")
        (job / "teacher.json").write_text("{}")
        write_marker(job, len(rows), {})
    return job


@pytest.fixture
def synthetic_sweep(tmp_path) -> Path:
    root = tmp_path / "multirun"
    for label, (epsilon, n_step, curve) in SYNTHETIC.items():
        for seed, sign in ((1, 1.0), (2, -1.0)):
            if curve is None:
                write_job(root, epsilon, n_step, seed, None, "failed")
                continue
            # The seeds differ (±0.3, ±0.1, …) and average to the curve.
            values = [v + sign * 0.3 / (i + 1) for i, v in enumerate(curve)]
            if label == "F":
                values = curve if seed == 1 else values
            status = "incomplete" if label == "F" and seed == 2 else "finished"
            write_job(root, epsilon, n_step, seed, values, status)
    return root


def test_a_curve_settles_where_it_stays_and_its_area_is_its_mean_over_x():
    x = [100, 200, 300, 400]
    assert settled_at(x, [9.6, 9.7, 9.8, 9.9], 9.5) == 100  # there from the start
    assert settled_at(x, [10.0, 2.0, 9.6, 9.7], 9.5) == 300  # touched, fell back, then stayed
    assert np.isnan(settled_at(x, [9.6, 9.7, 9.8, 9.0], 9.5))  # falls back at the end
    assert normalized_area([0, 1, 3], [0.0, 2.0, 2.0]) == pytest.approx((1.0 + 4.0) / 3)
    assert normalized_area([5], [7.0]) == 7.0 and normalized_area([2, 2], [1.0, 3.0]) == 2.0


def test_ranking_picks_the_fastest_to_converge_to_the_best_return(synthetic_sweep):
    sweep = load_sweep(synthetic_sweep)
    assert len(sweep.jobs) == 14
    assert sweep.jobs.status.value_counts().to_dict() == {
        "finished": 11,
        "failed": 2,
        "incomplete": 1,
    }
    ranking = rank_settings(sweep)
    by_epsilon = {v[0]: k for k, v in SYNTHETIC.items()}
    order = [by_epsilon[float(e)] for e in ranking["teacher.epsilon"]]
    assert order == ["A", "E", "C", "B", "D", "F", "G"]
    assert ranking.attrs["best_final"] == pytest.approx(10.0)
    row = ranking.set_index(ranking["teacher.epsilon"].astype(float)).loc
    assert row[0.01, "converged_env_steps"] == 200 and row[0.01, "converged_iteration"] == 2
    assert row[0.03, "converged_env_steps"] == 800 and row[0.03, "converged_iteration"] == 4
    assert row[0.04, "converged_env_steps"] == 250
    assert pd.isna(row[0.05, "converged_env_steps"])
    assert row[0.05, "auc_eval_return"] > row[0.01, "auc_eval_return"]  # area breaks ties only
    assert (row[0.06, "seeds"], row[0.06, "not_finished"]) == (1, 1)
    assert pd.isna(row[0.07, "rank"]) and row[0.07, "not_finished"] == 2
    # Counted in iterations instead of env steps, B (iteration 4) comes before C (iteration 5).
    by_iteration = rank_settings(sweep, Criterion(x="iteration"))
    order = [by_epsilon[float(e)] for e in by_iteration["teacher.epsilon"]]
    assert order[:4] == ["A", "E", "B", "C"]


def test_report_writes_the_best_setting_as_case_values(synthetic_sweep, capsys):
    assert main([str(synthetic_sweep)]) == 0
    out = capsys.readouterr().out
    assert "14 jobs, 11 finished, 2 failed, 1 incomplete" in out
    assert "best: runner.n_step=100,teacher.epsilon=0.01" in out
    best = OmegaConf.load(synthetic_sweep / "report" / "tuned" / "best.yaml")
    assert OmegaConf.to_container(best) == {
        "case": {"self_paced": {"epsilon": 0.01}, "budgets": {"paper": {"n_step": 100}}}
    }
    markdown = (synthetic_sweep / "report" / "ranking.md").read_text()
    assert "## Jobs that did not finish" in markdown and "run stopped: x" in markdown


def test_report_of_a_sweep_with_nothing_finished_yet_lists_its_jobs(tmp_path, capsys):
    root = tmp_path / "multirun"
    write_job(root, 0.01, 100, 1, [1.0, 2.0], "incomplete")
    write_job(root, 0.01, 100, 2, None, "failed")
    assert main([str(root)]) == 2
    captured = capsys.readouterr()
    assert "2 jobs, 0 finished, 1 failed, 1 incomplete" in captured.out
    assert captured.out.count("incomplete: ") == 1 and "failed: " in captured.out
    assert "no finished job with a 'eval_return' value (0 of 2 jobs finished)" in captured.err
    assert not (root / "report").exists()


def test_report_of_a_directory_without_jobs_says_so(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "no job directories" in capsys.readouterr().err
