"""Finished runs read back: where a run lives, whether it finished, and statistics across seeds.

A single run (``python -m rmsprl …``) and a multirun (``python -m rmsprl -m …``) write to the
same place, ``outputs/<case>/<teacher>/<budget>/seed<seed>[/<other overrides>]`` (``hydra.run``
and ``hydra.sweep`` in ``conf/config.yaml``), so figures and tables find runs by what they are,
whichever command made them.
"""

from __future__ import annotations

import json
import logging
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf
from scipy import stats

from rmsprl import finished
from rmsprl.checkpoint import latest_checkpoint

PROVENANCE_FILE = "provenance.json"  # rmsprl.__main__.PROVENANCE_FILE

log = logging.getLogger(__name__)

CONF = Path(__file__).resolve().parents[2] / "conf"
FINISHED, INCOMPLETE, FAILED, MISSING = "finished", "incomplete", "failed", "missing"
# Written in a run directory by rmsprl.__main__ when the run fails (its FAILURE_FILE).
FAILURE_FILE = "failure.json"


def excluded_override_keys() -> frozenset[str]:
    """The overrides that are not part of a run directory's suffix (they are in its path)."""
    cfg = OmegaConf.load(CONF / "config.yaml")
    return frozenset(cfg.hydra.job.config.override_dirname.exclude_keys)


def override_suffix(overrides: Iterable[str]) -> str:
    """The run directory's last part for these overrides, as Hydra's ``override_dirname``.

    Hydra sorts the overrides' text and joins it with commas, leaving out the excluded keys.
    """
    excluded = excluded_override_keys()
    kept = sorted(o for o in overrides if o.split("=", 1)[0].lstrip("+~") not in excluded)
    return ",".join(kept)


def run_directory(
    root: Path, case: str, teacher: str, budget: str, seed: int, overrides: Sequence[str] = ()
) -> Path:
    """Where ``python -m rmsprl case=<case> teacher=<teacher> budget=<budget> seed=<seed>`` runs."""
    path = root / case / teacher / budget / f"seed{seed}"
    suffix = override_suffix(overrides)
    return path / suffix if suffix else path


@dataclass
class Run:
    """One run directory: what it is, whether it finished, and its metrics rows."""

    case: str
    teacher: str
    seed: int
    path: Path
    status: str
    metrics: pd.DataFrame  # metrics.csv (empty when missing)
    detail: str = ""  # why it failed, or how far it got
    commit: str | None = None  # of the code that started it (its provenance.json), if recorded

    @property
    def finished(self) -> bool:
        return self.status == FINISHED


def expected_iterations(job_dir: Path) -> int | None:
    """The run's ``runner.iterations``, from the config Hydra saved beside it."""
    try:
        value = OmegaConf.select(
            OmegaConf.load(job_dir / ".hydra" / "config.yaml"), "runner.iterations"
        )
        return int(value)
    except Exception as err:  # any unreadable config: the job counts as incomplete
        log.warning("%s: cannot read runner.iterations from .hydra/config.yaml (%s)", job_dir, err)
        return None


def read_metrics(path: Path) -> pd.DataFrame | None:
    """``metrics.csv`` at ``path``, or None when it is absent or unreadable."""
    if not path.exists():
        return None
    try:
        return pd.read_csv(path)
    except (pd.errors.EmptyDataError, pd.errors.ParserError) as err:
        log.warning("%s: unreadable (%s)", path, err)
        return None


def run_status(job_dir: Path, metrics: pd.DataFrame | None) -> tuple[str, str]:
    """Failed (``failure.json``, or final files that are not those its marker names),
    finished (:mod:`rmsprl.finished`: the marker and every file it names, intact) or
    incomplete, with why it failed or how far it got."""
    failure = job_dir / FAILURE_FILE
    if failure.exists():
        try:
            record = json.loads(failure.read_text())
            return FAILED, f"exit {record.get('exit_code')}: {record.get('error')}"
        except (OSError, ValueError):
            return FAILED, f"{FAILURE_FILE} unreadable"
    try:
        marker = finished.read_marker(job_dir)
    except finished.MarkerError as err:
        return FAILED, f"damaged: {err}"
    if marker is not None:
        problem = finished.marker_problem(job_dir, marker)
        return (FINISHED, "") if problem is None else (FAILED, f"damaged: {problem}")
    iterations = expected_iterations(job_dir)
    rows = 0 if metrics is None else len(metrics)
    legacy = (job_dir / finished.POLICY_FILE).exists() and latest_checkpoint(job_dir) is None
    if legacy and iterations is not None:  # finished before markers existed
        problem = finished.legacy_problem(job_dir, iterations)
        return (FINISHED, "") if problem is None else (FAILED, f"damaged: {problem}")
    return INCOMPLETE, f"{rows} of {iterations} iterations"


