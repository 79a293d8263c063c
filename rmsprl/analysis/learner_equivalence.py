"""Does the seed-batched SAC learn as SB3's SAC does? The same settings, N seeds each.

    python -m rmsprl.analysis.learner_equivalence --no-run --out DIR
    python -m rmsprl.analysis.learner_equivalence --runs SB3_SWEEP_DIR BATCHED_SWEEP_DIR --out DIR

The report of a learner-equivalence study: the curves of ``DIR/curves.csv`` (one row per
learner, seed and evaluation), made by ``bench/learner_equivalence.py`` (which trains both
learners on ``conf/learner_study/<study>.yaml``) or read here from the app's runs of one setting
(``--runs``). This module only reads; it trains nothing. Writes ``equivalence.png`` (mean and
95 % t-interval across seeds per learner) and ``README.md``: per learner the final return and
the normalised area under the return curve (mean, std, min/median/max over seeds) and the test
of the two learners on each (Welch's, or Mann–Whitney's for success rates).
Where the curves have evaluation success, the page also times each seed's take-off (the first
evaluation at 50 % and at 90 %) and tests how often (Fisher) and how soon (Mann–Whitney) the two
learners' seeds got there, and the figure has a panel of the share of seeds that had; a table
shows every run's success and return at a few evaluations.
``--no-run`` rebuilds the figure and the page from an existing ``curves.csv``.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import OmegaConf
from scipy import stats as scipy_stats

from rmsprl.analysis.comparisons import mean_effect, rank_effect
from rmsprl.analysis.markdown import markdown_table
from rmsprl.analysis.plots import LineStyle, plot_band
from rmsprl.analysis.stats import (
    first_at_or_above,
    median_reached,
    normalized_area,
    reach_time_test,
    reached_count_test,
)
from rmsprl.rundir import atomic

log = logging.getLogger(__name__)

CURVES_FILE = "curves.csv"
LEARNERS = {"sb3_sac": "SB3 SAC (one seed at a time)", "batched_sac": "seed-batched SAC (group)"}


# The curves a report shows, where present: evaluation first, then training on the curriculum.
METRICS = {
    "eval_return": "evaluation return",
    "eval_success": "evaluation success",
    "train_return": "training return (curriculum contexts)",
    "train_success": "training success (curriculum contexts)",
    "kl_to_target": "KL from the curriculum to the target",  # how far the teacher has gone
}
BOUNDS = {"eval_success": (0.0, 1.0), "train_success": (0.0, 1.0), "kl_to_target": (0.0, None)}


SUCCESS_METRICS = ("eval_success", "train_success")  # rates that tie at 0 and 1: rank-tested


def summarise(curves: pd.DataFrame, metric: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per learner and seed the final value of ``metric`` and the normalised area under its
    curve; per learner their mean, std, min/median/max; the test of the two learners and the
    group's shift against SB3 with its 95 % interval: for a success rate Mann–Whitney's exact
    test and the Hodges–Lehmann shift (success rates tie, and often have no variance), else
    Welch's test and the difference of means (the rank test where a side has no variance)."""
    per_seed = []
    for (learner, seed), run in curves.dropna(subset=[metric]).groupby(["learner", "seed"]):
        run = run.sort_values("env_steps")
        per_seed.append(
            {
                "learner": learner,
                "seed": seed,
                "final": run[metric].iloc[-1],
                "area": normalized_area(run.env_steps, run[metric]),
            }
        )
    seeds = pd.DataFrame(per_seed)
    effect = rank_effect if metric in SUCCESS_METRICS else mean_effect
    rows = []
    for measure in ("final", "area"):
        groups = {name: seeds[seeds.learner == name][measure].to_numpy() for name in LEARNERS}
        e = effect(groups["sb3_sac"], groups["batched_sac"])
        for name, values in groups.items():
            group = name == "batched_sac"
            rows.append(
                {
                    "measure": f"final {METRICS[metric]}" if measure == "final" else "area / span",
                    "learner": LEARNERS[name],
                    "seeds": len(values),
                    "mean": values.mean(),
                    "std": values.std(ddof=1) if len(values) > 1 else np.nan,
                    "min": values.min(),
                    "median": np.median(values),
                    "max": values.max(),
                    "test": e.test if group else "",
                    "p": e.p if group else np.nan,
                    "group − SB3": e.shift if group else np.nan,
                    "95 % CI": f"[{e.low:.3g}, {e.high:.3g}]" if group and np.isfinite(e.p) else "",
                }
            )
    return seeds, pd.DataFrame(rows)


MILESTONES = (0.5, 0.9)  # evaluation success levels whose first crossing is timed
COLORS = {"sb3_sac": "tab:blue", "batched_sac": "tab:orange"}


