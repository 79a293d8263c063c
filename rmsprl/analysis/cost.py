"""What a paper-budget target is about to start: its number of runs and an estimate of their
cost, which ``make`` asks to be confirmed (``CONFIRM=1``) before anything starts.

The estimate is env steps ÷ the learner's env steps per second on one core of the 2-core
machine this was developed on (:data:`STEPS_PER_S`; a seed group's counts all its seeds'
steps): an order of magnitude, not a promise. It leaves out the teachers' own optimisation.

    python -m rmsprl.analysis.cost sweep two_door_rm_sprl --seeds 3 [learner=batched_sac]
    # exit 3 unless --confirm
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from rmsprl import CONF_DIR, schema
from rmsprl.analysis.runs import Run

log = logging.getLogger(__name__)

# Env steps per second on one core at each case's paper settings, per learner (the config name).
# Case 3 was not measured: it is taken as Case 2's (the same 256 x 256 networks on MuJoCo).
STEPS_PER_S = {
    # SB3 SAC in the app (Case 1: 16384 steps in 33-59 s, docs/batched_sac.md and
    # docs/results/learner_equivalence/two_door_paper/; Case 2: bench/seed_group.py, 187-205).
    "sac": {"two_door": 300.0, "swimmer": 190.0, "halfcheetah": 190.0},
    # sbx's SAC (Case 1: about 10 s an iteration in the app, the same folder; Case 2: the 850
    # steps/s of its benchmark).
    "sbx_sac": {"two_door": 1600.0, "swimmer": 850.0, "halfcheetah": 850.0},
    # A seed group, all its seeds' steps together (Case 1: 10 seeds in the app with their
    # evaluations, 9.2 x SB3's 278, docs/batched_sac.md; Case 2: bench/seed_group.py, 420).
    "batched_sac": {"two_door": 2560.0, "swimmer": 420.0, "halfcheetah": 420.0},
}
LEARNER_NAMES = {"sac": "SB3 SAC", "sbx_sac": "sbx SAC", "batched_sac": "seed groups"}
DEFAULT_LEARNER = "sac"  # conf/config.yaml's, and the rate of a learner not measured here
SB3_STEPS_PER_S = STEPS_PER_S[DEFAULT_LEARNER]
# The exit code of an unconfirmed start.
NOT_CONFIRMED = 3


@dataclass(frozen=True)
class Cost:
    runs: int
    env_steps: int
    core_hours: float
    learner: str = DEFAULT_LEARNER  # whose measured rate the core-hours are at

    def __add__(self, other: Cost) -> Cost:
        return Cost(
            self.runs + other.runs,
            self.env_steps + other.env_steps,
            self.core_hours + other.core_hours,
            self.learner,
        )


def learner_of(overrides: Sequence[str]) -> str:
    """The learner ``overrides`` choose (``learner=…``, the last one wins), else the default."""
    chosen = [o.split("=", 1)[1] for o in overrides if o.startswith("learner=")]
    return chosen[-1] if chosen else DEFAULT_LEARNER


def run_cost(case: str, runs: int, env_steps_per_run: int, learner: str = DEFAULT_LEARNER) -> Cost:
    """``runs`` runs of ``env_steps_per_run`` at ``learner``'s rate (SB3's if not measured)."""
    rated = learner if learner in STEPS_PER_S else DEFAULT_LEARNER
    steps = runs * env_steps_per_run
    return Cost(runs, steps, steps / STEPS_PER_S[rated][case] / 3600, learner)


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
    learner = learner_of(overrides)
    total = run_cost("two_door", 0, 0, learner)
    for run in {r.path: r for r in runs if not r.finished}.values():
        done = int(run.metrics["env_steps"].max()) if len(run.metrics) else 0
        left = max(paper_steps(run.case, n_step, iterations) - done, 0)
        total = total + run_cost(run.case, 1, left, learner)
    return total


def sweep_cost(sweep: str, seeds: int, learner: str = DEFAULT_LEARNER) -> Cost:
    """The cost of a grid search of ``sweeps/`` at the paper budget, for seeds 1..``seeds``,
    with ``learner``."""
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
    return run_cost(case, settings * seeds, int(mean_steps), learner)


def describe(what: str, cost: Cost) -> str:
    return (
        f"{what}: {cost.runs} runs at the paper budget, {cost.env_steps / 1e6:,.0f} M env steps, "
        f"about {cost.core_hours:,.0f} core-hours with {_rated(cost.learner)} on this "
        f"kind of machine ({cost.core_hours / 2:,.0f} h on 2 cores, "
        f"{cost.core_hours / 16:,.0f} h on 16)"
    )


def _rated(learner: str) -> str:
    if learner in LEARNER_NAMES:
        return LEARNER_NAMES[learner]
    return f"learner={learner} at SB3 SAC's rate (its own is not measured)"


def confirmed(what: str, cost: Cost, confirm: bool) -> bool:
    """Log the cost; without ``confirm``, say how to confirm and return False."""
    log.warning("%s", describe(what, cost))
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
    cost = sweep_cost(args.name, args.seeds, learner_of(args.overrides))
    return 0 if confirmed(f"sweep-{args.name}", cost, args.confirm) else NOT_CONFIRMED


if __name__ == "__main__":
    sys.exit(main())
