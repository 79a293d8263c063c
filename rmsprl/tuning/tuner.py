"""Tuning cheaper than the grid: an Optuna study over a grid's values, with pruning.

``python -m rmsprl -m -cn two_door_rm_sprl hydra/sweeper=tpe`` runs it (the sweeper is
``hydra_plugins/rmsprl_tuner``; this module is what it does). The search space is the sweep's
grid (``hydra.sweeper.params`` of the sweep file, and the command line's sweeps): each
dimension's values are a categorical choice for the sampler, TPE by default. ``seed`` is not a
dimension: a *trial* is one setting run for every seed of the sweep, and its value is the mean
over those seeds.

A trial runs in rungs. Its seeds' runs are launched (through the sweep's launcher, so a seed
group or joblib runs them as they run a grid) to the first rung's iteration, a share of
``runner.iterations``; the seed-mean evaluation curve up to there is reported to the study as
its area over env steps divided by its span (the sweep report's second key, the one criterion
that needs no other setting); the pruner (the median of the other trials at that rung by
default) stops the trial or lets it go on, and the same runs grow to the next rung
(``runner.iterations`` grows; each run continues from its final checkpoint, exactly as an
uninterrupted run) up to the full run. A setting asked for again is not run again: the trial
takes the earlier trial's values.

What a study leaves:

- the runs, where the grid's runs of the same settings go (``hydra.sweep.dir``); a run of a
  pruned trial holds ``pruned.json`` (:func:`rmsprl.rundir.layout.write_pruned`), so reports list it
  as pruned and never rank its shortened curve with the full ones;
- the study in SQLite (``hydra.sweeper.storage``): running the same command again continues it,
  trials interrupted mid-rung included (their runs resume from their checkpoints);
- ``<sweep dir>/tuning/<study>/trials.csv`` (one row per trial: state, setting, iterations
  reached, value, env steps it trained) and ``report/``, the sweep report (its criterion:
  fastest convergence to the best return) over the study's completed settings. Its rank 1 is
  the setting the study found.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import logging
import math
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override, ValueType
from optuna.trial import FrozenTrial, TrialState

from rmsprl.analysis.stats import normalized_area
from rmsprl.analysis.sweep_report import (
    Criterion,
    load_sweep,
    rank_settings,
    seed_mean_curve,
    write_report,
)
from rmsprl.errors import ConfigError
from rmsprl.rundir import atomic
from rmsprl.rundir.layout import (
    BASE_COLUMNS,
    ENV_STEPS,
    ERROR,
    METRICS_FILE,
    ROUND_START,
    RUN_CONFIG_FILE,
    RUN_DIRS,
    SAME_AS,
    TRIALS_FILE,
    TUNING_DIR,
    expected_iterations,
    read_marker,
    read_metrics,
    read_pruned,
    remove_pruned,
    write_pruned,
)

log = logging.getLogger(__name__)

SEED_KEY = "seed"
ITERATIONS_KEY = "runner.iterations"


class TuningError(ConfigError):
    """A tuning setting that cannot be used, as one line: ``"<field>: <what is wrong>"``."""

    def __init__(self, line: str) -> None:
        field, _, message = line.partition(": ")
        super().__init__(field, message)

    def within(self, prefix: str) -> TuningError:
        return type(self)(f"{prefix}.{self.field}: {self.message}" if prefix else str(self))


# ------------------------------------------------------------------------ what is searched


@dataclass(frozen=True)
class SearchSpace:
    """The grid a study searches: its dimensions' values, what every job gets, the seeds."""

    dimensions: dict[str, list[str]]  # override key → its values, as override strings
    fixed: list[str]  # overrides every job of every trial gets
    seeds: list[str]  # a trial's seeds; empty: one job, the config's seed
    iterations: str | None = None  # runner.iterations given (the full run), else the budget's

    @property
    def size(self) -> int:
        """The number of settings (points of the grid)."""
        return math.prod(len(v) for v in self.dimensions.values())


