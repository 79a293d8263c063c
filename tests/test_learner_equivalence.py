"""The learner-equivalence report (rmsprl/analysis/learner_equivalence.py) on made-up curves."""

import numpy as np
import pandas as pd
import pytest

from rmsprl.analysis import stats
from rmsprl.analysis.learner_equivalence import (
    main,
    milestones,
    per_run_evaluations,
    plot_reached,
    read_app_runs,
    summarise,
)


def curves(shift: float, seeds: int = 5) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for learner, offset in (("sb3_sac", 0.0), ("batched_sac", shift)):
        for seed in range(1, seeds + 1):
            noise = rng.normal(0, 0.05)
            for step in (1000, 2000, 3000, 4000):
                value = step / 4000 + offset + noise
                rows.append(
                    {"learner": learner, "seed": seed, "env_steps": step, "eval_return": value}
                )
    return pd.DataFrame(rows)


def test_summary_finds_a_shift_and_not_its_absence():
    _, same = summarise(curves(0.0), "eval_return")
    _, shifted = summarise(curves(1.0), "eval_return")
    p_same = same[same.learner.str.startswith("seed-batched")].p.to_numpy()
    p_shifted = shifted[shifted.learner.str.startswith("seed-batched")].p.to_numpy()
    assert (p_same > 0.05).all() and (p_shifted < 1e-3).all()
    final = shifted[shifted.measure.str.startswith("final")]
    assert final["mean"].iloc[1] - final["mean"].iloc[0] == pytest.approx(1.0, abs=0.1)
    group = final[final.learner.str.startswith("seed-batched")].iloc[0]
    assert group["group − SB3"] == pytest.approx(1.0, abs=0.1)
    low, high = (float(x) for x in group["95 % CI"].strip("[]").split(","))
    assert low < 1.0 < high and high - low < 0.3
    same_final = same[same.measure.str.startswith("final")]
    low, high = (float(x) for x in same_final["95 % CI"].iloc[1].strip("[]").split(","))
    assert low < 0 < high
    area = shifted[shifted.measure == "area / span"]
    # area / span of step/4000 over [1000, 4000] is 0.625, plus the offset and the noise
    assert area["mean"].iloc[0] == pytest.approx(0.625, abs=0.05)


def test_app_runs_are_read_and_reported(tmp_path):
    for learner, root in (("sac", "sb3"), ("batched_sac", "batched")):
        for seed in (1, 2):
            run = (
                tmp_path
                / root
                / "two_door"
                / "rm_sprl"
                / "quick"
                / f"seed{seed}"
                / f"learner={learner}"
            )
            run.mkdir(parents=True)
            lines = ["iteration,env_steps,train_return,eval_return"]
            lines += [f"{i},{100 * i},{0.1 * i + seed},{0.2 * i}" for i in (1, 2, 3)]
            (run / "metrics.csv").write_text("\n".join(lines) + "\n")
    found = read_app_runs({"sb3_sac": tmp_path / "sb3", "batched_sac": tmp_path / "batched"})
    assert sorted(set(zip(found.learner, found.seed, strict=True))) == [
        ("batched_sac", 1), ("batched_sac", 2), ("sb3_sac", 1), ("sb3_sac", 2)
    ]  # fmt: skip
    out = tmp_path / "report"
    main(["--runs", str(tmp_path / "sb3"), str(tmp_path / "batched"), "--out", str(out)])
    page = (out / "README.md").read_text()
    assert "## evaluation return" in page and "## training return" in page
    assert (out / "equivalence.png").stat().st_size > 0
    main(["--no-run", "--out", str(out)])  # rebuilt from curves.csv alone
    assert (out / "README.md").read_text() == page


def write_run(folder, iterations: int, seed: int) -> None:
    folder.mkdir(parents=True)
    lines = ["iteration,env_steps,eval_return"]
    lines += [f"{i},{100 * i},{0.2 * i + seed}" for i in range(1, iterations + 1)]
    (folder / "metrics.csv").write_text("\n".join(lines) + "\n")


