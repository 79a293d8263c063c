"""Wall time of one self-paced teacher update on a recorded 16384-step two-door iteration.

Records one iteration of the product two-door env (random actions; contexts from the initial
distribution), then times the SPDL-style (Ĵ) and RM-guided (Ĵ_RM) updates on it, each from the
same starting state, alternating. Prints ``name: value`` lines.

    python bench/teacher_update.py [--repeats 7] [--steps 16384] [--quick]
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch
from common import Figure, load_config, one_core, parse_args, print_figures, summary
from hydra.utils import instantiate

from rmsprl.teachers.episodes import CurriculumWrapper

FULL = {"repeats": 7, "steps": 16384}
QUICK = {"repeats": 2, "steps": 2048}
NAMES = {"spdl": "teacher_update_s_spdl", "rm_sprl": "teacher_update_s_rm"}


def record_iteration(teacher, machine, gamma: float, steps: int, seed: int) -> list:
    env = CurriculumWrapper(
        gym.make("rmsprl/TwoDoor-v0", product=True), teacher.sample, machine, gamma
    )
    env.action_space.seed(seed)
    env.reset(seed=seed)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return env.pop_finished()


def measure(args: argparse.Namespace) -> list[Figure]:
    torch.set_num_threads(1)
    teachers = {}
    for name in NAMES:
        # K_OFFSET = K_α = 0: the timed update is a full one, with α > 0.
        cfg = load_config(
            f"teacher={name}", "case.self_paced.k_offset=0", "case.self_paced.k_alpha=0"
        )
        probe = gym.make(cfg.env.id).unwrapped
        teachers[name] = instantiate(cfg.teacher)(
            context_space=probe.context_space, mapping=probe.context_mapping, seed=0
        )
    machine = probe.context_mapping.machine
    episodes = record_iteration(teachers["rm_sprl"], machine, 0.98, args.steps, seed=0)
    returns = np.array([e.discounted_return for e in episodes])
    print(
        f"recorded: {len(episodes)} episodes in {args.steps} steps, "
        f"mean return {returns.mean():.3f}"
    )
    times: dict[str, list[float]] = {name: [] for name in teachers}
    accepted = dict.fromkeys(teachers, 0)
    for _ in range(args.repeats):
        for name, teacher in teachers.items():
            fresh = copy.deepcopy(teacher)
            start = time.perf_counter()
            report = fresh.update(episodes)
            times[name].append(time.perf_counter() - start)
            accepted[name] += int(report.get("update_ok") == 1.0)
    for name, values in times.items():
        print(f"  {name}: {summary(values)} s; accepted {accepted[name]} of {args.repeats}")
    return [Figure(NAMES[name], tuple(values), "s") for name, values in times.items()]


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
