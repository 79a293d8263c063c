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
