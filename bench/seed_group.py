"""Aggregate env steps/s of a group of seeds in lockstep (learners/batched_sac/) vs one-seed SACs.

    python bench/seed_group.py [two_door] [swimmer] [halfcheetah] [--n-seeds 10]
                               [--steps 2000] [--repeats 3] [--sbx-cases halfcheetah ...]
                               [--eval-repeats 3] [--group OVERRIDE ...] [--quick]

Each case (all three by default) with its paper settings, as the app builds them: the group is
``learner=batched_sac`` (the case's networks, batch size, ``train_freq`` and seed axis: Case 1,
two_door, 64x64 tanh nets, batch 64, train_freq 5, vmap in lanes of 10; Cases 2 and 3,
swimmer and halfcheetah, 256x256 ReLU nets, batch 256, train_freq 8, map), product
observations, the random-action phase shortened to ``--learning-starts`` steps. The group
steps ``--n-seeds`` envs in lockstep as the app's runner does: one action call (which also
stores the previous step), the envs' step in their curriculum wrappers
(``rmsprl.loop.lockstep``: the two-door grid's as arrays; contexts drawn uniformly, not by a
teacher), the host's part of the store, and every ``train_freq`` steps one training call for
all seeds. SB3's SAC (``learner=sac``) and, on ``--sbx-cases``, sbx's (``learner=sbx_sac``,
what a user would run instead: one seed a process, 8 gradient steps a call) run one seed with
the same settings. Each measurement first runs the random-action phase and a few training
calls (not timed: JAX compiles there), then times ``--steps`` steps per seed; the group and the
one-seed learners alternate ``--repeats`` times. ``--group`` overrides the group's config
(``--group learner.seed_axis=vmap``: the other seed axis).

``seed_group_speedup_case<k>_n<N>`` is the median of the per-pair ratios of the group's
aggregate steps/s (N seeds' steps) to SB3's one-seed steps/s, ``seed_group_over_sbx_case<k>``
the same against sbx's. The ``seed_group_*_ms`` lines break the group's time per lockstep step
down into action calls, env steps (resets included), stores, training calls and the loop's own
Python (each part's timing includes its own Python).

``seed_group_eval_share_case1`` (Case 1 measured): an evaluation's share of a paper-setting
Case-1 group's time, ``eval_every`` (5) iterations of 16384 steps at the group's measured rate
plus one evaluation, the evaluation in its worst case: the group's 10 × 100 episodes all run to
the 4800-step cap (the group's policies are called every step, as the app calls them, and
their actions replaced by pacing along the start row, which no episode ends before the cap).
``seed_group_eval_s_case1_n<N>`` is that evaluation's time (``--eval-repeats 0``: not timed).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
from common import Figure, load_config, one_core, parse_args, per_case, print_figures, summary
from hydra.utils import instantiate
from omegaconf import DictConfig

import rmsprl  # noqa: F401  (registers the env ids)
from rmsprl.loop.collect import collect_step
from rmsprl.loop.lockstep import LockstepEnvs
from rmsprl.reward_machines import RewardMachineWrapper
from rmsprl.teachers.episodes import CurriculumWrapper

FULL = {"n_seeds": 10, "steps": 2000, "repeats": 3, "learning_starts": 500, "eval_repeats": 3}
QUICK = {"n_seeds": 4, "steps": 100, "repeats": 1, "learning_starts": 50, "eval_repeats": 1}
PARTS = ("act", "env", "store", "train", "python")


CASES = ("two_door", "swimmer", "halfcheetah")
LABELS = {"two_door": "case1", "swimmer": "case2", "halfcheetah": "case3"}


def config(args: argparse.Namespace, case: str, learner: str) -> DictConfig:
    starts = f"learner.learning_starts={args.learning_starts}"
    extra = args.group if learner == "batched_sac" else []
    return load_config(f"case={case}", "budget=paper", f"learner={learner}", starts, *extra)


def one_seed_steps_per_second(
    args: argparse.Namespace, case: str, learner: str, seed: int
) -> float:
    """One seed's env steps/s with SB3's SAC (``sac``) or sbx's (``sbx_sac``)."""
    cfg = config(args, case, learner)
    model = instantiate(cfg.learner)(env=gym.make(cfg.env.id, product=True), seed=seed)
    between_calls = model.train_freq.frequency * getattr(model, "updates_per_call", 1)
    model.learn(args.learning_starts + 2 * between_calls)  # warm-up, not timed
    start = time.perf_counter()
    model.learn(args.steps, reset_num_timesteps=False)
    return args.steps / (time.perf_counter() - start)


