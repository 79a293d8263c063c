"""Env steps/s of each case's training env, and what its wrappers cost over the raw env.

The training env is what the runner hands SAC: ``CurriculumWrapper(gym.make(id, product=True))``
with the RM-guided teacher drawing each episode's context — the contextual env, its reward
machine and product observation, Gymnasium's wrappers and the curriculum wrapper. The raw env
underneath is Gymnasium's MuJoCo env for Cases 2 and 3, and for the grid (whose dynamics are a
few lines of Python) a do-nothing env with the same spaces. Both are stepped with the same
random actions, reset at the same episode cap, alternately; ``wrapper_us_per_step_<case>`` is
the median over the pairs of the time per step the chain adds.

    python bench/env_steps.py [--steps 5000] [--repeats 5] [--quick] [case ...]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from common import Figure, load_config, one_core, parse_args, print_figures, summary
from hydra.utils import instantiate

from rmsprl.teachers.episodes import CurriculumWrapper

CASES = ("two_door", "swimmer", "halfcheetah")
FULL = {"steps": 5000, "repeats": 5}
QUICK = {"steps": 300, "repeats": 2}


class NullEnv(gym.Env):
    """Does nothing, with the given spaces: the floor under the grid's env chain."""

    def __init__(self, observation_space: gym.Space, action_space: gym.Space) -> None:
        self.observation_space = observation_space
        self.action_space = action_space
        self._obs = observation_space.sample()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        return self._obs, {}

    def step(self, action: Any):
        return self._obs, 0.0, False, False, {}


def training_env(case: str) -> tuple[gym.Env, gym.Env, int]:
    """The case's training env, the raw env underneath (a separate one) and the episode cap."""
    cfg = load_config(f"case={case}", "teacher=rm_sprl", "budget=paper")
    make_env = instantiate(cfg.env)
    base = make_env().unwrapped
    mapping = instantiate(cfg.mapping)(env=base)
    teacher = instantiate(cfg.teacher)(context_space=base.context_space, mapping=mapping, seed=0)
    env = CurriculumWrapper(
        make_env(),
        teacher.sample,
        mapping.machine,
        float(cfg.case.gamma),
        on_episode_end=teacher.on_episode_end,
    )
    cap = env.spec.max_episode_steps if env.spec else cfg.env.max_episode_steps
    inner = getattr(make_env().unwrapped, "inner", None)
    raw = inner if inner is not None else NullEnv(env.observation_space, env.action_space)
    return env, raw, int(cap or 10**9)


def steps_per_second(env: gym.Env, actions: np.ndarray, cap: int) -> float:
    env.reset(seed=0)
    length = 0
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        length += 1
        if terminated or truncated or length == cap:
            env.reset()
            length = 0
    return len(actions) / (time.perf_counter() - start)


def measure(args: argparse.Namespace) -> list[Figure]:
    rng = np.random.default_rng(0)
    figures = []
    for case in args.cases:
        env, raw, cap = training_env(case)
        space = env.action_space
        actions = rng.uniform(space.low, space.high, (args.steps, *space.shape)).astype(space.dtype)
        wrapped: list[float] = []
        bare: list[float] = []
        for _ in range(args.repeats):
            wrapped.append(steps_per_second(env, actions, cap))
            bare.append(steps_per_second(raw, actions, cap))
        added = tuple(1e6 / w - 1e6 / r for w, r in zip(wrapped, bare, strict=True))
        print(f"  {case}: training env {summary(wrapped)} steps/s, raw {summary(bare)} steps/s")
        figures += [
            Figure(f"env_steps_per_s_{case}", tuple(wrapped), "steps/s"),
            Figure(f"raw_env_steps_per_s_{case}", tuple(bare), "steps/s"),
            Figure(f"wrapper_us_per_step_{case}", added, "us"),
        ]
    return figures


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
