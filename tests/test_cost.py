"""Paper-budget targets say what they would start and start nothing until confirmed (issue 19)."""

import pandas as pd
import pytest

from rmsprl.analysis import cost, figures
from rmsprl.analysis.runs import Run


def test_a_sweep_counts_its_grid_times_its_seeds():
    # sweeps/two_door_rm_sprl.yaml: 3 x 2 x 2 x 2 x 2 x 4 = 192 settings; n_step 8192 or 16384.
    sweep = cost.sweep_cost("two_door_rm_sprl", seeds=3)
    assert sweep.runs == 192 * 3
    assert sweep.env_steps == 192 * 3 * 350 * (8192 + 16384) // 2
    assert sweep.core_hours == sweep.env_steps / cost.SB3_STEPS_PER_S["two_door"] / 3600


def test_an_unfinished_run_counts_what_it_has_left(tmp_path):
    def run(status, steps, name):
        metrics = pd.DataFrame({"env_steps": steps})
        return Run("two_door", "rm_sprl", 1, tmp_path / name, status, metrics)

    runs = [run("finished", [16384], "a"), run("incomplete", [16384, 32768], "b"),
            run("missing", [], "c")]  # fmt: skip
    left = cost.unfinished_cost(runs, ["runner.iterations=10"])
    assert left.runs == 2 and left.env_steps == (10 * 16384 - 32768) + 10 * 16384


def test_an_unconfirmed_paper_figure_starts_nothing(tmp_path, caplog):
    runs = tmp_path / "outputs"
    runs.mkdir()
    code = figures.main(["fig2", "--runs", str(runs), "--out", str(tmp_path / "results")])
    assert code == cost.NOT_CONFIRMED
    assert list(runs.iterdir()) == [] and not (tmp_path / "results").exists()
    assert "runs at the paper budget" in caplog.text and "CONFIRM=1" in caplog.text


def test_the_estimate_is_at_the_chosen_learners_rate(tmp_path, caplog):
    sb3 = cost.sweep_cost("two_door_rm_sprl", seeds=3)
    group = cost.sweep_cost("two_door_rm_sprl", 3, cost.learner_of(["learner=batched_sac"]))
    assert group.env_steps == sb3.env_steps
    rates = cost.STEPS_PER_S
    ratio = rates["sac"]["two_door"] / rates["batched_sac"]["two_door"]
    # Case 1's groups batch their seeds in lanes of 10: a group of 3 costs one of 10
    assert group.core_hours == pytest.approx(sb3.core_hours * ratio * 10 / 3)
    assert "with seed groups" in cost.describe("x", group)
    mine = cost.sweep_cost("two_door_rm_sprl", 3, "mine")
    assert mine.core_hours == sb3.core_hours
    assert "learner=mine at SB3 SAC's rate" in cost.describe("x", mine)
    runs = tmp_path / "outputs"
    runs.mkdir()
    out = str(tmp_path / "results")
    figures.main(["fig2", "--runs", str(runs), "--out", out, "--", "learner=batched_sac"])
    assert "core-hours with seed groups" in caplog.text


def test_a_group_padded_to_its_lanes_costs_its_lanes():
    """Case 1's seed groups (vmap in lanes of 10) cost their padded lanes; the MuJoCo cases'
    (map) their seeds; settings of more than 10 seeds run as several groups."""
    assert cost.padding("two_door", "batched_sac", 10, 10) == 1.0
    assert cost.padding("two_door", "batched_sac", 5, 10) == 2.0
    assert cost.padding("two_door", "batched_sac", 15, 10) == pytest.approx(20 / 15)
    assert cost.padding("two_door", "batched_sac", 5, cost.lanes_of(["learner.lanes=5"])) == 1.0
    assert cost.padding("halfcheetah", "batched_sac", 3, 10) == 1.0
    assert cost.padding("two_door", "sac", 3, 10) == 1.0
    five = cost.sweep_cost("two_door_rm_sprl", 5, "batched_sac")
    ten = cost.sweep_cost("two_door_rm_sprl", 10, "batched_sac")
    assert five.core_hours == pytest.approx(ten.core_hours)  # 5 seeds in lanes of 10


def test_wall_time_is_bounded_by_the_runs_or_groups_that_run_at_once(tmp_path):
    """On many cores a figure's seed groups, not its runs, bound the wall time: 2 settings of 15
    seeds are 30 runs but 4 groups (10 + 5 each), so 16 cores do no better than 4."""

    def run(teacher, seed):
        metrics = pd.DataFrame({"env_steps": []})
        return Run("halfcheetah", teacher, seed, tmp_path / f"{teacher}{seed}", "missing", metrics)

    runs = [run(t, s) for t in ("rm_sprl", "spdl") for s in range(1, 16)]
    group = cost.unfinished_cost(runs, ["learner=batched_sac"])
    assert group.runs == 30 and group.parallel == 4
    assert group.wall_hours(2) == pytest.approx(group.core_hours / 2)
    assert group.wall_hours(16) == pytest.approx(group.core_hours / 4)
    sb3 = cost.unfinished_cost(runs)
    assert sb3.parallel == 30 and sb3.wall_hours(16) == pytest.approx(sb3.core_hours / 16)
    assert "h on 16, one group a core" in cost.describe("x", group)
    sweep = cost.sweep_cost("two_door_rm_sprl", 12, "batched_sac")  # 192 settings, 2 groups each
    assert sweep.parallel == 192 * 2 and sweep.runs == 192 * 12


def test_an_unconfirmed_figure_quotes_every_learners_cost(tmp_path, caplog):
    runs = tmp_path / "outputs"
    runs.mkdir()
    figures.main(["fig2", "--runs", str(runs), "--out", str(tmp_path / "results")])
    assert "core-hours with SB3 SAC" in caplog.text
    [other] = [r.message for r in caplog.records if r.message.startswith("the other learners")]
    assert "sbx SAC (ARGS=learner=sbx_sac) about " in other
    assert "seed groups (LAUNCHER=seed_groups) about " in other
    assert "SB3 SAC" not in other


@pytest.mark.parametrize("target", ["fig2", "sweep-two_door_rm_sprl"])
def test_make_without_confirm_prints_the_cost_and_stops_quietly(tmp_path, target):
    """Exit 0 and no make error (``*** … Error 3`` read as a crash); nothing started."""
    import subprocess
    import sys

    from conftest import REPO

    runs = tmp_path / "outputs"
    done = subprocess.run(
        ["make", "-s", "-o", "install", target, f"VENV={sys.prefix}", f"RUN_ROOT={runs}",
         f"REPORT_DIR={tmp_path / 'report'}", f"ARGS=hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    output = done.stdout + done.stderr
    assert done.returncode == 0, output
    assert "Error" not in output and "not started: confirm with CONFIRM=1" in output
    assert "the other learners: " in output
    assert not runs.exists() and not (tmp_path / "sweep").exists()
