"""What a paper-budget target is about to start: its number of runs and an estimate of their
cost, which ``make`` asks to be confirmed (``CONFIRM=1``) before anything starts.

The estimate is env steps ÷ the learner's env steps per second on one core of the 2-core
machine this was developed on (:data:`STEPS_PER_S`, measured at commit :data:`MEASURED_AT`; a
seed group's counts all its seeds' steps): an order of magnitude, not a promise. It leaves out
the teachers' own optimisation and the evaluations.

    python -m rmsprl.analysis.cost sweep two_door_rm_sprl --seeds 3 [learner=batched_sac]
    # exit 3 unless --confirm
"""

from __future__ import annotations

import argparse
import functools
import logging
import math
import sys
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from hydra_plugins.rmsprl_seed_groups.seed_groups_launcher import SeedGroupsLauncherConf
from rmsprl import CONF_DIR, schema
from rmsprl.analysis.runs import Run

log = logging.getLogger(__name__)

# Env steps per second on one core at each case's paper settings, per learner (the config name),
# measured on this kind of machine (2 cores, one process a core, nothing else running) at commit
# MEASURED_AT, the median of their repeats (docs/batched_sac.md, "Speed"): SB3's and sbx's SAC by
# bench/sac_steps.py (one seed; sbx on Case 3 by bench/seed_group.py), a seed group by
# bench/group_app.py (the app's runner, 10 seeds, all their steps counted, the curriculum
# wrappers and checkpoints in; teacher updates (before K_OFFSET there are none) and evaluations
# out: a two-door evaluation adds at most 3.5 % in the worst case, bench/seed_group.py). Two
# groups side by side each keep this rate, pinned to a core of their own (bench/two_groups.py).
MEASURED_AT = "7f38579"
STEPS_PER_S = {
    "sac": {"two_door": 407.0, "swimmer": 256.0, "halfcheetah": 225.0},
    "sbx_sac": {"two_door": 2268.0, "swimmer": 443.0, "halfcheetah": 548.0},
    "batched_sac": {"two_door": 6823.0, "swimmer": 629.0, "halfcheetah": 577.0},
}
LEARNER_NAMES = {"sac": "SB3 SAC", "sbx_sac": "sbx SAC", "batched_sac": "seed groups"}
DEFAULT_LEARNER = "sac"  # conf/config.yaml's, and the rate of a learner not measured here
SB3_STEPS_PER_S = STEPS_PER_S[DEFAULT_LEARNER]
# The exit code of an unconfirmed start.
NOT_CONFIRMED = 3
# The seeds of one group at most (the seed-groups launcher's default hydra.launcher.max_seeds).
MAX_SEEDS = SeedGroupsLauncherConf.max_seeds


@dataclass(frozen=True)
class Cost:
    runs: int
    env_steps: int
    core_hours: float
    learner: str = DEFAULT_LEARNER  # whose measured rate the core-hours are at
    parallel: int = 0  # the runs or seed groups that can run at once, one a core

    def __add__(self, other: Cost) -> Cost:
        return Cost(
            self.runs + other.runs,
            self.env_steps + other.env_steps,
            self.core_hours + other.core_hours,
            self.learner,
            self.parallel + other.parallel,
        )

    def wall_hours(self, cores: int) -> float:
        """Hours on ``cores`` cores, one run or group a core, the work evenly spread: no faster
        than the core-hours over the number of runs or groups that can run at once."""
        return self.core_hours / max(1, min(cores, self.parallel))


def learner_of(overrides: Sequence[str]) -> str:
    """The learner ``overrides`` choose (``learner=…``, the last one wins), else the default."""
    chosen = [o.split("=", 1)[1] for o in overrides if o.startswith("learner=")]
    return chosen[-1] if chosen else DEFAULT_LEARNER


def lanes_of(overrides: Sequence[str]) -> int:
    """A seed group's lanes (``learner.lanes=…``, the last one wins), else the learner's."""
    chosen = [o.split("=", 1)[1] for o in overrides if o.startswith("learner.lanes=")]
    return int(chosen[-1]) if chosen else schema.BatchedSACConfig.lanes


