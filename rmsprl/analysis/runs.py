"""Finished runs read back: a method's seeds, their metrics as tables, and their targets.

A single run (``python -m rmsprl …``) and a multirun (``python -m rmsprl -m …``) write to the
same place, ``outputs/<case>/<teacher>/<budget>/seed<seed>[/<other overrides>]``
(:func:`rmsprl.rundir.layout.run_directory`), so figures and tables find runs by what they are,
whichever command made them; whether a run finished is :func:`rmsprl.rundir.layout.run_status`.
The statistics are :mod:`rmsprl.analysis.stats`'s; this module only gathers their inputs.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from rmsprl import CONF_DIR
from rmsprl.analysis.stats import median_iqr
from rmsprl.rundir.layout import (
    FAILURE_FILE,
    FINISHED,
    METRICS_FILE,
    MISSING,
    provenance_commit,
    read_metrics,
    run_directory,
    run_status,
    saved_config,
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
    columns = ["teacher", x, "median", "q25", "q75", "n"]
    if not frames:
        return pd.DataFrame(columns=columns)
    rows = pd.concat(frames).dropna(subset=[metric])
    out = pd.DataFrame(
        [
            (teacher, at, *median_iqr(values), len(values))
            for (teacher, at), values in rows.groupby(["teacher", x], sort=False)[metric]
        ],
        columns=columns,
    )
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
class Target:
    """The target context distribution a case's runs were made with."""

    mean: list[float]
    covariance: list[list[float]]


def run_target(case: str, runs: Sequence[Run]) -> Target:
    """The target of ``runs``, from each run's own saved config (a protocol or an override may
    have changed the case file's); the case file's when no run has a readable config."""
    targets = []
    for r in runs:
        config = saved_config(r.path)
        node = (config or {}).get("case", {}).get("target")
        if isinstance(node, dict) and "mean" in node and "covariance" in node:
            targets.append(Target(list(node["mean"]), [list(row) for row in node["covariance"]]))
    if not targets:
        node = OmegaConf.load(CONF_DIR / "case" / f"{case}.yaml").target
        return Target(list(node.mean), [list(row) for row in node.covariance])
    if any(t != targets[0] for t in targets):
        log.warning("%s: the runs have different targets; drawing the first run's", case)
    return targets[0]
