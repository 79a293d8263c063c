"""The app's seed-group runner: env steps/s of a whole group, teacher updates and checkpoints in.

    python bench/group_app.py [two_door] [swimmer] [halfcheetah] [--n-seeds 10]
                              [--iterations 3] [--repeats 1] [--quick]

What ``rmsprl.analysis.cost`` estimates with: ``python -m rmsprl -m learner=batched_sac
'seed=range(1,N+1)' hydra/launcher=seed_groups`` at the paper's settings, RM-guided SPRL's
teacher, built and run through ``rmsprl.app.build.build_group`` into a temporary folder, so that
every part of a run counts (the curriculum wrappers, the metrics rows, each iteration's
checkpoints) but for JAX's compilation, the evaluation and the teacher's updates (none: the
first ones come after K_OFFSET iterations): the first iteration (which compiles) and the
last one's evaluation (the only one: ``eval_every`` is past the end) are left out;
``bench/seed_group.py`` times the evaluation on its own, ``bench/teacher_update.py`` an
update. The
iterations are shorter than the paper's 16384 steps (Case 1 4096, Cases 2 and 3 2048), so the
checkpoints weigh a little more per step than in a paper run.
``seed_group_app_steps_per_s_case<k>_n<N>`` is the group's env steps/s, all seeds counted.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Sequence
from pathlib import Path

import torch
from common import Figure, load_config, one_core, parse_args, print_figures, summary

from rmsprl.app.build import build_group
from rmsprl.rundir import layout

CASES = ("two_door", "swimmer", "halfcheetah")
LABELS = {"two_door": "case1", "swimmer": "case2", "halfcheetah": "case3"}
N_STEP = {"two_door": 4096, "swimmer": 2048, "halfcheetah": 2048}
FULL = {"n_seeds": 10, "iterations": 3, "repeats": 1, "learning_starts": 500}
QUICK = {"n_seeds": 2, "iterations": 2, "repeats": 1, "learning_starts": 50}


def group_steps_per_second(args: argparse.Namespace, case: str, n_step: int) -> float:
    overrides = [
        f"case={case}",
        "teacher=rm_sprl",
        "budget=paper",
        "learner=batched_sac",
        f"learner.learning_starts={args.learning_starts}",
        f"runner.n_step={n_step}",
        f"runner.iterations={args.iterations}",
        f"runner.eval_every={args.iterations + 1}",
        "runner.progress_bar=false",
    ]
    seeds = range(1, args.n_seeds + 1)
    with tempfile.TemporaryDirectory() as tmp:
        dirs = [Path(tmp) / f"seed{s}" for s in seeds]
        build_group([load_config(*overrides, f"seed={s}") for s in seeds], dirs).run_all()
        rows = layout.read_rows(dirs[0] / layout.METRICS_FILE)
    timed = rows[1:]  # the first iteration compiles
    seconds = float(timed[-1]["wall_s"]) - float(rows[0]["wall_s"]) - float(timed[-1]["eval_s"])
    return args.n_seeds * n_step * len(timed) / seconds


def measure(args: argparse.Namespace) -> list[Figure]:
    torch.set_num_threads(1)
    figures = []
    for case in args.cases:
        n_step = 256 if args.quick else N_STEP[case]
        rates = [group_steps_per_second(args, case, n_step) for _ in range(args.repeats)]
        print(f"  {case}, the app's group of {args.n_seeds}: {summary(rates)} env steps/s")
        name = f"seed_group_app_steps_per_s_{LABELS[case]}_n{args.n_seeds}"
        figures.append(Figure(name, tuple(rates), "steps/s"))
    return figures


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES, quick_cases=["two_door"])


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
