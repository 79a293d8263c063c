"""Tuning with Optuna (rmsprl.tuning.tuner, ``hydra/sweeper=tpe``): the search space is the sweep's
grid without the seed; trials run in rungs and are pruned on their seed-mean curve; pruned runs
are marked and never ranked; a setting asked for twice is run once; the study resumes from
SQLite, trials interrupted mid-rung included; and the whole thing runs through Hydra."""

import csv
import json
import subprocess
from pathlib import Path

import optuna
import pandas as pd
import pytest
from conftest import metrics_rows, run_sweep
from omegaconf import OmegaConf
from optuna.trial import TrialState

from rmsprl.analysis.sweep_report import Criterion
from rmsprl.analysis.sweep_report import main as sweep_report_main
from rmsprl.analysis.tuning_study import main as tuning_study_main
from rmsprl.analysis.tuning_study import measure, random_search_rank
from rmsprl.rundir.layout import (
    FINISHED,
    PRUNED,
    PRUNED_FILE,
    TRIALS_FILE,
    TUNING_DIR,
    read_metrics,
    run_status,
    write_marker,
    write_pruned,
)
from rmsprl.tuning.tuner import (
    Budget,
    Outcome,
    Tuner,
    TuningError,
    check_study_settings,
    exclusive_study,
    open_study,
    rung_iterations,
    search_space,
    trial_value,
)

optuna.logging.set_verbosity(optuna.logging.WARNING)


# --- The search space and the rungs ------------------------------------------------------------


def test_the_search_space_is_the_grid_without_the_seed_and_the_command_line_wins():
    params = {
        "teacher.zeta": "0.96,1.2",
        "teacher.k_alpha": "0,5",
        "seed": "range(1,4)",
        "teacher.kl_lb": "8000,10000",
    }
    space = search_space(
        params,
        [
            "teacher.k_alpha=0,5,10",
            "teacher.kl_lb=choice(8000)",
            "runner.iterations=40",
            "learner=sac",
        ],
    )
    assert space.dimensions == {
        "teacher.zeta": ["0.96", "1.2"],
        "teacher.k_alpha": ["0", "5", "10"],
    }
    assert space.seeds == ["1", "2", "3"]
    assert space.fixed == ["teacher.kl_lb=8000", "learner=sac"]
    assert space.iterations == "40"  # the last rung's, not a fixed override: the rungs grow it
    assert space.size == 6


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["teacher.zeta=interval(0.9,1.2)"], "teacher.zeta: interval(0.9,1.2) is an interval"),
        (
            ["teacher.zeta=0.96,1.2", "runner.iterations=10,20"],
            "runner.iterations: the rungs grow it",
        ),
        (["teacher.zeta=0.96", "seed=range(1,3)"], "hydra.sweeper.params: nothing to search"),
        (["teacher.zeta=0.96,0.96"], "teacher.zeta: a value is given twice"),
    ],
)
def test_a_space_that_cannot_be_searched_is_refused_in_one_line(arguments, message):
    with pytest.raises(TuningError) as err:
        search_space(None, arguments)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_rungs_are_shares_of_the_run_rounded_up_to_an_evaluation():
    assert rung_iterations(40, 5, [0.25, 0.5]) == [10, 20, 40]
    assert rung_iterations(350, 5, [0.1, 0.3]) == [35, 105, 350]
    assert rung_iterations(4, 3, [0.5]) == [3, 4]
    assert rung_iterations(4, 1, []) == [4]
    for bad in ([0.5, 0.25], [0.0, 0.5], [0.5, 1.0]):
        with pytest.raises(TuningError, match="hydra.sweeper.rungs: must be increasing shares"):
            rung_iterations(40, 5, bad)


@pytest.mark.parametrize(
    ("field", "value"), [("n_trials", 0), ("n_jobs", 1.5), ("max_env_steps", 0)]
)
def test_a_bad_budget_is_refused_naming_its_field(field, value):
    with pytest.raises(TuningError, match=f"hydra.sweeper.{field}: must be"):
        Budget(**{field: value})


# --- The study's loop, on runs written by a fake launcher ----------------------------------------

N_STEP = 100
ITERATIONS = 8
QUALITY = {"0.01": 1.0, "0.02": 2.0, "0.03": 3.0, "0.04": 4.0}  # setting ε: QUALITY[ε]·t/8
ORDER = ("0.04", "0.01", "0.03", "0.02")
SEED_SHIFT = {"1": -0.1, "2": 0.1}  # the seeds differ and average to the setting's curve


