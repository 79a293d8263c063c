"""The self-paced teacher of SPDL, Intermediate SPRL and RM-guided SPRL (SPEC §2).

Each update solves, with SciPy's trust-constr and exact gradients from torch,

    max_ν  Ĵ(ν) − α_k · KL(ρ(·|ν) ‖ φ)   s.t.  KL(ρ(·|ν) ‖ ρ(·|ν_{k-1})) ≤ ε

where Ĵ is one of the return estimators in :data:`ESTIMATORS`: the episode-level importance-
sampled return (SPDL, Intermediate SPRL) or the reward-machine-decomposed one, which weights
each RM transition's reward only on the context coordinates F(q, q') it depends on (RM-guided
SPRL). Unlike the published implementation, the RM-decomposed weights stay differentiable.

The mean stays inside the context box and the Cholesky diagonal at σ_LB or above by
construction. The options that tell the published code from the supplement's text (α's
numerator and bound, K_α's count, the trust region's direction, the first update's episodes)
are the teacher's arguments; ``conf/protocol/`` sets them.
"""

from __future__ import annotations

import logging
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from scipy.optimize import BFGS, NonlinearConstraint, minimize

from rmsprl.choices import (
    CHOICES,
    AlphaOffset,
    AlphaPerformance,
    Estimator,
    TrustRegionKL,
    WarmupEpisodes,
    WeightDensity,
)
from rmsprl.distributions import (
    GaussianContextDistribution,
    kl_divergence,
    log_box_probability,
    log_prob,
    marginal,
)
from rmsprl.errors import ConfigError, require
from rmsprl.reward_machines import ContextMapping
from rmsprl.teachers.base import Teacher, distribution_metrics
from rmsprl.teachers.episodes import Episode, EpisodeBatch, episode_from_state, episode_state

log = logging.getLogger(__name__)

Tensor = torch.Tensor
ReturnEstimate = Callable[[Tensor, Tensor], Tensor]
_KL_FLOOR = 1e-8
# A covariance this ill-conditioned makes the next update's densities meaningless.
_MAX_CONDITION = 1e10


class ImportanceWeights:
    """log ρ_F(c_F | ν) − log ρ_F(c_F | ν_{k-1}) for the contexts of one iteration, per set F.

    ``box`` (low, high) makes the densities those of the Gaussian truncated to the context
    bounds, which is how contexts are drawn (rejection sampling): each marginal's density is
    divided by the probability of the box under it (:func:`log_box_probability`). Exact when
    the covariance is diagonal; with correlations, the normaliser is the product of the
    per-coordinate ones. ``box=None`` gives the untruncated Gaussian's ratios (as published).
    """

    def __init__(
        self,
        contexts: np.ndarray,
        old: GaussianContextDistribution,
        box: tuple[np.ndarray, np.ndarray] | None,
    ) -> None:
        self._contexts = torch.as_tensor(contexts, dtype=torch.float64)
        self._old = old.tensors()
        self._box = None if box is None else tuple(torch.as_tensor(b) for b in box)
        self._old_log_density: dict[tuple[int, ...], Tensor] = {}

    def _log_density(self, mean: Tensor, chol: Tensor, subset: tuple[int, ...]) -> Tensor:
        idx = list(subset)
        marginal_mean, marginal_chol = marginal(mean, chol, subset)
        log_density = log_prob(self._contexts[:, idx], marginal_mean, marginal_chol)
        if self._box is not None:
            low, high = (b[idx] for b in self._box)
            log_density = log_density - log_box_probability(marginal_mean, marginal_chol, low, high)
        return log_density

    def log_ratio(self, mean: Tensor, chol: Tensor, subset: tuple[int, ...]) -> Tensor:
        """Per context: log of the weight on the coordinates ``subset`` (non-empty)."""
        if subset not in self._old_log_density:
            self._old_log_density[subset] = self._log_density(*self._old, subset).detach()
        return self._log_density(mean, chol, subset) - self._old_log_density[subset]