def test_runs_of_different_lengths_are_compared_at_one_iteration(tmp_path):
    # a results folder's layout, learner/seed<N>/metrics.csv: SB3 to 4, the group to 6
    for seed in (1, 2):
        write_run(tmp_path / "sb3" / f"seed{seed}", 4, seed)
        write_run(tmp_path / "group" / f"seed{seed}", 6, seed)
    dirs = {"sb3_sac": tmp_path / "sb3", "batched_sac": tmp_path / "group"}
    assert read_app_runs(dirs).groupby("learner").iteration.max().to_dict() == {
        "batched_sac": 6, "sb3_sac": 4
    }  # fmt: skip
    cut = read_app_runs(dirs, until_iteration=4)
    assert set(cut.iteration) == {1, 2, 3, 4} and len(cut) == 16
    seeds, table = summarise(cut, "eval_return")
    assert set(seeds.final) == {0.8 + 1, 0.8 + 2}  # iteration 4's values, not the group's 6th
    with pytest.raises(ValueError, match=r"--until-iteration 5: .*sb3.*seed1.* has 4 iterations"):
        read_app_runs(dirs, until_iteration=5)


def test_a_run_short_of_until_iteration_is_refused_before_writing(tmp_path, capsys):
    for seed in (1, 2):
        write_run(tmp_path / "sb3" / f"seed{seed}", 4, seed)
        write_run(tmp_path / "group" / f"seed{seed}", 6, seed)
    out = tmp_path / "report"
    args = ["--runs", str(tmp_path / "sb3"), str(tmp_path / "group"), "--out", str(out)]
    with pytest.raises(SystemExit):
        main([*args, "--until-iteration", "5"])
    assert "has 4 iterations" in capsys.readouterr().err and not out.exists()
    main([*args, "--until-iteration", "4"])
    assert "up to iteration 4" in (out / "README.md").read_text()


def success_curves(takeoff: dict[str, list[float]]) -> pd.DataFrame:
    """Success 0 until a seed's take-off iteration, 1 from there (inf: never), evaluated at
    every second iteration up to 10 and NaN between, as the app's rows are."""
    rows = []
    for learner, times in takeoff.items():
        for seed, at in enumerate(times, start=1):
            for i in range(1, 11):
                success = (0.6 if i == at else float(i > at)) if i % 2 == 0 else np.nan
                rows.append(
                    {"learner": learner, "seed": seed, "iteration": i, "env_steps": 100 * i,
                     "eval_success": success}
                )  # fmt: skip
    return pd.DataFrame(rows)


def test_milestones_time_the_take_off_and_test_counts_and_times():
    inf = np.inf
    curves = success_curves({"sb3_sac": [2, 4, 4, 6, 8], "batched_sac": [6, inf, inf, inf, inf]})
    seeds, table = milestones(curves)
    sb3 = seeds[seeds.learner == "sb3_sac"]
    # 50 % is crossed at the take-off evaluation (0.6), 90 % at the next one
    assert sb3["iteration at 50%"].tolist() == [2, 4, 4, 6, 8]
    assert sb3["iteration at 90%"].tolist() == [4, 6, 6, 8, 10]
    group = seeds[seeds.learner == "batched_sac"]
    assert (
        group["iteration at 50%"].iloc[0] == 6 and group["iteration at 50%"].iloc[1:].isna().all()
    )
    half = table[table.level == "50%"].set_index("learner")
    sb3_row, group_row = half.iloc[0], half.iloc[1]
    assert (sb3_row.reached, group_row.reached) == (5, 1)
    assert sb3_row["median iteration"] == 4 and group_row["median iteration"] == np.inf
    assert sb3_row["last iteration"] == 8 and np.isnan(group_row["last iteration"])
    # 5 of 5 against 1 of 5: Fisher's two-sided p is 2 * C(5,1) / C(10,6) = 10 / 210
    assert group_row["Fisher p (counts)"] == pytest.approx(10 / 210)
    assert group_row["Mann–Whitney p (times)"] < 0.05
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    plot_reached(curves, ax)
    shares = {line.get_label(): line.get_ydata() for line in ax.lines}
    plt.close(fig)
    # evaluations at 2, 4, ..., 10: the share of seeds that had reached the level by each
    assert list(shares["SB3 SAC (one seed at a time): 50%, n=5"]) == [0.2, 0.6, 0.8, 1.0, 1.0]
    assert list(shares["seed-batched SAC (group): 90%, n=5"]) == [0, 0, 0, 0.2, 0.2]
    same = success_curves({"sb3_sac": [2, 4, inf, 6, inf], "batched_sac": [4, 2, 6, inf, inf]})
    _, table = milestones(same)
    row = table[(table.level == "50%") & table.learner.str.startswith("seed-batched")].iloc[0]
    assert row["Fisher p (counts)"] == pytest.approx(1.0) and row["Mann–Whitney p (times)"] > 0.5