def search_space(params: Mapping[str, str] | None, arguments: Sequence[str]) -> SearchSpace:
    """The grid of ``hydra.sweeper.params`` and the command line's sweeps (the command line's
    value wins for a key in both); a sweep of ``seed`` gives the trials' seeds."""
    parser = OverridesParser.create()
    merged: dict[str, Override] = {}
    for key, value in (params or {}).items():
        override = parser.parse_override(f"{key}={value}")
        merged[override.key_or_group] = override
    for override in parser.parse_overrides(list(arguments)):
        merged[override.key_or_group] = override
    dimensions: dict[str, list[str]] = {}
    fixed: list[str] = []
    seeds: list[str] = []
    iterations: str | None = None
    for key, override in merged.items():
        if key == ITERATIONS_KEY and not override.is_sweep_override():
            iterations = override.get_value_element_as_str()  # the last rung's; rungs grow to it
            continue
        if not override.is_sweep_override():
            fixed.append(f"{override.get_key_element()}={override.get_value_element_as_str()}")
            continue
        values = _values(override)
        if key == SEED_KEY:
            seeds = values
        elif key == ITERATIONS_KEY:
            raise TuningError(
                f"{ITERATIONS_KEY}: the rungs grow it to its one value; "
                f"got the sweep {_as_given(override)!r}"
            )
        elif len(values) == 1:
            fixed.append(f"{override.get_key_element()}={values[0]}")
        else:
            dimensions[override.get_key_element()] = values
    if not dimensions:
        raise TuningError(
            "hydra.sweeper.params: nothing to search; give at least one dimension with two "
            "or more values (a sweep file's grid, or key=a,b on the command line)"
        )
    return SearchSpace(dimensions=dimensions, fixed=fixed, seeds=seeds, iterations=iterations)


def _as_given(override: Override) -> str:
    """The value as the user wrote it (a sweep has no string form of its own)."""
    return (override.input_line or "").partition("=")[2]


def _values(override: Override) -> list[str]:
    if override.value_type == ValueType.INTERVAL_SWEEP:
        raise TuningError(
            f"{override.get_key_element()}: {_as_given(override)} is an "
            "interval; the tpe sweeper searches a grid's values (a,b,c, choice(…) or range(…))"
        )
    values = list(override.sweep_string_iterator())
    if len(set(values)) != len(values):
        raise TuningError(f"{override.get_key_element()}: a value is given twice in {values}")
    return values


def rung_iterations(iterations: int, eval_every: int, fractions: Sequence[float]) -> list[int]:
    """The iterations at which a trial is measured: each share of ``iterations`` rounded up to
    an evaluation (a multiple of ``eval_every``), then the full run."""
    if list(fractions) != sorted(set(fractions)) or any(not 0 < f < 1 for f in fractions):
        raise TuningError(
            f"hydra.sweeper.rungs: must be increasing shares of {ITERATIONS_KEY} strictly "
            f"between 0 and 1 (the full run is the last rung), got {list(fractions)}"
        )
    rungs = {
        min(iterations, math.ceil(f * iterations / eval_every) * eval_every) for f in fractions
    }
    return sorted(rungs | {iterations})


# ------------------------------------------------------------------------ reading the runs


def recorded_iterations(run_dir: Path) -> int:
    """The iterations the run in ``run_dir`` was last started with (0: no run there yet)."""
    if not (run_dir / RUN_CONFIG_FILE).exists():
        return 0
    return expected_iterations(run_dir) or 0


def trained_steps(run_dir: Path) -> int:
    """The env steps the run in ``run_dir`` has trained (its last metrics row's)."""
    metrics = read_metrics(run_dir / METRICS_FILE)
    if metrics is None or metrics.empty:
        return 0
    return int(metrics.env_steps.iloc[-1])


def trial_value(run_dirs: Sequence[Path], up_to: int, criterion: Criterion) -> float:
    """The seed-mean ``criterion.metric`` curve of the runs up to iteration ``up_to``, as its
    area over ``criterion.x`` divided by its span; NaN when no evaluation is shared."""
    tables = []
    for i, run_dir in enumerate(run_dirs):
        metrics = read_metrics(run_dir / METRICS_FILE)
        if metrics is None or criterion.metric not in metrics:
            return math.nan
        tables.append(metrics[metrics.iteration <= up_to].assign(job=i))
    curve = seed_mean_curve(pd.concat(tables, ignore_index=True), criterion.metric, criterion.x)
    if curve.empty:
        return math.nan
    return normalized_area(curve.index.to_numpy(dtype=float), curve.value.to_numpy())


