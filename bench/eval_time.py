"""Wall time of one evaluation per case: the case's evaluation episodes, one per fixed context.

The evaluator is the runner's (``rmsprl.loop.evaluation.Evaluator``: envs built once, stepped
together, one batched forward pass per time step), on the product MDP with the paper's episode
caps, evaluating an untrained SB3 SAC policy; the cases alternate.

    python bench/eval_time.py [--repeats 3] [--quick] [case ...]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import torch
from common import Figure, load_config, one_core, parse_args, print_figures, summary
from hydra.utils import instantiate

CASES = ("two_door", "swimmer", "halfcheetah")
FULL = {"repeats": 3, "max_episode_steps": None}
QUICK = {"repeats": 1, "max_episode_steps": 20}


def build(case: str, max_episode_steps: int | None):
    overrides = [f"case={case}", "teacher=rm_sprl", "budget=paper"]
    if max_episode_steps is not None:
        overrides.append(f"env.max_episode_steps={max_episode_steps}")
    cfg = load_config(*overrides)
    make_env = instantiate(cfg.env)
    env = make_env()
    evaluator = instantiate(cfg.evaluation)(
        make_env=make_env,
        target=instantiate(cfg.case.target),
        context_space=env.unwrapped.context_space,
        gamma=float(cfg.case.gamma),
    )
    return evaluator, instantiate(cfg.learner)(env=env, seed=0)


def measure(args: argparse.Namespace) -> list[Figure]:
    torch.set_num_threads(1)
    built = {case: build(case, args.max_episode_steps) for case in args.cases}
    times: dict[str, list[float]] = {case: [] for case in args.cases}
    for _ in range(args.repeats):
        for case, (evaluator, learner) in built.items():
            start = time.perf_counter()
            evaluator.evaluate(learner)
            times[case].append(time.perf_counter() - start)
    for case, values in times.items():
        print(f"  {case}: {len(built[case][0].envs)} episodes, {summary(values)} s")
    return [Figure(f"eval_s_{case}", tuple(values), "s") for case, values in times.items()]


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