def curriculum_env(cfg: DictConfig, seed: int) -> CurriculumWrapper:
    """The case's env in the curriculum wrapper, as a run has it, its contexts uniform (a
    stand-in teacher, drawing from the seed's own generator)."""
    env = gym.make(cfg.env.id, product=True)
    space = env.unwrapped.context_space
    rng = np.random.default_rng(seed)
    machine = env
    while not isinstance(machine, RewardMachineWrapper):
        machine = machine.env
    sample = lambda: rng.uniform(space.low, space.high)  # noqa: E731
    return CurriculumWrapper(env, sample, machine.machine, float(cfg.case.gamma))


def make_group(args: argparse.Namespace, case: str, seed: int):
    cfg = config(args, case, "batched_sac")
    seeds = [seed * args.n_seeds + i for i in range(args.n_seeds)]
    wrappers = [curriculum_env(cfg, s) for s in seeds]
    space = wrappers[0]
    group = instantiate(cfg.learner)(
        space.observation_space, space.action_space, n_seeds=args.n_seeds, seeds=seeds
    )
    obs = np.stack([w.reset(seed=s)[0] for w, s in zip(wrappers, seeds, strict=True)])
    return group, LockstepEnvs(wrappers, obs)


def run_group(group, envs: LockstepEnvs, steps: int, times: dict[str, float]) -> None:
    """``steps`` lockstep steps as the app's group takes them (its :func:`collect_step`),
    training when it is due; each part's seconds added to ``times``."""
    clock = time.perf_counter
    last = clock()

    def lap(part: str) -> None:
        nonlocal last
        now = clock()
        times[part] += now - last
        last = now

    for _ in range(steps):
        collect_step(group, envs, lap)
        if group.train_due():
            group.train()
        lap("train")


def group_steps_per_second(args: argparse.Namespace, case: str, seed: int, times: dict[str, float]):
    group, envs = make_group(args, case, seed)
    every = group.train_freq * group.gradient_steps
    warm_up = args.learning_starts + 2 * every  # not timed: JAX compiles here
    run_group(group, envs, warm_up, dict.fromkeys(PARTS, 0.0))
    parts = dict.fromkeys(PARTS, 0.0)
    start = time.perf_counter()
    run_group(group, envs, args.steps, parts)
    elapsed = time.perf_counter() - start
    parts["python"] = elapsed - sum(parts.values())
    for part, seconds in parts.items():
        times[part] += seconds
    return args.n_seeds * args.steps / elapsed, group


def worst_case_evaluation_seconds(args: argparse.Namespace, group) -> float:
    """One Case-1 paper-setting evaluation of every seed of ``group``, all episodes to the cap."""
    from rmsprl.loop.evaluation import evaluate_together

    cfg = load_config("case=two_door", "budget=paper", "learner=batched_sac")
    make_env = instantiate(cfg.env)
    env = make_env()
    base = env.unwrapped
    make_evaluator = instantiate(cfg.evaluation)
    kwargs = {"target": instantiate(cfg.case.target), "context_space": base.context_space}
    evaluators = [
        make_evaluator(make_env=make_env, gamma=float(cfg.case.gamma), **kwargs)
        for _ in range(group.n_seeds)
    ]
    pacing = np.stack([base.action_for("left"), base.action_for("right")])
    steps = [0]

    def act(obs: np.ndarray, active: np.ndarray) -> np.ndarray:
        group.predict_all(obs, evaluators[0].deterministic, active.any(1))
        steps[0] += 1
        return np.broadcast_to(pacing[steps[0] % 2], (*obs.shape[:2], 1))

    start = time.perf_counter()
    evaluate_together(evaluators, act)
    seconds = time.perf_counter() - start
    cap = env.spec.max_episode_steps
    assert steps[0] == cap, f"{steps[0]} evaluation steps, expected the cap, {cap}"
    return seconds


