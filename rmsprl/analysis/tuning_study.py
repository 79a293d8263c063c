"""How good is a tuning study? The rank of the setting it finds in the full grid's ranking,
against the env steps it spent.

    python -m rmsprl.analysis.tuning_study GRID_DIR STUDY_DIR --out DIR [--study NAME]
        [--made-with TEXT]
    python -m rmsprl.analysis.tuning_study --rebuild DIR

``GRID_DIR`` holds a grid run in full (Hydra's basic sweeper, every setting × seed) and
``STUDY_DIR`` the same grid at the same budget searched by ``hydra/sweeper=tpe``
(:mod:`rmsprl.tuning.tuner`). Both are ranked by the sweep report's criterion
(:func:`rmsprl.analysis.sweep_report.rank_settings`). Writes to ``DIR``:

- ``grid_ranking.csv`` (the grid's ranking, with each setting's seed spread of the area under
  its curve), ``grid_curves.csv`` (each setting's seed-mean curve), ``trials.csv`` and
  ``study_ranking.csv`` (the study's), ``measurement.json`` (env steps, the grid's size);
- ``tuning.png``: the grid rank of the study's best trial so far against the env steps it had
  spent, and the grid's curves with the study's setting and the grid's best drawn;
- ``README.md``: the table of the measurement, with random search's expected rank for the same
  env steps as a reference.

``--rebuild DIR`` rewrites the figure and the page from the files above, running nothing.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rmsprl.analysis.markdown import image, markdown_table, section
from rmsprl.analysis.plots import figure_grid, save_figure
from rmsprl.analysis.stats import normalized_area
from rmsprl.analysis.sweep_report import (
    Criterion,
    Sweep,
    SweepReportError,
    load_sweep,
    rank_settings,
    seed_mean_curve,
)
from rmsprl.rundir.layout import ENV_STEPS, FINISHED, SAME_AS, TRIALS_FILE, TUNING_DIR

log = logging.getLogger(__name__)

GRID_RANKING, GRID_CURVES, STUDY_RANKING = (
    "grid_ranking.csv",
    "grid_curves.csv",
    "study_ranking.csv",
)
MEASUREMENT, FIGURE, PAGE = "measurement.json", "tuning.png", "README.md"
GRID_BOOTSTRAP = "grid_bootstrap.csv"  # the grid's ranking with its seeds resampled
BOOTSTRAP_REPS = 200
TOP = 3  # the goal: a top-3 setting of the grid


def parse_setting(label: str) -> dict[str, str]:
    """``"a=1,b=2"`` (a sweep report's setting) → ``{"a": "1", "b": "2"}``."""
    return dict(item.split("=", 1) for item in label.split(",") if item)


def key_of(label: str, dims: Sequence[str]) -> tuple[str, ...]:
    """The values of the searched dimensions in a setting's label."""
    values = parse_setting(label)
    return tuple(values.get(d, "") for d in dims)


# ------------------------------------------------------------------------ reading the two sweeps


def collect(
    grid_dir: Path,
    study_dir: Path,
    study: str | None,
    out: Path,
    made_with: str,
    bootstrap: int = BOOTSTRAP_REPS,
) -> None:
    """Rank the grid, read the study, and write the measurement's files to ``out``."""
    criterion = Criterion()
    grid = load_sweep(grid_dir)
    ranking = rank_settings(grid, criterion)
    finished = grid.metrics[grid.metrics.job.isin(grid.jobs.job[grid.jobs.status == FINISHED])]
    per_seed = finished.dropna(subset=[criterion.metric]).groupby(["setting", "job"])
    seed_areas = per_seed.apply(
        lambda g: normalized_area(g[criterion.x].to_numpy(float), g[criterion.metric].to_numpy()),
        include_groups=False,
    )
    spread = seed_areas.groupby("setting").agg(["std", "count"])
    ranking["auc_seed_std"] = ranking.setting.map(spread["std"])
    curves = [
        seed_mean_curve(group, criterion.metric, criterion.x).reset_index().assign(setting=label)
        for label, group in finished.groupby("setting")
    ]
    out.mkdir(parents=True, exist_ok=True)
    ranking.to_csv(out / GRID_RANKING, index=False)
    boot = bootstrap_ranks(grid, bootstrap)  # settings as their row in grid_ranking.csv
    row_of = {label: i for i, label in enumerate(ranking.setting)}
    boot.assign(setting=boot.setting.map(row_of)).rename(columns={"setting": "grid_row"}).to_csv(
        out / GRID_BOOTSTRAP, index=False
    )
    pd.concat(curves, ignore_index=True).to_csv(out / GRID_CURVES, index=False)
    grid_steps = int(grid.metrics.groupby("job").env_steps.max().sum())
    tuning = study_dir / TUNING_DIR
    names = (
        [p.name for p in tuning.iterdir() if (p / TRIALS_FILE).exists()] if tuning.is_dir() else []
    )
    name = study or (names[0] if len(names) == 1 else None)
    if name is None:
        raise SweepReportError(f"{tuning}: give --study, one of {sorted(names)}")
    trials = pd.read_csv(tuning / name / TRIALS_FILE, dtype=str)
    trials.to_csv(out / TRIALS_FILE, index=False)
    study_ranking = pd.read_csv(tuning / name / "report" / "ranking.csv")
    study_ranking.to_csv(out / STUDY_RANKING, index=False)
    record = {
        "grid_dir": str(grid_dir),
        "study_dir": str(study_dir),
        "study": name,
        "grid_settings": len(ranking),
        "grid_jobs": len(grid.jobs),
        "grid_env_steps": grid_steps,
        "criterion": ranking.attrs["criterion"],
        "made_with": made_with,
    }
    (out / MEASUREMENT).write_text(json.dumps(record, indent=1) + "\n")


def bootstrap_ranks(grid: Sweep, reps: int, seed: int = 0) -> pd.DataFrame:
    """The grid's ranking redone ``reps`` times, each setting's seeds drawn with replacement
    from its finished seeds: how much of the ranking is the seeds' noise. One row per
    repetition and setting (``rep``, ``setting``, ``rank``)."""
    rng = np.random.default_rng(seed)
    finished = grid.jobs[grid.jobs.status == FINISHED]
    by_job = dict(tuple(grid.metrics.groupby("job")))
    out = []
    for rep in range(reps):
        jobs, metrics = [], []
        for _, members in finished.groupby("setting"):
            for i, job in enumerate(rng.choice(members.job.to_numpy(), size=len(members))):
                name = f"{job}#{i}"
                jobs.append(members[members.job == job].assign(job=name))
                metrics.append(by_job[job].assign(job=name))
        table = pd.concat(jobs, ignore_index=True)
        table.attrs = grid.jobs.attrs
        sample = Sweep(root=grid.root, jobs=table, metrics=pd.concat(metrics, ignore_index=True))
        ranking = rank_settings(sample)
        out.append(ranking[["setting", "rank"]].assign(rep=rep))
    return pd.concat(out, ignore_index=True)


# ------------------------------------------------------------------------ the measurement


def random_search_rank(n: int, k: int) -> tuple[float, float]:
    """For k distinct settings drawn at random from n: the expected best rank, and the
    chance that one of them is in the top ``TOP``."""
    if k <= 0:
        return math.nan, 0.0
    k = min(k, n)
    p_top = 1.0 - math.comb(n - TOP, k) / math.comb(n, k) if n - TOP >= k else 1.0
    return (n + 1) / (k + 1), p_top


def measure(out: Path) -> dict[str, Any]:
    """The measurement from the files :func:`collect` wrote."""
    record = json.loads((out / MEASUREMENT).read_text())
    grid = pd.read_csv(out / GRID_RANKING, dtype={"setting": str})
    trials = pd.read_csv(out / TRIALS_FILE, dtype=str)
    study_ranking = pd.read_csv(out / STUDY_RANKING, dtype={"setting": str})
    dims = list(trials.columns[2 : list(trials.columns).index("iterations")])
    ranked = grid.dropna(subset=["rank"])  # a setting with no finished seed has no rank
    grid_rank = {
        key_of(s, dims): int(r) for s, r in zip(ranked.setting, ranked["rank"], strict=True)
    }
    trials["grid_rank"] = [
        grid_rank.get(tuple(row[d] for d in dims)) for _, row in trials.iterrows()
    ]
    trials["value"] = pd.to_numeric(trials.value)
    trials[ENV_STEPS] = pd.to_numeric(trials[ENV_STEPS]).fillna(0).astype(int)
    trials["spent"] = trials[ENV_STEPS].cumsum()
    complete = trials[trials.state == "complete"]
    best_so_far, best_value, ranks = [], -math.inf, None
    for row in trials.itertuples():
        if row.state == "complete" and row.value > best_value:
            best_value, ranks = row.value, row.grid_rank
        best_so_far.append(ranks)
    trials["best_so_far_grid_rank"] = best_so_far
    found = study_ranking.dropna(subset=["rank"]).sort_values("rank").setting.iloc[0]
    found_key = key_of(found, dims)
    n = int(record["grid_settings"])
    spent = int(trials[ENV_STEPS].sum())
    per_setting = record["grid_env_steps"] / n
    distinct = complete[complete[SAME_AS].isna()]
    k_same_steps = int(spent // per_setting)
    boot = pd.read_csv(out / GRID_BOOTSTRAP)
    boot["setting"] = grid.setting.to_numpy()[boot.grid_row.to_numpy()]
    boot_key = boot.setting.map(lambda s: key_of(s, dims))
    found_ranks = boot["rank"][boot_key == found_key]
    first = grid.sort_values("rank").setting.iloc[0]
    first_ranks = boot["rank"][boot.setting == first]
    expected, p_top = random_search_rank(n, k_same_steps)
    return {
        **record,
        "dims": dims,
        "trials": trials,
        "found": dict(zip(dims, found_key, strict=True)),
        "found_grid_rank": grid_rank.get(found_key),
        "unranked": len(grid) - len(ranked),
        "optuna_best_grid_rank": complete.loc[complete.value.idxmax(), "grid_rank"],
        "study_env_steps": spent,
        "share": spent / record["grid_env_steps"],
        "n_trials": len(trials),
        "states": trials.state.value_counts().to_dict(),
        "repeats": int(trials[SAME_AS].notna().sum()),
        "distinct_complete": len(distinct),
        "best_complete_grid_rank": complete.grid_rank.min(),
        "random_k": k_same_steps,
        "random_expected_rank": expected,
        "random_p_top": p_top,
        "bootstrap_reps": int(boot.rep.nunique()),
        "found_rank_interval": (
            tuple(np.percentile(found_ranks, [2.5, 50, 97.5]))
            if len(found_ranks)
            else (math.nan,) * 3
        ),
        "found_p_top": float((found_ranks <= TOP).mean()),
        "first_p_top": float((first_ranks <= TOP).mean()),
        "grid": grid,
    }


# ------------------------------------------------------------------------ the figure and the page


def plot(out: Path, m: dict[str, Any]) -> Path:
    fig, axes = figure_grid(1, 2, (5.5, 3.8))
    ax = axes[0, 0]
    t = m["trials"]
    shown = t.dropna(subset=["best_so_far_grid_rank"])
    ax.step(
        shown.spent / 1e6,
        shown.best_so_far_grid_rank,
        where="post",
        label="study: best trial so far",
    )
    for state, marker in (("complete", "o"), ("pruned", "x")):
        sel = t[(t.state == state) & t.grid_rank.notna()]
        ax.scatter(sel.spent / 1e6, sel.grid_rank, marker=marker, alpha=0.6, label=f"{state} trial")
    ax.axhline(TOP + 0.5, color="grey", ls=":", label=f"top {TOP}")
    ax.axvline(
        m["grid_env_steps"] / 5e6, color="grey", ls="--", label="1/5 of the grid's env steps"
    )
    ax.set_xlabel("env steps the study spent (millions)")
    ax.set_ylabel(f"rank in the full grid ({m['grid_settings']} settings)")
    ax.invert_yaxis()
    ax.grid(alpha=0.3)
    ax = axes[0, 1]
    curves = pd.read_csv(out / GRID_CURVES, dtype={"setting": str})
    grid = m["grid"]
    best = grid.sort_values("rank").setting.iloc[0]
    found = next(s for s in grid.setting if key_of(s, m["dims"]) == tuple(m["found"].values()))
    for _, c in curves.groupby("setting"):
        ax.plot(c.env_steps / 1e3, c.value, color="lightgrey", lw=0.8)
    for label, colour, name in (
        (best, "C3", "the grid's rank 1"),
        (found, "C0", "the study's setting"),
    ):
        c = curves[curves.setting == label]
        ax.plot(c.env_steps / 1e3, c.value, color=colour, lw=2, label=name)
    ax.set_xlabel("env steps per seed (thousands)")
    ax.set_ylabel("seed-mean eval_return")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize="small", title="grey: the grid's other settings")
    return save_figure(
        fig, out / FIGURE, "A TPE study with pruning against the full grid", axes[0, 0]
    )


def page(out: Path, m: dict[str, Any]) -> str:
    dims = m["dims"]
    found = ", ".join(f"{k}={v}" for k, v in m["found"].items())
    grid = m["grid"]
    top = grid.sort_values("rank").head(5)
    shown = [
        "rank",
        *[d for d in dims if d in grid],
        "converged_env_steps",
        "auc_eval_return",
        "auc_seed_std",
        "final_eval_return",
        "seeds",
    ]
    states = ", ".join(f"{v} {k}" for k, v in m["states"].items())
    lo_med_hi = m["found_rank_interval"]
    random = f"random search, same env steps ({m['random_k']} full settings)"
    rows = pd.DataFrame(
        [
            (
                "settings in the grid (unranked: no finished seed)",
                f"{m['grid_settings']} ({m['unranked']})",
            ),
            ("grid: runs, env steps", f"{m['grid_jobs']}, {m['grid_env_steps']:,}"),
            (
                "study: trials (states)",
                f"{m['n_trials']} ({states}; {m['repeats']} repeats of a setting)",
            ),
            (
                "study: env steps, share of the grid's",
                f"{m['study_env_steps']:,}, {m['share']:.1%}",
            ),
            ("the study's setting (its report's rank 1)", found),
            ("its rank in the grid", f"{m['found_grid_rank']} of {m['grid_settings']}"),
            (
                f"its rank with the grid's seeds resampled ({m['bootstrap_reps']} times): "
                f"median [95 % interval], P(top {TOP})",
                f"{lo_med_hi[1]:.0f} [{lo_med_hi[0]:.0f}, {lo_med_hi[2]:.0f}], "
                f"{m['found_p_top']:.0%}",
            ),
            (
                f"the grid's own rank 1, seeds resampled: P(top {TOP})",
                f"{m['first_p_top']:.0%}",
            ),
            ("rank of Optuna's best trial (largest value)", m["optuna_best_grid_rank"]),
            ("best grid rank among its complete trials", m["best_complete_grid_rank"]),
            (
                f"{random}: expected best rank, P(top {TOP})",
                f"{m['random_expected_rank']:.1f}, {m['random_p_top']:.0%}",
            ),
        ],
        columns=["measure", "value"],
    )
    trial_cols = ["trial", "state", *dims, "iterations", "value", ENV_STEPS, SAME_AS, "grid_rank"]
    body = (
        f"{m['made_with']}\n\n"
        f"Criterion of both rankings: {m['criterion']}.\n\n"
        + image("tuning", out / FIGURE)
        + "\n"
        + section("The measurement", markdown_table(rows), 2)
        + "\n"
        + section("The grid's top 5", markdown_table(top[shown]), 2)
        + "\n"
        + section("The study's trials", markdown_table(m["trials"][trial_cols]), 2)
        + "\nRebuild this page: `python -m rmsprl.analysis.tuning_study --rebuild "
        + f"{out}`.\n"
    )
    return section("Tuning: a TPE study with pruning against the full grid", body, 1)


def write(out: Path) -> list[Path]:
    m = measure(out)
    figure = plot(out, m)
    (out / PAGE).write_text(page(out, m))
    return [figure, out / PAGE]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rmsprl.analysis.tuning_study", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("grid_dir", nargs="?", type=Path, help="the grid, run in full")
    parser.add_argument(
        "study_dir", nargs="?", type=Path, help="the same grid, searched by hydra/sweeper=tpe"
    )
    parser.add_argument("--study", help="the study's name (default: the only one there)")
    parser.add_argument("--out", type=Path, help="where to write")
    parser.add_argument(
        "--made-with", default="", help="how the two sweeps were made (the page's first paragraph)"
    )
    parser.add_argument(
        "--bootstrap",
        type=int,
        default=BOOTSTRAP_REPS,
        help="resamples of the grid's seeds (default: %(default)s)",
    )
    parser.add_argument(
        "--rebuild", type=Path, metavar="DIR", help="rewrite DIR's figure and page from its files"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    if args.rebuild is not None:
        out = args.rebuild
    elif args.grid_dir is None or args.study_dir is None or args.out is None:
        parser.error("give GRID_DIR STUDY_DIR --out DIR, or --rebuild DIR")
    else:
        out = args.out
        try:
            collect(args.grid_dir, args.study_dir, args.study, out, args.made_with, args.bootstrap)
        except SweepReportError as err:
            print(f"tuning_study: {err}", file=sys.stderr)
            return 2
    for path in write(out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