def job_values(overrides: list[str]) -> dict[str, str]:
    return dict(o.split("=", 1) for o in overrides)


class FakeRuns:
    """A launcher and run directories: each job writes the rows of the iterations it adds, its
    config and its finished marker, like a run of ``runner.iterations`` iterations."""

    def __init__(self, root: Path, fail: str | None = None, stop_after: int | None = None):
        self.root = root
        self.fail = fail  # the teacher.epsilon whose jobs fail
        self.stop_after = stop_after  # launches, then an interruption (the sweep is killed)
        self.launched: list[list[str]] = []

    def run_dir_of(self, overrides: list[str]) -> Path:
        return self.root / ",".join(sorted(overrides))

    def launch(self, jobs: list[list[str]]) -> list[Outcome]:
        if self.stop_after is not None and len(self.launched) >= self.stop_after:
            # Killed in the middle of the rung: the first job trained one iteration more.
            first = job_values(jobs[0])
            run_dir = self.run_dir_of(jobs[0][:-1])
            done = read_metrics(run_dir / "metrics.csv")
            partial = (0 if done is None else len(done)) + 1
            self.write_run(run_dir, first | {"runner.iterations": str(partial)})
            raise KeyboardInterrupt
        self.launched.append(
            [next(o for o in job if o.startswith("runner.iterations")) for job in jobs]
        )
        outcomes = []
        for job in jobs:
            values = job_values(job)
            if values["teacher.epsilon"] == self.fail:
                outcomes.append(Outcome(ok=False, error="run stopped: boom"))
                continue
            self.write_run(self.run_dir_of(job[:-1]), values)
            outcomes.append(Outcome(ok=True))
        return outcomes

    def write_run(self, run_dir: Path, values: dict[str, str]) -> None:
        run_dir.mkdir(parents=True, exist_ok=True)
        target = int(values["runner.iterations"])
        old = read_metrics(run_dir / "metrics.csv")
        start = 0 if old is None else len(old)
        quality = QUALITY[values["teacher.epsilon"]] + SEED_SHIFT[values["seed"]]
        with (run_dir / "metrics.csv").open("a", newline="") as f:
            writer = csv.writer(f)
            if start == 0:
                writer.writerow(["iteration", "env_steps", "eval_return"])
            for t in range(start + 1, target + 1):
                writer.writerow([t, t * N_STEP, quality * t / ITERATIONS])
        (run_dir / "run_config.yaml").write_text(
            OmegaConf.to_yaml({"runner": {"iterations": target}})
        )
        hydra_dir = run_dir / ".hydra"
        hydra_dir.mkdir(exist_ok=True)
        (hydra_dir / "overrides.yaml").write_text(
            OmegaConf.to_yaml([f"{k}={v}" for k, v in values.items()])
        )
        (hydra_dir / "hydra.yaml").write_text(
            OmegaConf.to_yaml({"hydra": {"runtime": {"choices": {"case": "two_door"}}}})
        )
        (run_dir / "policy.zip").write_bytes(b"")
        (run_dir / "teacher.json").write_text("{}")
        write_marker(run_dir, target, {})


def make_tuner(
    tmp_path: Path, runs: FakeRuns, *, n_trials: int, pruner=None, name="study", n_jobs=1, order=()
):
    space = search_space({"teacher.epsilon": "0.01,0.02,0.03,0.04", "seed": "1,2"}, [])
    study = open_study(
        name,
        f"sqlite:///{tmp_path}/tuning.db",
        optuna.samplers.RandomSampler(seed=3),
        pruner or optuna.pruners.MedianPruner(n_startup_trials=1),
    )
    for epsilon in order:  # these settings first, in this order
        study.enqueue_trial({"teacher.epsilon": epsilon})
    return Tuner(
        study=study,
        space=space,
        rungs=[2, 4, ITERATIONS],
        budget=Budget(n_trials=n_trials, n_jobs=n_jobs),
        launch=runs.launch,
        run_dir_of=runs.run_dir_of,
        sweep_dir=runs.root,
    )


def trials_table(tmp_path: Path, name: str = "study") -> pd.DataFrame:
    return pd.read_csv(
        tmp_path / "sweep" / TUNING_DIR / name / TRIALS_FILE, dtype={"teacher.epsilon": str}
    )


