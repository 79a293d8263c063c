"""The schemas of the config groups: each key declared once, with its type and documentation.

Every group's YAML file extends its schema (``defaults: - /schema/<group>/<name>@_here_``), so
Hydra types the group's node as it composes it: a key that is not in the schema, or a value
of the wrong type given on the command line, is refused before any work. :func:`validate`
checks what composing cannot: values read through interpolations (``${case.gamma}``, typed
only when read), keys added with ``+``, finiteness, and the ranges of the scalar keys (upper
bounds from :mod:`rmsprl.limits`), each a field's ``bound``; it imports no env, learner or
torch, so that the app refuses such a value within seconds (:func:`check`). The ranges that
need an object (a context inside the env's space, a map F for the env's reward machine, two
keys at once) are checked by the objects' constructors, which also check the scalar ranges
again for callers from Python. A user's own group option without a schema is left to its
constructor's checks.

Each field's one-line documentation is the string below it (as cleanrl's ``Args``);
:func:`field_docs` reads it back.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl import CONF_DIR, choices, extras, limits, targets
from rmsprl.config_errors import config_section, first_line, unknown_key
from rmsprl.errors import ConfigError, full_key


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


def bounded(bound: Bound, default: Any = MISSING) -> Any:
    """A field whose values :func:`validate` checks against ``bound``."""
    return field(default=default, metadata={"bound": bound})


def nested(schema: type) -> Any:
    """A field holding a node of ``schema`` that is usually an interpolation (``${case.target}``):
    typed ``Any`` for Hydra, which assigns the resolved node when it instantiates, and checked
    against ``schema`` by :func:`validate`."""
    return field(default=MISSING, metadata={"schema": schema})


_POSITIVE = Bound(0, math.inf, low_open=True)
_NON_NEGATIVE = Bound(0, math.inf)
_ITERATION_COUNT = Bound(0, limits.MAX_ITERATIONS, integer=True)
_DISCOUNT = Bound(0, 1, low_open=True)


# -------------------------------------------------------------------------------- distributions


@dataclass
class GaussianConfig:
    _target_: str = MISSING
    mean: list[float] = MISSING
    """the mean, one value per context coordinate"""
    covariance: list[list[float]] = MISSING
    """the covariance matrix, positive definite"""


# ------------------------------------------------------------------------------------- teachers


@dataclass
class OptimizerConfig:
    method: str = "trust-constr"
    """scipy.optimize.minimize's method for the constrained update"""
    options: dict[str, Any] = field(default_factory=dict)
    """the method's options (gtol, xtol, maxiter, ...)"""


@dataclass
class SelfPacedTeacherConfig:
    """``teacher=spdl|intermediate_sprl|rm_sprl|rm_sprl_published``, SPEC §2."""

    _target_: str = "rmsprl.teachers.SelfPacedTeacher"
    _partial_: bool = True
    initial: Any = nested(GaussianConfig)
    """ρ_0, the distribution the curriculum starts from"""
    target: Any = nested(GaussianConfig)
    """μ, the distribution the curriculum moves to"""
    estimator: choices.Estimator = MISSING
    """episode (Ĵ: SPDL, Intermediate SPRL), rm (Ĵ_RM) or rm_published (Ĵ_RM, gradient cut)"""
    epsilon: float = bounded(_POSITIVE)
    """ε, the trust region's bound on the KL of one update"""
    zeta: float = bounded(_NON_NEGATIVE)
    """ζ, α's share of the expected return"""
    k_alpha: int = bounded(_ITERATION_COUNT)
    """K_α, the updates with α = 0 before α follows the return"""
    k_offset: int = bounded(_ITERATION_COUNT)
    """K_OFFSET, the iterations before the first update"""
    sigma_lb: list[float] = MISSING
    """σ_LB, the lower bound on each coordinate's std while the KL to μ exceeds kl_lb"""
    kl_lb: float = bounded(_NON_NEGATIVE)
    """D_KL-LB, the KL to μ below which σ_LB no longer holds"""
    gamma: float = bounded(_DISCOUNT)
    """the discount of the returns the teacher estimates"""
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    """the constrained update's optimiser"""
    alpha_performance: choices.AlphaPerformance = choices.AlphaPerformance.clip
    """how α reads the return: clip (max(0, ·)) or abs (|·|)"""
    alpha_discount: bool = True
    """α's numerator is γ · mean return (true) or the mean return (false)"""
    alpha_max: float | None = bounded(Bound(0, math.inf, low_open=True, nullable=True), None)
    """an upper bound on α, or null"""
    alpha_offset: choices.AlphaOffset = choices.AlphaOffset.after_k_alpha
    """after_k_alpha or at_k_alpha: the update from which α > 0"""
    trust_region_kl: choices.TrustRegionKL = choices.TrustRegionKL.new_old
    """new_old: KL(ρ_new ‖ ρ_old) <= ε; old_new: KL(ρ_old ‖ ρ_new)"""
    warmup_episodes: choices.WarmupEpisodes = choices.WarmupEpisodes.drop
    """drop or keep the episodes of the iterations before K_OFFSET"""
    importance_weights: choices.WeightDensity = choices.WeightDensity.truncated
    """truncated (the densities of the Gaussians truncated to the context bounds) or gaussian"""


