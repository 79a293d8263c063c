"""Schemas of the config groups: the types every option must have, checked before any work.

Each schema is a dataclass; :func:`validate` merges a group's node into it, which checks that
every key is known and every value has (or converts to) the declared type. Value ranges are
checked by the objects' constructors. Schemas are looked up by the node's ``_target_``, so a
user's own teacher or env without a schema here is left to its constructor's checks.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl.errors import ConfigError


@dataclass
class GaussianConfig:
    _target_: str = MISSING
    mean: list[float] = MISSING
    covariance: list[list[float]] = MISSING


@dataclass
class OptimizerConfig:
    method: str = "trust-constr"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class SelfPacedTeacherConfig:
    _target_: str = MISSING
    _partial_: bool = True
    initial: GaussianConfig = MISSING
    target: GaussianConfig = MISSING
    estimator: str = MISSING
    epsilon: float = MISSING
    zeta: float = MISSING
    k_alpha: int = MISSING
    k_offset: int = MISSING
    sigma_lb: list[float] = MISSING
    kl_lb: float = MISSING
    gamma: float = MISSING
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    alpha_performance: str = "clip"
    alpha_discount: bool = True
    alpha_max: float | None = None
    alpha_offset: str = "after_k_alpha"
    trust_region_kl: str = "new_old"
    warmup_episodes: str = "drop"
    importance_weights: str = "truncated"


@dataclass
class DefaultTeacherConfig:
    _target_: str = MISSING
    _partial_: bool = True
    target: GaussianConfig = MISSING


@dataclass
class GoalGANTeacherConfig:
    _target_: str = MISSING
    _partial_: bool = True
    initial: GaussianConfig = MISSING
    noise: float = MISSING
    n_rollout: int = MISSING
    p_success: float = MISSING
    goal_rollouts: int = MISSING
    intermediate_band: list[float] = MISSING
    generator_layers: list[int] = MISSING
    discriminator_layers: list[int] = MISSING
    latent_size: int | None = None
    learning_rate: float = MISSING
    batch_size: int = MISSING
    pretrain_samples: int = MISSING
    pretrain_uniform_share: float = MISSING
    pretrain_iterations: int = MISSING
    train_iterations: int = MISSING
    generator_target: float = MISSING
    buffer_min_distance: float = MISSING


@dataclass
class ALPGMMTeacherConfig:
    _target_: str = MISSING
    _partial_: bool = True
    p_rand: float = MISSING
    n_rollout: int = MISSING
    buffer_size: int = MISSING
    components_min: int = MISSING
    components_max: int = MISSING
    criterion: str = MISSING
    em_inits: int = MISSING


@dataclass
class EnvConfig:
    _target_: str = MISSING
    _partial_: bool = True
    id: str = MISSING
    product: bool = False
    max_episode_steps: int | None = None


@dataclass
class BoxCellsConfig:
    x: list[int] = MISSING
    y: list[int] = MISSING


@dataclass
class TwoDoorEnvConfig(EnvConfig):
    """``env=two_door``: the generic keys and the two-door env's own."""

    action_map: str = "rounded"
    box: BoxCellsConfig = field(default_factory=BoxCellsConfig)


@dataclass
class SACConfig:
    _target_: str = MISSING
    _partial_: bool = True
    _convert_: str = "all"
    policy: str = "MlpPolicy"
    gamma: float = MISSING
    learning_rate: float = MISSING
    buffer_size: int = MISSING
    batch_size: int = MISSING
    learning_starts: int = MISSING
    train_freq: int = MISSING
    ent_coef: Any = "auto"  # "auto", "auto_<init>" or a number
    policy_kwargs: dict[str, Any] = field(default_factory=dict)
    device: str = "cpu"
    verbose: int = 0


@dataclass
class SbxSACConfig(SACConfig):
    """``learner=sbx_sac`` (:class:`rmsprl.sbx_sac.SAC`): SB3's keys and ``updates_per_call``."""

    updates_per_call: int = 1


@dataclass
class RunnerConfig:
    _target_: str = MISSING
    _partial_: bool = True
    n_step: int = MISSING
    iterations: int = MISSING
    eval_every: int = MISSING
    keep_checkpoints: int = 2
    progress_bar: bool = True


@dataclass
class EvaluationConfig:
    _target_: str = MISSING
    _partial_: bool = True
    episodes: int = MISSING
    seed: int = MISSING
    deterministic: bool = False


SCHEMAS: dict[str, type] = {
    "rmsprl.teachers.SelfPacedTeacher": SelfPacedTeacherConfig,
    "rmsprl.teachers.DefaultTeacher": DefaultTeacherConfig,
    "rmsprl.teachers.GoalGANTeacher": GoalGANTeacherConfig,
    "rmsprl.teachers.ALPGMMTeacher": ALPGMMTeacherConfig,
    "gymnasium.make": EnvConfig,
    "stable_baselines3.SAC": SACConfig,
    "rmsprl.sbx_sac.SAC": SbxSACConfig,
    "rmsprl.runner.CurriculumRunner": RunnerConfig,
    "rmsprl.evaluation.Evaluator": EvaluationConfig,
}

# Envs built by gymnasium.make, by id: an env with keys of its own has a schema of its own.
ENV_SCHEMAS: dict[str, type] = {"rmsprl/TwoDoor-v0": TwoDoorEnvConfig}

GROUPS = ("env", "teacher", "learner", "runner", "evaluation")


def validate(cfg: DictConfig) -> None:
    """Check the types and keys of every group with a schema; raise one :class:`ConfigError`."""
    for name, kind in (("seed", int), ("torch_threads", int)):
        value = cfg.get(name)
        if not isinstance(value, kind) or isinstance(value, bool):
            raise ConfigError(name, f"must be an integer, got {value!r}")
    for group in GROUPS:
        node = cfg.get(group)
        if node is None:
            raise ConfigError(group, "is missing; choose one of the options in conf/")
        schema = SCHEMAS.get(str(node.get("_target_")))
        if schema is EnvConfig:
            schema = ENV_SCHEMAS.get(str(node.get("id")), EnvConfig)
        if schema is None:
            continue
        try:
            OmegaConf.merge(
                OmegaConf.structured(schema), OmegaConf.to_container(node, resolve=True)
            )
        except OmegaConfBaseException as err:
            key = re.search(r"full_key: (\S+)", str(err))
            where = f"{group}.{key.group(1)}" if key and key.group(1) else group
            raise ConfigError(where, str(err).splitlines()[0]) from None