def group_sizes(seeds: int) -> list[int]:
    """The seed groups of a setting's ``seeds``: of at most :data:`MAX_SEEDS` each."""
    return [MAX_SEEDS] * (seeds // MAX_SEEDS) + ([seeds % MAX_SEEDS] if seeds % MAX_SEEDS else [])


def padding(case: str, learner: str, seeds: int, lanes: int) -> float:
    """How many seeds' work each of a setting's ``seeds`` costs: its seeds run in groups of at
    most :data:`MAX_SEEDS`, and a case whose groups batch their seeds
    (``case.sac.seed_axis: vmap``) pads each group to a multiple of its ``lanes``; the rates
    are those of full groups."""
    if learner != "batched_sac" or _seed_axis(case) != "vmap" or seeds < 1:
        return 1.0
    return sum(math.ceil(g / lanes) * lanes for g in group_sizes(seeds)) / seeds


@functools.cache
def _seed_axis(case: str) -> str:
    return OmegaConf.load(CONF_DIR / "case" / f"{case}.yaml").sac.get("seed_axis", "map")


def run_cost(
    case: str,
    runs: int,
    env_steps_per_run: int,
    learner: str = DEFAULT_LEARNER,
    pad: float = 1.0,
    parallel: int | None = None,
) -> Cost:
    """``runs`` runs of ``env_steps_per_run`` at ``learner``'s rate (SB3's if not measured),
    ``pad`` times the work (:func:`padding`), ``parallel`` of them at once (by default all)."""
    rated = learner if learner in STEPS_PER_S else DEFAULT_LEARNER
    steps = runs * env_steps_per_run
    hours = pad * steps / STEPS_PER_S[rated][case] / 3600
    return Cost(runs, steps, hours, learner, runs if parallel is None else parallel)


def processes_of(learner: str, seeds_per_setting: Iterable[int]) -> int:
    """How many processes the settings' seeds run as: a seed group per :func:`group_sizes`
    with ``batched_sac``, else one per run."""
    if learner != "batched_sac":
        return sum(seeds_per_setting)
    return sum(len(group_sizes(n)) for n in seeds_per_setting)


def paper_steps(case: str, n_step: int | None = None, iterations: int | None = None) -> int:
    """A paper-budget run's env steps on ``case`` (with ``n_step`` or ``iterations`` instead of
    the case's)."""
    paper = OmegaConf.load(CONF_DIR / "case" / f"{case}.yaml").budgets.paper
    return int((n_step or paper.n_step) * (iterations or paper.iterations))


def unfinished_cost(runs: Iterable[Run], overrides: Sequence[str] = ()) -> Cost:
    """What the unfinished ``runs`` (paper budget) still have to do; ``overrides`` are those of
    every run (``runner.n_step=`` and ``runner.iterations=`` change a run's length)."""
    given = dict(o.split("=", 1) for o in overrides if "=" in o)
    n_step = int(given["runner.n_step"]) if "runner.n_step" in given else None
    iterations = int(given["runner.iterations"]) if "runner.iterations" in given else None
    learner, lanes = learner_of(overrides), lanes_of(overrides)
    unfinished = {r.path: r for r in runs if not r.finished}.values()
    groups = Counter((r.case, r.teacher) for r in unfinished)  # a setting's seeds: one group
    total = run_cost("two_door", 0, 0, learner)
    for run in unfinished:
        done = int(run.metrics["env_steps"].max()) if len(run.metrics) else 0
        left = max(paper_steps(run.case, n_step, iterations) - done, 0)
        pad = padding(run.case, learner, groups[run.case, run.teacher], lanes)
        total = total + run_cost(run.case, 1, left, learner, pad)
    return replace(total, parallel=processes_of(learner, groups.values()))


def sweep_cost(
    sweep: str, seeds: int, learner: str = DEFAULT_LEARNER, lanes: int | None = None
) -> Cost:
    """The cost of a grid search of ``sweeps/`` at the paper budget, for seeds 1..``seeds``,
    with ``learner`` (and a seed group's ``lanes``, by default the learner's)."""
    cfg = schema.compose_config(config_name=sweep, return_hydra_config=True)
    case = cfg.hydra.runtime.choices.case
    params = {k: v for k, v in cfg.hydra.sweeper.params.items() if k != "seed"}
    parser = OverridesParser.create()
    values = {}
    for key, value in params.items():
        (override,) = parser.parse_overrides([f"{key}={value}"])
        values[key] = list(override.sweep_iterator()) if override.is_sweep_override() else [value]
    settings = math.prod(len(v) for v in values.values())
    n_steps = [int(n) for n in values.get("runner.n_step", [None]) if n is not None]
    mean_steps = (
        sum(paper_steps(case, n) for n in n_steps) / len(n_steps) if n_steps else paper_steps(case)
    )
    lanes = lanes_of([]) if lanes is None else lanes
    pad = padding(case, learner, seeds, lanes)
    processes = processes_of(learner, [seeds] * settings)
    return run_cost(case, settings * seeds, int(mean_steps), learner, pad, processes)


def describe(what: str, cost: Cost) -> str:
    return (
        f"{what}: {cost.runs} runs at the paper budget, {cost.env_steps / 1e6:,.0f} M env steps, "
        f"about {cost.core_hours:,.0f} core-hours with {_rated(cost.learner)} on this "
        f"kind of machine ({cost.wall_hours(2):,.0f} h on 2 cores, "
        f"{cost.wall_hours(16):,.0f} h on 16, one {_unit(cost.learner)} a core)"
    )


def _unit(learner: str) -> str:
    return "group" if learner == "batched_sac" else "run"


def _rated(learner: str) -> str:
    if learner in LEARNER_NAMES:
        return LEARNER_NAMES[learner]
    return f"learner={learner} at SB3 SAC's rate (its own is not measured)"


# How a make user picks each measured learner.
CHOOSE_LEARNER = {
    "sac": "the default",
    "sbx_sac": "ARGS=learner=sbx_sac",
    "batched_sac": "LAUNCHER=seed_groups",
}


def with_learner(overrides: Sequence[str], learner: str) -> list[str]:
    """``overrides`` with ``learner=<learner>`` in place of any learner they choose."""
    return [*(o for o in overrides if not o.startswith("learner=")), f"learner={learner}"]


def alternatives(cost: Cost, others: Iterable[Cost]) -> str:
    """The same work with the other measured learners, one clause each: what to choose."""
    clauses = [
        f"{LEARNER_NAMES[c.learner]} ({CHOOSE_LEARNER[c.learner]}) about "
        f"{c.core_hours:,.0f} core-hours, {c.wall_hours(2):,.0f} h on 2 cores"
        for c in others
        if c.learner != cost.learner and c.learner in LEARNER_NAMES
    ]
    return "the other learners: " + "; ".join(clauses) if clauses else ""


def confirmed(what: str, cost: Cost, confirm: bool, others: Iterable[Cost] = ()) -> bool:
    """Log the cost (and ``others``: the same work with the other learners); without
    ``confirm``, say how to confirm and return False."""
    log.warning("%s", describe(what, cost))
    if line := alternatives(cost, others):
        log.warning("%s", line)
    if not confirm:
        log.warning(
            "not started: confirm with CONFIRM=1 (make) or --confirm; finished runs are "
            "reused and unfinished ones resume, so this counts the most it can start"
        )
    return confirm


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="The runs and cost of a paper-budget sweep.")
    parser.add_argument("kind", choices=["sweep"])
    parser.add_argument("name", help="a file of sweeps/, without .yaml")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--confirm", action="store_true", help="go ahead (exit 0)")
    parser.add_argument(
        "overrides", nargs="*", default=[], help="the sweep's overrides (learner=… sets the rate)"
    )
    args = parser.parse_intermixed_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    lanes = lanes_of(args.overrides)
    cost = sweep_cost(args.name, args.seeds, learner_of(args.overrides), lanes)
    others = [sweep_cost(args.name, args.seeds, learner, lanes) for learner in STEPS_PER_S]
    return 0 if confirmed(f"sweep-{args.name}", cost, args.confirm, others) else NOT_CONFIRMED


if __name__ == "__main__":
    sys.exit(main())