@dataclass
class DefaultTeacherConfig:
    """``teacher=default|default_star``: the target distribution throughout."""

    _target_: str = "rmsprl.teachers.DefaultTeacher"
    _partial_: bool = True
    target: Any = nested(GaussianConfig)
    """μ, the distribution every context is drawn from"""


@dataclass
class GoalGANTeacherConfig:
    """``teacher=goal_gan`` (Florensa et al.), supplement Table 3."""

    _target_: str = "rmsprl.teachers.GoalGANTeacher"
    _partial_: bool = True
    initial: Any = nested(GaussianConfig)
    """the distribution of the pretraining goals that are not uniform"""
    noise: float = MISSING
    """δ_NOISE, the noise std added to generated goals, as a share of each bound's range"""
    n_rollout: int = MISSING
    """n_ROLLOUT, the training episodes between GAN refits"""
    p_success: float = MISSING
    """p_SUCCESS, the share of contexts replayed from mastered goals"""
    goal_rollouts: int = MISSING
    """rollouts per proposed goal to estimate its success rate"""
    intermediate_band: list[float] = MISSING
    """the success rates labelled intermediate, [low, high]"""
    generator_layers: list[int] = MISSING
    """the generator's hidden layers (ReLU; tanh output)"""
    discriminator_layers: list[int] = MISSING
    """the discriminator's hidden layers (LeakyReLU(0.1); linear output)"""
    latent_size: int | None = None
    """the generator's noise dimension; null: the context dimension"""
    learning_rate: float = MISSING
    """RMSprop's learning rate, both networks"""
    batch_size: int = MISSING
    """the GAN's batch size"""
    pretrain_samples: int = MISSING
    """goals of the pretraining"""
    pretrain_uniform_share: float = MISSING
    """the share of the pretraining goals drawn uniformly over the context space"""
    pretrain_iterations: int = MISSING
    """GAN iterations of the pretraining"""
    train_iterations: int = MISSING
    """GAN iterations of each refit"""
    generator_target: float = MISSING
    """c of the least-squares GAN"""
    buffer_min_distance: float = MISSING
    """a mastered goal joins the replay buffer only if farther than this share of the context
    space's diagonal from every goal there"""


@dataclass
class ALPGMMTeacherConfig:
    """``teacher=alp_gmm`` (Portelas et al.), supplement Table 3."""

    _target_: str = "rmsprl.teachers.ALPGMMTeacher"
    _partial_: bool = True
    p_rand: float = MISSING
    """p_RAND, the share of contexts drawn uniformly"""
    n_rollout: int = MISSING
    """n_ROLLOUT, the episodes between GMM fits"""
    buffer_size: int = MISSING
    """s_BUFFER, the episodes kept for the nearest-neighbour learning progress"""
    components_min: int = MISSING
    """the fewest GMM components tried"""
    components_max: int = MISSING
    """the most GMM components tried"""
    criterion: str = MISSING
    """aic or bic: how the number of components is chosen"""
    em_inits: int = MISSING
    """EM initialisations per fit"""


# ----------------------------------------------------------------------------------------- envs


@dataclass
class EnvConfig:
    """``env=<case>``: an env of :mod:`rmsprl.envs`, made by ``gymnasium.make``."""

    _target_: str = "gymnasium.make"
    _partial_: bool = True
    id: str = MISSING
    """the Gymnasium id"""
    product: bool = False
    """append the one-hot RM state to the observation (the product MDP; teachers that need it
    set it)"""
    max_episode_steps: int | None = bounded(
        Bound(1, limits.MAX_EPISODE_STEPS, integer=True, nullable=True), None
    )
    """the episode cap; null: the registered one (two-door 4800, Swimmer 10000, HalfCheetah
    2000 steps, SPEC §3)"""


@dataclass
class BoxCellsConfig:
    x: list[int] = MISSING
    """the box's first and last column, both inclusive"""
    y: list[int] = MISSING
    """its first and last row, both inclusive"""


