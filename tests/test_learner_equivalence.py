"""The learner-equivalence report (rmsprl/analysis/learner_equivalence.py) on made-up curves."""

import numpy as np
import pandas as pd
import pytest

from rmsprl.analysis.learner_equivalence import main, read_app_runs, summarise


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