def episode_return_estimate(
    batch: EpisodeBatch,
    old: GaussianContextDistribution,
    mapping: ContextMapping,
    box: tuple[np.ndarray, np.ndarray] | None = None,
) -> ReturnEstimate:
    """Ĵ(ν) = (1/N) Σ_i ρ(c_i|ν)/ρ(c_i|ν_{k-1}) · R_i, as a function of (mean, Cholesky)."""
    weights = ImportanceWeights(batch.contexts, old, box)
    returns = torch.as_tensor(batch.returns)
    every = tuple(range(batch.contexts.shape[1]))

    def estimate(mean: Tensor, chol: Tensor) -> Tensor:
        return torch.mean(torch.exp(weights.log_ratio(mean, chol, every)) * returns)

    return estimate


def rm_return_estimate(
    batch: EpisodeBatch,
    old: GaussianContextDistribution,
    mapping: ContextMapping,
    box: tuple[np.ndarray, np.ndarray] | None = None,
) -> ReturnEstimate:
    """Ĵ_RM(ν): each RM transition's discounted reward weighted on its marginal ρ_F only.

    Transitions that share the same set F are summed first, so the estimate costs one
    marginal density per distinct F, vectorised over episodes.
    """
    subsets = sorted(
        {mapping[t] for t in mapping.machine.rm_transitions}, key=lambda s: (len(s), s)
    )
    membership = np.array(
        [[mapping[t] == subset for subset in subsets] for t in mapping.machine.rm_transitions],
        dtype=np.float64,
    )
    returns_by_subset = batch.transition_returns @ membership  # (N, n_subsets)
    weights = ImportanceWeights(batch.contexts, old, box)
    constant = torch.tensor(0.0, dtype=torch.float64)
    terms = []
    for j, subset in enumerate(subsets):
        returns = torch.as_tensor(returns_by_subset[:, j])
        if not subset:
            constant = constant + returns.mean()
            continue
        terms.append((tuple(subset), returns))

    def estimate(mean: Tensor, chol: Tensor) -> Tensor:
        total = constant
        for subset, returns in terms:
            total = total + torch.mean(torch.exp(weights.log_ratio(mean, chol, subset)) * returns)
        return total

    return estimate


def rm_published_return_estimate(
    batch: EpisodeBatch,
    old: GaussianContextDistribution,
    mapping: ContextMapping,
    box: tuple[np.ndarray, np.ndarray] | None = None,
) -> ReturnEstimate:
    """Ĵ_RM as the published implementation optimised it: its value, but no gradient.

    The published code turned the importance weights into NumPy constants, so the return term
    contributed nothing to the gradient and the curriculum only followed −α·KL(ρ ‖ φ). Kept
    to reproduce that behaviour (``teacher=rm_sprl_published``), not as a method to use.
    """
    estimate = rm_return_estimate(batch, old, mapping, box)

    def constant_in_the_optimisation(mean: Tensor, chol: Tensor) -> Tensor:
        return estimate(mean.detach(), chol.detach())

    return constant_in_the_optimisation


ESTIMATORS: dict[Estimator, Callable[..., ReturnEstimate]] = {
    Estimator.episode: episode_return_estimate,
    Estimator.rm: rm_return_estimate,
    Estimator.rm_published: rm_published_return_estimate,
}
# How the iteration's mean discounted return enters α_k.
ALPHA_PERFORMANCE: dict[AlphaPerformance, Callable[[float], float]] = {
    AlphaPerformance.clip: lambda mean: max(0.0, mean),
    AlphaPerformance.abs: abs,
}
# The last update (1-based) with α = 0 is K_α, or K_α − 1 (the published `iteration < offset`).
ALPHA_OFFSETS: dict[AlphaOffset, int] = {AlphaOffset.after_k_alpha: 0, AlphaOffset.at_k_alpha: -1}
# The trust region's KL between a candidate (m, L) and the update's start (m0, L0).
TRUST_REGION: dict[TrustRegionKL, Callable[[Tensor, Tensor, Tensor, Tensor], Tensor]] = {
    TrustRegionKL.new_old: lambda m, c, m0, c0: kl_divergence(m, c, m0, c0),
    TrustRegionKL.old_new: lambda m, c, m0, c0: kl_divergence(m0, c0, m, c),
}