def test_reach_time_and_count_tests():
    nan = np.nan
    assert stats.reach_time_test([1, 2, 3, 4], [5, 6, nan, nan]) < 0.05
    assert stats.reach_time_test([5, 6, nan, nan], [1, 2, 3, 4]) < 0.05  # two-sided
    assert stats.reach_time_test([1, 2, 3, 4], [5, 6, nan, nan], "greater") > 0.5
    assert np.isnan(stats.reach_time_test([nan], [nan, nan]))
    assert stats.reached_count_test([1, 2, 3], [nan, nan, nan]) == pytest.approx(0.1)
    assert stats.reached_count_test([1, nan], [nan, 3]) == pytest.approx(1.0)
    assert np.isnan(stats.reached_count_test([], [1.0]))


def test_the_power_of_the_count_test_grows_with_seeds_and_stays_at_alpha_without_a_difference():
    assert stats.reached_count_power(0.3, 0.3, 40) <= 0.05  # Fisher's test is conservative
    few, many = stats.reached_count_power(0.4, 0.2, 10), stats.reached_count_power(0.4, 0.2, 80)
    assert few < 0.15 < 0.6 < many < 0.9
    assert stats.reached_count_power(0.9, 0.1, 10) > 0.95
    assert stats.reached_count_power(0.4, 0.2, 10) == few  # seeded: the same every time


def test_the_report_page_has_the_milestones_when_there_is_success(tmp_path):
    for root, takeoff in (("sb3", (4, 6)), ("group", (6, 99))):
        for seed, at in enumerate(takeoff, start=1):
            run = tmp_path / root / f"seed{seed}"
            run.mkdir(parents=True)
            lines = ["iteration,env_steps,eval_return,eval_success"]
            lines += [f"{i},{100 * i},{0.1 * i},{float(i >= at)}" for i in range(1, 9)]
            (run / "metrics.csv").write_text("\n".join(lines) + "\n")
    out = tmp_path / "report"
    main(["--runs", str(tmp_path / "sb3"), str(tmp_path / "group"), "--out", str(out)])
    page = (out / "README.md").read_text()
    assert "## when evaluation success first reached 50 % and 90 %" in page
    assert "| 50% | seed-batched SAC (group) | 2 | 1 | inf | 6 |" in page
    assert "## evaluation success (and return) per run" in page


