"""The ``_target_`` allow-list: what a config may make Hydra import and call.

A config, a sweep file or a command line names Python callables (``_target_``, and the ``path``
of ``hydra.utils.get_class``); Hydra imports and calls them. Hydra's own block list stops a
list of known-dangerous names; this allow-list admits only this project's code and the
libraries it configures (:data:`ALLOWED`), so a sweep file or config from someone else cannot
run a command through a name the block list misses. ``RMSPRL_ALLOW_ANY_TARGET=1`` in the
environment lifts it, for your own classes; it is read when the process starts, so that the
files you are given cannot set it (not even through ``hydra.job.env_set``). An allowed name
that would load code of its own choosing is checked too: ``gymnasium.make`` takes a
registered env id, never an ``EnvSpec`` node or a ``module:`` id.

Two places check: :func:`check_config` walks a run's config before anything is built (in every
process that builds a run), and :func:`guard_hydra`, installed by ``python -m rmsprl`` before
Hydra starts, checks every name Hydra itself resolves (callbacks, launchers, sweepers, logging
handlers), which Hydra builds before the app runs.
"""

from __future__ import annotations

import functools
import os
import re
import sys
from collections.abc import Callable, Mapping
from typing import Any

from omegaconf import DictConfig, OmegaConf

from rmsprl.errors import ConfigError

ALLOW_ANY_VARIABLE = "RMSPRL_ALLOW_ANY_TARGET"
# Dotted names, or prefixes ending in ".", that a config may name.
ALLOWED = (
    "rmsprl.",  # this project
    "stable_baselines3.",  # the learner (learner=sac)
    "sbx.",  # learner=sbx_sac
    "gymnasium.make",  # the envs, by a registered id (a string: _check_env_id)
    "gymnasium.envs.registration.make",  # the same function, as Hydra resolves the name
    "torch.nn.",  # activation classes (case.sac.activation_fn)
    "flax.linen.",  # their JAX counterparts
    "jax.numpy.",  # what flax.linen's activations are (flax.linen.tanh is jax.numpy.tanh)
    "jax.nn.",  # (flax.linen.relu is jax.nn.relu)
    "hydra.utils.get_class",
    "hydra._internal.core_plugins.",  # Hydra's basic launcher and sweeper
    "hydra_plugins.",  # the joblib, submitit and Optuna plugins
    "submitit.",
    "optuna.samplers.",
    "optuna.pruners.",
    "optuna.distributions.",
    "logging.StreamHandler",  # Hydra's logging configs
    "logging.FileHandler",
    "logging.NullHandler",
    "logging.Formatter",
    "sys.stdout",  # their streams (ext://sys.stdout)
    "sys.stderr",
)
# Targets whose ``path`` argument names a further callable to look up.
# Hydra's own keys of a node that it instantiates: not arguments of what it calls.
HYDRA_KEYS = frozenset({"_target_", "_partial_", "_convert_", "_recursive_", "_args_"})
_LOOKUPS = ("hydra.utils.get_class", "hydra.utils.get_method", "hydra.utils.get_object")


def _lift_in(environment: Mapping[str, str]) -> bool:
    return environment.get(ALLOW_ANY_VARIABLE, "") not in ("", "0")


# Read once, when the process starts (this module is imported before Hydra composes a config
# or applies ``hydra.job.env_set``), so that no config or sweep file can lift the allow-list
# by setting the variable for its own job.
LIFTED = _lift_in(os.environ)


def lifted() -> bool:
    """Whether the user lifted the allow-list (``RMSPRL_ALLOW_ANY_TARGET=1`` in the
    environment the process started with)."""
    return LIFTED


def is_allowed(name: str) -> bool:
    """Whether the dotted ``name`` is on the allow-list (or the allow-list is lifted)."""
    return lifted() or any(
        name.startswith(entry) if entry.endswith(".") else name == entry for entry in ALLOWED
    )


def refusal(name: str) -> str:
    """What is allowed instead of ``name``, in one line."""
    return (
        f"{name!r} is not on the allow-list; allowed: this project's and the configured "
        f"libraries' names ({', '.join(e.rstrip('.') for e in ALLOWED[:4])}, torch.nn, "
        "flax.linen, Hydra's plugins); "
        f"set {ALLOW_ANY_VARIABLE}=1 to lift it for code you trust"
    )


def _walk(node: Any, where: str) -> None:
    if isinstance(node, dict):
        target = node.get("_target_")
        if isinstance(target, str):
            if not is_allowed(target):
                raise ConfigError(f"{where}._target_".lstrip("."), refusal(target))
            path = node.get("path")
            if target in _LOOKUPS and isinstance(path, str) and not is_allowed(path):
                raise ConfigError(f"{where}.path".lstrip("."), refusal(path))
            if target in _ENV_MAKERS and not lifted():
                _check_env_id(node.get("id"), f"{where}.id".lstrip("."))
        for key, value in node.items():
            _walk(value, f"{where}.{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _walk(value, f"{where}[{i}]")


# A registered env id, as gymnasium.make reads one: [namespace/]name[-vN]. An id with
# "module:" imports that module first, and an EnvSpec (a node) loads any entry point: both
# would let a config run code through an allowed name.
_ENV_MAKERS = ("gymnasium.make", "gymnasium.envs.registration.make")
_ENV_ID = re.compile(r"[A-Za-z0-9_.\-]+(/[A-Za-z0-9_.\-]+)?")


def _check_env_id(env_id: Any, where: str) -> None:
    if not isinstance(env_id, str) or not _ENV_ID.fullmatch(env_id):
        raise ConfigError(
            where,
            f"must be a registered env id ([namespace/]name-vN, no module:), got {env_id!r}; "
            f"set {ALLOW_ANY_VARIABLE}=1 to lift it for code you trust",
        )


def check_config(cfg: DictConfig) -> None:
    """Refuse, in one :class:`ConfigError`, the first ``_target_`` off the allow-list."""
    _walk(OmegaConf.to_container(cfg, resolve=True), "")


def _guarded(authorize: Callable[..., None]) -> Callable[..., None]:
    @functools.wraps(authorize)
    def check(target_name: str, resolved_from: str, full_key: str, **kwargs: Any) -> None:
        if not is_allowed(target_name):
            where = full_key or "hydra"
            print(f"rmsprl: invalid config: {where}: {refusal(target_name)}", file=sys.stderr)
            sys.exit(2)  # SystemExit passes through Hydra's error handling: one line, exit 2
        authorize(target_name, resolved_from, full_key, **kwargs)

    check.rmsprl_guard = True  # type: ignore[attr-defined]
    return check


def guard_hydra() -> None:
    """Make every name Hydra authorises in this process pass the allow-list first.

    Hydra 1.3.8 authorises each target it resolves in one function (``_authorize_target_name``
    of ``hydra._internal.target_policy``), which its instantiate and logging modules import;
    the check is put in front of it in all three.
    """
    from hydra._internal import logging_config, target_policy
    from hydra._internal.instantiate import _instantiate2

    original = target_policy._authorize_target_name
    if getattr(original, "rmsprl_guard", False):
        return
    guarded = _guarded(original)
    for module in (target_policy, _instantiate2, logging_config):
        module._authorize_target_name = guarded
