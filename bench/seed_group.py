"""Aggregate env steps/s of a group of seeds in lockstep (rmsprl/batched_sac.py) vs SB3's SAC.

    python bench/seed_group.py [two_door] [swimmer] [--n-seeds 10] [--steps 2000] [--repeats 3]
                               [--updates-per-call 1] [--seed-axis vmap|map] [--quick]

Each case (both by default) with its SAC settings (Case 1, two_door: 64x64 tanh nets, batch 64,
one gradient step per train_freq = 5 env steps; Case 2, swimmer: 256x256 ReLU nets, batch 256,
train_freq 8), product observations, the random-action phase shortened to
``--learning-starts`` steps. The group steps ``--n-seeds`` envs in lockstep: one batched action
call, each env's step, one store, and every ``train_freq`` steps one training call for all seeds
(``--updates-per-call k``: every ``k * train_freq`` steps, ``k`` gradient steps at once, the
same update-to-data ratio). SB3's SAC runs one seed with the same settings. Each measurement
first runs the random-action phase and a few training calls (not timed: JAX compiles there),
then times ``--steps`` steps per seed; the group and SB3 alternate ``--repeats`` times.
``seed_group_speedup_case<k>_n<N>`` is the median of the per-pair ratios of the group's
aggregate steps/s (N seeds' steps) to SB3's one-seed steps/s. The ``seed_group_*_ms`` lines
break the group's time per lockstep step down into action calls, env steps (resets included),
stores, training calls and the loop's own Python (each part's timing includes its own Python:
the env part is the list of ``env.step`` calls and the resets).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch
from common import Figure, load_config, parse_args, print_figures, summary
from hydra.utils import instantiate
from omegaconf import DictConfig

import rmsprl  # noqa: F401  (registers the env ids)

FULL = {"n_seeds": 10, "steps": 2000, "repeats": 3, "learning_starts": 500, "updates_per_call": 1}
QUICK = {"n_seeds": 4, "steps": 100, "repeats": 1, "learning_starts": 50, "updates_per_call": 1}
PARTS = ("act", "env", "store", "train", "python")


CASES = ("two_door", "swimmer")
LABELS = {"two_door": "case1", "swimmer": "case2", "halfcheetah": "case3"}


def config(args: argparse.Namespace, case: str) -> DictConfig:
    starts = f"learner.learning_starts={args.learning_starts}"
    return load_config(f"case={case}", "budget=paper", "learner=sac", starts)


def sb3_steps_per_second(args: argparse.Namespace, case: str, seed: int) -> float:
    cfg = config(args, case)
    model = instantiate(cfg.learner)(env=gym.make(cfg.env.id, product=True), seed=seed)
    model.learn(args.learning_starts + 2 * cfg.learner.train_freq)  # warm-up, not timed
    start = time.perf_counter()
    model.learn(args.steps, reset_num_timesteps=False)
    return args.steps / (time.perf_counter() - start)


def make_group(args: argparse.Namespace, case: str, seed: int):
    from rmsprl.batched_sac import SeedBatchedSAC

    cfg = config(args, case)
    learner = cfg.learner
    envs = [gym.make(cfg.env.id, product=True) for _ in range(args.n_seeds)]
    seeds = [seed * args.n_seeds + i for i in range(args.n_seeds)]
    group = SeedBatchedSAC(
        envs[0].observation_space,
        envs[0].action_space,
        args.n_seeds,
        seeds,
        gamma=learner.gamma,
        learning_rate=learner.learning_rate,
        buffer_size=learner.buffer_size,
        batch_size=learner.batch_size,
        learning_starts=learner.learning_starts,
        train_freq=learner.train_freq,
        gradient_steps=args.updates_per_call,
        ent_coef=learner.ent_coef,
        net_arch=list(learner.policy_kwargs.net_arch),
        activation_fn=cfg.case.sac.activation_fn,
        seed_axis=args.seed_axis,
    )
    obs = np.stack([env.reset(seed=s)[0] for env, s in zip(envs, seeds, strict=True)])
    return group, envs, obs


def run_group(group, envs, obs, steps: int, times: dict[str, float]) -> np.ndarray:
    """``steps`` lockstep steps, training whenever the learner says it is due."""
    clock = time.perf_counter
    for _ in range(steps):
        t0 = clock()
        actions = group.act(obs)
        t1 = clock()
        results = [env.step(a) for env, a in zip(envs, actions, strict=True)]
        next_obs = np.stack([r[0] for r in results])
        terminated = np.array([r[2] for r in results])
        truncated = np.array([r[3] for r in results])
        t2 = clock()
        group.store(obs, actions, [r[1] for r in results], next_obs, terminated, truncated)
        t3 = clock()
        obs = next_obs
        for i in np.flatnonzero(terminated | truncated):
            obs[i] = envs[i].reset()[0]
        t4 = clock()
        if group.train_due():
            group.train()
        t5 = clock()
        parts = (t1 - t0, t2 - t1 + t4 - t3, t3 - t2, t5 - t4)
        for part, seconds in zip(PARTS[:4], parts, strict=True):
            times[part] += seconds
    return obs


def group_steps_per_second(
    args: argparse.Namespace, case: str, seed: int, times: dict[str, float]
) -> float:
    group, envs, obs = make_group(args, case, seed)
    every = group.train_freq * args.updates_per_call
    warm_up = args.learning_starts + 2 * every  # not timed: JAX compiles here
    obs = run_group(group, envs, obs, warm_up, dict.fromkeys(PARTS, 0.0))
    parts = dict.fromkeys(PARTS, 0.0)
    start = time.perf_counter()
    run_group(group, envs, obs, args.steps, parts)
    elapsed = time.perf_counter() - start
    parts["python"] = elapsed - sum(parts.values())
    for part, seconds in parts.items():
        times[part] += seconds
    return args.n_seeds * args.steps / elapsed


def measure(args: argparse.Namespace) -> list[Figure]:
    torch.set_num_threads(1)
    figures = []
    for case in args.cases:
        figures += measure_case(args, case)
    return figures


def measure_case(args: argparse.Namespace, case: str) -> list[Figure]:
    group_rates, sb3_rates = [], []
    times = dict.fromkeys(PARTS, 0.0)
    for i in range(args.repeats):
        group_rates.append(group_steps_per_second(args, case, seed=i, times=times))
        sb3_rates.append(sb3_steps_per_second(args, case, seed=i))
    n, label = args.n_seeds, LABELS[case]
    print(f"  {case}, seed group of {n}: {summary(group_rates)} env steps/s (all seeds)")
    print(f"  {case}, SB3 SAC, one seed: {summary(sb3_rates)} env steps/s")
    lockstep_steps = args.steps * args.repeats
    figures = [
        Figure(f"seed_group_steps_per_s_{label}_n{n}", tuple(group_rates), "steps/s"),
        Figure(f"seed_group_sb3_steps_per_s_{label}", tuple(sb3_rates), "steps/s"),
        Figure.ratio(f"seed_group_speedup_{label}_n{n}", group_rates, sb3_rates),
    ]
    for part in PARTS:
        ms = 1e3 * times[part] / lockstep_steps
        figures.append(Figure(f"seed_group_{part}_ms_per_step_{label}_n{n}", (ms,), "ms"))
    return figures


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    def seed_axis(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--seed-axis", choices=("vmap", "map"), default="map")

    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES, extra=seed_axis)


if __name__ == "__main__":
    print_figures(measure(parse()))
