"""Two seed groups side by side, as ``make fig2 LAUNCHER=seed_groups GROUP_JOBS=2`` runs them:
each free to run on any core, or each pinned to a core of its own (``rmsprl.app.cores``).

    python bench/two_groups.py [two_door] [swimmer] [halfcheetah] [--n-seeds 10]
                               [--steps 1500] [--repeats 2] [--quick]

Per case and repeat, two processes run ``bench/seed_group.py <case>`` at once (its group
only: no SB3 comparison counted, no evaluation), first unpinned, then each inside
:func:`rmsprl.app.cores.claimed_core`, which is what the seed-groups launcher does with
``n_jobs > 1`` (``hydra.launcher.pin_cores``). ``seed_group_two_groups_steps_per_s_case<k>``
and ``…_pinned_…`` are the two groups' env steps/s added together;
``seed_group_pinned_over_unpinned_case<k>`` the median of the per-repeat ratios.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from common import ALL_CORES, ANY_CORE, Figure, parse_args, parse_lines, print_figures, summary

BENCH = Path(__file__).resolve().parent
CASES = ("two_door", "swimmer", "halfcheetah")
LABELS = {"two_door": "case1", "swimmer": "case2", "halfcheetah": "case3"}
FULL = {"n_seeds": 10, "steps": 1500, "repeats": 2}
QUICK = {"n_seeds": 2, "steps": 50, "repeats": 1}
STEPS = {"two_door": 1.0, "swimmer": 0.25, "halfcheetah": 0.25}  # of --steps: similar times
PINNED = """
import runpy, sys
from rmsprl.app.cores import claimed_core
sys.argv = ["seed_group.py", *sys.argv[1:]]
with claimed_core() as core:
    assert core is not None, "no core to claim"
    runpy.run_path("seed_group.py", run_name="__main__")
"""


def side_by_side(case: str, args: argparse.Namespace, pinned: bool) -> float:
    """The two groups' env steps/s together."""
    steps = max(10, int(args.steps * STEPS[case]))
    argv = [case, "--n-seeds", str(args.n_seeds), "--steps", str(steps), "--repeats", "1"]
    argv += ["--eval-repeats", "0", "--sbx-cases"]
    if args.quick:
        argv += ["--learning-starts", "50"]
    script = [sys.executable, "-c", PINNED] if pinned else [sys.executable, "seed_group.py"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore", ANY_CORE: "" if pinned else "1"}
    runs = [
        subprocess.Popen(
            [*script, *argv],
            cwd=BENCH,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            preexec_fn=lambda: os.sched_setaffinity(0, ALL_CORES),  # run_all's one core undone
        )
        for _ in range(2)
    ]
    total = 0.0
    for run in runs:
        out, err = run.communicate()
        if run.returncode != 0:
            raise RuntimeError(f"seed_group.py {case} failed: {err[-2000:]}")
        total += parse_lines(out)[f"seed_group_steps_per_s_{LABELS[case]}_n{args.n_seeds}"]
    return total


def measure(args: argparse.Namespace) -> list[Figure]:
    if len(ALL_CORES) < 2:
        print("  two groups need two cores: not measured")
        return []
    figures = []
    for case in args.cases:
        free, pinned = [], []
        for _ in range(args.repeats):
            free.append(side_by_side(case, args, pinned=False))
            pinned.append(side_by_side(case, args, pinned=True))
        print(f"  {case}, two groups unpinned: {summary(free)} env steps/s together")
        print(f"  {case}, two groups pinned: {summary(pinned)} env steps/s together")
        label = LABELS[case]
        figures += [
            Figure(f"seed_group_two_groups_steps_per_s_{label}", tuple(free), "steps/s"),
            Figure(f"seed_group_two_groups_pinned_steps_per_s_{label}", tuple(pinned), "steps/s"),
            Figure.ratio(f"seed_group_pinned_over_unpinned_{label}", pinned, free),
        ]
    return figures


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES, quick_cases=["two_door"])


if __name__ == "__main__":
    print_figures(measure(parse()))
