"""The reward-machine-context map F of a run: the expert's, or one derived by probing.

``mapping=expert`` (:func:`expert_mapping`) takes ``case.mapping`` or the env's own F (the
supplement's); ``mapping=derived`` (:func:`derived_mapping`) probes the env's labelling
function (:mod:`rmsprl.reward_machines.probe`) on the probe set the env provides
(``env.probe_set(settings)``) and takes the smallest sufficient F. ``python -m
rmsprl.app.check_mapping`` prints both side by side.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from rmsprl.errors import ConfigError
from rmsprl.reward_machines.machine import RewardMachineError
from rmsprl.reward_machines.mapping import ContextMapping
from rmsprl.reward_machines.probe import MappingProbe, ProbeReport, ProbeSet

log = logging.getLogger(__name__)

SETTINGS_FIELD = "mapping.probe"  # where the settings live, for error messages


@dataclass(frozen=True)
class ProbeSettings:
    """How hard to probe (``probe`` of ``conf/mapping/derived.yaml``); all seeded by ``seed``."""

    seed: int = 0
    base_contexts: int = 2  # contexts each one-coordinate-at-a-time sweep starts from
    pairs: int = 32  # random context pairs per agreement set, for the pairwise check
    grid_points: int = 21  # MuJoCo: sweep values per coordinate (two-door: every door column)
    rollouts: int = 4  # MuJoCo: short rollouts, alternately random and constant actions
    rollout_steps: int = 100  # MuJoCo: steps per rollout
    samples: int = 64  # MuJoCo: further next positions drawn around the context bounds

    def __post_init__(self) -> None:
        for spec in fields(self):
            value = getattr(self, spec.name)
            smallest = 0 if spec.name == "seed" else 1
            if spec.name == "grid_points":
                smallest = 2
            if not isinstance(value, int) or isinstance(value, bool) or value < smallest:
                raise ConfigError(
                    f"{SETTINGS_FIELD}.{spec.name}",
                    f"must be an integer >= {smallest}, got {value!r}",
                )

    @classmethod
    def from_config(cls, node: Mapping[str, Any] | None) -> ProbeSettings:
        """Settings from a config node; unknown keys are refused with the allowed ones."""
        given = dict(node or {})
        allowed = [spec.name for spec in fields(cls)]
        unknown = sorted(set(given) - set(allowed))
        if unknown:
            raise ConfigError(
                f"{SETTINGS_FIELD}.{unknown[0]}", f"unknown setting; allowed: {', '.join(allowed)}"
            )
        return cls(**given)


def probes_for(env: Any, settings: ProbeSettings) -> ProbeSet:
    """The probe set the labelled env ``env`` (unwrapped) provides for ``settings``."""
    build = getattr(env, "probe_set", None)
    if build is None:
        raise ConfigError(
            "env",
            f"{type(env).__name__} has no probe_set(settings) method, which F is derived and "
            "checked with; the envs of rmsprl.envs have one",
        )
    return build(settings)


def probe_mapping(
    env: Any,
    settings: ProbeSettings,
    expert: Mapping[tuple[int, int], Iterable[int]] | None = None,
) -> ProbeReport:
    """Probe ``env``'s labelling function: derive F and, if given, check ``expert`` against it."""
    env = env.unwrapped
    started = time.perf_counter()
    probes = probes_for(env, settings)
    probe = MappingProbe(
        env.reward_machine,
        env.label,
        probes,
        seed=settings.seed,
        base_contexts=settings.base_contexts,
        pairs=settings.pairs,
    )
    report = probe.report(expert)
    report.seconds = time.perf_counter() - started
    return report


def expert_mapping(env: Any, entries: Mapping[str, Any] | None = None) -> ContextMapping:
    """F as an expert wrote it: ``entries`` (``case.mapping``) if given, else the env's own."""
    env = env.unwrapped
    if entries is None:
        return env.context_mapping
    try:
        return ContextMapping.from_config(entries, env.reward_machine, env.context_space.shape[0])
    except RewardMachineError as err:
        raise err.within("case.mapping") from None


def derived_mapping(env: Any, probe: Mapping[str, Any] | None = None) -> ContextMapping:
    """F derived by probing ``env``'s labelling function (seeded, so the same for every run)."""
    env = env.unwrapped
    report = probe_mapping(env, ProbeSettings.from_config(probe))
    mapping = ContextMapping(report.derived, env.reward_machine, env.context_space.shape[0])
    log.info(
        "derived F in %.2f s (%d probes, %d contexts): %s",
        report.seconds,
        report.probes,
        report.contexts,
        format_entries(mapping),
    )
    unseen = [row.transition for row in report.rows if not row.observed]
    if unseen:
        log.warning("derived F: transitions %s never happened on the probes; F = {} there", unseen)
    return mapping


def format_entries(mapping: Mapping[tuple[int, int], Iterable[int]]) -> str:
    """F as a ``case.mapping=`` override: ``{0-0:[],0-1:[0],...}``.

    ``q-q'`` rather than ``q_q'``: Hydra's grammar reads ``1_1`` as the integer 11.
    """
    items = (f"{q}-{q2}:[{','.join(map(str, indices))}]" for (q, q2), indices in mapping.items())
    return "{" + ",".join(items) + "}"
