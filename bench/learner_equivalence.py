"""Does the seed-batched SAC learn as SB3's SAC does? Trains both on one study, N seeds each.

    python bench/learner_equivalence.py [pendulum] [--seeds 5] [--out DIR] [setting=value ...]

Runs SB3's SAC on one seed at a time and :class:`rmsprl.learners.batched_sac.SeedBatchedSAC` on all
seeds in one lockstep group, on the task of ``conf/learner_study/<study>.yaml`` (Pendulum-v1 with
the MuJoCo cases' networks), evaluating each seed's deterministic policy every ``eval_every`` env
steps on the same ``eval_episodes`` episodes (fixed reset seeds). Writes ``curves.csv`` and
``study.yaml`` (the settings and each learner's wall time), then the report of
:mod:`rmsprl.analysis.learner_equivalence` (which reads, and trains nothing).
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from rmsprl import CONF_DIR
from rmsprl.analysis import learner_equivalence
from rmsprl.analysis.learner_equivalence import CURVES_FILE
from rmsprl.loop.collect import collect_step
from rmsprl.loop.lockstep import LockstepEnvs

log = logging.getLogger(__name__)


def evaluate(predict: Any, envs: list[gym.Env], seed: int) -> np.ndarray:
    """The undiscounted return of one deterministic episode per env, reset seeds seed + k.
    ``predict(obs[episodes, *obs]) -> actions``; every env's episode runs to its end."""
    obs = np.stack([env.reset(seed=seed + k)[0] for k, env in enumerate(envs)])
    returns, active = np.zeros(len(envs)), np.ones(len(envs), bool)
    while active.any():
        actions = predict(obs)
        for k in np.flatnonzero(active):
            obs[k], reward, terminated, truncated, _ = envs[k].step(actions[k])
            returns[k] += reward
            active[k] = not (terminated or truncated)
    return returns


def run_sb3(study: Any, seed: int) -> list[dict[str, Any]]:
    """SB3's SAC on one seed: the evaluation rows of its run."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    sac = study.sac
    envs = [gym.make(study.env_id) for _ in range(study.eval_episodes)]
    rows: list[dict[str, Any]] = []

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % study.eval_every == 0:
                returns = evaluate(
                    lambda obs: self.model.predict(obs, deterministic=True)[0],
                    envs,
                    study.eval_seed,
                )
                rows.append(_row("sb3_sac", seed, self.num_timesteps, returns))
            return True

    model = SAC(
        "MlpPolicy",
        gym.make(study.env_id),
        **_shared_settings(sac),
        policy_kwargs={
            "net_arch": list(sac.net_arch),
            "activation_fn": getattr(torch.nn, sac.activation_fn.rsplit(".", 1)[-1]),
        },
        seed=seed,
        device="cpu",
    )
    model.learn(study.steps, callback=Evaluate())
    return rows


def run_group(study: Any, seeds: list[int]) -> list[dict[str, Any]]:
    """The seed-batched SAC on all ``seeds`` at once: every seed's evaluation rows."""
    from rmsprl.learners.batched_sac import SeedBatchedSAC

    sac = study.sac
    envs = [gym.make(study.env_id) for _ in seeds]
    eval_envs = [[gym.make(study.env_id) for _ in range(study.eval_episodes)] for _ in seeds]
    learner = SeedBatchedSAC(
        envs[0].observation_space,
        envs[0].action_space,
        len(seeds),
        seeds,
        **_shared_settings(sac),
        net_arch=list(sac.net_arch),
        activation_fn=sac.activation_fn,
        seed_axis="map",
    )
    obs = np.stack([env.reset(seed=s)[0] for env, s in zip(envs, seeds, strict=True)])
    lockstep = LockstepEnvs(envs, obs)
    rows: list[dict[str, Any]] = []
    for step in range(1, study.steps + 1):
        collect_step(learner, lockstep)
        if learner.train_due():
            learner.train()
        if step % study.eval_every == 0:
            for i, seed in enumerate(seeds):
                view = learner.seed_view(i)
                returns = evaluate(
                    lambda o, v=view: v.predict(o, deterministic=True)[0],
                    eval_envs[i],
                    study.eval_seed,
                )
                rows.append(_row("batched_sac", seed, step, returns))
    return rows


def _shared_settings(sac: Any) -> dict[str, Any]:
    """The settings both learners take under SB3's names."""
    keys = ("gamma", "learning_rate", "buffer_size", "batch_size", "learning_starts")
    return {key: sac[key] for key in (*keys, "train_freq", "ent_coef")}


def _row(learner: str, seed: int, step: int, returns: np.ndarray) -> dict[str, Any]:
    return {"learner": learner, "seed": seed, "env_steps": step, "eval_return": returns.mean()}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default="pendulum", help="conf/learner_study/<name>")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 1..SEEDS per learner")
    parser.add_argument("--out", type=Path, default=None, help="default results/learner_<study>")
    parser.add_argument(
        "overrides",
        nargs="*",
        default=[],
        help="study settings to change: steps=2000 sac.batch_size=64",
    )
    args = parser.parse_intermixed_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.seeds < 1:
        parser.error(f"--seeds {args.seeds}: at least 1")
    study_file = CONF_DIR / "learner_study" / f"{args.study}.yaml"
    if not study_file.is_file():
        known = sorted(p.stem for p in study_file.parent.glob("*.yaml"))
        parser.error(f"study {args.study!r}: not one of {', '.join(known)}")
    out = args.out or Path("results") / f"learner_{args.study}"
    study = OmegaConf.merge(OmegaConf.load(study_file), OmegaConf.from_dotlist(args.overrides))
    out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(1, args.seeds + 1))
    wall: dict[str, float] = {}
    start = time.perf_counter()
    rows = run_group(study, seeds)
    wall["batched_sac"] = time.perf_counter() - start
    log.info("seed-batched SAC, %d seeds: %.0f s", len(seeds), wall["batched_sac"])
    start = time.perf_counter()
    for seed in seeds:
        rows += run_sb3(study, seed)
        log.info("SB3 SAC, seed %d done", seed)
    wall["sb3_sac"] = time.perf_counter() - start
    pd.DataFrame(rows).to_csv(out / CURVES_FILE, index=False)
    OmegaConf.save({"study": args.study, "settings": study, "wall_s": wall}, out / "study.yaml")
    learner_equivalence.main([args.study, "--no-run", "--out", str(out)])


if __name__ == "__main__":
    main()
