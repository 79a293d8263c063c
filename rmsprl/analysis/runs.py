"""Finished runs read back as a method's seeds, and statistics across seeds.

A single run (``python -m rmsprl …``) and a multirun (``python -m rmsprl -m …``) write to the
same place, ``outputs/<case>/<teacher>/<budget>/seed<seed>[/<other overrides>]``
(:func:`rmsprl.run_files.run_directory`), so figures and tables find runs by what they are,
whichever command made them; whether a run finished is :func:`rmsprl.run_files.run_status`.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from rmsprl.run_files import (
    FAILURE_FILE,
    FINISHED,
    METRICS_FILE,
    MISSING,
    provenance_commit,
    read_metrics,
    run_directory,
    run_status,
)

log = logging.getLogger(__name__)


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


def read_run(path: Path, case: str, teacher: str, seed: int) -> Run:
    """The run in ``path`` (see :func:`run_status`); missing when it has no metrics yet."""
    metrics = read_metrics(path / METRICS_FILE)
    commit = provenance_commit(path)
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
