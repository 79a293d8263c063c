"""The sweep report: a multirun directory → one table, its settings ranked, the best as config.

``python -m rmsprl.analysis.sweep_report multirun/two_door_rm_sprl/paper`` reads every job of a
sweep — its overrides (``.hydra/overrides.yaml``), its choices of case, teacher and budget
(``.hydra/hydra.yaml``) and its ``metrics.csv`` — ranks the settings (a setting: a job's
overrides but the seed) by the supplement's selection criterion (B.1: fastest convergence to
the optimal expected discounted return, made precise in :func:`rank_settings`), prints the
ranking and writes, under ``<sweep>/report/``:

- ``ranking.csv`` and ``ranking.md``: one row per setting, best first;
- ``jobs.csv``: one row per job with its status (finished, failed, incomplete) and error;
- ``metrics.csv``: every job's metrics rows with the job's seed and setting, one table;
- ``tuned/best.yaml``: the best setting as case values, a config a case can use
  (``python -m rmsprl --config-dir <sweep>/report case=… teacher=… +tuned=best``).

A job is *failed* when its directory holds ``failure.json`` (written by ``rmsprl`` when a run
stops on bad input, a run error or an exception) or final files that are not the ones its
``finished.json`` names, *finished* when its ``finished.json`` and every file it names are
intact (``rmsprl.rundir.layout``), and *incomplete* otherwise (still running, or killed — rerunning
the sweep resumes it).
"""

from __future__ import annotations

import argparse
import logging
import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf

from rmsprl import CONF_DIR
from rmsprl.analysis.markdown import markdown_table, section
from rmsprl.analysis.stats import normalized_area, settled_at
from rmsprl.rundir import atomic
from rmsprl.rundir.layout import (
    FAILED,
    FINISHED,
    HYDRA_DIR,
    INCOMPLETE,
    METRICS_FILE,
    PRUNED,
    read_metrics,
    run_status,
)

log = logging.getLogger(__name__)

SEED_KEY = "seed"
# Overrides that are not part of a setting: the progress bar changes no result, and a run's
# iterations may grow (a tuning study grows its trials' runs rung by rung).
PROGRESS_BAR_KEY = "runner.progress_bar"
IGNORED_KEYS = frozenset({PROGRESS_BAR_KEY, "runner.iterations"})


class SweepReportError(Exception):
    """The directory holds nothing the report can rank; the message says what it found."""


@dataclass(frozen=True)
class Criterion:
    """The selection criterion of supplement B.1, made precise (see :func:`rank_settings`)."""

    metric: str = "eval_return"  # the expected discounted return on the target contexts
    x: str = "env_steps"  # time axis; n_STEP is a grid dimension, so not iterations
    tolerance: float = 0.05  # "within 5 % of the best final return"

    def describe(self) -> str:
        return (
            f"rank = the first {self.x} from which the seed-mean {self.metric} stays within "
            f"{self.tolerance:.0%} of the best final seed-mean {self.metric} (earlier is better); "
            f"ties, and settings that never get there, by the area under the seed-mean curve "
            f"(its mean over {self.x}), then by the final {self.metric}"
        )


@dataclass
class Sweep:
    """A multirun read into pandas: one row per job, and every job's metrics in one table."""

    root: Path
    jobs: pd.DataFrame  # job, status, error, seed, setting, case, teacher, budget, <override keys>
    metrics: pd.DataFrame  # job, seed, setting, then metrics.csv's columns

    @property
    def varying_keys(self) -> list[str]:
        """The override keys (but the seed) whose value differs between the sweep's jobs."""
        keys = [k for k in self.jobs.attrs.get("override_keys", []) if k in self.jobs]
        return [k for k in keys if self.jobs[k].fillna("").nunique() > 1]


