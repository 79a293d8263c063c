"""Figures and tables from runs: finding runs, statistics across seeds, plots, launching,
products, the report."""

from __future__ import annotations

import math
import re
import shlex
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import TINY
from omegaconf import OmegaConf
from scipy import stats as scipy_stats

from rmsprl import CONF_DIR
from rmsprl.analysis import figures, plots, stats
from rmsprl.analysis.figures import EXPERIMENTS, Experiment, main, make_products
from rmsprl.analysis.launch import launch_runs, run_command
from rmsprl.analysis.runs import final_values, find_runs, run_target, seed_quantiles
from rmsprl.rundir.layout import FINISHED, INCOMPLETE, run_directory, write_marker


def write_run(
    root: Path,
    case: str,
    teacher: str,
    seed: int,
    rows: list[dict],
    iterations: int | None = None,
    budget: str = "quick",
) -> Path:
    """A run directory as the runner leaves it: metrics.csv, .hydra/config.yaml and, when
    every iteration has its row, the final files and their marker."""
    path = run_directory(root, case, teacher, budget, seed)
    path.mkdir(parents=True)
    pd.DataFrame(rows).to_csv(path / "metrics.csv", index=False)
    iterations = len(rows) if iterations is None else iterations
    (path / ".hydra").mkdir()
    OmegaConf.save({"runner": {"iterations": iterations}}, path / ".hydra" / "config.yaml")
    if len(rows) == iterations:
        (path / "policy.zip").write_bytes(b"")
        (path / "teacher.json").write_text("{}")
        write_marker(path, iterations, {})
    return path


def curve_rows(successes: list[float | None], returns: list[float | None], dim: int = 2):
    return [
        {
            "iteration": k + 1,
            "env_steps": 100 * (k + 1),
            "eval_success": s,
            "eval_return": r,
            **{f"teacher_mean_{i}": 0.1 * k + i for i in range(dim)},
            **{f"teacher_std_{i}": 0.5 for i in range(dim)},
        }
        for k, (s, r) in enumerate(zip(successes, returns, strict=True))
    ]


def test_quantiles_and_finals_use_finished_runs_only(tmp_path):
    values = {1: [0.0, 0.2, 0.4], 2: [0.0, 0.4, 0.8], 3: [0.0, 0.6, 0.5]}
    for seed, s in values.items():
        write_run(tmp_path, "two_door", "rm_sprl", seed, curve_rows([None, s[1], s[2]], s))
    write_run(tmp_path, "two_door", "spdl", 1, curve_rows([0.1], [0.1]), iterations=3)
    for seed, s in {1: 0.1, 2: 0.3, 3: 0.2}.items():
        write_run(tmp_path, "two_door", "default", seed, curve_rows([0.0, s, s], [0, 0, 0]))
    runs = find_runs(tmp_path, "two_door", ["rm_sprl", "spdl", "default"], "quick", [1, 2, 3])
    status = {(r.teacher, r.seed): r.status for r in runs}
    assert status[("rm_sprl", 1)] == FINISHED
    assert status[("spdl", 1)] == INCOMPLETE  # 1 of 3 iterations
    assert status[("spdl", 2)] == "missing"

    q = seed_quantiles(runs, "eval_success", "iteration")
    rm = q[q.teacher == "rm_sprl"].set_index("iteration")
    assert list(rm.index) == [2, 3]  # iteration 1 had no evaluation
    finals = np.array([0.4, 0.8, 0.5])
    assert rm.loc[3, "median"] == pytest.approx(np.median(finals))
    assert rm.loc[3, "q25"] == pytest.approx(np.quantile(finals, 0.25))
    assert rm.loc[3, "q75"] == pytest.approx(np.quantile(finals, 0.75))
    assert rm.loc[3, "n"] == 3
    assert "spdl" not in set(q.teacher)

    assert final_values(runs, "eval_success") == {
        "rm_sprl": list(finals),
        "default": [0.1, 0.3, 0.2],
    }  # the unfinished SPDL run is left out


