"""The runner's env steps/s against a bare SB3 ``SAC.learn`` on the same env and settings.

Case 1 settings, product two-door env, RM-guided teacher updating every iteration, iterations
of the paper's 16384 steps (so the per-iteration work, a teacher update, a metrics row and a
checkpoint, is spread over as many steps as in a published run). The two are run alternately
(A, B, A, B, …) in one process so that machine noise hits both; ``runner_overhead`` is the
median of the per-pair ratios runner / bare. The runner's time includes its teacher updates,
metrics, logging and checkpoints but not its evaluation (which a bare ``learn`` does not do;
the runner always evaluates after its last iteration): that is ``eval_s_<case>``
(``bench/eval_time.py``). ``teacher_update_share`` is the teacher updates' share of the
runner's wall time.

    python bench/runner_overhead.py [--iterations 2] [--repeats 3] [--n-step 16384] [--quick]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence

import gymnasium as gym
import torch
from common import Figure, load_config, one_core, parse_args, print_figures
from hydra.utils import instantiate

from rmsprl.app.build import build_runner

FULL = {"iterations": 2, "repeats": 3, "n_step": 16384, "learning_starts": None}
QUICK = {"iterations": 2, "repeats": 1, "n_step": 256, "learning_starts": 100}


def bare_sac(cfg, steps: int, seed: int) -> float:
    env = gym.make(cfg.env.id, product=True)
    learner = instantiate(cfg.learner)(env=env, seed=seed)
    start = time.perf_counter()
    learner.learn(steps)
    return steps / (time.perf_counter() - start)


def runner(cfg, steps: int, seed: int) -> tuple[float, float, float]:
    """Steps/s without evaluation, the evaluation's seconds, the teacher updates' share."""
    cfg = cfg.copy()
    cfg.seed = seed
    with tempfile.TemporaryDirectory() as out:
        run = build_runner(cfg, out)
        start = time.perf_counter()
        rows = run.run()
        elapsed = time.perf_counter() - start
    eval_s = sum(r.get("eval_s", 0.0) for r in rows)
    teacher_s = sum(r["teacher_update_s"] for r in rows)
    return steps / (elapsed - eval_s), eval_s, teacher_s / (elapsed - eval_s)


def measure(args: argparse.Namespace) -> list[Figure]:
    torch.set_num_threads(1)
    overrides = [
        "teacher=rm_sprl",
        "budget=paper",
        f"runner.n_step={args.n_step}",
        f"runner.iterations={args.iterations}",
        f"runner.eval_every={10**6}",  # the last iteration is still evaluated: excluded
        "runner.progress_bar=false",
        "evaluation.episodes=10",
        "case.self_paced.k_offset=0",
        "case.self_paced.k_alpha=0",
    ]
    if args.learning_starts is not None:
        overrides.append(f"learner.learning_starts={args.learning_starts}")
    cfg = load_config(*overrides)
    steps = args.n_step * args.iterations
    bare: list[float] = []
    ran: list[float] = []
    shares: list[float] = []
    for i in range(args.repeats):
        bare.append(bare_sac(cfg, steps, seed=i))
        rate, eval_s, share = runner(cfg, steps, seed=i)
        ran.append(rate)
        shares.append(share)
        print(
            f"repeat {i}: bare {bare[-1]:.0f} steps/s, runner {rate:.0f} steps/s "
            f"(teacher updates {100 * share:.2f} % of it; final evaluation {eval_s:.2f} s, "
            "excluded)"
        )
    return [
        Figure.ratio("runner_overhead", ran, bare),
        Figure("runner_steps_per_s_two_door", tuple(ran), "steps/s"),
        Figure("bare_sac_steps_per_s_two_door", tuple(bare), "steps/s"),
        Figure("teacher_update_share", tuple(shares)),
    ]


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