def measure(args: argparse.Namespace) -> list[Figure]:
    return per_case(args, measure_case)


def measure_case(args: argparse.Namespace, case: str) -> list[Figure]:
    group_rates, one_seed = [], {"sac": [], "sbx_sac": []}
    learners = ("sac", "sbx_sac") if case in args.sbx_cases else ("sac",)
    times = dict.fromkeys(PARTS, 0.0)
    for i in range(args.repeats):
        rate, group = group_steps_per_second(args, case, seed=i, times=times)
        group_rates.append(rate)
        for learner in learners:
            one_seed[learner].append(one_seed_steps_per_second(args, case, learner, seed=i))
    n, label = args.n_seeds, LABELS[case]
    print(f"  {case}, seed group of {n}: {summary(group_rates)} env steps/s (all seeds)")
    for learner in learners:
        print(f"  {case}, {learner}, one seed: {summary(one_seed[learner])} env steps/s")
    lockstep_steps = args.steps * args.repeats
    figures = [
        Figure(f"seed_group_steps_per_s_{label}_n{n}", tuple(group_rates), "steps/s"),
        Figure(f"seed_group_sb3_steps_per_s_{label}", tuple(one_seed["sac"]), "steps/s"),
        Figure.ratio(f"seed_group_speedup_{label}_n{n}", group_rates, one_seed["sac"]),
    ]
    if "sbx_sac" in learners:
        figures += [
            Figure(f"seed_group_sbx_steps_per_s_{label}", tuple(one_seed["sbx_sac"]), "steps/s"),
            Figure.ratio(f"seed_group_over_sbx_{label}", group_rates, one_seed["sbx_sac"]),
        ]
    for part in PARTS:
        ms = 1e3 * times[part] / lockstep_steps
        figures.append(Figure(f"seed_group_{part}_ms_per_step_{label}_n{n}", (ms,), "ms"))
    if case == "two_door" and args.eval_repeats > 0:
        figures += eval_share(args, group, group_rates)
    return figures


def eval_share(args: argparse.Namespace, group, group_rates: Sequence[float]) -> list[Figure]:
    """The worst-case evaluation's share of a paper-setting group's 5-iteration cycle."""
    paper = load_config("case=two_door", "budget=paper").runner
    evaluations = [worst_case_evaluation_seconds(args, group) for _ in range(args.eval_repeats)]
    iteration_s = [group.n_seeds * paper.n_step / rate for rate in group_rates]
    eval_s, cycle = np.median(evaluations), paper.eval_every * np.median(iteration_s)
    print(
        f"  two_door, worst-case evaluation of {group.n_seeds} seeds: {summary(evaluations)} s; "
        f"an iteration {np.median(iteration_s):.1f} s at the group's rate"
    )
    n = group.n_seeds
    return [
        Figure(f"seed_group_eval_s_case1_n{n}", tuple(evaluations), "s"),
        Figure("seed_group_eval_share_case1", (float(eval_s / (eval_s + cycle)),)),
    ]


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    def options(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--sbx-cases", nargs="*", default=["halfcheetah"])
        parser.add_argument(
            "--group",
            nargs="*",
            default=[],
            metavar="OVERRIDE",
            help="overrides of the group's config, e.g. learner.seed_axis=vmap",
        )

    return parse_args(__doc__, argv, FULL, QUICK, cases=CASES, extra=options)


if __name__ == "__main__":
    one_core()
    print_figures(measure(parse()))