@dataclass
class TwoDoorEnvConfig(EnvConfig):
    """``env=two_door``: the generic keys and the two-door env's own."""

    action_map: str = MISSING
    """equal_bins (four equal bins of [-1, 1]) or rounded (the published env's
    round-half-even(3 · (a + 1) / 2))"""
    box: BoxCellsConfig = MISSING
    """the box's cells"""


# -------------------------------------------------------------------------------------- learners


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


_ACTIVATION = re.compile(r"torch\.nn\.[A-Z][A-Za-z0-9_]*")


def _check_policy_kwargs(where: str, value: Any) -> None:
    """The networks: ``net_arch`` a list of widths >= 1 (or ``{pi: …, qf: …}``), and
    ``activation_fn`` a ``torch.nn`` class by its path (whether it exists is known once torch
    is imported, when the learner is built)."""
    if not isinstance(value, dict):
        raise ConfigError(where, f"must be a mapping (net_arch, activation_fn), got {value!r}")
    arch = value.get("net_arch")
    if arch is not None:
        lists = arch.items() if isinstance(arch, dict) else [("", arch)]
        for key, widths in lists:
            field_ = f"{where}.net_arch{f'.{key}' if key else ''}"
            ok = (
                isinstance(widths, list)
                and widths
                and all(
                    isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= limits.MAX_WIDTH
                    for w in widths
                )
            )
            if not ok or (isinstance(arch, dict) and set(arch) != {"pi", "qf"}):
                raise ConfigError(
                    field_,
                    f"must be a list of layer widths, integers in [1, {limits.MAX_WIDTH}] (or "
                    f"pi and qf lists), got {widths if key else arch!r}",
                )
    activation = value.get("activation_fn")
    # A class's path (learner=batched_sac), or a node that takes it as `path` (get_class, for
    # SB3) or `name` (rmsprl.learners.sbx_sac.flax_activation, for sbx).
    key = (
        next((k for k in ("path", "name") if k in activation), None)
        if isinstance(activation, dict)
        else ""
    )
    path = activation.get(key) if key else activation
    if (
        activation is not None
        and key is not None
        and not (isinstance(path, str) and _ACTIVATION.fullmatch(path))
    ):
        raise ConfigError(
            f"{where}.activation_fn{f'.{key}' if key else ''}",
            f"must be a torch.nn class by its path (torch.nn.ReLU, torch.nn.Tanh, …), got {path!r}",
        )


def _one_of(*choices: str) -> Callable[[str, Any], None]:
    def check(where: str, value: Any) -> None:
        if value not in choices:
            raise ConfigError(where, f"must be one of {', '.join(choices)}, got {value!r}")

    return check


@dataclass
class SACKeys:
    """The keys every SAC learner shares, SB3's names (``conf/learner_base/sac.yaml``)."""

    _target_: str = MISSING
    _partial_: bool = True
    _convert_: str = "all"
    gamma: float = bounded(_DISCOUNT)
    """the discount"""
    learning_rate: float = bounded(_POSITIVE)
    """Adam's learning rate, every network"""
    buffer_size: int = bounded(Bound(1, limits.MAX_BUFFER_SIZE, integer=True))
    """transitions the replay buffer holds"""
    batch_size: int = bounded(Bound(1, limits.MAX_BATCH_SIZE, integer=True))
    """transitions per gradient step"""
    learning_starts: int = bounded(Bound(0, limits.MAX_ENV_STEPS, integer=True))
    """env steps of uniform random actions before training starts"""
    train_freq: int = bounded(Bound(1, limits.MAX_N_STEP, integer=True))
    """env steps per gradient step"""
    ent_coef: Any = field(default="auto", metadata={"check": _check_ent_coef})
    """auto (tuned, from 1.0), auto_<initial value> or a fixed number"""
    policy_kwargs: dict[str, Any] = field(
        default_factory=dict, metadata={"check": _check_policy_kwargs}
    )
    """net_arch and activation_fn of the networks"""


@dataclass
class SACConfig(SACKeys):
    """``learner=sac``: stable-baselines3's SAC with the case's settings (supplement B.1)."""

    _target_: str = "stable_baselines3.SAC"
    policy: str = "MlpPolicy"
    """SB3's policy class"""
    device: str = "cpu"
    """torch's device"""
    verbose: int = 0
    """SB3's verbosity"""