def test_the_per_run_table_spaces_its_rows_to_the_last_evaluation_and_marks_short_runs():
    rows = [
        {"learner": learner, "seed": seed, "iteration": i, "env_steps": 10 * i,
         "eval_success": 0.25 * (i == 40), "eval_return": 0.5 + i / 100}
        for learner, seeds in (("sb3_sac", (1,)), ("batched_sac", (1, 2)))
        for seed in seeds
        for i in range(5, 45 if (learner, seed) != ("batched_sac", 2) else 25, 5)
    ]  # fmt: skip
    table = per_run_evaluations(pd.DataFrame(rows), rows=4)
    assert list(table.columns) == ["iteration", "SB3 1", "group 1", "group 2"]
    assert table["iteration"].tolist() == [10, 20, 30, 40]  # every 2nd of 8, ending at 40
    assert table["group 1"].tolist() == ["0% (0.60)", "0% (0.70)", "0% (0.80)", "25% (0.90)"]
    assert table["group 2"].tolist() == ["0% (0.60)", "0% (0.70)", "—", "—"]


def test_short_runs_are_left_out_by_name_when_asked(tmp_path, capsys):
    write_run(tmp_path / "sb3" / "seed1", 4, 1)
    write_run(tmp_path / "sb3" / "seed2", 6, 2)
    for seed in (1, 2):
        write_run(tmp_path / "group" / f"seed{seed}", 6, seed)
    out = tmp_path / "report"
    args = ["--runs", str(tmp_path / "sb3"), str(tmp_path / "group"), "--out", str(out)]
    with pytest.raises(SystemExit):
        main([*args, "--leave-out-short"])  # only with --until-iteration
    assert "--leave-out-short: only with --until-iteration" in capsys.readouterr().err
    main([*args, "--until-iteration", "5", "--leave-out-short"])
    curves = pd.read_csv(out / "curves.csv")
    assert sorted(set(zip(curves.learner, curves.seed, strict=True))) == [
        ("batched_sac", 1), ("batched_sac", 2), ("sb3_sac", 2)
    ]  # fmt: skip
    page = (out / "README.md").read_text()
    assert "Left out, short of iteration 5** (`--leave-out-short`): SB3 SAC" in page
    assert "seed 1: 4 iterations." in page
    main(["--no-run", "--out", str(out)])
    assert (out / "README.md").read_text() == page
    with pytest.raises(SystemExit):  # a learner with no run left
        main([*args, "--until-iteration", "7", "--leave-out-short"])
    assert "no run has reached iteration 7" in capsys.readouterr().err


def test_two_runs_of_one_seed_are_refused(tmp_path):
    write_run(tmp_path / "sb3" / "seed1", 4, 1)
    write_run(tmp_path / "sb3" / "kept" / "seed1" / "learner=sac", 4, 1)
    write_run(tmp_path / "group" / "seed1", 4, 1)
    dirs = {"sb3_sac": tmp_path / "sb3", "batched_sac": tmp_path / "group"}
    with pytest.raises(ValueError, match=r"two runs of seed 1: .*kept.*seed1.*, .*sb3/seed1"):
        read_app_runs(dirs)


def test_success_rates_are_rank_tested_not_welch_tested():
    """Final success rates tie at 0 and 1: one learner at 100 % on every seed has no variance,
    for which Welch's test is no test. The summary uses Mann–Whitney's exact test and the
    Hodges–Lehmann shift there, Welch's where both sides vary."""
    rows = [
        {"learner": learner, "seed": seed, "env_steps": step, "eval_success": value}
        for learner, finals in (("sb3_sac", [1.0] * 5), ("batched_sac", [0.0, 0.0, 0.0, 0.0, 1.0]))
        for seed, final in enumerate(finals, 1)
        for step, value in ((1000, 0.0), (2000, final))
    ]
    _, table = summarise(pd.DataFrame(rows), "eval_success")
    final = table[table.measure.str.startswith("final")].iloc[1]
    assert final.test.startswith("Mann–Whitney")
    assert final.p == pytest.approx(stats.rank_test([1.0] * 5, [0.0] * 4 + [1.0]))
    assert final["group − SB3"] == -1.0  # the median of the seed-pair differences
    _, returns = summarise(curves(1.0), "eval_return")
    assert set(returns.test) == {"", "Welch; difference of means"}
