"""Gaussian context distributions: closed-form KL, marginals, sampling kept inside the bounds.

The maths is written once, on torch tensors (float64), so that the self-paced teacher can
differentiate it exactly; :class:`GaussianContextDistribution` is the NumPy-facing value type
the rest of the framework passes around.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from rmsprl.errors import ConfigError

_LOG_2PI = math.log(2.0 * math.pi)


def _as_tensor(x: np.ndarray | torch.Tensor) -> torch.Tensor:
    return x if isinstance(x, torch.Tensor) else torch.as_tensor(x, dtype=torch.float64)


def log_prob(x: torch.Tensor, mean: torch.Tensor, chol: torch.Tensor) -> torch.Tensor:
    """Log-density of ``N(mean, chol cholᵀ)`` at the rows of ``x`` (shape ``(N, D)``)."""
    z = torch.linalg.solve_triangular(chol, (x - mean).T, upper=False)
    dim = mean.shape[-1]
    half_log_det = torch.log(torch.diagonal(chol)).sum()
    return -0.5 * (z * z).sum(0) - half_log_det - 0.5 * dim * _LOG_2PI


def kl_divergence(
    mean0: torch.Tensor, chol0: torch.Tensor, mean1: torch.Tensor, chol1: torch.Tensor
) -> torch.Tensor:
    """Closed-form ``KL(N0 ‖ N1)`` of two Gaussians given by means and Cholesky factors."""
    dim = mean0.shape[-1]
    m = torch.linalg.solve_triangular(chol1, chol0, upper=False)
    d = torch.linalg.solve_triangular(chol1, (mean1 - mean0).unsqueeze(-1), upper=False)
    log_det_ratio = 2.0 * (
        torch.log(torch.diagonal(chol1)).sum() - torch.log(torch.diagonal(chol0)).sum()
    )
    return 0.5 * ((m * m).sum() + (d * d).sum() - dim + log_det_ratio)


def marginal(
    mean: torch.Tensor, chol: torch.Tensor, coords: Sequence[int]
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and Cholesky factor of the marginal over ``coords`` (``μ[F]``, ``chol(Σ[F, F])``)."""
    idx = torch.as_tensor(list(coords), dtype=torch.long)
    rows = chol[idx]
    return mean[idx], torch.linalg.cholesky(rows @ rows.T)


def log_box_probability(
    mean: torch.Tensor, chol: torch.Tensor, low: torch.Tensor, high: torch.Tensor
) -> torch.Tensor:
    """Σ_j log P(low_j ≤ c_j ≤ high_j) under each coordinate's marginal ``N(μ_j, Σ_jj)``.

    The log of the box's probability when the covariance is diagonal (the coordinates are then
    independent); with correlations, the probability of the product of the marginals.
    Differentiable in ``mean`` and ``chol``, and finite for a mean far outside the box.
    """
    std = torch.sqrt((chol * chol).sum(-1))
    a = (low - mean) / std
    b = (high - mean) / std
    # log(Φ(b) − Φ(a)) from log Φ, on the side of 0 where the tails are small: Φ(b) − Φ(a)
    # = Φ(−a) − Φ(−b) for a > 0.
    flip = a > 0
    lo, hi = torch.where(flip, -b, a), torch.where(flip, -a, b)
    log_hi = torch.special.log_ndtr(hi)
    log_inside = log_hi + torch.log1p(-torch.exp(torch.special.log_ndtr(lo) - log_hi))
    return log_inside.sum()


