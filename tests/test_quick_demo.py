"""The default demo (`make run`): RM-guided SPRL on the two-door grid, budget=quick.

Slow (about 2–5 minutes): kept out of CI, run with `make test-slow`.
"""

import numpy as np
import pytest

from rmsprl.app.build import build_runner


@pytest.mark.slow
def test_quick_demo_moves_the_rm_guided_curriculum_towards_the_target(compose_config, tmp_path):
    runner = build_runner(compose_config("runner.progress_bar=false"), tmp_path)
    rows = runner.run()
    assert len(rows) == runner.iterations
    start = np.array([rows[0]["teacher_mean_0"], rows[0]["teacher_mean_1"]])
    end = np.array([rows[-1]["teacher_mean_0"], rows[-1]["teacher_mean_1"]])
    target = np.array([2.0, 2.0])
    np.testing.assert_array_equal(start, [0.0, 0.0])
    assert np.linalg.norm(end - target) < 0.5 * np.linalg.norm(start - target)
    assert rows[-1]["kl_to_target"] < 0.5 * rows[0]["kl_to_target"]
    assert all(r.get("update_ok", 1.0) in (0.0, 1.0) for r in rows)