def _choice(field: str, value: Any) -> Any:
    """``value`` as a member of the type of choice ``field`` (:data:`rmsprl.choices.CHOICES`);
    a one-line :class:`ConfigError` naming the allowed values otherwise (Hydra refuses one as it
    composes; this is for callers from Python)."""
    kind = CHOICES[field]
    try:
        return kind(value)
    except ValueError:
        raise ConfigError(field, f"got {value!r}; allowed: {', '.join(sorted(kind))}") from None


def pack(distribution: GaussianContextDistribution) -> np.ndarray:
    """Optimisation vector: mean, log of the Cholesky diagonal, strictly-lower entries."""
    dim = distribution.dim
    rows, cols = np.tril_indices(dim, -1)
    return np.concatenate(
        [
            distribution.mean,
            np.log(np.diag(distribution.cholesky)),
            distribution.cholesky[rows, cols],
        ]
    )


def unpack(x: Tensor, dim: int) -> tuple[Tensor, Tensor]:
    """Inverse of :func:`pack`, differentiable: (mean, Cholesky factor)."""
    mean = x[:dim]
    rows, cols = np.tril_indices(dim, -1)
    chol = torch.diag(torch.exp(x[dim : 2 * dim]))
    if len(rows):
        chol = chol.index_put((torch.as_tensor(rows), torch.as_tensor(cols)), x[2 * dim :])
    return mean, chol


def optimisation_scale(distribution: GaussianContextDistribution) -> np.ndarray:
    """Per packed parameter, the unit the optimiser moves it in (see :func:`pack`).

    The mean in the distribution's standard deviations, the log-diagonal as it is, each
    strictly-lower entry of the Cholesky factor in the standard deviation of its row.
    """
    dim = distribution.dim
    rows, _ = np.tril_indices(dim, -1)
    std = distribution.std
    return np.concatenate([std, np.ones(dim), std[rows]])


def improving_step(
    loss: _Differentiable,
    trust: _Differentiable,
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    scale: np.ndarray,
    epsilon: float,
    tolerance: float,
) -> np.ndarray | None:
    """A feasible point that lowers ``loss`` by more than ``tolerance``, if steepest descent
    finds one: along the gradient (in the optimiser's units, without the parts that leave the
    bounds), from the trust region's edge back towards ``x0``. None when it finds none.
    """
    grad = loss.grad(x0) * scale
    blocked = ((x0 <= lower) & (grad > 0)) | ((x0 >= upper) & (grad < 0))
    direction = -np.where(blocked, 0.0, grad) * scale
    if not np.any(direction):
        return None
    length = 1.0
    while trust.value(x0 + length * direction) <= epsilon and length < 1e12:
        length *= 2.0
    for _ in range(60):
        point = np.clip(x0 + length * direction, lower, upper)
        if trust.value(point) <= epsilon and loss.value(point) < loss.value(x0) - tolerance:
            return point
        length *= 0.5
    return None


def to_distribution(x: np.ndarray, dim: int) -> GaussianContextDistribution:
    mean, chol = unpack(torch.as_tensor(x, dtype=torch.float64), dim)
    return GaussianContextDistribution(mean.numpy().copy(), chol.numpy().copy())


class _Differentiable:
    """A scalar or vector function of the packed parameters with its exact gradient, cached
    per point because trust-constr asks for values and Jacobians in separate calls."""

    def __init__(self, fn: Callable[[Tensor, Tensor], Tensor], dim: int) -> None:
        self._fn = fn
        self._dim = dim
        self._key: bytes | None = None
        self._value: np.ndarray | float = 0.0
        self._grad: np.ndarray = np.zeros(0)

    def _evaluate(self, x: np.ndarray) -> None:
        key = x.tobytes()
        if key == self._key:
            return
        xt = torch.tensor(x, dtype=torch.float64, requires_grad=True)
        out = self._fn(*unpack(xt, self._dim))
        if out.ndim == 0:
            (grad,) = torch.autograd.grad(out, xt)
            self._value, self._grad = float(out.detach()), grad.numpy()
        else:
            rows = [torch.autograd.grad(o, xt, retain_graph=True)[0] for o in out]
            self._value, self._grad = out.detach().numpy(), torch.stack(rows).numpy()
        self._key = key

    def value(self, x: np.ndarray) -> np.ndarray | float:
        self._evaluate(x)
        return self._value

    def grad(self, x: np.ndarray) -> np.ndarray:
        self._evaluate(x)
        return self._grad

    def value_and_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        self._evaluate(x)
        return self._value, self._grad