def read_run(path: Path, case: str, teacher: str, seed: int) -> Run:
    """The run in ``path`` (see :func:`run_status`); missing when it has no metrics yet."""
    metrics = read_metrics(path / "metrics.csv")
    commit = None
    if (path / PROVENANCE_FILE).exists():
        commit = json.loads((path / PROVENANCE_FILE).read_text()).get("commit")
    if (metrics is None or metrics.empty) and not (path / FAILURE_FILE).exists():
        return Run(case, teacher, seed, path, MISSING, pd.DataFrame(), commit=commit)
    status, detail = run_status(path, metrics)
    metrics = pd.DataFrame() if metrics is None else metrics
    return Run(case, teacher, seed, path, status, metrics, detail, commit)


def find_runs(
    root: Path,
    case: str,
    teachers: Sequence[str],
    budget: str,
    seeds: Sequence[int],
    overrides: Sequence[str] = (),
) -> list[Run]:
    """Every (teacher, seed) run of ``case``, finished or not, in ``teachers`` order."""
    return [
        read_run(run_directory(root, case, t, budget, s, overrides), case, t, s)
        for t in teachers
        for s in seeds
    ]


def seed_quantiles(runs: Sequence[Run], metric: str, x: str) -> pd.DataFrame:
    """Per teacher and ``x``: the median and interquartile range of ``metric`` across seeds.

    Only finished runs count; rows where ``metric`` was not measured (no evaluation in that
    iteration) are left out. Columns: teacher, x, median, q25, q75, n (seeds at that x).
    """
    frames = [
        r.metrics[[x, metric]].assign(teacher=r.teacher, seed=r.seed)
        for r in runs
        if r.finished and metric in r.metrics
    ]
    if not frames:
        return pd.DataFrame(columns=["teacher", x, "median", "q25", "q75", "n"])
    rows = pd.concat(frames).dropna(subset=[metric])
    grouped = rows.groupby(["teacher", x], sort=False)[metric]
    out = pd.DataFrame(
        {
            "median": grouped.median(),
            "q25": grouped.quantile(0.25),
            "q75": grouped.quantile(0.75),
            "n": grouped.count(),
        }
    ).reset_index()
    return out.sort_values(["teacher", x], kind="stable").reset_index(drop=True)


def final_values(runs: Sequence[Run], metric: str) -> dict[str, list[float]]:
    """Per teacher, each finished run's last measured ``metric`` (seed order)."""
    finals: dict[str, list[float]] = {}
    for r in runs:
        if r.finished and metric in r.metrics:
            measured = r.metrics[metric].dropna()
            if not measured.empty:
                finals.setdefault(r.teacher, []).append(float(measured.iloc[-1]))
    return finals


@dataclass(frozen=True)
class WelchResult:
    """Welch's t-test of one method's final values against the reference method's."""

    teacher: str
    n: int
    mean: float
    std: float
    t: float  # NaN when the test is undefined (fewer than 2 seeds, or both constant)
    p: float
    note: str = ""


def welch_tests(finals: dict[str, list[float]], reference: str) -> list[WelchResult]:
    """Welch's t-test (unequal variances) of ``reference`` against every other method.

    The reference's own row carries its mean and std, with t and p NaN.
    """
    ref = np.asarray(finals.get(reference, []), dtype=float)
    results = []
    for teacher, values in finals.items():
        v = np.asarray(values, dtype=float)
        std = float(v.std(ddof=1)) if len(v) > 1 else math.nan
        t = p = math.nan
        note = "reference" if teacher == reference else ""
        if teacher != reference:
            if len(v) < 2 or len(ref) < 2:
                note = "fewer than 2 seeds"
            elif np.ptp(v) == 0 and np.ptp(ref) == 0:
                note = "equal" if v[0] == ref[0] else "both constant, different values"
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    test = stats.ttest_ind(ref, v, equal_var=False)
                t, p = float(test.statistic), float(test.pvalue)
        results.append(WelchResult(teacher, len(v), float(v.mean()), std, t, p, note))
    return results