@dataclass
class SbxSACConfig(SACConfig):
    """``learner=sbx_sac`` (:class:`rmsprl.learners.sbx_sac.SAC`): SB3's keys and
    ``updates_per_call``."""

    _target_: str = "rmsprl.learners.sbx_sac.SAC"
    updates_per_call: int = bounded(Bound(1, limits.MAX_UPDATES_PER_CALL, integer=True), 1)
    """gradient steps per jitted call: trains every updates_per_call × train_freq env steps,
    that many steps at once (SB3's update-to-data ratio)"""


@dataclass
class BatchedSACConfig(SACKeys):
    """``learner=batched_sac`` (:class:`rmsprl.learners.batched_sac.SeedBatchedSAC`): the seeds of a
    multirun trained in lockstep groups, each seed SB3's SAC with these settings."""

    _target_: str = "rmsprl.learners.batched_sac.from_policy_kwargs"
    tau: float = bounded(Bound(0, 1, low_open=True), 0.005)
    """Polyak coefficient of the target critics"""
    gradient_steps: int = bounded(Bound(1, limits.MAX_UPDATES_PER_CALL, integer=True), 1)
    """gradient steps per jitted call: trains every gradient_steps × train_freq env steps,
    that many steps at once (SB3's update-to-data ratio)"""
    seed_axis: str = field(default="map", metadata={"check": _one_of("map", "vmap")})
    """how the seeds share a jitted call: map, one seed after another (large networks); vmap,
    lanes seeds batched into each operation (small networks: faster). Either way a seed
    learns bit-identically alone and in any group"""
    lanes: int = bounded(Bound(2, limits.MAX_LANES, integer=True), 10)
    """with vmap, the seeds batched together: a group is padded to a multiple of lanes
    (padding costs time: a group of 5 in lanes of 10 trains about as slowly as 10)"""


# ------------------------------------------------------------------------- runner and evaluation


@dataclass
class RunnerConfig:
    """The curriculum loop (:class:`rmsprl.loop.runner.CurriculumRunner`)."""

    _target_: str = "rmsprl.loop.runner.CurriculumRunner"
    _partial_: bool = True
    n_step: int = bounded(Bound(1, limits.MAX_N_STEP, integer=True))
    """env steps per curriculum iteration (set by the budget)"""
    iterations: int = bounded(Bound(1, limits.MAX_ITERATIONS, integer=True))
    """curriculum iterations (set by the budget)"""
    eval_every: int = bounded(Bound(1, math.inf, integer=True))
    """evaluate the policy every this many iterations (and after the last)"""
    keep_checkpoints: int = bounded(Bound(1, limits.MAX_KEEP_CHECKPOINTS, integer=True), 2)
    """checkpoints kept in <run>/checkpoints (one per iteration boundary)"""
    progress_bar: bool = True
    """show a progress bar"""


@dataclass
class EvaluationConfig:
    """Evaluation on fixed target contexts (:class:`rmsprl.loop.evaluation.Evaluator`, SPEC §5)."""

    _target_: str = "rmsprl.loop.evaluation.Evaluator"
    _partial_: bool = True
    episodes: int = bounded(Bound(1, limits.MAX_EVAL_EPISODES, integer=True))
    """evaluation episodes, one per fixed context drawn from the target"""
    seed: int = MISSING
    """the seed of those contexts: the same set for every method and seed"""
    deterministic: bool = False
    """act with the policy's mean action"""


# -------------------------------------------------------------------------------------- tracking


@dataclass
class NoTrackingConfig:
    """``tracking=none``: nothing tracked (:class:`rmsprl.app.tracking.NoTracking`)."""

    _target_: str = "rmsprl.app.tracking.NoTracking"


@dataclass
class MLflowTrackingConfig:
    """``tracking=mlflow`` (:class:`rmsprl.app.tracking.MLflowTracker`, docs/tracking.md)."""

    _target_: str = "rmsprl.app.tracking.MLflowTracker"
    tracking_uri: str | None = None
    """the MLflow store; null: MLFLOW_TRACKING_URI, else file:<run root>/mlruns"""
    experiment: str = "rmsprl"
    """the MLflow experiment of every run (the seeds of a setting share the tag setting)"""
    artifacts: bool = True
    """log the final policy.zip and teacher.json as the run's artifacts"""


def _check_wandb_mode(where: str, value: Any) -> None:
    if value is not None:
        _one_of("offline", "online")(where, value)


@dataclass
class WandbTrackingConfig:
    """``tracking=wandb`` (:class:`rmsprl.app.tracking.WandbTracker`, docs/tracking.md)."""

    _target_: str = "rmsprl.app.tracking.WandbTracker"
    project: str = "rmsprl"
    """the W&B project"""
    entity: str | None = None
    """the W&B entity (user or team); null: W&B's default"""
    mode: str | None = field(default=None, metadata={"check": _check_wandb_mode})
    """offline or online; null: WANDB_MODE, else offline (files under <run root>/wandb)"""