def test_a_report_without_finished_self_paced_runs_says_so(tmp_path):
    """Figure 2 while only its baselines have finished: the curricula section says which
    methods are missing, over a CSV with the columns and no rows."""
    for seed in (1, 2):
        rows = curve_rows([None, 0.5 * seed], [None, 1.0 + seed])
        write_run(tmp_path, "two_door", "default", seed, [r | {"kl_to_target": 0.0} for r in rows])
    section = make_products("fig2", "quick", [1, 2], tmp_path, tmp_path / "out")
    assert "No run of SPDL, Intermediate SPRL, RM-guided SPRL" in section
    curricula = pd.read_csv(tmp_path / "out" / "fig2_curricula.csv")
    assert curricula.empty and "final KL to target (median)" in curricula.columns
    tests = pd.read_csv(tmp_path / "out" / "fig2_final_tests.csv")  # no reference: no test
    assert tests.empty and "p (Holm)" in tests.columns


def test_tables_4_and_5_list_every_seed_beside_the_supplement(tmp_path):
    """Tables 4 and 5: each seed's final return and success, and final curriculum mean, in a
    row below the supplement's; how many seeds succeeded (converged), with the exact binomial
    interval, and a verdict on the supplement's count by Fisher's exact test."""
    out = tmp_path / "results"
    for seed in (1, 2):
        for teacher in ("rm_sprl", "intermediate_sprl"):
            rows = curve_rows([None, 0.5 * seed], [None, 100.0 + seed], dim=3)
            write_run(tmp_path, "halfcheetah", teacher, seed, rows)
    make_products("table4", "quick", [1, 2], tmp_path, out)
    text5 = make_products("table5", "quick", [1, 2], tmp_path, out)
    table4 = pd.read_csv(out / "table4.csv")
    assert table4.columns.tolist() == ["Algorithm", "Source", *(f"Seed {k}" for k in range(1, 11))]
    supplement, ours = table4.iloc[0], table4.iloc[1]
    assert (supplement.Algorithm, supplement.Source) == ("RM-guided SPRL", figures.SUPPLEMENT)
    assert supplement["Seed 5"] == "446.76 99%"  # the published estimator's seed 5
    assert ours.Source == "rmsprl" and ours[["Seed 1", "Seed 2"]].tolist() == [
        "101.00 50%",
        "102.00 100%",
    ]
    assert ours["Seed 3"] == "—"
    counts = pd.read_csv(out / "table4_counts.csv").set_index(["Algorithm", "Source"])
    rm = counts.loc[("RM-guided SPRL", "rmsprl")]
    assert (rm.seeds, rm.succeeded) == (2, 1)  # seed 1 ended at 50 %
    low, high = stats.binomial_interval(1, 2)
    assert (rm["95 % CI low (exact)"], rm["95 % CI high (exact)"]) == pytest.approx((low, high))
    assert counts.loc[("Intermediate SPRL", figures.SUPPLEMENT)].succeeded == 9
    text4 = (out / "table4.md").read_text()
    # 1 of 2 against the supplement's 10 of 10: Fisher p = 2/12; not every seed: inconclusive
    assert "**Inconclusive** (RM-guided SPRL): 1 of 2 seeds succeeded here, 10 of 10" in text4
    assert "p = 0.17" in text4 and "γ = ?" in text4
    # Intermediate: 1 of 2 against 9 of 10, not every seed in either: the pattern agrees
    assert "**Agrees** (Intermediate SPRL): 1 of 2 seeds succeeded here, 9 of 10" in text4
    assert "The supplement's own seeds, 10 of 10 against 9 of 10, give p = 0.5" in text4
    table5 = pd.read_csv(out / "table5.csv")
    assert table5.iloc[-1].tolist()[:4] == [
        "Intermediate SPRL",
        "rmsprl",
        "0.10 1.10 2.10",
        "0.10 1.10 2.10",
    ]
    assert table5.iloc[-2]["Seed 10"] == "0.11 1.44 3.74"  # the supplement's failed seed
    converged = pd.read_csv(out / "table5_counts.csv").set_index(["Algorithm", "Source"])
    assert converged.loc[("RM-guided SPRL", "rmsprl")].converged == 0  # far from (4, 7, 10)
    assert converged.loc[("RM-guided SPRL", figures.SUPPLEMENT)].converged == 10
    assert "(4, 7, 10)" in text5 and "4 of 6 runs finished" in text5
    # 0 of 2 against 10 of 10: Fisher p = 1/66, significant: a contradiction
    assert "**Disagrees** (RM-guided SPRL): 0 of 2 seeds converged here, 10 of 10" in text5
    assert "RM-guided SPRL, published (constant weights) (`rm_sprl_published`): seeds 1–2" in text5


