"""SAC from sbx-rl (the JAX port of stable-baselines3), tuned for this runner (``learner=sbx_sac``).

An optional learner (``pip install -e '.[sbx]'``); SB3's SAC stays the default. Three changes to
sbx's SAC, none to its mathematics:

- **Batched updates at the same update-to-data ratio.** ``train_freq`` keeps SB3's meaning (one
  gradient step per ``train_freq`` env steps); with ``updates_per_call = k`` the learner trains
  every ``k * train_freq`` steps and runs the ``k`` gradient steps in one jitted call (sbx's
  ``fori_loop``), so Python and dispatch costs are paid once per ``k`` updates.
- **One jitted call per action.** sbx splits its action-noise key eagerly at every step, which
  costs more than the policy's forward pass; here the split and the sample are one jitted
  function. Batches (the evaluation's) are padded to one size, so that an evaluation whose
  episodes end one by one compiles one shape, not one per batch size.
- **Exact resumption.** SB3's ``load`` re-seeds the algorithm, which in sbx replaces the saved
  JAX key by ``PRNGKey(seed)``; a loaded learner keeps its saved key, so a run resumed from a
  checkpoint draws the same random numbers as one that was never interrupted.

XLA runs on one thread, like torch here (``torch_threads``): on small shared machines a second
thread competes with the env and the other runs. The flag must be in ``XLA_FLAGS`` before JAX is
first imported, which is why it is set at the top of this module, the first place the app
imports JAX (Hydra imports it through ``_target_``); flags the user set are kept.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from functools import partial
from typing import Any, ClassVar

log = logging.getLogger(__name__)

from rmsprl.learners import xla  # noqa: E402  (before JAX: XLA on one thread)

xla.one_thread(__name__)

import numpy as np  # noqa: E402

from rmsprl.errors import ConfigError  # noqa: E402
from rmsprl.extras import install_hint  # noqa: E402


class MissingExtraError(ConfigError, ImportError):
    """``learner=sbx_sac`` without the ``sbx`` extra installed."""


try:
    import flax.linen as nn
    import jax
    from sbx import SAC as _SbxSAC
    from sbx.sac.policies import SACPolicy
except ImportError as err:
    raise MissingExtraError(
        "_target_", f"rmsprl.learners.sbx_sac needs the sbx extra ({err}); {install_hint('sbx')}"
    ) from None


def flax_activation(name: str) -> Callable[[jax.Array], jax.Array]:
    """The flax activation for a torch class name (``torch.nn.Tanh`` → ``flax.linen.tanh``).

    The cases name torch's classes (``case.sac.activation_fn``); sbx takes flax functions.
    A flax path (``flax.linen.gelu``) is taken as it is.
    """
    short = name.rsplit(".", 1)[-1]
    function = getattr(nn, short if name.startswith("flax.") else short.lower(), None)
    if not callable(function):
        raise ConfigError("name", f"no flax activation for {name!r}")
    return function


@partial(jax.jit, static_argnums=0)
def _sample(
    apply_fn: Callable[..., Any], params: Any, observations: jax.Array, key: jax.Array
) -> tuple[jax.Array, jax.Array]:
    # The parameters alone, not the whole train state: its optimiser state would be flattened
    # at every call, which costs more than the forward pass.
    key, noise_key = jax.random.split(key)
    return apply_fn(params, observations).sample(seed=noise_key), key


class FusedSACPolicy(SACPolicy):
    """sbx's SAC policy with the noise-key split and the sampling in one jitted call."""

    _pad_to = 1  # the batch size batches of more than one observation are padded to

    def _predict(self, observation: np.ndarray, deterministic: bool = False) -> np.ndarray:  # type: ignore[override]
        n = observation.shape[0]
        observation = self._padded(observation)
        if deterministic or self.use_sde:
            return np.asarray(super()._predict(observation, deterministic))[:n]
        state = self.actor_state
        actions, self.key = _sample(state.apply_fn, state.params, observation, self.key)
        return np.asarray(actions)[:n]

    def _padded(self, observation: np.ndarray) -> np.ndarray:
        """A batch of several observations padded (with its first row) to the largest batch
        size seen so far, rounded up to a power of two: the jitted sampler compiles (≈0.4 s)
        once per batch shape, and an evaluation's batch shrinks as its episodes end."""
        n = observation.shape[0]
        if n == 1:
            return observation
        self._pad_to = max(self._pad_to, 1 << (n - 1).bit_length())
        return np.concatenate([observation, np.repeat(observation[:1], self._pad_to - n, axis=0)])


class SAC(_SbxSAC):
    """sbx's SAC with ``updates_per_call`` gradient steps per jitted call (same UTD ratio)."""

    policy_aliases: ClassVar[dict[str, type[SACPolicy]]] = {"MlpPolicy": FusedSACPolicy}

    def __init__(
        self,
        policy: Any,
        env: Any,
        *,
        train_freq: int = 1,
        updates_per_call: int = 1,
        **kwargs: Any,
    ) -> None:
        for name, value in (("train_freq", train_freq), ("updates_per_call", updates_per_call)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ConfigError(name, f"must be an integer >= 1, got {value!r}")
        if "gradient_steps" in kwargs:
            raise ConfigError("gradient_steps", "is set by updates_per_call; leave it out")
        super().__init__(
            policy,
            env,
            train_freq=train_freq * updates_per_call,
            gradient_steps=updates_per_call,
            **kwargs,
        )

    def _setup_model(self) -> None:
        # SB3's load sets the saved attributes, the policy among them, then calls this, which
        # re-seeds: keep the saved key of a loaded learner (a fresh one has no policy yet).
        loaded_key = self.key if getattr(self, "policy", None) is not None else None
        super()._setup_model()
        if loaded_key is not None:
            self.key = loaded_key