class GaussianContextDistribution:
    """A Gaussian over contexts, parameterised by its mean and lower Cholesky factor."""

    def __init__(self, mean: Sequence[float] | np.ndarray, cholesky: Sequence[Any] | np.ndarray):
        mean = np.asarray(mean, dtype=np.float64)
        cholesky = np.asarray(cholesky, dtype=np.float64)
        if mean.ndim != 1 or mean.size == 0:
            raise ConfigError("mean", f"must be a non-empty vector, got shape {mean.shape}")
        dim = mean.size
        if cholesky.shape != (dim, dim):
            raise ConfigError(
                "cholesky", f"must be {dim}x{dim} to match the mean, got shape {cholesky.shape}"
            )
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cholesky))):
            raise ConfigError("mean", "mean and Cholesky factor must be finite")
        if np.any(np.triu(cholesky, 1) != 0.0) or np.any(np.diag(cholesky) <= 0.0):
            raise ConfigError("cholesky", "must be lower-triangular with a positive diagonal")
        self.mean = mean
        self.cholesky = cholesky

    @classmethod
    def from_covariance(
        cls, mean: Sequence[float] | np.ndarray, covariance: Sequence[Any] | np.ndarray
    ) -> GaussianContextDistribution:
        """Build from a mean and a covariance matrix; the covariance must be positive definite."""
        mean = np.asarray(mean, dtype=np.float64)
        covariance = np.asarray(covariance, dtype=np.float64)
        if mean.ndim != 1 or mean.size == 0:
            raise ConfigError("mean", f"must be a non-empty vector, got shape {mean.shape}")
        if covariance.shape != (mean.size, mean.size):
            raise ConfigError(
                "covariance",
                f"must be {mean.size}x{mean.size} to match the mean, got shape {covariance.shape}",
            )
        if not np.allclose(covariance, covariance.T) or not np.all(np.isfinite(covariance)):
            raise ConfigError("covariance", "must be a finite symmetric matrix")
        try:
            chol = np.linalg.cholesky(covariance)
        except np.linalg.LinAlgError:
            raise ConfigError(
                "covariance",
                f"must be positive definite, got eigenvalues {np.linalg.eigvalsh(covariance)}",
            ) from None
        return cls(mean, chol)

    @property
    def dim(self) -> int:
        return self.mean.size

    @property
    def covariance(self) -> np.ndarray:
        return self.cholesky @ self.cholesky.T

    @property
    def std(self) -> np.ndarray:
        """Per-coordinate standard deviations, ``sqrt(diag Σ)``."""
        return np.sqrt(np.sum(self.cholesky**2, axis=1))

    def tensors(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Mean and Cholesky factor as float64 tensors (no gradient)."""
        return _as_tensor(self.mean), _as_tensor(self.cholesky)

    def log_prob(self, x: np.ndarray) -> np.ndarray:
        """Log-density at the rows of ``x`` (the untruncated Gaussian, as in SPDL)."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        with torch.no_grad():
            return log_prob(_as_tensor(x), *self.tensors()).numpy()

    def kl(self, other: GaussianContextDistribution) -> float:
        """Closed-form ``KL(self ‖ other)``."""
        with torch.no_grad():
            # Non-negative in exact arithmetic; rounding can leave -1e-16 at the target.
            return max(0.0, float(kl_divergence(*self.tensors(), *other.tensors())))

    def marginal(self, coords: Sequence[int]) -> GaussianContextDistribution:
        """The marginal over ``coords``: mean ``μ[F]``, covariance ``Σ[F, F]``."""
        with torch.no_grad():
            mean, chol = marginal(*self.tensors(), coords)
        return GaussianContextDistribution(mean.numpy(), chol.numpy())

    def sample(
        self,
        rng: np.random.Generator,
        n: int,
        low: np.ndarray | None = None,
        high: np.ndarray | None = None,
        max_rounds: int = 100,
    ) -> np.ndarray:
        """Draw ``n`` contexts (shape ``(n, D)``) inside ``[low, high]``.

        Rejection sampling first; whatever is still outside after ``max_rounds`` rounds (a
        distribution with almost no mass inside the bounds) is clipped, as a last resort.
        """
        draws = self.mean + rng.standard_normal((n, self.dim)) @ self.cholesky.T
        if low is None and high is None:
            return draws
        low = np.full(self.dim, -np.inf) if low is None else np.asarray(low, dtype=np.float64)
        high = np.full(self.dim, np.inf) if high is None else np.asarray(high, dtype=np.float64)
        outside = np.any((draws < low) | (draws > high), axis=1)
        for _ in range(max_rounds):
            if not outside.any():
                break
            redraw = (
                self.mean + rng.standard_normal((int(outside.sum()), self.dim)) @ self.cholesky.T
            )
            draws[outside] = redraw
            outside = np.any((draws < low) | (draws > high), axis=1)
        return np.clip(draws, low, high)

    def state_dict(self) -> dict[str, list]:
        return {"mean": self.mean.tolist(), "cholesky": self.cholesky.tolist()}

    @classmethod
    def from_state_dict(cls, state: dict[str, list]) -> GaussianContextDistribution:
        return cls(state["mean"], state["cholesky"])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GaussianContextDistribution):
            return NotImplemented
        return np.array_equal(self.mean, other.mean) and np.array_equal(
            self.cholesky, other.cholesky
        )

    def __repr__(self) -> str:
        mean = np.array2string(self.mean, precision=3, separator=", ")
        std = np.array2string(self.std, precision=3, separator=", ")
        return f"GaussianContextDistribution(mean={mean}, std={std})"