def find_jobs(root: Path) -> list[Path]:
    """Every job directory under ``root``: a directory with Hydra's ``.hydra/overrides.yaml``
    (not the leftover of an interrupted copy)."""
    found = (p.parent.parent for p in root.rglob("overrides.yaml") if p.parent.name == HYDRA_DIR)
    return sorted(
        p
        for p in found
        if ".submitit" not in (rel := p.relative_to(root)).parts and not atomic.is_leftover(rel)
    )


def read_job(job_dir: Path) -> tuple[list[str], dict[str, str]]:
    """A job's override lines (``.hydra/overrides.yaml``) and its config group choices
    (``.hydra/hydra.yaml``'s ``hydra.runtime.choices``; empty when not recorded)."""
    hydra_dir = job_dir / HYDRA_DIR
    lines = OmegaConf.to_container(OmegaConf.load(hydra_dir / "overrides.yaml"))
    choices = OmegaConf.select(OmegaConf.load(hydra_dir / "hydra.yaml"), "hydra.runtime.choices")
    return lines, {} if choices is None else OmegaConf.to_container(choices)


def parse_overrides(lines: Sequence[str]) -> dict[str, str]:
    """``["seed=1", "teacher.epsilon=0.1"]`` → ``{"seed": "1", "teacher.epsilon": "0.1"}``."""
    parsed = OverridesParser.create().parse_overrides(list(lines))
    return {o.key_or_group: o.get_value_element_as_str() for o in parsed}


def setting_label(overrides: dict[str, str]) -> str:
    """A setting's name: its overrides but the seed, sorted (like Hydra's override_dirname)."""
    items = sorted((k, v) for k, v in overrides.items() if k != SEED_KEY and k not in IGNORED_KEYS)
    return ",".join(f"{k}={v}" for k, v in items)


def load_sweep(root: str | Path, job_dirs: Sequence[Path] | None = None) -> Sweep:
    """Read every job of the multirun directory ``root`` (its overrides, status and metrics),
    or only ``job_dirs``, job directories under ``root`` (a tuning study's)."""
    root = Path(root)
    if not root.is_dir():
        raise SweepReportError(f"{root}: not a directory")
    jobs, tables, keys = [], [], {}
    for job_dir in find_jobs(root) if job_dirs is None else sorted(map(Path, job_dirs)):
        lines, choices = read_job(job_dir)
        overrides = parse_overrides(lines)
        metrics = read_metrics(job_dir / METRICS_FILE)
        status, error = run_status(job_dir, metrics)
        name = job_dir.relative_to(root).as_posix()
        label = setting_label(overrides)
        seed = overrides.get(SEED_KEY)
        jobs.append(
            {
                "job": name,
                "status": status,
                "error": error,
                "seed": seed,
                "setting": label,
                "case": choices.get("case"),
                "teacher": choices.get("teacher"),
                "budget": choices.get("budget"),
                "rows": 0 if metrics is None else len(metrics),
                **{k: v for k, v in overrides.items() if k != SEED_KEY},
            }
        )
        keys.update(dict.fromkeys(k for k in overrides if k != SEED_KEY and k not in IGNORED_KEYS))
        if metrics is not None and len(metrics):
            tables.append(metrics.assign(job=name, seed=seed, setting=label))
    if not jobs:
        raise SweepReportError(f"{root}: no job directories (with .hydra/overrides.yaml) found")
    job_table = pd.DataFrame(jobs)
    job_table.attrs["override_keys"] = list(keys)
    metrics = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    if not metrics.empty:
        front = ["job", "seed", "setting"]
        metrics = metrics[front + [c for c in metrics.columns if c not in front]]
    return Sweep(root=root, jobs=job_table, metrics=metrics)