def test_tables_read_iteration_240_as_the_published_code_does(tmp_path):
    """The published code saves its model every 10 iterations from 0, so its tables read
    iteration 240 of 250: the row there, not the last one."""
    success = [None] * 250
    success[239], success[249] = 1.0, 0.0  # 100 % at 240, 0 % at 250
    rows = curve_rows(success, [None if s is None else 400.0 + 100 * s for s in success], dim=3)
    write_run(tmp_path, "halfcheetah", "rm_sprl", 1, rows)
    out = tmp_path / "out"
    make_products("table4", "quick", [1], tmp_path, out)
    make_products("table5", "quick", [1], tmp_path, out)
    ours = pd.read_csv(out / "table4.csv").set_index("Source").loc["rmsprl"]
    assert ours.iloc[0]["Seed 1"] == "500.00 100%"  # iteration 240's evaluation
    means = pd.read_csv(out / "table5.csv").set_index("Source").loc["rmsprl"]
    assert means.iloc[0]["Seed 1"] == "23.90 24.90 25.90"  # curve_rows: 0.1 · (240 − 1) + i


def test_figure5_has_one_panel_per_case_and_the_runs_not_run_are_listed(tmp_path):
    for case, dim in (("swimmer", 2), ("halfcheetah", 3)):
        for teacher in ("spdl", "intermediate_sprl", "rm_sprl"):
            write_run(tmp_path, case, teacher, 1, curve_rows([None, 0.0], [None, 1.0], dim=dim))
    section = make_products("fig5", "quick", [1, 2], tmp_path, tmp_path / "out")
    assert (tmp_path / "out" / "fig5a.png").stat().st_size > 10_000
    assert (tmp_path / "out" / "fig5b.png").stat().st_size > 10_000
    assert "6 of 16 runs finished" in section
    assert "Not run (no run directory under" in section
    assert "swimmer, RM-guided SPRL (`rm_sprl`): seed 2" in section
    published = "RM-guided SPRL, published (constant weights) (`rm_sprl_published`): seeds 1–2"
    assert f"half-cheetah, {published}" in section


def test_make_target_launches_its_runs_then_reuses_them(tmp_path, monkeypatch):
    """The whole path of `make <figure>`: a multirun per case, products, the report."""
    small = Experiment(
        "A small comparison, two-door",
        ("two_door",),
        ("rm_sprl", "default"),
        (figures.curves, figures.curricula, figures.curriculum_summary, figures.final_tests),
        x="env_steps",
    )
    monkeypatch.setitem(EXPERIMENTS, "small", small)
    runs, out = tmp_path / "outputs", tmp_path / "results"
    argv = ["small", "--budget", "quick", "--seeds", "2", "--runs", str(runs), "--out", str(out)]
    assert main([*argv, "--", *TINY]) == 0
    found = find_runs(runs, "two_door", small.teachers, "quick", [1, 2], TINY)
    assert [r.status for r in found] == [FINISHED] * 4
    assert all(r.commit for r in found)  # each run's provenance.json
    for name in (
        "small.png",
        "small_curricula.png",
        "small_final_tests.csv",
        "small.md",
        "README.md",
    ):
        assert (out / name).stat().st_size > 0
    report = (out / "README.md").read_text()
    assert "budget `quick`" in report and "seeds 1, 2" in report
    assert f"Runs started at commit `{found[0].commit}`." in report
    assert "Learner: `learner=sac` (4 runs); this section made" in report
    assert "![A small comparison, two-door](small.png)" in report
    summary = pd.read_csv(out / "small_curricula.csv").set_index("method")
    assert summary.loc["Default", "reached KL ≤ 0.01 (seeds)"] == 2  # it samples the target
    assert summary.loc["Default", "at iteration (median)"] == 1
    assert summary.loc["Default", "final mean (median)"] == "(2.00, 2.00)"
    tests = pd.read_csv(out / "small_final_tests.csv")
    assert set(tests.reference) == {"RM-guided SPRL"} and set(tests.method) == {"Default"}
    assert set(tests.metric) == {"eval_success", "eval_return"}

    stamps = {r.path: (r.path / "metrics.csv").stat().st_mtime_ns for r in found}
    assert main([*argv, "--", *TINY]) == 0
    assert {p: (p / "metrics.csv").stat().st_mtime_ns for p in stamps} == stamps

    # The section's "Reproduce:" command remakes it from the same runs, overrides and all.
    before = (out / "small.md").read_text()
    (command,) = re.findall(r"Reproduce: `([^`]*)`", before)
    words = shlex.split(command)
    assert words[:4] == ["python", "-m", "rmsprl.analysis.figures", "small"]
    assert set(TINY) <= set(words) and str(runs) in words
    (out / "small.md").unlink()
    assert main(words[3:]) == 0
    assert (out / "small.md").read_text() == before


