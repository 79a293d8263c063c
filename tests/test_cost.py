"""Paper-budget targets say what they would start and start nothing until confirmed (issue 19)."""

import pandas as pd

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