@pytest.mark.parametrize("n_jobs", [1, 2])
def test_a_trial_is_the_seed_mean_curve_and_a_worse_one_is_pruned_and_marked(
    tmp_path, n_jobs, capsys
):
    runs = FakeRuns(tmp_path / "sweep")
    tuner = make_tuner(tmp_path, runs, n_trials=6, n_jobs=n_jobs, order=ORDER)
    tuner.run()
    trials = trials_table(tmp_path)
    assert len(trials) == 6
    # One at a time: 0.04 in full; then each of the others below the median of the complete
    # trials (0.04's alone) at iteration 2. Two at a time: 0.04 and 0.01 both in full (no
    # trial was complete at their rungs), then 0.03 above their median, 0.02 below it.
    if n_jobs == 1:
        assert trials.state[:4].tolist() == ["complete", "pruned", "pruned", "pruned"]
        assert trials.iterations[:4].tolist() == [8, 2, 2, 2]
    else:
        assert trials.state[:4].tolist() == ["complete", "complete", "complete", "pruned"]
    states = set(trials.state)
    assert {"complete", "pruned"} <= states and "fail" not in states
    study = tuner.study
    for t in study.trials:
        x = t.params["teacher.epsilon"]
        dirs = [runs.run_dir_of([f"teacher.epsilon={x}", f"seed={s}"]) for s in ("1", "2")]
        # The value at each rung is the seed mean's area over env steps / span: the mean of a
        # line from QUALITY/8 at 100 steps to QUALITY·t/8 at 100·t steps.
        for step, value in t.intermediate_values.items():
            assert value == pytest.approx(QUALITY[x] * (1 + step) / 2 / ITERATIONS)
            assert value == pytest.approx(trial_value(dirs, step, Criterion()))
        if t.state == optuna.trial.TrialState.PRUNED and not t.user_attrs.get("same_as"):
            stopped = max(t.intermediate_values)
            assert stopped < ITERATIONS
            for d in dirs:  # shortened runs, visibly so: never ranked with the full ones
                assert json.loads((d / PRUNED_FILE).read_text())["iterations"] == stopped
                assert run_status(d, read_metrics(d / "metrics.csv"))[0] == PRUNED
        if t.state == optuna.trial.TrialState.COMPLETE and not t.user_attrs.get("same_as"):
            assert max(t.intermediate_values) == ITERATIONS
            assert all(run_status(d, None)[0] == FINISHED for d in dirs)
    # The best complete setting is the best of those tried in full, by the sweep report too.
    complete = trials[trials.state == "complete"]
    best = complete.loc[complete.value.idxmax(), "teacher.epsilon"]
    ranking = pd.read_csv(tuner.record_dir / "report" / "ranking.csv")
    assert ranking.setting.iloc[0] == f"teacher.epsilon={best}"
    assert set(ranking.setting) == {f"teacher.epsilon={x}" for x in complete["teacher.epsilon"]}
    # The sweep report of the whole directory lists the pruned runs and ranks only full ones.
    assert sweep_report_main([str(runs.root), "--out", str(tmp_path / "report")]) == 0
    assert "pruned (stopped early by a tuning study)" in capsys.readouterr().out
    whole = pd.read_csv(tmp_path / "report" / "ranking.csv")
    assert set(whole.setting[whole["rank"].notna()]) == set(ranking.setting)
    # Env steps: what the runs trained, each run counted once, less than the full grid's.
    trained = sum(
        int(read_metrics(d / "metrics.csv").env_steps.iloc[-1]) for d in runs.root.glob("seed=*")
    )
    assert trials.env_steps.sum() == tuner.spent_env_steps() == trained
    assert trained < len(QUALITY) * 2 * ITERATIONS * N_STEP


def test_a_setting_asked_for_again_takes_the_earlier_values_without_a_launch(tmp_path):
    runs = FakeRuns(tmp_path / "sweep")
    tuner = make_tuner(tmp_path, runs, n_trials=12, pruner=optuna.pruners.NopPruner())
    tuner.run()
    trials = trials_table(tmp_path)
    repeats = trials[trials.same_as.notna()]
    assert len(repeats) == 12 - trials["teacher.epsilon"].nunique() > 0
    assert (repeats.env_steps == 0).all()
    for row in repeats.itertuples():
        assert row.value == trials.value[int(row.same_as)]
    assert sum(len(batch) for batch in runs.launched) == 2 * 3 * trials["teacher.epsilon"].nunique()