# ------------------------------------------------------------------------ the study


@dataclass(frozen=True)
class Outcome:
    """What became of one launched job."""

    ok: bool
    error: str = ""


Launch = Callable[[list[list[str]]], list[Outcome]]  # jobs' overrides → their outcomes
RunDirOf = Callable[[list[str]], Path]  # a job's overrides → its run directory


@dataclass(frozen=True)
class Budget:
    """When a study stops asking for trials, and how often trials run at once."""

    n_trials: int = 20  # trials in the study, all states, resumed ones counted
    n_jobs: int = 1  # trials whose rungs are launched together
    max_env_steps: int | None = None  # stop asking once the study's trials trained this many

    def __post_init__(self) -> None:
        for name in ("n_trials", "n_jobs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise TuningError(f"hydra.sweeper.{name}: must be an integer >= 1, got {value!r}")
        if self.max_env_steps is not None and (
            isinstance(self.max_env_steps, bool)
            or not isinstance(self.max_env_steps, int)
            or self.max_env_steps < 1
        ):
            raise TuningError(
                f"hydra.sweeper.max_env_steps: must be null or an integer >= 1, "
                f"got {self.max_env_steps!r}"
            )


@dataclass
class _Active:
    """A trial being run: its rung, and the trial with the same setting it waits for."""

    trial: optuna.Trial
    params: dict[str, str]
    rung: int = 0
    leader: _Active | None = None
    ended: bool = False
    run_dirs: list[Path] = field(default_factory=list)
    round_start: dict[str, int] = field(default_factory=dict)  # of an interrupted rung


class Tuner:
    """One study's loop: ask for settings, run their rungs, report, prune, until the budget."""

    def __init__(
        self,
        study: optuna.Study,
        space: SearchSpace,
        rungs: Sequence[int],
        budget: Budget,
        launch: Launch,
        run_dir_of: RunDirOf,
        sweep_dir: Path,
        criterion: Criterion | None = None,
    ) -> None:
        self.study = study
        self.space = space
        self.rungs = list(rungs)
        self.budget = budget
        self.launch = launch
        self.run_dir_of = run_dir_of
        self.sweep_dir = Path(sweep_dir)
        self.record_dir = self.sweep_dir / TUNING_DIR / study.study_name
        self.criterion = criterion or Criterion()
        self._draws = _seeded_draws(study.sampler)

    # The loop -------------------------------------------------------------------------------

    def run(self) -> None:
        """Run the study to its budget, continuing the trials an earlier sweep left running."""
        with self._exclusive():
            self._check_grid()
            active: list[_Active] = []
            for frozen in self._trials(TrialState.RUNNING):
                resumed = self._reattach(frozen)
                if resumed is not None and self._place(resumed, active):
                    active.append(resumed)
            if active:
                log.info("continuing %d interrupted trial(s) of study %r", len(active), self.name)
            while True:
                while len([a for a in active if a.leader is None]) < self.budget.n_jobs:
                    if not self._may_ask():
                        break
                    asked = self._ask()
                    if self._place(asked, active):
                        active.append(asked)
                    if asked.leader is not None:
                        break  # it drew a running setting: ask again once that one has results
                if not active:
                    break
                self._round(active)
                active = [a for a in active if not a.ended]
                self.write_trials()
            self.write_trials()
        self._summarise()

    def _check_grid(self) -> None:
        """A study continues over the grid it was made over, or is refused in one line."""
        space = self.space.dimensions
        for t in self._trials():
            grid = {k: list(getattr(d, "choices", ())) for k, d in t.distributions.items()}
            other = any(space.get(k) != v for k, v in grid.items())
            if other or (t.state.is_finished() and grid and set(grid) != set(space)):
                raise TuningError(
                    f"hydra.sweeper.study_name: study {self.name!r} searches another grid "
                    f"({_grid_label(grid)}, not {_grid_label(space)}); give "
                    "another study_name to search this one"
                )

    @property
    def name(self) -> str:
        return self.study.study_name

    def _trials(self, *states: TrialState) -> list[FrozenTrial]:
        return self.study.get_trials(deepcopy=False, states=states or None)

    def spent_env_steps(self) -> int:
        """The env steps the study's trials have trained so far (repeats cost nothing)."""
        return sum(int(t.user_attrs.get(ENV_STEPS, 0)) for t in self._trials())

    def _may_ask(self) -> bool:
        started = len([t for t in self._trials() if t.state != TrialState.WAITING])  # enqueued
        if started >= self.budget.n_trials:
            return False
        limit = self.budget.max_env_steps
        return limit is None or self.spent_env_steps() < limit

    def _ask(self) -> _Active:
        """A new trial, its setting drawn by the sampler."""
        self._draws(len(self._trials()))
        trial = self.study.ask()
        params = {k: trial.suggest_categorical(k, v) for k, v in self.space.dimensions.items()}
        return _Active(trial=trial, params=params)

    def _place(self, new: _Active, active: list[_Active]) -> bool:
        """Whether ``new`` is to be run. A setting tried before is not run again: the trial
        takes the earlier values (and ends at once), or, if the earlier trial is running,
        waits for it (and is run, as its follower)."""
        number = new.trial.number
        for other in active:
            if other.params == new.params:
                new.leader = other.leader or other
                log.info(
                    "trial %d: the setting of trial %d, which is running",
                    number,
                    new.leader.trial.number,
                )
                return True
        for earlier in self._trials(TrialState.COMPLETE, TrialState.PRUNED):
            if earlier.params == new.params and earlier.number != number:
                self._repeat(new, earlier)
                return False
        log.info("trial %d: %s", number, _label(new.params))
        return True

    def _reattach(self, frozen: FrozenTrial) -> _Active | None:
        """A trial an interrupted sweep left running, at the rung it had reached (None, and
        the trial failed, if it was interrupted before its setting was drawn)."""
        trial = optuna.Trial(self.study, frozen._trial_id)
        if set(frozen.params) != set(self.space.dimensions):
            self.study.tell(trial, state=TrialState.FAIL)
            log.warning("trial %d: interrupted before its setting was drawn; failed", frozen.number)
            return None
        reached = len(frozen.intermediate_values)
        started = dict(frozen.user_attrs.get(ROUND_START, {}))
        if reached and not started:
            # Its last rung was measured and reported, and the sweep stopped before it told
            # the study what follows (complete, pruned, go on): decided now, as then.
            log.info("trial %d (continued after rung %d's report)", frozen.number, reached)
            measured = _Active(
                trial=trial,
                params=dict(frozen.params),
                rung=reached - 1,
                run_dirs=[Path(d) for d in frozen.user_attrs.get(RUN_DIRS, [])],
            )
            self._decide(measured, frozen.intermediate_values[max(frozen.intermediate_values)])
            return None if measured.ended else measured
        log.info("trial %d (continued at rung %d)", frozen.number, reached + 1)
        return _Active(trial=trial, params=dict(frozen.params), rung=reached, round_start=started)

    def _repeat(self, new: _Active, earlier: FrozenTrial) -> None:
        """End ``new`` with the values of ``earlier``, a trial of the same setting."""
        trial = new.trial
        if earlier.state == TrialState.PRUNED and earlier.intermediate_values:
            # Its value where it was stopped (what TPE reads of a pruned trial); a complete
            # repeat reports no curve: the pruner's medians count each setting's curve once.
            step = max(earlier.intermediate_values)
            trial.report(earlier.intermediate_values[step], step)
        trial.set_user_attr(SAME_AS, earlier.number)
        trial.set_user_attr(RUN_DIRS, earlier.user_attrs.get(RUN_DIRS, []))
        trial.set_user_attr(ENV_STEPS, 0)
        if earlier.state == TrialState.COMPLETE:
            self.study.tell(trial, earlier.value)
        else:
            self.study.tell(trial, state=TrialState.PRUNED)
        log.info(
            "trial %d: the setting of trial %d (%s): %s",
            trial.number,
            earlier.number,
            earlier.state.name.lower(),
            _label(new.params),
        )
        new.ended = True

    # One round: the next rung of every running trial, launched together ---------------------

    def _overrides(self, params: Mapping[str, str], seed: str | None) -> list[str]:
        seed_part = [] if seed is None else [f"{SEED_KEY}={seed}"]
        return [*self.space.fixed, *(f"{k}={v}" for k, v in params.items()), *seed_part]

    def _round(self, active: list[_Active]) -> None:
        leaders = [a for a in active if a.leader is None]
        jobs: list[list[str]] = []
        owners: list[_Active] = []
        before: dict[Path, int] = {}
        for a in leaders:
            target = self.rungs[a.rung]
            a.run_dirs = []
            for seed in self.space.seeds or [None]:
                overrides = self._overrides(a.params, seed)
                run_dir = self.run_dir_of(overrides)
                recorded = recorded_iterations(run_dir)
                iterations = max(target, recorded)
                if iterations > recorded and read_pruned(run_dir) is not None:
                    remove_pruned(run_dir)  # it grows past where a study stopped it
                # Counted from where the rung began, also when an interrupted rung resumes.
                before[run_dir] = a.round_start.get(str(run_dir), trained_steps(run_dir))
                a.run_dirs.append(run_dir)
                jobs.append([*overrides, f"{ITERATIONS_KEY}={iterations}"])
                owners.append(a)
        for a in leaders:
            a.trial.set_user_attr(ROUND_START, {str(d): before[d] for d in a.run_dirs})
        log.info(
            "launching %d job(s): %s",
            len(jobs),
            "; ".join(f"trial {a.trial.number} to iteration {self.rungs[a.rung]}" for a in leaders),
        )
        outcomes = self.launch(jobs) if jobs else []
        for a in leaders:
            errors = [
                o.error
                for o, owner in zip(outcomes, owners, strict=True)
                if owner is a and not o.ok
            ]
            trained = sum(trained_steps(d) - before[d] for d in a.run_dirs)
            self._account(a, trained)
            if errors:
                self._fail(a, errors[0])
            else:
                self._measure(a)
        for a in active:
            if a.leader is not None and a.leader.ended:
                self._follow(a)

    def _account(self, a: _Active, trained: int) -> None:
        spent = int(a.trial.user_attrs.get(ENV_STEPS, 0))
        a.trial.set_user_attr(ENV_STEPS, spent + max(trained, 0))
        a.trial.set_user_attr(RUN_DIRS, [str(d) for d in a.run_dirs])
        a.trial.set_user_attr(ROUND_START, {})
        a.round_start = {}

    def _fail(self, a: _Active, error: str) -> None:
        a.trial.set_user_attr(ERROR, error[:500])
        self.study.tell(a.trial, state=TrialState.FAIL)
        log.error("trial %d failed: %s", a.trial.number, error)
        a.ended = True

    def _measure(self, a: _Active) -> None:
        target = self.rungs[a.rung]
        value = trial_value(a.run_dirs, target, self.criterion)
        if math.isnan(value):
            self._fail(a, f"no evaluation of {self.criterion.metric} up to iteration {target}")
            return
        a.trial.report(value, target)
        self._decide(a, value)

    def _decide(self, a: _Active, value: float) -> None:
        """After rung ``a.rung`` reported ``value``: complete, prune, or go on to the next."""
        target = self.rungs[a.rung]
        last = a.rung == len(self.rungs) - 1
        if last:
            self.study.tell(a.trial, value)
            log.info("trial %d complete: %.4g (%s)", a.trial.number, value, _label(a.params))
            a.ended = True
        elif a.trial.should_prune():
            for run_dir in a.run_dirs:
                marker = read_marker(run_dir)
                if marker is not None and marker["iterations"] < self.rungs[-1]:
                    write_pruned(run_dir, marker["iterations"], self._by(a), value)
            self.study.tell(a.trial, state=TrialState.PRUNED)
            log.info(
                "trial %d pruned at iteration %d: %.4g (%s)",
                a.trial.number,
                target,
                value,
                _label(a.params),
            )
            a.ended = True
        else:
            log.info("trial %d at iteration %d: %.4g, goes on", a.trial.number, target, value)
            a.rung += 1

    def _by(self, a: _Active) -> str:
        return f"study {self.name!r}, trial {a.trial.number}"

    def _follow(self, a: _Active) -> None:
        """A trial that waited for a running trial of its setting takes its values."""
        assert a.leader is not None
        number = a.leader.trial.number
        earlier = next(t for t in self._trials() if t.number == number)
        if earlier.state == TrialState.FAIL:
            a.leader = None  # run it itself, from the first rung
            return
        self._repeat(a, earlier)

    # What the study leaves ------------------------------------------------------------------

    def write_trials(self) -> Path:
        """``trials.csv``: one row per trial of the study."""
        keys = list(self.space.dimensions)
        columns = ["trial", "state", *keys, "iterations", "value", ENV_STEPS, SAME_AS, ERROR]
        out = io.StringIO()
        writer = csv.DictWriter(out, fieldnames=columns)
        writer.writeheader()
        for t in self._trials():
            steps = sorted(t.intermediate_values)
            writer.writerow(
                {
                    "trial": t.number,
                    "state": t.state.name.lower(),
                    **{k: t.params.get(k, "") for k in keys},
                    "iterations": steps[-1] if steps else "",
                    "value": "" if t.value is None else t.value,
                    ENV_STEPS: t.user_attrs.get(ENV_STEPS, 0),
                    SAME_AS: t.user_attrs.get(SAME_AS, ""),
                    ERROR: t.user_attrs.get(ERROR, ""),
                }
            )
        path = self.record_dir / TRIALS_FILE
        atomic.write_text(path, out.getvalue())
        return path

    def completed_run_dirs(self) -> list[Path]:
        """The run directories of the study's completed trials, each once."""
        dirs: dict[str, None] = {}
        for t in self._trials(TrialState.COMPLETE):
            dirs.update(dict.fromkeys(t.user_attrs.get(RUN_DIRS, [])))
        return [Path(d) for d in dirs]

    def _summarise(self) -> None:
        trials = self._trials()
        states = {s: sum(t.state == s for t in trials) for s in TrialState}
        log.info(
            "study %r: %d trials (%d complete, %d pruned, %d failed), %d env steps trained; "
            "the grid has %d settings",
            self.name,
            len(trials),
            states[TrialState.COMPLETE],
            states[TrialState.PRUNED],
            states[TrialState.FAIL],
            self.spent_env_steps(),
            self.space.size,
        )
        dirs = self.completed_run_dirs()
        if not dirs:
            log.warning("study %r: no completed trial to report", self.name)
            return
        sweep = load_sweep(self.sweep_dir, job_dirs=dirs)
        ranking = rank_settings(sweep, self.criterion)
        written = write_report(sweep, ranking, self.record_dir / "report")
        log.info(
            "the study's best setting by the sweep report's criterion: %s", ranking.setting.iloc[0]
        )
        log.info("wrote %s and %s", self.record_dir / TRIALS_FILE, written[1])

    def _exclusive(self) -> contextlib.AbstractContextManager[None]:
        return exclusive_study(self.sweep_dir, self.name)


_HELD_STUDIES: set[Path] = set()


@contextlib.contextmanager
def exclusive_study(sweep_dir: Path, name: str) -> Iterator[None]:
    """One sweep at a time per study: a second is refused in one line, before it opens the
    study or writes anything. Held again by the same process, it is already held."""
    record_dir = (Path(sweep_dir) / TUNING_DIR / name).absolute()
    if record_dir in _HELD_STUDIES:
        yield
        return
    record_dir.mkdir(parents=True, exist_ok=True)
    with (record_dir / ".lock").open("w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise TuningError(
                f"hydra.sweeper.study_name: study {name!r} is being run by another "
                f"sweep ({Path(sweep_dir) / TUNING_DIR / name}); wait for it, or give another "
                "study_name"
            ) from None
        _HELD_STUDIES.add(record_dir)
        try:
            yield
        finally:
            _HELD_STUDIES.discard(record_dir)


def _seeded_draws(sampler: optuna.samplers.BaseSampler) -> Callable[[int], None]:
    """What seeds the sampler's draws for trial ``number`` from its own seed and the number,
    so that a study continued in a new process draws what the uninterrupted one drew (a
    sampler seeded once would start its stream again: trial 1 would redraw trial 0's setting).

    Optuna's samplers keep their stream in ``_rng`` (TPE also in its ``_random_sampler``'s),
    set here; a sampler without one is left as it is.
    """
    streams = [s for s in (sampler, getattr(sampler, "_random_sampler", None)) if s is not None]
    streams = [s for s in streams if isinstance(getattr(s, "_rng", None), np.random.RandomState)]
    key = int(streams[0]._rng.randint(2**31)) if streams else 0  # fixed by the sampler's seed

    def seed(number: int) -> None:
        for s in streams:
            s._rng = np.random.RandomState([key, number])

    return seed


def _grid_label(grid: Mapping[str, Sequence[Any]]) -> str:
    return "; ".join(f"{k}: {','.join(map(str, v))}" for k, v in sorted(grid.items()))


def _label(params: Mapping[str, Any]) -> str:
    return ",".join(f"{k}={v}" for k, v in sorted(params.items()))


STUDY_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
_METRIC = re.compile(r"teacher_(mean|std)_[0-9]+")


def check_study_settings(
    study_name: str, storage: str, metric: str, extra_metrics: Sequence[str] = ()
) -> None:
    """Refuse, in one line before any trial, a study name that is not a plain name (it names
    a directory of the sweep's), a storage that is not a database URL and a metric that is not
    a column of the trials' ``metrics.csv`` (the columns every run has, and the teacher's
    ``extra_metrics``)."""
    if not isinstance(study_name, str) or not STUDY_NAME.fullmatch(study_name):
        raise TuningError(
            f"hydra.sweeper.study_name: got {study_name!r}; allowed: a name of letters, "
            "digits, '_', '.' and '-' that starts with a letter or digit"
        )
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        make_url(str(storage))
    except ArgumentError:
        raise TuningError(
            f"hydra.sweeper.storage: got {storage!r}; allowed: a database URL, "
            "e.g. sqlite:///<path>/tuning.db"
        ) from None
    columns = [*BASE_COLUMNS, *extra_metrics]
    if metric not in columns and not _METRIC.fullmatch(str(metric)):
        raise TuningError(
            f"hydra.sweeper.metric: got {metric!r}; allowed: a column of metrics.csv "
            f"({', '.join(columns)}, teacher_mean_<i>, teacher_std_<i>)"
        )


def open_study(
    name: str, storage: str, sampler: optuna.samplers.BaseSampler, pruner: optuna.pruners.BasePruner
) -> optuna.Study:
    """The study ``name`` in ``storage`` (an SQLite URL): created, or loaded to continue."""
    logging.getLogger("alembic").setLevel(logging.WARNING)  # the storage's schema set-up lines
    if storage.startswith("sqlite:///"):
        Path(storage.removeprefix("sqlite:///")).parent.mkdir(parents=True, exist_ok=True)
    from sqlalchemy.exc import SQLAlchemyError

    try:
        return optuna.create_study(
            study_name=name,
            storage=storage,
            sampler=sampler,
            pruner=pruner,
            direction="maximize",
            load_if_exists=True,
        )
    except SQLAlchemyError as err:  # a damaged or foreign file: left exactly as it is
        reason = str(getattr(err, "orig", None) or type(err).__name__).splitlines()[0]
        raise TuningError(
            f"hydra.sweeper.storage: {storage} is not a study database Optuna can read "
            f"({reason}); left as it is: restore it, or give another storage"
        ) from None


def describe(space: SearchSpace, rungs: Sequence[int], budget: Budget) -> str:
    """One line on what the study will do."""
    return (
        f"{len(space.dimensions)} dimensions, {space.size} settings, "
        f"{len(space.seeds) or 1} seed(s) a trial, rungs at iterations {list(rungs)}, "
        f"at most {budget.n_trials} trials"
        + ("" if budget.max_env_steps is None else f" or {budget.max_env_steps} env steps")
    )