def seed_mean_curve(metrics: pd.DataFrame, metric: str, x: str) -> pd.DataFrame:
    """One setting's curve: the mean over its jobs (seeds) of ``metric`` at each ``x`` that
    every job evaluated, sorted by ``x`` (index), with columns ``value`` and ``iteration``.

    ``metrics`` holds the jobs' rows with a ``job`` column; rows without ``metric`` are left out.
    """
    metrics = metrics.dropna(subset=[metric])
    n_jobs = metrics.job.nunique()
    points = metrics.groupby(x).agg(
        value=(metric, "mean"), n=(metric, "size"), iteration=("iteration", "first")
    )
    return points[points.n == n_jobs].sort_index()[["value", "iteration"]]


def rank_settings(sweep: Sweep, criterion: Criterion = Criterion()) -> pd.DataFrame:
    """Rank the sweep's settings, best first, by the supplement's criterion made precise.

    For each setting, the curve is the mean over its finished seeds of ``criterion.metric`` at
    each evaluation (points that every one of those seeds evaluated), against ``criterion.x``.
    The optimum is the best final value of any setting's curve, ``R*``; a setting *converges*
    at the first evaluation from which its curve stays at or above ``R* - tolerance·|R*|`` to
    its end. Settings are ranked by that point (earlier first; never: last), then by the area
    under the curve divided by its span (higher first), then by the final value (higher first).
    Settings without a finished job are listed last, unranked.
    """
    jobs, metric, x = sweep.jobs, criterion.metric, criterion.x
    finished = set(jobs.loc[jobs.status == FINISHED, "job"])
    metrics = sweep.metrics
    if metrics.empty or metric not in metrics or x not in metrics:
        raise SweepReportError(f"{sweep.root}: no finished job has '{metric}' and '{x}' columns")
    metrics = metrics[metrics.job.isin(finished)].dropna(subset=[metric])
    if metrics.empty:
        raise SweepReportError(
            f"{sweep.root}: no finished job with a '{metric}' value "
            f"({(jobs.status == FINISHED).sum()} of {len(jobs)} jobs finished)"
        )
    rows: list[dict[str, Any]] = []
    for label, group in metrics.groupby("setting", sort=True):
        points = seed_mean_curve(group, metric, x)
        rows.append(
            {
                "setting": label,
                "seeds": group.job.nunique(),
                "_x": points.index.to_numpy(dtype=float),
                "_curve": points.value.to_numpy(dtype=float),
                "_iteration": points.iteration.to_numpy(),
            }
        )
    finals = [r["_curve"][-1] for r in rows if len(r["_curve"])]
    if not finals:
        raise SweepReportError(f"{sweep.root}: no setting has an evaluation all its seeds share")
    best_final = max(finals)
    threshold = best_final - criterion.tolerance * abs(best_final)
    for r in rows:
        xs, curve = r.pop("_x"), r.pop("_curve")
        iterations = r.pop("_iteration")
        at = settled_at(xs, curve, threshold) if len(curve) else math.nan
        r[f"converged_{x}"] = at
        r["converged_iteration"] = (
            math.nan if math.isnan(at) else int(iterations[np.flatnonzero(xs == at)[0]])
        )
        r[f"auc_{metric}"] = normalized_area(xs, curve) if len(curve) else math.nan
        r[f"final_{metric}"] = float(curve[-1]) if len(curve) else math.nan
    ranking = pd.DataFrame(rows).sort_values(
        [f"converged_{x}", f"auc_{metric}", f"final_{metric}", "setting"],
        ascending=[True, False, False, True],
        na_position="last",
    )
    ranking.insert(0, "rank", range(1, len(ranking) + 1))
    # Every setting of the sweep, with the jobs that did not finish; unranked if none did.
    per_setting = jobs.groupby("setting").agg(
        jobs=("job", "size"), not_finished=("status", lambda s: int((s != FINISHED).sum()))
    )
    ranking = ranking.merge(per_setting, on="setting", how="outer")
    ranking["seeds"] = ranking["seeds"].fillna(0).astype(int)
    ranking = ranking.sort_values("rank", na_position="last", kind="stable")
    ranking["rank"] = ranking["rank"].astype("Int64")
    first = jobs.drop_duplicates("setting").set_index("setting")
    for key in reversed(sweep.varying_keys):
        ranking.insert(1, key, ranking.setting.map(first[key]))
    ranking.attrs.update(criterion=criterion.describe(), best_final=best_final, threshold=threshold)
    return ranking.reset_index(drop=True)