def test_a_running_setting_drawn_again_waits_for_it_and_runs_once(tmp_path):
    runs = FakeRuns(tmp_path / "sweep")
    order = ("0.04", "0.04", "0.03")
    tuner = make_tuner(
        tmp_path, runs, n_trials=3, n_jobs=2, order=order, pruner=optuna.pruners.NopPruner()
    )
    tuner.run()
    trials = trials_table(tmp_path)
    assert trials.state.tolist() == ["complete"] * 3
    assert pd.isna(trials.same_as[0]) and trials.same_as[1] == 0
    assert trials.env_steps.tolist() == [1600, 0, 1600]
    assert trials.value[1] == trials.value[0]
    # The drawn-again trial did not fill a slot: the first rung ran trial 0 alone.
    assert runs.launched[0] == ["runner.iterations=2"] * 2


def test_an_interrupted_study_continues_from_sqlite_and_its_runs(tmp_path):
    runs = FakeRuns(tmp_path / "sweep", stop_after=4)
    with pytest.raises(KeyboardInterrupt):
        make_tuner(tmp_path, runs, n_trials=6).run()
    stored = optuna.load_study(study_name="study", storage=f"sqlite:///{tmp_path}/tuning.db")
    running = [t for t in stored.trials if t.state == optuna.trial.TrialState.RUNNING]
    assert len(running) == 1
    reached = max(running[0].intermediate_values, default=0)
    again = FakeRuns(tmp_path / "sweep")
    tuner = make_tuner(tmp_path, again, n_trials=6)
    tuner.run()
    trials = tuner.study.trials
    assert len(trials) == 6 and all(t.state.is_finished() for t in trials)
    # The interrupted trial went on at the rung after the one it had reached.
    next_rung = min(r for r in (2, 4, ITERATIONS) if r > reached)
    assert again.launched[0] == [f"runner.iterations={next_rung}"] * 2
    continued = trials[running[0].number].intermediate_values
    assert set(running[0].intermediate_values.items()) <= set(continued.items())
    # No run trained an iteration twice: the env steps counted are the runs' own.
    trained = sum(
        int(read_metrics(d / "metrics.csv").env_steps.iloc[-1]) for d in runs.root.glob("seed=*")
    )
    assert tuner.spent_env_steps() == trained


def _study_as_run(tuner) -> list[tuple]:
    return [(t.number, t.state, t.params, t.value) for t in tuner.study.trials]


@pytest.mark.parametrize("stop", ["report-then-tell", "report-then-prune", "mid-rung"])
def test_a_study_killed_anywhere_continues_to_the_uninterrupted_study(tmp_path, stop):
    """Killed between a rung's report() and the tell() that follows (the last rung's, a prune)
    or in the middle of a rung, a rerun continues the study to the trials of the uninterrupted
    one: the same settings drawn in the same order, the same states and values."""
    order = ("0.04", "0.01")  # trial 1 is the worse: pruned at its first rung
    elsewhere = tmp_path / "reference"
    reference = make_tuner(elsewhere, FakeRuns(elsewhere / "sweep"), n_trials=6, order=order)
    reference.run()
    assert reference.study.trials[1].state == TrialState.PRUNED
    runs = FakeRuns(tmp_path / "sweep", stop_after=4 if stop == "mid-rung" else None)
    tuner = make_tuner(tmp_path, runs, n_trials=6, order=order)
    if stop != "mid-rung":
        tell = tuner.study.tell

        def killed_tell(trial, *args, **kw):
            pruned = kw.get("state") == TrialState.PRUNED
            completed = bool(args) and "state" not in kw
            if pruned if "prune" in stop else completed:
                tuner.study.tell = tell
                raise KeyboardInterrupt  # the trial's value reported, the study not told
            return tell(trial, *args, **kw)

        tuner.study.tell = killed_tell
    with pytest.raises(KeyboardInterrupt):
        tuner.run()
    again = make_tuner(tmp_path, FakeRuns(tmp_path / "sweep"), n_trials=6)
    again.run()
    assert _study_as_run(again) == _study_as_run(reference)


