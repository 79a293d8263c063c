"""Schemas of the config groups: the types every option must have, checked before any work.

Each schema is a dataclass; :func:`validate` merges a group's node into it, which checks that
every key is known and every value has (or converts to) the declared type, and every number is
finite. Value ranges are checked by the objects' constructors, but for the classes this project
does not own (SB3's SAC, ``gymnasium.make``) and the top-level keys, whose ranges are
:data:`BOUNDS` here (upper bounds from :mod:`rmsprl.limits`). Schemas are looked up by the
node's ``_target_``, so a user's own teacher or env without a schema here is left to its
constructor's checks.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl import limits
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


@dataclass(frozen=True)
class Bound:
    """The numbers a key allows: ``[low, high]`` (``(low, high]`` when ``low_open``), integers
    only when ``integer``, and null when ``nullable``."""

    low: float
    high: float
    integer: bool = False
    low_open: bool = False
    nullable: bool = False

    def allowed(self) -> str:
        kind = "an integer" if self.integer else "a number"
        left = "(" if self.low_open else "["
        text = f"{kind} in {left}{_number(self.low)}, {_number(self.high)}]"
        if self.high == math.inf:
            relation = ">" if self.low_open else ">="
            text = f"a finite {kind.split()[1]} {relation} {_number(self.low)}"
        return f"{text} or null" if self.nullable else text

    def check(self, field: str, value: Any) -> None:
        """Raise a one-line :class:`ConfigError` if ``value`` is not allowed."""
        if value is None and self.nullable:
            return
        number = isinstance(value, int | float) and not isinstance(value, bool)
        ok = (
            number
            and (isinstance(value, int) or not self.integer)
            and math.isfinite(value)
            and (value > self.low if self.low_open else value >= self.low)
            and value <= self.high
        )
        if not ok:
            raise ConfigError(field, f"must be {self.allowed()}, got {value!r}")


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) >= 1 else repr(x)


_POSITIVE = Bound(0, math.inf, low_open=True)
_DISCOUNT = Bound(0, 1, low_open=True)
_SAC_BOUNDS = {
    "gamma": _DISCOUNT,
    "learning_rate": _POSITIVE,
    "buffer_size": Bound(1, limits.MAX_BUFFER_SIZE, integer=True),
    "batch_size": Bound(1, limits.MAX_BATCH_SIZE, integer=True),
    "learning_starts": Bound(0, limits.MAX_ENV_STEPS, integer=True),
    "train_freq": Bound(1, limits.MAX_N_STEP, integer=True),
}
# The ranges of the keys whose objects do not check them, by ``_target_`` as in SCHEMAS.
BOUNDS: dict[str, dict[str, Bound]] = {
    "gymnasium.make": {
        "max_episode_steps": Bound(1, limits.MAX_EPISODE_STEPS, integer=True, nullable=True)
    },
    "stable_baselines3.SAC": _SAC_BOUNDS,
    "rmsprl.sbx_sac.SAC": {
        **_SAC_BOUNDS,
        "updates_per_call": Bound(1, limits.MAX_UPDATES_PER_CALL, integer=True),
    },
}
TOP_LEVEL_BOUNDS = {
    "seed": Bound(0, limits.MAX_SEED, integer=True),
    "torch_threads": Bound(1, limits.MAX_TORCH_THREADS, integer=True),
    "case.gamma": _DISCOUNT,
}


def _floats_in_matrices(value: Any) -> Any:
    """Integers of nested lists as floats: OmegaConf does not convert them for a
    ``list[list[float]]`` (a covariance written ``[[1, 0], [0, 1]]``), as it does for lists."""
    if isinstance(value, dict):
        return {k: _floats_in_matrices(v) for k, v in value.items()}
    if isinstance(value, list) and any(isinstance(v, list) for v in value):
        return [
            [float(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v]
            if isinstance(v, list)
            else v
            for v in value
        ]
    return value


def _check_finite(where: str, value: Any) -> None:
    if isinstance(value, dict):
        for key, item in value.items():
            _check_finite(f"{where}.{key}", item)
    elif isinstance(value, list):
        for item in value:
            _check_finite(where, item)
    elif isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(where, f"must be a finite number, got {value}")


def _check_ent_coef(where: str, value: Any) -> None:
    """SB3's ``ent_coef``: ``auto``, ``auto_<initial value>`` (> 0) or a number >= 0."""
    text = str(value)
    initial = text.removeprefix("auto_") if text.startswith("auto_") else None
    try:
        ok = (
            text == "auto"
            or (initial is not None and 0 < float(initial) < math.inf)
            or (not isinstance(value, bool | str) and 0 <= float(value) < math.inf)
        )
    except ValueError:
        ok = False
    if not ok:
        raise ConfigError(
            where, f"must be auto, auto_<initial value > 0> or a finite number >= 0, got {value!r}"
        )


def validate(cfg: DictConfig) -> None:
    """Check the types, keys and ranges of every group with a schema; raise one ConfigError."""
    for name in ("seed", "torch_threads"):
        value = cfg.get(name)
        if not isinstance(value, int) or isinstance(value, bool):
            raise ConfigError(name, f"must be an integer, got {value!r}")
    for name, bound in TOP_LEVEL_BOUNDS.items():
        bound.check(name, OmegaConf.select(cfg, name))
    for group in GROUPS:
        node = cfg.get(group)
        if node is None:
            raise ConfigError(group, "is missing; choose one of the options in conf/")
        target = str(node.get("_target_"))
        schema = SCHEMAS.get(target)
        if schema is EnvConfig:
            schema = ENV_SCHEMAS.get(str(node.get("id")), EnvConfig)
        if schema is None:
            continue
        values = OmegaConf.to_container(node, resolve=True)
        try:
            OmegaConf.merge(OmegaConf.structured(schema), _floats_in_matrices(values))
        except OmegaConfBaseException as err:
            key = re.search(r"full_key: (\S+)", str(err))
            where = f"{group}.{key.group(1)}" if key and key.group(1) else group
            raise ConfigError(where, str(err).splitlines()[0]) from None
        _check_finite(group, values)
        for key, bound in BOUNDS.get(target, {}).items():
            bound.check(f"{group}.{key}", values.get(key))
        if "ent_coef" in values and target in BOUNDS:
            _check_ent_coef(f"{group}.ent_coef", values["ent_coef"])