# The schemas, by the Hydra group they are stored in (``/schema/<group>/<name>``).
SCHEMAS: dict[str, dict[str, type]] = {
    "teacher": {
        "self_paced": SelfPacedTeacherConfig,
        "default": DefaultTeacherConfig,
        "goal_gan": GoalGANTeacherConfig,
        "alp_gmm": ALPGMMTeacherConfig,
    },
    "env": {"gymnasium": EnvConfig, "two_door": TwoDoorEnvConfig},
    "learner": {"sac": SACConfig, "sbx_sac": SbxSACConfig, "batched_sac": BatchedSACConfig},
    "runner": {"curriculum": RunnerConfig},
    "evaluation": {"target_contexts": EvaluationConfig},
    "tracking": {
        "none": NoTrackingConfig,
        "mlflow": MLflowTrackingConfig,
        "wandb": WandbTrackingConfig,
    },
}
GROUPS = tuple(SCHEMAS)


def register_configs() -> None:
    """Store every schema in Hydra's ConfigStore, for the YAML files' defaults lists."""
    store = ConfigStore.instance()
    for group, schemas in SCHEMAS.items():
        for name, schema in schemas.items():
            store.store(group=f"schema/{group}", name=name, node=schema)


def compose_config(
    overrides: Sequence[str] = (),
    job_name: str | None = None,
    config_name: str = "config",
    return_hydra_config: bool = False,
) -> DictConfig:
    """The app's config (``conf/config.yaml``, or a sweep file's ``config_name``) with
    ``overrides``, composed as ``python -m rmsprl`` composes it, outside the app (reports,
    tools, tests)."""
    from hydra.core.global_hydra import GlobalHydra

    register_configs()
    # Inside a running app (a tuning sweep writing its report) Hydra is initialised already:
    # set it aside while composing, and put it back.
    running = GlobalHydra.instance().hydra
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None, job_name=job_name):
            return compose(
                config_name, overrides=list(overrides), return_hydra_config=return_hydra_config
            )
    finally:
        if running is not None:
            GlobalHydra.instance().hydra = running


def field_docs(schema: type) -> dict[str, str]:
    """Each field's documentation: the string literal below it in the class body (its own or
    an ancestor's)."""
    docs: dict[str, str] = {}
    for cls in reversed(schema.__mro__[:-1]):
        body = ast.parse(inspect.getsource(cls)).body[0].body  # type: ignore[attr-defined]
        for item, after in zip(body, body[1:], strict=False):
            if (
                isinstance(item, ast.AnnAssign)
                and isinstance(item.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[item.target.id] = " ".join(after.value.value.split())
    return docs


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


def check(cfg: DictConfig) -> None:
    """Every check of a run's config that needs no env, learner or torch: each ``_target_`` on
    the allow-list and each value the schema's; raises one :class:`ConfigError`."""
    with config_section(""):
        targets.check_config(cfg)
        validate(cfg)


def validate(cfg: DictConfig) -> None:
    """Check the types, keys and ranges of every group with a schema; raise one ConfigError."""
    learner_target = OmegaConf.select(cfg, "learner._target_")
    if isinstance(learner_target, str):
        extras.check_target("learner._target_", learner_target)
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
        schema = OmegaConf.get_type(node)
        if not dataclasses.is_dataclass(schema):
            continue
        try:
            values = OmegaConf.to_container(node, resolve=True)
            # Keys added with ``+`` are not in the schema: merging into a fresh one finds them.
            OmegaConf.merge(OmegaConf.structured(schema), _floats_in_matrices(values))
            for item in dataclasses.fields(schema):
                if "schema" in item.metadata and isinstance(values.get(item.name), dict):
                    typed = {item.name: OmegaConf.structured(item.metadata["schema"])}
                    OmegaConf.merge(typed, {item.name: _floats_in_matrices(values[item.name])})
        except OmegaConfBaseException as err:
            key = full_key(err)
            where = f"{group}.{key}" if key and not key.startswith(f"{group}.") else key or group
            raise ConfigError(where, unknown_key(err, within=group) or first_line(err)) from None
        _check_finite(group, values)
        for item in dataclasses.fields(schema):
            if "bound" in item.metadata:
                item.metadata["bound"].check(f"{group}.{item.name}", values.get(item.name))
            if "check" in item.metadata and item.name in values:
                item.metadata["check"](f"{group}.{item.name}", values[item.name])
