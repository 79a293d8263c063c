"""What a paper-budget target is about to start: its number of runs and an estimate of their
cost, which ``make`` asks to be confirmed (``CONFIRM=1``) before anything starts.

The estimate is env steps ÷ SB3 SAC's env steps per second on one core of the 2-core machine
this was developed on (:data:`SB3_STEPS_PER_S`): an order of magnitude, not a promise. It
leaves out the teachers' own optimisation and the evaluations.

    python -m rmsprl.analysis.cost sweep two_door_rm_sprl --seeds 3   # exit 3 unless --confirm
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

# SB3 SAC, env steps per second on one core, at each case's paper settings, measured in the app
# (Case 1: 16384 steps in 37-59 s, docs/batched_sac.md; Case 2: bench/seed_group.py, 187-205).
# Case 3 was not measured: it is taken as Case 2's (the same 256 x 256 networks on MuJoCo).
SB3_STEPS_PER_S = {"two_door": 300.0, "swimmer": 190.0, "halfcheetah": 190.0}
# The exit code of an unconfirmed start.
NOT_CONFIRMED = 3


@dataclass(frozen=True)
class Cost:
    runs: int
    env_steps: int
    core_hours: float

    def __add__(self, other: Cost) -> Cost:
        return Cost(
            self.runs + other.runs,
            self.env_steps + other.env_steps,
            self.core_hours + other.core_hours,
        )


def run_cost(case: str, runs: int, env_steps_per_run: int) -> Cost:
    steps = runs * env_steps_per_run
    return Cost(runs, steps, steps / SB3_STEPS_PER_S[case] / 3600)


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
    total = Cost(0, 0, 0.0)
    for run in {r.path: r for r in runs if not r.finished}.values():
        done = int(run.metrics["env_steps"].max()) if len(run.metrics) else 0
        left = max(paper_steps(run.case, n_step, iterations) - done, 0)
        total = total + run_cost(run.case, 1, left)
    return total


def sweep_cost(sweep: str, seeds: int) -> Cost:
    """The cost of a grid search of ``sweeps/`` at the paper budget, for seeds 1..``seeds``."""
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
    return run_cost(case, settings * seeds, int(mean_steps))


def describe(what: str, cost: Cost) -> str:
    return (
        f"{what}: {cost.runs} runs at the paper budget, {cost.env_steps / 1e6:,.0f} M env steps, "
        f"about {cost.core_hours:,.0f} core-hours with SB3 SAC on this kind of machine "
        f"({cost.core_hours / 2:,.0f} h on 2 cores, {cost.core_hours / 16:,.0f} h on 16)"
    )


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
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    cost = sweep_cost(args.name, args.seeds)
    return 0 if confirmed(f"sweep-{args.name}", cost, args.confirm) else NOT_CONFIRMED


if __name__ == "__main__":
    sys.exit(main())
