"""The seed-batched SAC's networks and their settings, as SB3's ``SACPolicy`` has them: the actor
with its squashed Gaussian, the twin critics, torch's layer initialisation and the activations
(the names flax's trees carry are the checkpoints', so the modules keep theirs)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from rmsprl.errors import ConfigError, require

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SB3's sac/policies.py
SQUASH_EPS = 1e-6  # SB3's SquashedDiagGaussianDistribution epsilon

_ACTIVATIONS: dict[str, Callable[[jax.Array], jax.Array]] = {
    "relu": nn.relu,
    "tanh": nn.tanh,
    "elu": nn.elu,
    "gelu": partial(nn.gelu, approximate=False),  # torch's GELU is the exact one
    "silu": nn.silu,
    "leakyrelu": nn.leaky_relu,  # both slope 0.01
    "leaky_relu": nn.leaky_relu,
    "sigmoid": nn.sigmoid,
    "softplus": nn.softplus,
}


def activation(value: Any) -> Callable[[jax.Array], jax.Array]:
    """The flax function for ``value``: a torch class (``torch.nn.Tanh``), its dotted name, a
    short name (``tanh``) or a JAX callable, taken as it is."""
    if isinstance(value, str):
        name = value.rsplit(".", 1)[-1].lower()
    elif isinstance(value, type):
        name = value.__name__.lower()
    elif callable(value):
        return value
    else:
        name = repr(value)
    if name not in _ACTIVATIONS:
        raise ConfigError(
            "activation_fn", f"no flax activation for {value!r}; known: {sorted(_ACTIVATIONS)}"
        )
    return _ACTIVATIONS[name]


def _torch_activation(value: Any) -> type:
    """The torch class for an activation given as a torch class or its dotted name."""
    import torch

    if isinstance(value, type) and issubclass(value, torch.nn.Module):
        return value
    name = str(value)
    found = getattr(torch.nn, name.rsplit(".", 1)[-1], None) if name.startswith("torch.") else None
    require(isinstance(found, type), "activation_fn", f"no torch class for {value!r}; pass one")
    return found


def _torch_uniform(fan_in: int) -> Callable[..., jax.Array]:
    """torch's ``nn.Linear`` initialisation: uniform in ±1/sqrt(fan_in)."""
    bound = 1.0 / math.sqrt(fan_in)

    def init(key: jax.Array, shape: Sequence[int], dtype: Any = jnp.float32) -> jax.Array:
        return jax.random.uniform(key, shape, dtype, -bound, bound)

    return init


class _Linear(nn.Module):
    features: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        init = _torch_uniform(x.shape[-1])
        return nn.Dense(self.features, kernel_init=init, bias_init=init)(x)


class _Actor(nn.Module):
    """SB3's SAC actor: the MLP, then the mean and the clipped log-std heads."""

    net_arch: tuple[int, ...]
    action_dim: int
    activation_fn: Callable[[jax.Array], jax.Array]

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = obs
        for width in self.net_arch:
            x = self.activation_fn(_Linear(width)(x))
        mean = _Linear(self.action_dim)(x)
        # ALGO LOGIC: log-std clipped as SB3 (clamp) and sbx (clip) do
        log_std = jnp.clip(_Linear(self.action_dim)(x), LOG_STD_MIN, LOG_STD_MAX)
        return mean, log_std


class _Critics(nn.Module):
    """SB3's ``ContinuousCritic`` with ``n_critics=2``: Q-values of shape [2, batch, 1]."""

    net_arch: tuple[int, ...]
    activation_fn: Callable[[jax.Array], jax.Array]

    @nn.compact
    def __call__(self, obs: jax.Array, actions: jax.Array) -> jax.Array:
        qs = []
        for _ in range(2):
            x = jnp.concatenate([obs, actions], axis=-1)
            for width in self.net_arch:
                x = self.activation_fn(_Linear(width)(x))
            qs.append(_Linear(1)(x))
        return jnp.stack(qs)


def _squashed_sample(
    mean: jax.Array, log_std: jax.Array, key: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """An action in [-1, 1] and its log-probability (SB3's ``action_log_prob``)."""
    std = jnp.exp(log_std)
    # ALGO LOGIC: reparameterised Gaussian sample, squashed by tanh
    gaussian = mean + std * jax.random.normal(key, mean.shape, mean.dtype)
    action = jnp.tanh(gaussian)
    log_prob = -0.5 * ((gaussian - mean) / std) ** 2 - log_std - 0.5 * jnp.log(2 * jnp.pi)
    # ALGO LOGIC: tanh correction, SB3's epsilon
    log_prob = log_prob.sum(-1) - jnp.log(1 - action**2 + SQUASH_EPS).sum(-1)
    return action, log_prob


def _positive_int(value: Any, field: str, minimum: int = 1) -> int:
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= minimum
    require(ok, field, f"must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _net_arch(value: Any) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(actor, critic) layer widths from a list (both) or SB3's ``{"pi": ..., "qf": ...}``."""
    if isinstance(value, dict) or hasattr(value, "keys"):
        require(set(value.keys()) == {"pi", "qf"}, "net_arch", f"needs pi and qf, got {value!r}")
        pi, qf = value["pi"], value["qf"]
    else:
        pi = qf = value
    out = []
    for widths in (pi, qf):
        require(
            isinstance(widths, Sequence | np.ndarray) and not isinstance(widths, str),
            "net_arch",
            f"must be a list of layer widths, got {value!r}",
        )
        out.append(tuple(_positive_int(w, "net_arch") for w in widths))
    return out[0], out[1]
