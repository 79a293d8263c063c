"""SAC env steps/s on each case with the case's settings, SB3's and sbx's (``learner=sbx_sac``).

    python bench/sac_steps.py [--steps 4096] [--repeats 3] [--quick] [case ...]

Each measurement first runs SAC's random-action phase, shortened to ``--learning-starts``
steps, and a few training calls (not timed: sbx compiles its jitted functions there, once per
run), then times ``--steps`` steps of training at the case's update-to-data ratio (one
gradient step every ``train_freq`` steps; sbx takes them ``updates_per_call`` at a time). For
each case SB3 and sbx alternate, ``--repeats`` times; ``learner_speedup_case<k>`` is the median
of the per-pair ratios sbx / SB3 steps/s. sbx is timed on the cases of ``--sbx-cases`` and
only where the ``sbx`` extra is installed.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import gymnasium as gym
import torch
from common import Figure, load_config, one_core, parse_args, print_figures, summary
from hydra.utils import instantiate

import rmsprl  # noqa: F401  (registers the env ids)

CASES = ("two_door", "swimmer", "halfcheetah")
CASE_NUMBER = {"two_door": 1, "swimmer": 2, "halfcheetah": 3}
FULL = {"steps": 4096, "repeats": 3, "learning_starts": 1000}
QUICK = {"steps": 200, "repeats": 1, "learning_starts": 100}


def steps_per_second(case: str, learner: str, args: argparse.Namespace, seed: int) -> float:
    cfg = load_config(
        f"case={case}",
        "budget=paper",
        f"learner={learner}",
        f"learner.learning_starts={args.learning_starts}",
    )
    env = gym.make(cfg.env.id, product=True)
    model = instantiate(cfg.learner)(env=env, seed=seed)
    between_calls = model.train_freq.frequency
    model.learn(args.learning_starts + 2 * between_calls)  # warm-up and compilation, not timed
    start = time.perf_counter()
    model.learn(args.steps, reset_num_timesteps=False)
    return args.steps / (time.perf_counter() - start)


def sbx_installed() -> bool:
    try:
        import rmsprl.learners.sbx_sac  # noqa: F401
    except ImportError as err:
        print(f"sbx learner not timed: {err}")
        return False
    return True


def measure(args: argparse.Namespace) -> list[Figure]:
    torch.set_num_threads(1)
    sbx_cases = [c for c in args.sbx_cases if c in args.cases] if sbx_installed() else []
    rates: dict[tuple[str, str], list[float]] = {}
    for i in range(args.repeats):
        for case in args.cases:
            for learner in ("sac", "sbx_sac") if case in sbx_cases else ("sac",):
                rate = steps_per_second(case, learner, args, seed=i)
                rates.setdefault((case, learner), []).append(rate)
    figures = []
    for (case, learner), values in rates.items():
        print(f"  {case}, {learner}: {summary(values)} steps/s")
        prefix = "sac" if learner == "sac" else "sbx"
        figures.append(Figure(f"{prefix}_steps_per_s_{case}", tuple(values), "steps/s"))
    for case in sbx_cases:
        name = f"learner_speedup_case{CASE_NUMBER[case]}"
        figures.append(Figure.ratio(name, rates[case, "sbx_sac"], rates[case, "sac"]))
    return figures


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    def sbx_cases(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--sbx-cases", nargs="*", default=["two_door", "swimmer"])

    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES, extra=sbx_cases)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
