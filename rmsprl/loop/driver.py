"""What the app asks of a run's driver, whichever drives it: the :class:`Runner` protocol.

A run is driven one of two ways: inside SB3's ``learn`` with callbacks
(:class:`~rmsprl.loop.runner.CurriculumRunner`, one seed) or by the lockstep loop over the
seeds of a setting (:class:`~rmsprl.loop.seed_group.SeedGroupRunner`, ``learner=batched_sac``).
Each seed's part of a run but the learner is a :class:`SeedRun`, built the same way for both
(:func:`rmsprl.app.build.build_seed_run`). The driver is chosen in one place, the config's
``runner._target_`` (``conf/learner/batched_sac.yaml`` sets the lockstep one); the class it
names says how its learner is built (:meth:`Driver.learner_for`) and whether a multirun's
seeds share a process (:attr:`Driver.groups_seeds`), so nothing else asks which it is.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

from rmsprl.loop.callbacks import RowWriter
from rmsprl.loop.evaluation import Evaluator
from rmsprl.rundir.planning import StartPlan
from rmsprl.teachers import Teacher
from rmsprl.teachers.episodes import CurriculumWrapper


@dataclass
class SeedRun:
    """One seed's run: everything a driver needs of it but the learner (which a seed group
    shares between its seeds)."""

    seed: int
    teacher: Teacher
    train_env: CurriculumWrapper
    evaluator: Evaluator
    output_dir: Path
    run_config: dict[str, Any]
    writers: list[RowWriter] = field(default_factory=list)
    labels: dict[str, str] = field(default_factory=dict)
    """method, case, budget, protocol: the run's choices
    (:func:`rmsprl.rundir.hydra_run.run_labels`)"""

    def __post_init__(self) -> None:
        self.output_dir = Path(self.output_dir)


@runtime_checkable
class Runner(Protocol):
    """One run directory driven to its end: what a job (:mod:`rmsprl.app.jobs`) runs."""

    iterations: int
    n_step: int

    def plan(self) -> StartPlan:
        """What the start will do (fresh, resume, finished), decided by reading only; raises a
        one-line ConfigError when the start must be refused."""
        ...

    def run(
        self, plan: StartPlan | None = None, writers: Sequence[RowWriter] = ()
    ) -> list[dict[str, Any]]:
        """Run, resume or find finished the run; ``writers`` get each row after the run's own
        files. Returns the run's metrics rows."""
        ...


class Driver(Protocol):
    """A runner class as ``runner._target_`` names it, called as
    ``Driver(runs, make_learner, learner=..., **runner_settings)`` and giving a runner."""

    groups_seeds: ClassVar[bool]
    """Whether a multirun's seeds of one setting run together (hydra/launcher=seed_groups)."""

    @staticmethod
    def learner_for(runs: Sequence[SeedRun], make_learner: Callable[..., Any]) -> Any:
        """The learner of ``runs``, from the config's partial ``make_learner``."""
        ...