def test_a_failing_setting_fails_its_trial_and_the_study_goes_on(tmp_path):
    runs = FakeRuns(tmp_path / "sweep", fail="0.02")
    tuner = make_tuner(tmp_path, runs, n_trials=8, pruner=optuna.pruners.NopPruner())
    tuner.run()
    trials = trials_table(tmp_path)
    failed = trials[trials.state == "fail"]
    assert len(failed) >= 1 and set(failed["teacher.epsilon"]) == {"0.02"}
    assert failed.error.str.contains("run stopped: boom").all()
    assert (trials.state == "complete").sum() >= 1


def test_a_pruned_run_grown_again_is_finished_and_its_record_removed(tmp_path):
    runs = FakeRuns(tmp_path / "sweep")
    run_dir = runs.run_dir_of(["teacher.epsilon=0.01", "seed=1"])
    runs.write_run(run_dir, {"teacher.epsilon": "0.01", "seed": "1", "runner.iterations": "2"})
    write_pruned(run_dir, 2, "study 'old', trial 0", 0.1)
    assert run_status(run_dir, None)[0] == PRUNED
    write_pruned(run_dir, 1, "study 'old', trial 0", 0.1)  # a record of another length: stale
    assert run_status(run_dir, None)[0] == FINISHED
    write_pruned(run_dir, 2, "study 'old', trial 0", 0.1)
    full = make_tuner(
        tmp_path, runs, n_trials=4, pruner=optuna.pruners.NopPruner(), name="full", order=ORDER
    )
    full.run()
    assert not (run_dir / PRUNED_FILE).exists()
    assert run_status(run_dir, None)[0] == FINISHED
    assert len(read_metrics(run_dir / "metrics.csv")) == ITERATIONS


def test_one_sweep_at_a_time_per_study(tmp_path):
    runs = FakeRuns(tmp_path / "sweep")
    """Another sweep's lock (a flock on the study's ``.lock``, as its process holds it)."""
    import fcntl

    record = tmp_path / "sweep" / TUNING_DIR / "study"
    record.mkdir(parents=True)
    refused = pytest.raises(TuningError, match="study_name: study 'study' is being run by another")
    with (record / ".lock").open("w") as lock, refused:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        make_tuner(tmp_path, runs, n_trials=2).run()
    assert runs.launched == []
    with exclusive_study(tmp_path / "sweep", "study"):  # held here, the tuner runs within it
        make_tuner(tmp_path, runs, n_trials=1).run()
    assert runs.launched


def test_a_study_made_over_another_grid_is_refused(tmp_path):
    runs = FakeRuns(tmp_path / "sweep")
    make_tuner(tmp_path, runs, n_trials=2).run()
    other = make_tuner(tmp_path, runs, n_trials=3)
    other.space = search_space({"teacher.epsilon": "0.01,0.02", "seed": "1,2"}, [])
    with pytest.raises(TuningError, match="study_name: study 'study' searches another grid"):
        other.run()
    assert len(other.study.trials) == 2


# --- Through Hydra: a sweep file's grid, its launcher, SQLite and the report ----------------------

TINY_TUNING = [
    "teacher.epsilon=0.05,0.1",
    "teacher.zeta=0.96,1.2",
    "seed=range(1,3)",
    "teacher.k_alpha=choice(0)",
    "teacher.k_offset=choice(1)",
    "teacher.kl_lb=choice(8000)",
    "runner.n_step=choice(200)",
    "runner.iterations=4",
    "runner.eval_every=1",
    "evaluation.episodes=4",
    "learner.learning_starts=100",
    "hydra.sweeper.rungs=[0.5]",
    "hydra.sweeper.pruner.n_startup_trials=1",
    "hydra.sweeper.sampler.n_startup_trials=2",
]


def run_tuning(sweep_dir: Path, *overrides: str) -> subprocess.CompletedProcess:
    return run_sweep(sweep_dir, "hydra/sweeper=tpe", *TINY_TUNING, *overrides)