def test_the_reproduce_command_is_make_where_the_folders_are_the_makefiles():
    command = figures.reproduce_command(
        "fig2", "quick", [1, 2, 3], Path("outputs"), Path("results/quick"),
        ["runner.iterations=100", "teacher.zeta=1.0"],
    )  # fmt: skip
    assert command == "make fig2 BUDGET=quick SEEDS=3 ARGS='runner.iterations=100 teacher.zeta=1.0'"
    assert (
        figures.reproduce_command("fig3", "paper", [1], Path("outputs"), Path("results/paper"))
        == "make fig3 BUDGET=paper SEEDS=1"
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fig9"], "experiments: unknown fig9; allowed: fig2, fig3"),
        (["fig2", "--budget", "huge"], "--budget: 'huge' is not one of long, paper, quick"),
        (["fig2", "--seeds", "0"], "--seeds: 0 is not a positive number of seeds"),
    ],
)
def test_bad_arguments_get_one_line(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--runs", str(tmp_path)])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("case", ["two_door", "swimmer", "halfcheetah"])
def test_long_budget_takes_the_cases_numbers(case, compose_config):
    cfg = compose_config(f"case={case}", "budget=long")
    long = cfg.case.budgets.long
    assert (cfg.runner.n_step, cfg.runner.iterations) == (long.n_step, long.iterations)
    assert cfg.teacher.k_offset == long.k_offset and cfg.teacher.k_alpha == long.k_alpha
    assert cfg.env.max_episode_steps == long.max_episode_steps
    assert cfg.learner.learning_starts == long.learning_starts


def test_the_curricula_are_drawn_against_each_runs_own_target(tmp_path):
    """A protocol or an override changes the target: the figure takes it from the run's saved
    config, not from conf/case/<case>.yaml (the narrow MuJoCo targets differ by protocol)."""
    rows = [{"iteration": 1, "env_steps": 10, "teacher_mean_0": 0.0, "teacher_mean_1": 0.0}]
    path = write_run(tmp_path, "two_door", "rm_sprl", 1, rows)
    [run] = find_runs(tmp_path, "two_door", ["rm_sprl"], "quick", [1])
    case_file = OmegaConf.load(CONF_DIR / "case" / "two_door.yaml").target
    assert run_target("two_door", [run]).mean == list(case_file.mean)  # no saved target
    OmegaConf.save(
        {"case": {"target": {"mean": [3.0, -1.0], "covariance": [[0.5, 0.0], [0.0, 0.25]]}}},
        path / "run_config.yaml",
    )
    target = run_target("two_door", [run])
    assert target.mean == [3.0, -1.0] and target.covariance == [[0.5, 0.0], [0.0, 0.25]]


def test_the_statistics_over_arrays():
    values = [0.4, 0.8, 0.5, 0.1]
    assert stats.median_iqr(values) == pytest.approx(
        (np.median(values), np.quantile(values, 0.25), np.quantile(values, 0.75))
    )
    assert stats.nan_median([3.0, np.nan, 1.0]) == 2.0
    assert np.isnan(stats.nan_median([np.nan, np.nan]))
    kl = [1.0, np.nan, 0.005, 0.2, 0.001]
    assert stats.first_at_or_below([1, 2, 3, 4, 5], kl, 0.01) == 3
    assert np.isnan(stats.first_at_or_below([1, 2], [np.nan, 0.5], 0.01))
    t, p, note = stats.welch_test(values, [0.1, 0.3, 0.2])
    expected = scipy_stats.ttest_ind(values, [0.1, 0.3, 0.2], equal_var=False)
    assert (t, p, note) == (pytest.approx(expected.statistic), pytest.approx(expected.pvalue), "")
    assert stats.welch_test([1.0, 1.0], [2.0, 2.0])[2] == "both constant, different values"


def test_each_plot_draws_on_the_axes_it_is_given_or_a_new_one(tmp_path):
    styles = plots.method_styles({"a": "Method A", "b": "Method B"})
    assert (styles["a"].label, styles["b"].linestyle, styles["b"].marker) == ("Method A", "--", "s")
    ax = plots.plot_band([1, 2, 3], [0.5, 0.6, 0.7], [0.4, 0.5, 0.6], [0.6, 0.7, 0.8], styles["a"])
    assert [line.get_label() for line in ax.get_lines()] == ["Method A"]
    quantiles = pd.DataFrame(
        {
            "teacher": ["a", "a"],
            "x": [1, 2],
            "median": [1.0, 2.0],
            "q25": [0.5, 1.5],
            "q75": [1.5, 2.5],
        }
    )
    fig, axes = plots.figure_grid(1, 2, (3.0, 2.0))
    assert axes.shape == (1, 2) and tuple(fig.get_size_inches()) == (6.0, 2.0)
    drawn = plots.plot_seed_bands(
        quantiles,
        "x",
        ["a", "b"],
        styles,
        xlabel="x",
        ylabel="y",
        target=1.0,
        log_y=True,
        ax=axes[0, 1],
    )
    assert drawn is axes[0, 1] and drawn.get_yscale() == "log"
    assert [line.get_label() for line in drawn.get_lines()] == ["Method A", "target"]
    path = plots.save_figure(fig, tmp_path / "f.png", "a title", legend_from=drawn)
    assert path.stat().st_size > 0


def test_the_run_command_is_one_multirun_of_rmsprl(tmp_path):
    command = run_command(
        "two_door", ["rm_sprl", "default"], [1, 2], "quick", tmp_path, ["a=1"], ["hydra.x=y"]
    )
    assert command[1:] == [
        "-m",
        "rmsprl",
        "-m",
        "case=two_door",
        "teacher=rm_sprl,default",
        "seed=1,2",
        "budget=quick",
        "runner.progress_bar=false",
        f"hydra.sweep.dir={tmp_path}",
        "a=1",
        "hydra.x=y",
    ]


def test_started_teachers_are_launched_before_new_ones(tmp_path, monkeypatch):
    """A session that goes on from a stopped one resumes its started runs first: here
    rm_sprl (one seed stopped half-way) before default (never started), whatever the order
    of ``teachers``; finished teachers are not launched at all."""
    write_run(tmp_path, "two_door", "rm_sprl", 1, curve_rows([None], [None]), iterations=2)
    for seed in (1, 2):
        write_run(tmp_path, "two_door", "spdl", seed, curve_rows([0.5, 0.5], [1.0, 1.0]))
    launched = []
    monkeypatch.setattr(
        "rmsprl.analysis.launch.subprocess.run", lambda command, check: launched.append(command)
    )
    launch_runs(["two_door"], ["default", "spdl", "rm_sprl"], "quick", [1, 2], tmp_path)
    (command,) = launched
    assert "teacher=rm_sprl,default" in command


def test_interquartile_mean_bootstrap_and_time_to_a_level():
    assert stats.interquartile_mean([0, 1, 2, 3, 100]) == pytest.approx(2.0)  # 1, 2, 3
    assert stats.interquartile_mean([5, 1, 2, 4, 3, 0, 100, 6]) == pytest.approx(3.5)  # 2..5
    values = [0.9, 1.0, 1.0, 0.95, 0.2, 0.97]
    low, high = stats.bootstrap_interval(values)
    assert low <= stats.interquartile_mean(values) <= high and 0.2 <= low < high <= 1.0
    assert stats.bootstrap_interval(values) == (low, high)  # seeded
    assert np.isnan(stats.bootstrap_interval([1.0])).all()
    low, high = stats.bootstrap_interval(values, np.median)  # any statistic taking axis=
    assert low <= np.median(values) <= high
    nan = float("nan")
    assert stats.first_at_or_above([1, 2, 3], [0.1, 0.9, 0.95], 0.9) == 2
    assert np.isnan(stats.first_at_or_above([1, 2], [nan, 0.5], 0.9))
    assert stats.median_reached([3, 1, nan]) == 3  # the never-reached seed counts as last
    assert stats.median_reached([1, nan, nan]) == np.inf
    assert stats.reach_time_test([1, 2, 3, 4], [5, 6, nan, nan], "less") < 0.05
    assert stats.reach_time_test([5, 6, nan, nan], [1, 2, 3, 4], "less") > 0.5
    assert np.isnan(stats.reach_time_test([nan, nan], [nan]))


def success_rows(reach: int | None, iterations: int = 6) -> list[dict]:
    """Success 0 until iteration ``reach``, then 1 (never when None); return = success."""
    s = [1.0 if reach is not None and k + 1 >= reach else 0.0 for k in range(iterations)]
    return [{**row, "kl_to_target": 1.0 / row["iteration"]} for row in curve_rows(s, s)]


@pytest.mark.parametrize(
    ("seeds", "other_reach", "verdict"),
    [
        # 5 against 5: the smallest one-sided p is 1/252, × 6 comparisons (Holm) 0.024
        (5, 4, "**Agrees**: RM-guided SPRL (median iteration 2) is significantly sooner than each"),
        # 4 against 4: the smallest p is 1/70, × 6 = 0.086: never significant across the family
        (4, 4, "**Inconclusive**: RM-guided SPRL (median iteration 2) is not told apart from"),
        (3, 2, "**Inconclusive**: RM-guided SPRL (median iteration 2) is not told apart from"),
    ],
)
def test_figure2_milestones_intervals_and_the_paper(tmp_path, seeds, other_reach, verdict):
    exp = EXPERIMENTS["fig2"]
    assert "rm_sprl_published" in exp.teachers and exp.x == "env_steps"
    for teacher in exp.teachers:
        for seed in range(1, seeds + 1):
            if teacher == "rm_sprl":
                reach = 2
            elif teacher == "default":
                reach = None  # never reaches 90 %
            else:
                reach = other_reach + (seed == 1)  # seed 1 a little later
            write_run(tmp_path, "two_door", teacher, seed, success_rows(reach))
    out = tmp_path / "out"
    text = make_products("fig2", "quick", list(range(1, seeds + 1)), tmp_path, out)
    for name in ("fig2.png", "fig2_curricula.png", "fig2_milestones.csv", "fig2_final.csv"):
        assert (out / name).stat().st_size > 0
    marks = pd.read_csv(out / "fig2_milestones.csv").set_index("method")
    assert marks.loc["RM-guided SPRL", "90%: median"] == "0.0002 M"  # 200 env steps
    assert marks.loc["RM-guided SPRL", "reached 90% (seeds)"] == seeds
    assert marks.loc["Default", "reached 50% (seeds)"] == 0
    assert marks.loc["Default", "90%: median"] == "not reached"
    final = pd.read_csv(out / "fig2_final.csv")
    rm = final[(final.method == "RM-guided SPRL") & (final.metric == "eval_success")].iloc[0]
    assert (rm.seeds, rm.IQM, rm["95 % CI low"], rm["95 % CI high"]) == (seeds, 1.0, 1.0, 1.0)
    sooner = pd.read_csv(out / "fig2_sooner.csv").set_index(["reference", "method"])
    rm_default = sooner.loc[("RM-guided SPRL", "Default")]
    assert rm_default["shift, method − reference (M env steps)"] == np.inf  # never reached
    assert rm_default["p (method later)"] == pytest.approx(1 / math.comb(2 * seeds, seeds))
    assert rm_default["p (method later, Holm)"] == pytest.approx(6 / math.comb(2 * seeds, seeds))
    assert rm_default["method vs reference"] == (
        "reference sooner" if seeds == 5 else "no significant difference"
    )
    references = set(sooner.index.get_level_values("reference"))
    assert references == {"RM-guided SPRL", figures.METHODS["rm_sprl_published"]}
    assert "Beside the paper" in text and "published code, Intermediate SPRL" in text
    assert verdict in text
    curricula = pd.read_csv(out / "fig2_curricula.csv")  # the self-paced methods only
    assert set(curricula.method) == {figures.METHODS[t] for t in exp.curriculum_teachers}


@pytest.mark.parametrize(
    ("spdl_reach", "verdict"),
    [
        # SPDL sooner on every seed: one-sided p 1/70, Holm across the 2 comparisons 0.029
        (
            [1, 2, 3, 4],
            "**Disagrees**: significantly sooner than RM-guided SPRL (median iteration 6.5): "
            "SPDL (median 2.5, shift -4 [-7, -1], Holm p = 0.029)",
        ),
        # a median one iteration ahead on 4 seeds is a tie, not a reversal
        (
            [4, 5, 6, 7],
            "**Inconclusive**: RM-guided SPRL (median iteration 6.5) is significantly sooner "
            "than Default; not told apart from SPDL (median 5.5, shift -1 [-4, +2], Holm p = 0.89)",
        ),
    ],
)
def test_a_verdict_disagrees_only_where_the_data_contradict_the_claim(spdl_reach, verdict):
    """A method ahead of RM-guided SPRL disagrees with the paper only where it is significantly
    sooner (one-sided Mann–Whitney, Holm across the comparisons); a median ahead on a few seeds
    is inconclusive, with the Hodges–Lehmann shift and its interval beside it."""
    reached = {
        "rm_sprl": np.array([5.0, 6.0, 7.0, 8.0]),
        "spdl": np.array(spdl_reach, dtype=float),
        "default": np.array([np.inf] * 4),
    }
    text = figures._verdict("rm_sprl", reached)
    assert text.startswith(verdict)
    assert "Holm across the 2 comparisons" in text


@pytest.mark.parametrize(
    ("alp_gmm_best", "verdict"),
    [
        (0.4, "**Agrees**: no seed of theirs reached 50% success."),
        (0.6, "**Disagrees**: 50% success was reached by ALP-GMM in 1 of 2 seeds."),
    ],
)
def test_figure2_checks_the_methods_the_paper_says_never_succeed(tmp_path, alp_gmm_best, verdict):
    """The supplement says GoalGAN and ALP-GMM never accomplish the task: the report names
    the highest evaluation success each reached, and disagrees once a seed reaches 50 %."""
    for teacher in ("rm_sprl", "goal_gan", "alp_gmm"):
        for seed in (1, 2):
            s = [0.0, 0.1, 0.0, 0.2]
            if teacher == "rm_sprl":
                s = [0.0, 0.5, 1.0, 1.0]
            elif teacher == "alp_gmm" and seed == 2:
                s = [0.0, alp_gmm_best, 0.1, 0.0]
            rows = [{**row, "kl_to_target": 1.0} for row in curve_rows(s, s)]
            write_run(tmp_path, "two_door", teacher, seed, rows)
    text = make_products("fig2", "quick", [1, 2], tmp_path, tmp_path / "out")
    assert "GoalGAN and ALP-GMM fail to accomplish the task" in text
    highest = f"seed: GoalGAN 20% (2 seeds), ALP-GMM {alp_gmm_best:.0%} (2 seeds)."
    assert highest in text and verdict in text