def _source_key(cfg: DictConfig, key: str) -> str:
    """Where ``key``'s value comes from: follows plain interpolations (``${case.…}``) to a value."""
    seen = {key}
    while True:
        parent_key, _, leaf = key.rpartition(".")
        parent = OmegaConf.select(cfg, parent_key) if parent_key else cfg
        node = parent._get_node(leaf) if isinstance(parent, DictConfig) else None
        match = (
            re.fullmatch(r"\$\{([\w.]+)\}", str(node._value()))
            if node is not None and node._is_interpolation()
            else None
        )
        if match is None or match.group(1) in seen:
            return key
        key = match.group(1)
        seen.add(key)


def _composed(choices: dict[str, str]) -> DictConfig | None:
    from rmsprl.schema import compose_config

    overrides = [
        f"{group}={choices[group]}" for group in ("case", "teacher", "budget") if choices.get(group)
    ]
    try:
        return compose_config(overrides)
    except Exception as err:  # not this project's configs: keep the overrides as they are
        log.warning(
            "cannot compose %s from %s (%s); keys kept as overridden", overrides, CONF_DIR, err
        )
        return None


def best_config(sweep: Sweep, setting: str, out_dir: Path) -> str:
    """The YAML of a config that applies ``setting`` to its case, for ``out_dir/tuned/best.yaml``.

    Each override is written where its value comes from in the composed config: a teacher's
    ``epsilon`` is ``${case.self_paced.epsilon}``, so ``teacher.epsilon=0.1`` is written as
    ``case.self_paced.epsilon: 0.1`` (under the ``quick`` budget K_OFFSET and K_α come from
    ``case.budgets.quick``, and are written there). Other overrides stay as they are.
    """
    jobs = sweep.jobs
    job = jobs[(jobs.setting == setting) & (jobs.status == FINISHED)].iloc[0]
    lines, groups = read_job(sweep.root / job.job)
    choices = {g: groups[g] for g in ("case", "teacher", "budget") if groups.get(g)}
    parsed = [
        o
        for o in OverridesParser.create().parse_overrides(lines)
        if o.key_or_group not in (SEED_KEY, PROGRESS_BAR_KEY)  # the run's iterations stay
    ]
    values = [o for o in parsed if o.key_or_group not in groups]
    other_groups = [
        o.input_line for o in parsed if o.key_or_group in groups and o.key_or_group not in choices
    ]
    cfg = _composed(choices)
    tree = OmegaConf.create({})
    for override in values:
        key = override.key_or_group
        source = _source_key(cfg, key) if cfg is not None else key
        OmegaConf.update(tree, source, override.value(), force_add=True)
    selection = " ".join([*(f"{g}={v}" for g, v in choices.items()), *other_groups])
    command = " ".join([selection, *(o.input_line for o in values)])
    header = [
        "# @package _global_",
        f"# The best setting of the sweep in {sweep.root}: {setting}",
        "# Use it with its case and method:",
        f"#   python -m rmsprl --config-dir {out_dir} {selection} +tuned=best",
        f"# or copy the case values into conf/case/{choices.get('case', '<case>')}.yaml, or run",
        f"#   python -m rmsprl {command}",
    ]
    return "\n".join(header) + "\n" + OmegaConf.to_yaml(tree)