def test_a_second_sweep_of_a_running_study_is_refused_in_one_line(tmp_path):
    """The lock the first sweep holds, taken here: the second is one line and trains nothing."""
    import fcntl

    sweep_dir = tmp_path / "tuned"
    record = sweep_dir / TUNING_DIR / "two_door_rm_sprl"
    record.mkdir(parents=True)
    with (record / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        result = run_tuning(sweep_dir, "hydra.sweeper.n_trials=2")
    assert result.returncode == 2, result.stderr[-3000:]
    [printed] = result.stderr.strip().splitlines()
    assert printed == (
        "rmsprl: invalid config: hydra.sweeper.study_name: study 'two_door_rm_sprl' is being run "
        f"by another sweep ({record}); wait for it, or give another study_name"
    )
    assert sorted(p.name for p in sweep_dir.iterdir()) == [TUNING_DIR]  # no study, no multirun
    assert not list(sweep_dir.rglob("metrics.csv"))


def test_a_tiny_study_through_hydra_resumes_and_its_runs_are_the_grids(tmp_path):
    sweep_dir = tmp_path / "tuned"
    first = run_tuning(sweep_dir, "hydra.sweeper.n_trials=2")
    assert first.returncode == 0, first.stderr[-3000:]
    log = first.stdout + first.stderr
    assert "2 dimensions, 4 settings, 2 seed(s) a trial, rungs at iterations [2, 4]" in log
    assert "cannot compose" not in log  # the report's best.yaml, composed inside the app
    assert (sweep_dir / "tuning.db").exists()
    again = run_tuning(sweep_dir, "hydra.sweeper.n_trials=3")
    assert again.returncode == 0, again.stderr[-3000:]
    record = sweep_dir / TUNING_DIR / "two_door_rm_sprl"
    trials = pd.read_csv(record / TRIALS_FILE)
    assert trials.trial.tolist() == [0, 1, 2]  # the second sweep went on with the same study
    assert set(trials.state) <= {"complete", "pruned"}
    ranking = pd.read_csv(record / "report" / "ranking.csv")
    assert ranking["rank"].iloc[0] == 1
    # A completed trial's runs grew 2 → 4 iterations: the rows of an uninterrupted grid run.
    complete = trials[(trials.state == "complete") & trials.same_as.isna()].iloc[0]
    setting = [
        f"teacher.epsilon={complete['teacher.epsilon']}",
        f"teacher.zeta={complete['teacher.zeta']}",
    ]
    grid_dir = tmp_path / "grid"
    grid_args = [
        a.replace("teacher.epsilon=0.05,0.1", setting[0]).replace(
            "teacher.zeta=0.96,1.2", setting[1]
        )
        for a in TINY_TUNING
        if not a.startswith("hydra.sweeper")
    ]
    grid = run_sweep(grid_dir, *grid_args)
    assert grid.returncode == 0, grid.stderr[-3000:]
    for seed_dir in grid_dir.glob("*seed=*"):
        assert metrics_rows(sweep_dir / seed_dir.name) == metrics_rows(seed_dir)


# --- The measurement: the study's setting in the full grid's ranking -----------------------------


def test_random_search_reference_is_the_expected_best_of_k_draws():
    assert random_search_rank(48, 1) == (24.5, pytest.approx(3 / 48))
    assert random_search_rank(48, 47)[0] == pytest.approx(49 / 48)
    assert random_search_rank(48, 46)[1] == 1.0  # 46 of 48 always hold one of the top 3
    assert random_search_rank(48, 0) == (pytest.approx(float("nan"), nan_ok=True), 0.0)


def test_the_measurement_ranks_the_studys_setting_in_the_grid(tmp_path):
    grid = FakeRuns(tmp_path / "grid")
    for epsilon in QUALITY:
        for seed in SEED_SHIFT:
            overrides = {
                "teacher.epsilon": epsilon,
                "seed": seed,
                "runner.iterations": str(ITERATIONS),
            }
            grid.write_run(
                grid.run_dir_of([f"teacher.epsilon={epsilon}", f"seed={seed}"]), overrides
            )
    runs = FakeRuns(tmp_path / "sweep")
    make_tuner(tmp_path, runs, n_trials=4, order=ORDER).run()
    out = tmp_path / "measured"
    argv = [str(grid.root), str(runs.root), "--out", str(out), "--made-with", "Made by a test."]
    argv += ["--bootstrap", "10"]
    assert tuning_study_main(argv) == 0
    m = measure(out)
    assert m["found"] == {"teacher.epsilon": "0.04"} and m["found_grid_rank"] == 1
    assert m["grid_env_steps"] == len(QUALITY) * 2 * ITERATIONS * N_STEP
    # 0.04 in full (1600 steps), then three trials pruned at iteration 2 (400 steps each).
    assert m["study_env_steps"] == 1600 + 3 * 400
    assert m["share"] == pytest.approx(2800 / 6400)
    assert m["states"] == {"complete": 1, "pruned": 3}
    assert m["random_k"] == 1  # 2800 steps buy one full setting (1600 steps) of random search
    text = (out / "README.md").read_text()
    assert text.startswith("# Tuning") and "Made by a test." in text
    assert "| its rank in the grid | 1 of 4 |" in text
    assert (out / "tuning.png").stat().st_size > 0
    # --rebuild rewrites the page from the files alone.
    (out / "README.md").unlink()
    assert tuning_study_main(["--rebuild", str(out)]) == 0
    assert (out / "README.md").read_text() == text


@pytest.mark.parametrize(
    ("override", "line"),
    [
        ("hydra.sweeper.n_trials=-1", "hydra.sweeper.n_trials: must be an integer >= 1, got -1"),
        ("hydra.sweeper.n_jobs=0", "hydra.sweeper.n_jobs: must be an integer >= 1, got 0"),
        ("hydra.sweeper.max_env_steps=-5", "hydra.sweeper.max_env_steps: must be null or"),
        ("hydra.sweeper.rungs=[2]", "hydra.sweeper.rungs: must be increasing shares"),
        ("hydra.sweeper.rungs=[0.5,0.4]", "hydra.sweeper.rungs: must be increasing shares"),
        ("hydra.sweeper.metric=nonexistent", "hydra.sweeper.metric: got 'nonexistent'; allowed"),
        ("hydra.sweeper.study_name=../../away", "hydra.sweeper.study_name: got '../../away'"),
        ("hydra.sweeper.storage=notaurl", "hydra.sweeper.storage: got 'notaurl'; allowed"),
        ("runner.iterations=2,4", "runner.iterations: the rungs grow it to its one value"),
    ],
    ids=lambda v: v.split("=")[0] if "=" in v else None,
)
def test_every_setting_of_the_sweeper_is_refused_in_one_line_before_any_trial(
    tmp_path, override, line
):
    result = run_tuning(tmp_path / "sweep", override)
    assert result.returncode == 2, result.stderr[-3000:]
    [printed] = result.stderr.strip().splitlines()
    assert printed.startswith(f"rmsprl: invalid config: {line}")
    assert "setup plugin alembic" not in result.stdout + result.stderr
    assert not list(tmp_path.rglob("metrics.csv")) and not (tmp_path / "away").exists()


def test_a_metric_of_the_teachers_own_may_be_tuned():
    from rmsprl.teachers.self_paced import SelfPacedTeacher

    check_study_settings("s", "sqlite:///x.db", "update_kl", SelfPacedTeacher.extra_metrics)
    with pytest.raises(TuningError, match="hydra.sweeper.metric: got 'update_kl'"):
        check_study_settings("s", "sqlite:///x.db", "update_kl")


@pytest.mark.parametrize(
    ("override", "line"),
    [
        ("hydra.launcher.n_jobs=0", "hydra.launcher.n_jobs: must be an integer >= 1, got 0"),
        ("hydra.launcher.max_seeds=0", "hydra.launcher.max_seeds: must be an integer >= 1, got 0"),
    ],
)
def test_a_bad_seed_groups_setting_is_refused_in_one_line(tmp_path, override, line):
    result = run_sweep(tmp_path, "hydra/launcher=seed_groups", "learner=batched_sac", override)
    assert result.returncode == 2, result.stderr[-3000:]
    assert result.stderr.strip().splitlines() == [f"rmsprl: invalid config: {line}"]


@pytest.mark.parametrize(
    "content", [b"not a database at all" * 50, b"SQLite format 3\0"], ids=["garbage", "truncated"]
)
def test_a_damaged_study_file_is_refused_in_one_line_and_left_as_it_is(tmp_path, content):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "tuning.db").write_bytes(content)
    result = run_tuning(sweep)
    assert result.returncode == 2, result.stderr[-3000:]
    [printed] = result.stderr.strip().splitlines()
    assert printed.startswith("rmsprl: invalid config: hydra.sweeper.storage: sqlite:///")
    assert "is not a study database Optuna can read" in printed
    assert (sweep / "tuning.db").read_bytes() == content
    assert not list(tmp_path.rglob("metrics.csv"))
