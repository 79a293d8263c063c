"""Every benchmark of bench/, one after another in one process, then all figures together.

``make bench`` runs this; it ends with one ``name: value`` line per figure (with min/median/max
where a figure was measured repeatedly). It runs on one core (``common.one_core``; but
``two_groups``, whose two groups get both), so that every figure is per core. ``--quick``
(``make bench BENCH_ARGS=--quick``) runs every script on tiny budgets, to check that they run,
not to measure.

    python bench/run_all.py [--quick]
"""

from __future__ import annotations

import argparse
import time

import env_steps
import eval_time
import group_app
import roofline
import runner_overhead
import sac_steps
import seed_group
import teacher_update
import two_groups
import versus_commit
from common import one_core, print_figures

SCRIPTS = (
    teacher_update,
    env_steps,
    eval_time,
    runner_overhead,
    sac_steps,
    seed_group,
    group_app,
    two_groups,
    roofline,
    versus_commit,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budgets: a smoke run")
    args = parser.parse_args()
    one_core()
    figures = []
    start = time.perf_counter()
    for script in SCRIPTS:
        print(f"== {script.__name__}", flush=True)
        found = script.measure(script.parse(["--quick"] if args.quick else []))
        print_figures(found)
        figures += found
    print(f"== summary ({time.perf_counter() - start:.0f} s{', quick mode' if args.quick else ''})")
    print_figures(figures)


if __name__ == "__main__":
    main()