def write_report(sweep: Sweep, ranking: pd.DataFrame, out: Path) -> list[Path]:
    """Write the ranking (CSV, Markdown), the jobs, the metrics and the best setting's config."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "tuned").mkdir(exist_ok=True)
    paths = [out / "ranking.csv", out / "ranking.md", out / "jobs.csv", out / "metrics.csv"]
    ranking.to_csv(paths[0], index=False)
    counts = sweep.jobs.status.value_counts()
    summary = (
        f"{len(sweep.jobs)} jobs: {counts.get(FINISHED, 0)} finished, {counts.get(FAILED, 0)} "
        f"failed, {counts.get(INCOMPLETE, 0)} incomplete{_pruned(counts)}.\n\n"
        f"Criterion: {ranking.attrs['criterion']}. "
        f"Best final value {ranking.attrs['best_final']:.4g}, "
        f"threshold {ranking.attrs['threshold']:.4g}.\n\n"
    )
    body = summary + markdown_table(ranking) + _failures_md(sweep)
    paths[1].write_text(section(f"Sweep report: {sweep.root}", body, 1))
    sweep.jobs.to_csv(paths[2], index=False)
    sweep.metrics.to_csv(paths[3], index=False)
    best = out / "tuned" / "best.yaml"
    best.write_text(best_config(sweep, ranking.setting.iloc[0], out))
    return [*paths, best]


def _pruned(counts: pd.Series) -> str:
    """ ", N pruned" when a tuning study stopped some of the jobs early (rmsprl.tuning.tuner)."""
    return (
        f", {counts[PRUNED]} pruned (stopped early by a tuning study)" if PRUNED in counts else ""
    )


def _failures_md(sweep: Sweep) -> str:
    bad = sweep.jobs[sweep.jobs.status != FINISHED]
    if bad.empty:
        return ""
    return "\n" + section(
        "Jobs that did not finish", markdown_table(bad[["job", "status", "error"]]), 2
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rmsprl.analysis.sweep_report",
        description="Rank the settings of a sweep (a multirun directory) by the supplement's "
        "criterion; write ranking.csv, ranking.md, jobs.csv, metrics.csv and tuned/best.yaml.",
    )
    parser.add_argument(
        "sweep_dir", type=Path, help="the multirun directory, e.g. multirun/two_door_rm_sprl/paper"
    )
    parser.add_argument("--out", type=Path, help="where to write (default: <sweep_dir>/report)")
    parser.add_argument(
        "--metric", default=Criterion.metric, help="metrics.csv column (default: %(default)s)"
    )
    parser.add_argument("--x", default=Criterion.x, help="time axis column (default: %(default)s)")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=Criterion.tolerance,
        help="share of the best final value (default: %(default)s)",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    criterion = Criterion(metric=args.metric, x=args.x, tolerance=args.tolerance)
    try:
        sweep = load_sweep(args.sweep_dir)
    except SweepReportError as err:
        print(f"sweep_report: {err}", file=sys.stderr)
        return 2
    counts = sweep.jobs.status.value_counts()
    status = (
        f"{sweep.root}: {len(sweep.jobs)} jobs, {counts.get(FINISHED, 0)} finished, "
        f"{counts.get(FAILED, 0)} failed, {counts.get(INCOMPLETE, 0)} incomplete{_pruned(counts)}"
    )
    unfinished = [
        f"{job.status}: {job.job} ({job.error})"
        for job in sweep.jobs[sweep.jobs.status != FINISHED].itertuples()
    ]
    try:
        ranking = rank_settings(sweep, criterion)
    except SweepReportError as err:
        # Nothing to rank yet (every job failed, was cancelled or still runs): say which.
        print("\n".join([status, *unfinished]))
        print(f"sweep_report: {err}", file=sys.stderr)
        return 2
    written = write_report(sweep, ranking, args.out or args.sweep_dir / "report")
    print(status)
    print(f"criterion: {ranking.attrs['criterion']}")
    shown = ranking.drop(columns=["setting"]) if sweep.varying_keys else ranking
    with pd.option_context(
        "display.width", 200, "display.max_columns", 50, "display.float_format", "{:.4g}".format
    ):
        print(shown.to_string(index=False))
    for line in unfinished:
        print(line)
    print(f"best: {ranking.setting.iloc[0]}")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
