"""``python -m rmsprl.check_mapping case=<case>``: is the reward-machine-context map F sufficient?

In the paper an expert writes F by hand (supplement B.2.1); a wrong F silently biases
RM-guided SPRL. This tool probes the case's labelling function (every cell and move of the
two-door grid; rollout and sampled steps around the flags for the MuJoCo cases), checks that
every pair of contexts agreeing on F(q, q') agrees on whether ``(q, q')`` happens, derives the
smallest sufficient set of every RM transition (Theorem 2) and prints both side by side. Exit
status: 0 if the configured F is sufficient on the probes, 1 if not, 2 on a bad config.

The configured F is the case's ``case.mapping``, or the env's when that is null, so
``case.mapping={0-0:[],0-1:[0],...}`` checks one of your own (write keys ``q-q'``: Hydra reads
``1_1`` as the integer 11). The probe settings are those of
``conf/mapping/derived.yaml`` (``mapping.probe.pairs=256`` and so on), the same ones that
``python -m rmsprl mapping=derived`` uses to train RM-guided SPRL with the derived F.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl import CONF_DIR
from rmsprl.envs.two_door import CONTEXT_HIGH, CONTEXT_LOW, GRID_SIZE, TwoDoorEnv, door_column
from rmsprl.errors import ConfigError, config_section
from rmsprl.reward_machines import ContextMapping, RewardMachineError
from rmsprl.reward_machines.probe import MappingProbe, ProbeReport, ProbeSet

if TYPE_CHECKING:  # imported with the MuJoCo envs only: a two-door run never loads MuJoCo
    from rmsprl.envs.mujoco_base import ContextualMujocoEnv

log = logging.getLogger("rmsprl.check_mapping")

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


def door_positions() -> np.ndarray:
    """One context value per door column: the middle of the values ``door_column`` maps there.

    Sweeping a door coordinate over these puts the door, and so each of its edges, at every
    column the context bounds allow.
    """
    fine = np.linspace(CONTEXT_LOW, CONTEXT_HIGH, 1601)
    columns = np.array([door_column(c) for c in fine])
    return np.array([np.median(fine[columns == k]) for k in np.unique(columns)])


def grid_probes(env: TwoDoorEnv, settings: ProbeSettings) -> ProbeSet:
    """Every cell and move of the two-door grid, moved by the env itself; doors at every column."""
    env.reset(seed=settings.seed)
    start = env.position
    steps = []
    for y in range(GRID_SIZE):
        for x in range(GRID_SIZE):
            for move, name in enumerate(env.MOVES):
                env.position = (x, y)
                env.step(env.action_for(name))
                steps.append(((x, y), move, env.position))
    positions = door_positions()
    low = env.context_space.low.astype(np.float64)
    high = env.context_space.high.astype(np.float64)

    def describe(step: tuple[Any, Any, Any]) -> str:
        s, move, s_next = step
        return f"s={s} a={env.MOVES[move]} s'={s_next}"

    return ProbeSet(
        steps=tuple(steps),
        low=low,
        high=high,
        sweep_values=tuple(positions for _ in range(low.size)),
        start=start,
        describe=describe,
    )


def rollout_transitions(env: ContextualMujocoEnv, settings: ProbeSettings) -> list[tuple]:
    """``(x, a, x')`` of short rollouts: even ones take random actions, odd ones a constant one.

    The context does not change the dynamics (only the labels), so it is the bounds' centre.
    """
    rng = np.random.default_rng([settings.seed, 0])
    low, high = _bounds(env)
    centre = np.clip((low + high) / 2.0, low, high)
    space = env.action_space
    steps = []
    for r in range(settings.rollouts):
        env.reset(seed=settings.seed + r, options={"context": centre})
        constant = rng.uniform(space.low, space.high)
        for _ in range(settings.rollout_steps):
            action = rng.uniform(space.low, space.high) if r % 2 == 0 else constant
            x = env.x_position
            env.step(action)
            steps.append((x, action, env.x_position))
    return steps


def _bounds(env: gymnasium.Env) -> tuple[np.ndarray, np.ndarray]:
    space = env.context_space
    return space.low.astype(np.float64), space.high.astype(np.float64)


def mujoco_probes(env: ContextualMujocoEnv, settings: ProbeSettings) -> ProbeSet:
    """Rollout steps, plus steps ending just either side of every swept flag position and at
    positions drawn around the context bounds (each with a rollout step's move and action)."""
    rng = np.random.default_rng([settings.seed, 1])
    low, high = _bounds(env)
    rollouts = rollout_transitions(env, settings)
    sweeps = tuple(np.linspace(low[i], high[i], settings.grid_points) for i in range(low.size))
    ends = []
    for values in sweeps:
        gap = 1e-3 * float(np.min(np.diff(values)))
        ends.extend(np.concatenate((values - gap, values + gap)))
    margin = 0.1 * float(high.max() - low.min())
    ends.extend(rng.uniform(low.min() - margin, high.max() + margin, size=settings.samples))
    borrowed = rng.integers(len(rollouts), size=len(ends))
    steps = list(rollouts)
    for x_next, k in zip(ends, borrowed, strict=True):
        x, action, x_after = rollouts[k]
        steps.append((float(x_next) - (x_after - x), action, float(x_next)))

    def describe(step: tuple[Any, Any, Any]) -> str:
        x, action, x_next = step
        return f"x={x:.4f} a={np.array2string(np.asarray(action), precision=2)} x'={x_next:.4f}"

    return ProbeSet(steps=tuple(steps), low=low, high=high, sweep_values=sweeps, describe=describe)


# Which probe set each kind of env gets: the first class, named "module:Class", that the env is
# an instance of. A class whose module is not imported yet has no instances, so it is skipped
# without importing it (and MuJoCo with it).
PROBE_BUILDERS: tuple[tuple[str, Callable[[Any, ProbeSettings], ProbeSet]], ...] = (
    ("rmsprl.envs.two_door:TwoDoorEnv", grid_probes),
    ("rmsprl.envs.mujoco_base:ContextualMujocoEnv", mujoco_probes),
)


def probes_for(env: gymnasium.Env, settings: ProbeSettings) -> ProbeSet:
    """The probe set for the labelled env ``env`` (unwrapped)."""
    for path, build in PROBE_BUILDERS:
        module, name = path.split(":")
        kind = getattr(sys.modules.get(module), name, None)
        if kind is not None and isinstance(env, kind):
            return build(env, settings)
    known = ", ".join(path.split(":")[1] for path, _ in PROBE_BUILDERS)
    raise ConfigError("env", f"no probe set for {type(env).__name__}; known: {known}")


def probe_mapping(
    env: gymnasium.Env,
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


def expert_mapping(env: gymnasium.Env, entries: Mapping[str, Any] | None = None) -> ContextMapping:
    """F as an expert wrote it: ``entries`` (``case.mapping``) if given, else the env's own."""
    env = env.unwrapped
    if entries is None:
        return env.context_mapping
    try:
        return ContextMapping.from_config(entries, env.reward_machine, env.context_space.shape[0])
    except RewardMachineError as err:
        raise err.within("case.mapping") from None


def derived_mapping(env: gymnasium.Env, probe: Mapping[str, Any] | None = None) -> ContextMapping:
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


def _set(indices: Iterable[int] | None) -> str:
    return "-" if indices is None else "{" + ", ".join(map(str, indices)) + "}"


def format_report(report: ProbeReport, probes_line: str) -> str:
    """The report: a table per RM transition, then each violation with one example."""
    header = ("transition", "expert F", "derived F", "status", "probes seen", "violating")
    table = [header]
    for row in report.rows:
        q, q2 = row.transition
        table.append(
            (
                f"({q},{q2})",
                _set(row.expert),
                _set(row.derived),
                row.status,
                str(row.observed),
                str(row.violation.probes) if row.violation else "-",
            )
        )
    for q, q2 in report.skipped:
        table.append((f"({q},{q2})", "", "", "skipped", "", ""))
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = [probes_line, "context indices are 0-based (the supplement writes them 1-based)", ""]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)) for r in table]
    if report.skipped:
        lines.append("skipped: self-loops of terminal RM states, which are never taken")
    lines.append("")
    if report.violations:
        lines.append(f"VIOLATIONS of the configured F ({len(report.violations)} transitions):")
        for row in report.violations:
            extra = sorted(set(row.derived) - set(row.expert or ()))
            example = row.violation.example.describe(report.probe_set)
            lines.append(
                f"  ({row.transition[0]},{row.transition[1]}) on {row.violation.probes} probe "
                f"steps; needs coordinate(s) {extra}. Example: {example}"
            )
    else:
        lines.append("no violations: the configured F is sufficient on every probe")
    lines.append(f"derived F as an override: case.mapping={format_entries(report.derived)}")
    return "\n".join(lines)