def _time_axis(curves: pd.DataFrame) -> str:
    """The column take-offs are timed in: iterations where the curves have them, else env steps."""
    return (
        "iteration" if "iteration" in curves and curves["iteration"].notna().all() else "env_steps"
    )


def milestones(curves: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """When each seed's evaluation success first reached 50 % and 90 %, and per learner and
    level: how many seeds reached it, the median (a seed that never did counts as later than
    every one that did), the first and last, Fisher's exact test of the two learners' counts
    and Mann–Whitney's two-sided test of their times (never reached: later than all).

    Success on a sparse task is close to all or nothing per seed, so the time it takes off is
    what the learners differ in, not its level at the end; a Welch test of final success sees
    a handful of 0s and 1s. Times are iterations where the curves have them, else env steps."""
    x = _time_axis(curves)
    evaluated = curves.dropna(subset=["eval_success"])
    per_seed = []
    for (learner, seed), run in evaluated.groupby(["learner", "seed"]):
        run = run.sort_values(x)
        row = {"learner": learner, "seed": seed, "last evaluated": run[x].iloc[-1]}
        for level in MILESTONES:
            row[f"{x} at {level:.0%}"] = first_at_or_above(run[x], run.eval_success, level)
        per_seed.append(row)
    seeds = pd.DataFrame(per_seed)
    rows = []
    for level in MILESTONES:
        column = f"{x} at {level:.0%}"
        times = {name: seeds[seeds.learner == name][column].to_numpy() for name in LEARNERS}
        count_p = reached_count_test(times["sb3_sac"], times["batched_sac"])
        time_p = reach_time_test(times["sb3_sac"], times["batched_sac"])
        for name, t in times.items():
            hit = t[np.isfinite(t)]
            group = name == "batched_sac"
            rows.append(
                {
                    "level": f"{level:.0%}",
                    "learner": LEARNERS[name],
                    "seeds": len(t),
                    "reached": len(hit),
                    f"median {x}": median_reached(t),
                    f"first {x}": hit.min() if len(hit) else np.nan,
                    f"last {x}": t.max() if len(hit) == len(t) else np.nan,
                    "Fisher p (counts)": count_p if group else np.nan,
                    "Mann–Whitney p (times)": time_p if group else np.nan,
                }
            )
    return seeds, pd.DataFrame(rows)


SHORT_NAMES = {"sb3_sac": "SB3", "batched_sac": "group"}


def per_run_evaluations(curves: pd.DataFrame, rows: int = 8) -> pd.DataFrame:
    """Every run's evaluation success (and return) at about ``rows`` evaluations, evenly spaced
    and ending at the last one: one column per learner and seed (``—``: not evaluated there,
    a run that has not got so far)."""
    x = _time_axis(curves)
    evaluated = curves.dropna(subset=["eval_success"])
    times = np.sort(evaluated[x].unique())
    every = -(-len(times) // rows)
    shown = times[::-1][::every][::-1]
    table = pd.DataFrame({x.replace("_", " "): shown})
    for name in LEARNERS:
        for seed, run in evaluated[evaluated.learner == name].groupby("seed"):
            at = run.set_index(x)
            cells = []
            for t in shown:
                if t not in at.index:
                    cells.append("—")
                    continue
                cell = f"{at.at[t, 'eval_success']:.0%}"
                if "eval_return" in at and np.isfinite(at.at[t, "eval_return"]):
                    cell += f" ({at.at[t, 'eval_return']:.2f})"
                cells.append(cell)
            table[f"{SHORT_NAMES[name]} {seed}"] = cells
    return table


def plot_metric(curves: pd.DataFrame, metric: str, ax: Any) -> Any:
    """Per learner the mean of ``metric`` over seeds and its 95 % t-interval, on ``ax``."""
    for name, label in LEARNERS.items():
        table = curves[curves.learner == name].dropna(subset=[metric]).groupby("env_steps")
        mean, std, n = table[metric].mean(), table[metric].std(ddof=1), table[metric].count()
        half = scipy_stats.t.ppf(0.975, np.maximum(n - 1, 1)) * std / np.sqrt(n)
        lower, upper = BOUNDS.get(metric, (None, None))  # an interval stays where values can be
        low, high = (mean - half).clip(lower, upper), (mean + half).clip(lower, upper)
        style = LineStyle(label=f"{label}, n={int(n.max())}", color=COLORS[name], linestyle="-")
        plot_band(mean.index, mean, low, high, style, ax=ax)
    ax.set_xlabel("env steps per seed")
    ax.set_ylabel(METRICS[metric])
    ax.grid(alpha=0.3)
    return ax


def plot_reached(curves: pd.DataFrame, ax: Any) -> Any:
    """Per learner and level the share of seeds whose evaluation success has reached the level
    by each evaluation (a step curve, 0 to 1), on ``ax``: when the learners take off."""
    seeds, _ = milestones(curves)
    x = _time_axis(curves)
    grid = np.sort(curves.dropna(subset=["eval_success"])[x].unique())
    for name, label in LEARNERS.items():
        mine = seeds[seeds.learner == name]
        for level, style in zip(MILESTONES, ("--", "-"), strict=True):
            times = mine[f"{x} at {level:.0%}"].to_numpy()
            share = [(times <= g).mean() for g in grid]  # NaN (never) is never <= g
            ax.step(grid, share, where="post", color=COLORS[name], linestyle=style,
                    label=f"{label}: {level:.0%}, n={len(times)}")  # fmt: skip
    ax.set_xlabel(x.replace("_", " "))
    ax.set_ylabel("share of seeds that reached the level")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title("evaluation success first at 50 % (dashed) and 90 % (solid)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def metrics_of(curves: pd.DataFrame) -> list[str]:
    return [m for m in METRICS if m in curves and curves[m].notna().any()]


def report(curves: pd.DataFrame, out: Path, title: str, intro: str) -> str:
    """The figure (one panel per metric) and the page's Markdown."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = metrics_of(curves)
    panels = len(metrics) + ("eval_success" in metrics)
    cols = min(2, panels)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.0 * cols, 4.2 * rows), squeeze=False)
    for metric, ax in zip(metrics, axes.flat, strict=False):
        plot_metric(curves, metric, ax)
    if "eval_success" in metrics:
        plot_reached(curves, axes.flat[len(metrics)])
    for ax in axes.flat[panels:]:
        ax.set_visible(False)
    axes[0][0].legend()
    fig.suptitle(f"{title}: mean and 95 % t-interval over seeds")
    fig.tight_layout()
    fig.savefig(out / "equivalence.png", dpi=110)
    plt.close(fig)
    page = f"# Learner equivalence: {title}\n\n{intro}\n\n![curves](equivalence.png)\n"
    for metric in metrics:
        seeds, table = summarise(curves, metric)
        page += f"\n## {METRICS[metric]}\n\n{markdown_table(table)}\n\nPer seed:\n\n"
        page += markdown_table(seeds) + "\n"
    if "eval_success" in metrics:
        seeds, table = milestones(curves)
        page += (
            "\n## when evaluation success first reached 50 % and 90 %\n\n"
            f"{markdown_table(table)}\n\nA seed that never reached the level counts as later "
            "than every seed that did (`inf` median: half of the seeds or more never did; no "
            "last: some seed never did). Fisher's exact test asks whether the two learners' "
            "seeds reached it as often, Mann–Whitney's U test (two-sided, exact permutations) "
            "whether they reached it as soon.\n\nPer seed (empty: never):\n\n"
            + markdown_table(seeds)
            + "\n"
        )
        page += (
            "\n## evaluation success (and return) per run\n\n"
            + markdown_table(per_run_evaluations(curves))
            + "\n"
        )
    return page


def read_app_runs(
    sweep_dirs: dict[str, Path],
    until_iteration: int | None = None,
    short: list[str] | None = None,
) -> pd.DataFrame:
    """The metrics of the app's runs under each learner's directory, as curves: every
    ``metrics.csv`` below it whose path has a ``seed<N>`` folder (a sweep's
    ``<case>/<teacher>/<budget>/seed<N>/…`` or a results folder's ``seed<N>/``).

    With ``until_iteration`` the curves stop at that iteration, so that runs of different
    lengths are compared at the same budget; a run that has not reached it is refused, since
    its last value would pass for a final one, unless ``short`` is a list: then the run is
    left out and named in it (``learner seed N: K iterations``)."""
    from rmsprl.rundir.layout import METRICS_FILE, read_rows

    rows = []
    for learner, root in sweep_dirs.items():
        paths = sorted(
            p
            for p in Path(root).rglob(METRICS_FILE)
            if any(_seed_of(q) for q in p.parts) and not atomic.is_leftover(p.relative_to(root))
        )
        if not paths:
            raise ValueError(f"--runs {root}: no run (seed<N>/…/{METRICS_FILE}) below it")
        seen: dict[int, Path] = {}
        for path in paths:
            seed = next(s for s in map(_seed_of, reversed(path.parts)) if s)
            if seed in seen:  # two copies of a seed would count it twice
                raise ValueError(f"--runs {root}: two runs of seed {seed}: {seen[seed]}, {path}")
            seen[seed] = path
            run = read_rows(path)
            if until_iteration is not None:
                last = max((int(r["iteration"]) for r in run), default=0)
                if last < until_iteration and short is not None:
                    short.append(f"{LEARNERS[learner]} seed {seed}: {last} iterations")
                    continue
                if last < until_iteration:
                    raise ValueError(
                        f"--until-iteration {until_iteration}: {path} has {last} iterations"
                        " (--leave-out-short leaves such runs out)"
                    )
                run = [r for r in run if r["iteration"] <= until_iteration]
            rows += [{"learner": learner, "seed": seed, **r} for r in run]
        if not any(row["learner"] == learner for row in rows):
            raise ValueError(f"--runs {root}: no run has reached iteration {until_iteration}")
    return pd.DataFrame(rows)


def _seed_of(folder: str) -> int | None:
    """N for a folder named ``seed<N>``, else None."""
    digits = folder[4:]
    return int(digits) if folder.startswith("seed") and digits.isdigit() else None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", nargs="?", default="pendulum", help="conf/learner_study/<name>")
    parser.add_argument("--out", type=Path, default=None, help="default results/learner_<study>")
    parser.add_argument("--no-run", action="store_true", help="report an existing curves.csv")
    parser.add_argument(
        "--runs",
        nargs=2,
        type=Path,
        metavar=("SB3_SWEEP_DIR", "BATCHED_SWEEP_DIR"),
        help="instead of a study: the app's runs of one setting with learner=sac and with "
        "learner=batched_sac, under these two multirun directories",
    )
    parser.add_argument(
        "--title", default="app runs", help="with --runs: the setting, for the page's title"
    )
    parser.add_argument(
        "--made-with",
        default="",
        help="with --runs: the commands that made the runs, for the page (Markdown)",
    )
    parser.add_argument(
        "--until-iteration",
        type=int,
        default=None,
        metavar="N",
        help="with --runs: compare the curves up to iteration N (every run must have reached it)",
    )
    parser.add_argument(
        "--leave-out-short",
        action="store_true",
        help="with --until-iteration: leave out the runs that have not reached it (the page "
        "names them) instead of refusing them",
    )
    args = parser.parse_intermixed_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.until_iteration is not None and (args.runs is None or args.until_iteration < 1):
        parser.error("--until-iteration: a positive iteration, and only with --runs")
    if args.leave_out_short and args.until_iteration is None:
        parser.error("--leave-out-short: only with --until-iteration")
    out = args.out or Path("results") / f"learner_{args.study}"
    record = out / "study.yaml"  # what the curves were made with, and the wall times
    if args.runs is not None:
        dirs = dict(zip(("sb3_sac", "batched_sac"), args.runs, strict=True))
        try:
            left_out: list[str] = []
            curves = read_app_runs(
                dirs, args.until_iteration, left_out if args.leave_out_short else None
            )
        except ValueError as err:
            parser.error(str(err))
        out.mkdir(parents=True, exist_ok=True)
        curves.to_csv(out / CURVES_FILE, index=False)
        made = {
            "study": args.title,
            "runs": [str(p) for p in args.runs],
            "made_with": args.made_with,
            "until_iteration": args.until_iteration,
            "left_out": left_out,
        }
        OmegaConf.save(made, record)
    elif not args.no_run:
        parser.error(
            "give --no-run (rebuild from curves.csv) or --runs; the study itself trains: "
            "python bench/learner_equivalence.py (make learner-equivalence)"
        )
    made = OmegaConf.load(record)
    curves = pd.read_csv(out / CURVES_FILE)
    if "settings" in made:
        intro = (
            "SB3's SAC and the seed-batched SAC (`rmsprl/learners/batched_sac/`, `seed_axis=map`) "
            f"with the settings below (`conf/learner_study/{made.study}.yaml`). Rebuild: "
            f"`python -m rmsprl.analysis.learner_equivalence {made.study} --no-run --out {out}`."
            "\n\n"
            + "".join(f"- {LEARNERS[k]}: {v:.0f} s of wall time\n" for k, v in made.wall_s.items())
        )
        title = str(made.study)
    else:
        until = made.get("until_iteration")
        intro = (
            "The app's runs of one setting with `learner=sac` and `learner=batched_sac`, "
            f"their metrics in `{CURVES_FILE}`"
            + (f", up to iteration {until} (final values are iteration {until}'s)" if until else "")
            + f". {made.made_with}\n\nRebuild this page: `python -m "
            f"rmsprl.analysis.learner_equivalence --no-run --out {out}`."
        )
        if made.get("left_out"):
            intro += (
                f"\n\n**Left out, short of iteration {until}** (`--leave-out-short`): "
                + "; ".join(made.left_out)
                + "."
            )
        title = str(made.study)
    page = report(curves, out, title, intro)
    if "settings" in made:
        page += f"\nSettings (`study.yaml`):\n\n```yaml\n{OmegaConf.to_yaml(made.settings)}```\n"
    (out / "README.md").write_text(page)
    log.info("wrote %s", out / "README.md")


if __name__ == "__main__":
    main()