class SelfPacedTeacher(Teacher):
    """Moves a Gaussian context distribution from an easy start towards the target φ.

    Args:
        initial: ρ(c|ν_0).
        target: φ (sampling truncates it to the context bounds; the KL ignores the truncation).
        estimator: an :class:`~rmsprl.choices.Estimator` — ``episode`` (Ĵ), ``rm`` (Ĵ_RM) or
            ``rm_published`` (Ĵ_RM without its gradient, as published).
        epsilon: trust region, KL(ρ_new ‖ ρ_old) ≤ ε (or KL(ρ_old ‖ ρ_new), ``trust_region_kl``).
        zeta: ζ, the KL-penalty proportion in α_k.
        k_alpha: α_k = 0 for the first K_α updates (K_α − 1 with ``alpha_offset=at_k_alpha``).
        k_offset: the first K_OFFSET iterations make no update (the value function warms up).
        sigma_lb: σ_LB, a floor on each diagonal entry of the Cholesky factor (so on each
            coordinate's std), enforced while KL(ρ ‖ φ) > ``kl_lb``.
        kl_lb: D_KL-LB.
        gamma: the learner's discount, for α_k's numerator γ · mean_i R_i.
        optimizer: ``scipy.optimize.minimize`` method and options.
        alpha_performance: an :class:`~rmsprl.choices.AlphaPerformance`, how the mean return
            enters α_k.
        alpha_discount: whether α_k's numerator is γ · mean_i R_i (the supplement) or mean_i R_i.
        alpha_max: an upper bound on α_k (the published 1e5), or None.
        alpha_offset: an :class:`~rmsprl.choices.AlphaOffset`.
        trust_region_kl: a :class:`~rmsprl.choices.TrustRegionKL`.
        warmup_episodes: a :class:`~rmsprl.choices.WarmupEpisodes`.
        importance_weights: a :class:`~rmsprl.choices.WeightDensity`.
        (Each choice also as its value, a string.)

    The mean is kept inside the context bounds and the Cholesky diagonal at or above σ_LB by
    bounds on the optimisation variables, so both hold by construction; every update reports
    its step, ``update_kl`` = KL(ρ_new ‖ ρ_old).
    """

    extra_metrics = ("update_kl",)

    def __init__(
        self,
        initial: GaussianContextDistribution,
        target: GaussianContextDistribution,
        *,
        estimator: Estimator | str,
        epsilon: float,
        zeta: float,
        k_alpha: int,
        k_offset: int,
        sigma_lb: Sequence[float],
        kl_lb: float,
        gamma: float,
        optimizer: dict[str, Any],
        alpha_performance: AlphaPerformance | str = AlphaPerformance.clip,
        alpha_discount: bool = True,
        alpha_max: float | None = None,
        alpha_offset: AlphaOffset | str = AlphaOffset.after_k_alpha,
        trust_region_kl: TrustRegionKL | str = TrustRegionKL.new_old,
        warmup_episodes: WarmupEpisodes | str = WarmupEpisodes.drop,
        importance_weights: WeightDensity | str = WeightDensity.truncated,
        **runtime: Any,
    ) -> None:
        super().__init__(**runtime)
        self._check_in_bounds("initial", initial)
        self._check_in_bounds("target", target)
        estimator = _choice("estimator", estimator)
        alpha_performance = _choice("alpha_performance", alpha_performance)
        alpha_offset = _choice("alpha_offset", alpha_offset)
        trust_region_kl = _choice("trust_region_kl", trust_region_kl)
        warmup_episodes = _choice("warmup_episodes", warmup_episodes)
        importance_weights = _choice("importance_weights", importance_weights)
        require(epsilon > 0, "epsilon", f"must be > 0, got {epsilon}")
        require(zeta >= 0, "zeta", f"must be >= 0, got {zeta}")
        require(_is_count(k_alpha), "k_alpha", f"must be an integer >= 0, got {k_alpha}")
        require(_is_count(k_offset), "k_offset", f"must be an integer >= 0, got {k_offset}")
        require(kl_lb >= 0, "kl_lb", f"must be >= 0, got {kl_lb}")
        require(0 < gamma <= 1, "gamma", f"must be in (0, 1], got {gamma}")
        require(
            alpha_max is None or alpha_max > 0,
            "alpha_max",
            f"must be > 0 or null, got {alpha_max}",
        )
        sigma_lb = np.asarray(sigma_lb, dtype=np.float64)
        require(
            sigma_lb.shape == (self.context_dim,) and bool(np.all(sigma_lb >= 0)),
            "sigma_lb",
            f"must be {self.context_dim} values >= 0 (one per context coordinate), "
            f"got {sigma_lb.tolist()}",
        )
        self.distribution = initial
        self.target = target
        self.estimator = estimator
        self.epsilon = float(epsilon)
        self.zeta = float(zeta)
        self.k_alpha = int(k_alpha)
        self.k_offset = int(k_offset)
        self.sigma_lb = sigma_lb
        self.kl_lb = float(kl_lb)
        self.gamma = float(gamma)
        self.method = optimizer.get("method", "trust-constr")
        self.optimizer_options = dict(optimizer.get("options", {}))
        self.alpha_performance = alpha_performance
        self.alpha_discount = bool(alpha_discount)
        self.alpha_max = None if alpha_max is None else float(alpha_max)
        self.alpha_offset = alpha_offset
        self.trust_region_kl = trust_region_kl
        self._trust_kl = TRUST_REGION[trust_region_kl]  # chosen once: _optimise does not branch
        self.warmup_episodes = warmup_episodes
        self.importance_weights = importance_weights
        self.iteration = 0
        self.n_updates = 0
        self.failed_updates = 0
        self.skipped_updates = 0
        self.held: list[Episode] = []  # warmup_episodes=keep: the episodes before the first update

    def sample(self) -> np.ndarray:
        return self.distribution.sample(self.rng, 1, self.low, self.high)[0]

    def metrics(self) -> dict[str, float]:
        return distribution_metrics(self.distribution, self.target)

    def alpha(self, batch: EpisodeBatch) -> float:
        """α_k: 0 for the first K_α updates, then ζ · max(0, γ · mean_i R_i) / KL(ρ ‖ φ).

        ``alpha_offset``, ``alpha_performance``, ``alpha_discount`` and ``alpha_max`` choose
        the published variants (α from the K_α-th update, |·|, no γ, α ≤ 1e5).
        """
        if self.n_updates <= self.k_alpha + ALPHA_OFFSETS[self.alpha_offset]:
            return 0.0
        kl = self.distribution.kl(self.target)
        mean_return = float(np.mean(batch.returns))
        if self.alpha_discount:
            mean_return *= self.gamma
        performance = ALPHA_PERFORMANCE[self.alpha_performance](mean_return)
        # At the target the KL is 0 up to rounding; the floor keeps α finite there.
        alpha = self.zeta * performance / max(kl, _KL_FLOOR)
        return alpha if self.alpha_max is None else min(alpha, self.alpha_max)

    def _first_update(self) -> int:
        """The iteration of the first update (1-based)."""
        return (
            max(self.k_offset, 1)
            if self.warmup_episodes == WarmupEpisodes.keep
            else self.k_offset + 1
        )

    def update(self, episodes: Sequence[Episode]) -> dict[str, float]:
        self.iteration += 1
        if self.iteration < self._first_update():
            if self.warmup_episodes == WarmupEpisodes.keep:
                self.held.extend(episodes)
            return {}
        if self.held:
            episodes, self.held = [*self.held, *episodes], []
        batch = EpisodeBatch.from_episodes(
            episodes, self.context_dim, len(self.mapping.machine.rm_transitions)
        )
        reason = None
        if len(batch) == 0:
            reason = "no episode finished in this iteration"
        elif not (
            np.all(np.isfinite(batch.returns)) and np.all(np.isfinite(batch.transition_returns))
        ):
            reason = "non-finite returns"
        if reason is not None:
            self.skipped_updates += 1
            log.warning("teacher update skipped at iteration %d: %s", self.iteration, reason)
            return self._report(update_ok=0.0, alpha=float("nan"), step=float("nan"))
        self.n_updates += 1
        alpha = self.alpha(batch)
        old = self.distribution
        new, reason = self._optimise(batch, alpha)
        if new is None:
            self.failed_updates += 1
            log.warning(
                "teacher update %d failed, keeping the old distribution: %s", self.n_updates, reason
            )
            return self._report(update_ok=0.0, alpha=alpha, step=0.0)
        self.distribution = new
        return self._report(update_ok=1.0, alpha=alpha, step=new.kl(old))

    def _report(self, update_ok: float, alpha: float, step: float) -> dict[str, float]:
        return {
            "update_ok": update_ok,
            "alpha": alpha,
            "update_kl": step,
            "failed_updates": float(self.failed_updates),
            "skipped_updates": float(self.skipped_updates),
        }

    def objective(
        self, batch: EpisodeBatch, alpha: float, old: GaussianContextDistribution | None = None
    ) -> Callable[[Tensor, Tensor], Tensor]:
        """The maximised objective Ĵ(ν) − α · KL(ρ(·|ν) ‖ φ), as a function of (mean, Cholesky).

        ``old`` is the distribution the batch's contexts were drawn from (the current one).
        """
        old = self.distribution if old is None else old
        truncated = self.importance_weights == WeightDensity.truncated
        box = (self.low, self.high) if truncated else None
        estimate = ESTIMATORS[self.estimator](batch, old, self.mapping, box)
        target = self.target.tensors()

        def objective(mean: Tensor, chol: Tensor) -> Tensor:
            return estimate(mean, chol) - alpha * kl_divergence(mean, chol, *target)

        return objective

    def bounds(self, floor_active: bool) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on the packed parameters: the mean in the context box, log L_ii ≥ log σ_LB.

        The floor is on the Cholesky diagonal, as the published teachers keep it; a
        coordinate's std, the norm of its row of L, is then at least σ_LB too.
        """
        dim = self.context_dim
        lower = np.full(dim * (dim + 3) // 2, -np.inf)
        upper = np.full_like(lower, np.inf)
        lower[:dim], upper[:dim] = self.low, self.high
        if floor_active:
            with np.errstate(divide="ignore"):
                lower[dim : 2 * dim] = np.log(self.sigma_lb)
        return lower, upper

    def _optimise(
        self, batch: EpisodeBatch, alpha: float
    ) -> tuple[GaussianContextDistribution | None, str]:
        """Solve one update; ``(None, reason)`` when it fails, stalls or does not improve.

        trust-constr maximises the objective under the trust region; its result is then
        clipped into :meth:`bounds` and, if outside the trust region, moved back along the
        segment from the start, which satisfies both: the accepted point is feasible by
        construction. (Bounds inside trust-constr are barrier terms: starting on the floor, or
        with the mean on the box's edge, its iterates are pushed off them or stall at the
        start.) An update that takes no step although the optimiser found a better point
        within the bounds has stalled, and is reported as failed.
        """
        dim = self.context_dim
        lower, upper = self.bounds(floor_active=self.distribution.kl(self.target) > self.kl_lb)
        x0 = np.clip(pack(self.distribution), lower, upper)
        start = to_distribution(x0, dim)
        objective = self.objective(batch, alpha)
        loss = _Differentiable(lambda m, c: -objective(m, c), dim)
        start_mean, start_chol = start.tensors()
        trust = _Differentiable(lambda m, c: self._trust_kl(m, c, start_mean, start_chol), dim)
        # The optimiser works in units of the start's spread (y = (x - x0) / scale): a mean
        # moves in standard deviations, an off-diagonal entry relative to its row. Near σ_LB a
        # mean step of 1e-3 is already at the trust region's edge, and trust-constr's
        # quasi-Newton steps, which start from unit curvature, shrink to nothing in raw units.
        scale = optimisation_scale(start)

        def unscaled(y: np.ndarray) -> np.ndarray:
            return x0 + scale * y

        def loss_y(y: np.ndarray) -> tuple[float, np.ndarray]:
            value, grad = loss.value_and_grad(unscaled(y))
            return value, grad * scale

        constraint = NonlinearConstraint(
            lambda y: trust.value(unscaled(y)),
            -np.inf,
            self.epsilon,
            jac=lambda y: trust.grad(unscaled(y)) * scale,
            hess=BFGS(),
        )
        try:
            with warnings.catch_warnings():
                # trust-constr's BFGS warns when a step leaves the gradient unchanged (a flat Ĵ).
                warnings.filterwarnings("ignore", "delta_grad == 0.0", UserWarning)
                result = minimize(
                    loss_y,
                    np.zeros_like(x0),
                    jac=True,
                    method=self.method,
                    constraints=[constraint],
                    options=self.optimizer_options,
                )
            found = unscaled(np.asarray(result.x, dtype=np.float64))
        except (ValueError, np.linalg.LinAlgError, RuntimeError) as err:
            return None, f"optimiser raised {type(err).__name__}: {err}"
        if not np.all(np.isfinite(found)):
            return None, f"optimiser returned non-finite parameters ({result.message})"
        x = np.clip(found, lower, upper)
        if trust.value(x) > self.epsilon:
            # trust-constr may end marginally outside the trust region: step back along the
            # segment to the start (KL 0) until the KL is within ε. The bounds are a box that
            # holds both ends, so they hold on the whole segment.
            lo, hi = 0.0, 1.0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                inside = trust.value(x0 + mid * (x - x0)) <= self.epsilon
                lo, hi = (mid, hi) if inside else (lo, mid)
            x = x0 + lo * (x - x0)
        # Rounding in α · KL grows with α, so the tolerance does too.
        tolerance = 1e-9 * (1.0 + abs(loss.value(x0)) + alpha)
        if loss.value(x) > loss.value(x0) + tolerance:
            return None, (
                f"objective got worse ({-loss.value(x0):.6g} -> {-loss.value(x):.6g}; "
                f"{result.message})"
            )
        if loss.value(x) >= loss.value(x0) - tolerance:
            probe = improving_step(loss, trust, x0, lower, upper, scale, self.epsilon, tolerance)
            if probe is not None:
                return None, (
                    f"stalled: the update improves the objective by less than {tolerance:.3g}, "
                    f"but a step along its gradient gains {loss.value(x0) - loss.value(probe):.3g}"
                    f" ({result.message})"
                )
        try:
            new = to_distribution(x, dim)
        except ConfigError as err:
            return None, f"invalid distribution from optimiser: {err}"
        condition = np.linalg.cond(new.covariance)
        if not np.isfinite(condition) or condition > _MAX_CONDITION:
            return None, f"near-singular covariance (condition number {condition:.3g})"
        return new, str(result.message)

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "distribution": self.distribution.state_dict(),
            "iteration": self.iteration,
            "n_updates": self.n_updates,
            "failed_updates": self.failed_updates,
            "skipped_updates": self.skipped_updates,
            "held": [episode_state(e) for e in self.held],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.distribution = GaussianContextDistribution.from_state_dict(state["distribution"])
        self.iteration = int(state["iteration"])
        self.n_updates = int(state["n_updates"])
        self.failed_updates = int(state["failed_updates"])
        self.skipped_updates = int(state["skipped_updates"])
        self.held = [episode_from_state(e) for e in state.get("held", [])]


def _is_count(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= 0
