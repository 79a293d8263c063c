"""The seed-batched SAC's export to stable-baselines3: one seed as ``SAC.save`` writes it (a run's
``policy.zip``), which ``SAC.load`` and every tool that reads a run's policy read."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rmsprl.learners.batched_sac.networks import _torch_activation

if TYPE_CHECKING:
    from rmsprl.learners.batched_sac.learner import SeedBatchedSAC


def save_sb3(
    learner: SeedBatchedSAC, i: int, path: str | Path, env: Any, activation_fn: Any = None
) -> None:
    """Seed ``i`` of ``learner`` in an SB3 SAC of the same settings, saved to ``path`` without
    its replay buffer (:meth:`SeedBatchedSAC.save_sb3`)."""
    import torch
    from stable_baselines3 import SAC

    if activation_fn is None:
        activation_fn = _torch_activation(learner._activation_setting)

    params = learner.params(i)
    model = SAC(
        "MlpPolicy",
        env,
        learning_rate=learner.learning_rate,
        buffer_size=1,  # not saved; the real size is recorded below
        learning_starts=learner.learning_starts,
        batch_size=learner.batch_size,
        tau=learner.tau,
        gamma=learner.gamma,
        train_freq=learner.train_freq,
        ent_coef=learner.ent_coef,
        target_entropy=learner.target_entropy,
        policy_kwargs={"net_arch": learner.net_arch, "activation_fn": activation_fn},
        device="cpu",
        seed=learner.seeds[i],
    )
    model.buffer_size = learner.buffer_size

    def linears(module: torch.nn.Module) -> list[torch.nn.Linear]:
        return [m for m in module.modules() if isinstance(m, torch.nn.Linear)]

    def copy(tree: dict[str, Any], layers: list[torch.nn.Linear]) -> None:
        for k, layer in enumerate(layers):
            dense = tree["params"][f"_Linear_{k}"]["Dense_0"]
            layer.weight.copy_(torch.tensor(np.asarray(dense["kernel"]).T))
            layer.bias.copy_(torch.tensor(np.asarray(dense["bias"])))

    actor = model.actor
    with torch.no_grad():
        copy(params["actor"], [*linears(actor.latent_pi), actor.mu, actor.log_std])
        for name in ("critic", "critic_target"):
            critic = getattr(model, name)
            copy(params[name], [m for q in critic.q_networks for m in linears(q)])
        if learner.learn_ent_coef:
            model.log_ent_coef.fill_(float(params["log_ent_coef"]))
    model.num_timesteps = int(learner.num_timesteps[i])
    model._n_updates = learner.n_updates
    model.save(path, exclude=["replay_buffer"])