def check(cfg: DictConfig) -> int:
    """Run the check for a composed config; the exit status (0 sufficient, 1 violations)."""
    with config_section("env"):
        env = instantiate(cfg.env)()
    try:
        base = env.unwrapped
        expert = expert_mapping(base, cfg.case.get("mapping"))
        settings = ProbeSettings.from_config(cfg.mapping.get("probe"))
        report = probe_mapping(base, settings, expert)
    finally:
        env.close()
    source = "case.mapping" if cfg.case.get("mapping") is not None else "the env's (supplement)"
    line = (
        f"case {cfg.case.name}: F from {source}; {report.steps} env steps, {report.probes} "
        f"(RM state, step) probes, {report.contexts} contexts; seed {settings.seed}; "
        f"{report.seconds:.2f} s"
    )
    log.info("%s", format_report(report, line))
    return 1 if report.violations else 0


USAGE = """usage: python -m rmsprl.check_mapping [case=two_door|swimmer|halfcheetah] [OVERRIDE ...]

Checks the reward-machine-context map F of a case (case.mapping, or the env's) by probing the
labelling function, and derives the smallest sufficient F. Overrides as in the main app, e.g.
  case.mapping={0-0:[],0-1:[0],...}   check your own map (keys q-q': Hydra reads 1_1 as 11)
  mapping.probe.pairs=256             probe harder (settings: conf/mapping/derived.yaml)
Exit status: 0 sufficient, 1 violations found, 2 bad config."""


def compose_config(overrides: Sequence[str]) -> DictConfig:
    """The app's config with ``overrides``, its probe settings from ``mapping=derived``."""
    with initialize_config_dir(
        config_dir=str(CONF_DIR), version_base=None, job_name="check_mapping"
    ):
        return compose("config", overrides=["mapping=derived", *overrides])


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout)
    logging.getLogger("rmsprl").setLevel(logging.INFO)
    if any(arg in ("-h", "--help") for arg in args):
        log.info("%s", USAGE)
        return 0
    try:
        if any(arg.split("=")[0].lstrip("+~") == "mapping" for arg in args):
            raise ConfigError(
                "mapping",
                "is fixed to 'derived' here (its probe settings); override mapping.probe.*",
            )
        cfg = compose_config(args)
        OmegaConf.resolve(cfg.case)
        return check(cfg)
    except ConfigError as err:
        log.error("invalid config: %s", err)
        return 2
    except (HydraException, OmegaConfBaseException) as err:
        log.error("invalid config: %s", str(err).splitlines()[0])
        return 2


if __name__ == "__main__":
    sys.exit(main())
