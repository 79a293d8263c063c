"""``make bench`` in quick mode: every script runs and the summary is one name: value a line."""

import importlib.util
import math
import os
import subprocess
import sys

from conftest import REPO

sys.path.insert(0, str(REPO / "bench"))

from common import parse_lines  # noqa: E402  (bench/ is no package)

CASES = ("two_door", "swimmer", "halfcheetah")
EXPECTED = {
    "runner_overhead",
    "teacher_update_s_spdl",
    "teacher_update_s_rm",
    "teacher_update_share",
    *(f"{name}_{case}" for name in ("env_steps_per_s", "wrapper_us_per_step") for case in CASES),
    *(f"eval_s_{case}" for case in CASES),
}
# Without the sbx extra the learner speedups are left out (CI installs it: there they count).
if os.environ.get("CI") or importlib.util.find_spec("sbx") is not None:
    EXPECTED |= {
        "learner_speedup_case1",
        "learner_speedup_case2",
        *(f"seed_group_speedup_case{k}_n4" for k in (1, 2, 3)),
        "seed_group_over_sbx_case3",
        "seed_group_eval_share_case1",
        *(f"seed_group_roofline_share_case{k}" for k in (1, 2, 3)),
        "seed_group_new_over_old_case1",
        "seed_group_app_steps_per_s_case1_n2",
        "seed_group_pinned_over_unpinned_case1",
    }


def test_quick_bench_ends_with_every_figure_as_a_name_value_line():
    result = subprocess.run(
        [sys.executable, "bench/run_all.py", "--quick"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "== summary" in result.stdout
    lines = result.stdout.split("== summary")[-1].splitlines()[1:]
    figures = parse_lines("\n".join(lines))
    assert len(figures) == len(lines), lines  # every line of the summary parses
    assert set(figures) >= EXPECTED
    assert all(math.isfinite(value) for value in figures.values()), figures
    assert figures["runner_overhead"] > 0
