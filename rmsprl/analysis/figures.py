"""Figures 2–5 and Tables 4–5 of the supplement, and the published-variant comparison, from runs.

``python -m rmsprl.analysis.figures fig2 --budget quick --seeds 3 -- hydra/launcher=joblib``
launches the runs an experiment needs (every method × seed, one Hydra multirun per case: the
arguments after ``--`` go to it), waits for them, and then reads every run back, aggregates
across seeds (median and interquartile range) and writes, under ``results/<budget>/``:

- ``<experiment>*.png``: the figures;
- ``<experiment>.md``: the experiment's section — figures, tables, Welch's t-tests between
  RM-guided SPRL and every other method on the final performance, and which runs it used;
- ``README.md``: the report page, every experiment done so far with the budget, the seeds and
  the commit they came from.

Runs live where single runs live (``outputs/<case>/<teacher>/<budget>/seed<n>``), so finished
runs are reused and unfinished ones resume: an interrupted ``make fig2`` picks up where it
stopped. ``--no-launch`` only aggregates what is there.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import logging
import math
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from rmsprl import CONF_DIR
from rmsprl.analysis.runs import (
    Run,
    final_values,
    find_runs,
    seed_quantiles,
    welch_tests,
)
from rmsprl.analysis.sweep_report import markdown_table
from rmsprl.provenance import git_commit
from rmsprl.run_files import saved_config

log = logging.getLogger(__name__)

REFERENCE = "rm_sprl"
METHODS = {  # teacher config → the name in the supplement's figures
    "default": "Default",
    "default_star": "Default*",
    "goal_gan": "GoalGAN",
    "alp_gmm": "ALP-GMM",
    "spdl": "SPDL",
    "intermediate_sprl": "Intermediate SPRL",
    "rm_sprl": "RM-guided SPRL",
    "rm_sprl_published": "RM-guided SPRL, published (constant weights)",
}
COLORS = dict(zip(METHODS, plt.get_cmap("tab10").colors, strict=False))
# Markers and dashes too, so lines that coincide (every method at 0 % success early on) stay
# told apart.
MARKERS = dict(zip(METHODS, "osv^Dx*P", strict=False))
DASHES = dict(zip(METHODS, ["-", "--", "-.", ":", "-", "--", "-", ":"], strict=False))
CASE_NAMES = {"two_door": "two-door", "swimmer": "swimmer", "halfcheetah": "half-cheetah"}
ALL_METHODS = tuple(m for m in METHODS if m != "rm_sprl_published")
SELF_PACED = ("spdl", "intermediate_sprl", "rm_sprl")
METRICS = {
    "eval_success": "success rate on target contexts",
    "eval_return": "expected discounted return on target contexts",
}
AXES = {"iteration": "curriculum iteration", "env_steps": "environment steps"}


@dataclass(frozen=True)
class Experiment:
    """A figure or table: the runs it needs and what it makes of them."""

    title: str
    cases: tuple[str, ...]
    teachers: tuple[str, ...]
    products: tuple[Callable[[Experiment, str, dict[str, list[Run]], Path], str], ...]
    metrics: tuple[str, ...] = ("eval_success", "eval_return")  # curves, first = Welch's test
    x: str = "iteration"


# ----------------------------------------------------------------------------- products
# Each product writes its files under ``out`` and returns the Markdown that shows them.


def _label(teacher: str) -> str:
    return METHODS.get(teacher, teacher)


def _plot_band(ax: plt.Axes, line: pd.DataFrame, x: str, teacher: str) -> None:
    """The median (markers every tenth point or so) and the interquartile range shaded."""
    color = COLORS[teacher]
    ax.plot(
        line[x],
        line["median"],
        color=color,
        linestyle=DASHES[teacher],
        marker=MARKERS[teacher],
        markevery=max(1, len(line) // 10),
        markersize=5,
        label=_label(teacher),
    )
    ax.fill_between(line[x], line.q25, line.q75, color=color, alpha=0.18, linewidth=0)


def _save(fig: plt.Figure, handles: list, labels: list[str], path: Path) -> None:
    """Legend under the panels, and nothing clipped."""
    fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3, frameon=False
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def curves(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """One panel per metric: median across seeds over ``exp.x``, the IQR shaded."""
    (case,) = exp.cases
    fig, axes = plt.subplots(1, len(exp.metrics), figsize=(6.4 * len(exp.metrics), 4.6))
    for ax, metric in zip(np.atleast_1d(axes), exp.metrics, strict=True):
        q = seed_quantiles(runs[case], metric, exp.x)
        for teacher in exp.teachers:
            line = q[q.teacher == teacher]
            if not line.empty:
                _plot_band(ax, line, exp.x, teacher)
        ax.set_xlabel(AXES[exp.x])
        ax.set_ylabel(METRICS[metric])
        ax.grid(alpha=0.3)
        if metric == "eval_success":
            ax.set_ylim(-0.03, 1.03)
    handles, labels = np.atleast_1d(axes)[0].get_legend_handles_labels()
    fig.suptitle(f"{exp.title}: median and interquartile range across seeds")
    path = out / f"{name}.png"
    _save(fig, handles, labels, path)
    return f"![{exp.title}]({path.name})\n"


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


def curricula(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Per case: the curricula's mean and variance per coordinate over iterations, target dashed."""
    parts = []
    for panel, case in zip("abcdefgh", exp.cases, strict=False):
        target = run_target(case, runs[case])
        dim = len(target.mean)
        fig, axes = plt.subplots(2, dim, figsize=(4.2 * dim, 6.6), squeeze=False)
        with_variance = [_with_variance(r, dim) for r in runs[case]]
        for i in range(dim):
            for row, (column, label, goal) in enumerate(
                [
                    (f"teacher_mean_{i}", f"mean of c[{i}]", target.mean[i]),
                    (f"teacher_var_{i}", f"variance of c[{i}]", target.covariance[i][i]),
                ]
            ):
                ax = axes[row, i]
                q = seed_quantiles(with_variance, column, "iteration")
                for teacher in exp.teachers:
                    line = q[q.teacher == teacher]
                    if not line.empty:
                        _plot_band(ax, line, "iteration", teacher)
                ax.axhline(goal, color="black", linestyle="--", linewidth=1, label="target")
                if row == 1:
                    ax.set_yscale("log")
                ax.set_xlabel("curriculum iteration")
                ax.set_ylabel(label)
                ax.grid(alpha=0.3)
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.suptitle(f"Curricula, {CASE_NAMES.get(case, case)}: median and IQR across seeds")
        # Figure 5's panels a, b; a comparison's curricula beside its curves.
        path = out / (f"{name}{panel}.png" if len(exp.cases) > 1 else f"{name}_curricula.png")
        _save(fig, handles, labels, path)
        parts.append(f"![Curricula, {CASE_NAMES.get(case, case)}]({path.name})\n")
    return "\n".join(parts)


def _with_variance(run: Run, dim: int) -> Run:
    if f"teacher_std_{dim - 1}" not in run.metrics:
        return run
    extra = {f"teacher_var_{i}": run.metrics[f"teacher_std_{i}"] ** 2 for i in range(dim)}
    return dataclasses.replace(run, metrics=run.metrics.assign(**extra))


def welch(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Welch's t-test of RM-guided SPRL against every other method, on each final metric."""
    (case,) = exp.cases
    rows = []
    for metric in exp.metrics:
        for r in welch_tests(final_values(runs[case], metric), REFERENCE):
            rows.append(
                {
                    "metric": metric,
                    "method": _label(r.teacher),
                    "seeds": r.n,
                    "final mean": r.mean,
                    "final std": r.std,
                    "t (RM-guided − method)": r.t,
                    "p": r.p,
                    "note": r.note,
                }
            )
    table = pd.DataFrame(rows)
    table.to_csv(out / f"{name}_welch.csv", index=False)
    title = f"Welch's t-test, {_label(REFERENCE)} against each method, final values"
    return f"#### {title}\n\n{markdown_table(table, missing='—')}"


# A curriculum has "reached" the target once KL(ρ‖φ) falls below this (nats).
REACHED_KL = 0.01


def curriculum_summary(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Per method: when the curricula reached the target, and where they ended (seed medians)."""
    (case,) = exp.cases
    rows = []
    for teacher in exp.teachers:
        done = [r for r in runs[case] if r.teacher == teacher and r.finished]
        if not done:
            continue
        reached = []
        for r in done:
            hit = r.metrics[r.metrics.kl_to_target <= REACHED_KL]
            reached.append(float(hit.iteration.iloc[0]) if not hit.empty else math.nan)
        last = pd.DataFrame([r.metrics.iloc[-1] for r in done])
        means = [c for c in last.columns if c.startswith("teacher_mean_")]
        stds = [c for c in last.columns if c.startswith("teacher_std_")]
        rows.append(
            {
                "method": _label(teacher),
                "seeds": len(done),
                f"reached KL ≤ {REACHED_KL:g} (seeds)": int(np.isfinite(reached).sum()),
                "at iteration (median)": float(np.nanmedian(reached))
                if np.isfinite(reached).any()
                else math.nan,
                "final KL to target (median)": float(last.kl_to_target.median()),
                "final mean (median)": "("
                + ", ".join(f"{last[c].median():.2f}" for c in means)
                + ")",
                "final std (median)": "("
                + ", ".join(f"{last[c].median():.2f}" for c in stds)
                + ")",
                "failed updates (all seeds)": int(last.failed_updates.fillna(0).sum())
                if "failed_updates" in last
                else 0,
            }
        )
    table = pd.DataFrame(rows)
    table.to_csv(out / f"{name}_curricula.csv", index=False)
    return f"#### The curricula\n\n{markdown_table(table, missing='—')}"


def final_table(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Table 4: per seed, the final policy's discounted return and success rate."""
    (case,) = exp.cases
    rows = []
    for teacher in exp.teachers:
        row: dict[str, object] = {"Algorithm": _label(teacher)}
        ret = {r.seed: r for r in runs[case] if r.teacher == teacher and r.finished}
        for seed, r in sorted(ret.items()):
            last = r.metrics.dropna(subset=["eval_return"]).iloc[-1]
            row[f"Seed {seed}"] = f"{last.eval_return:.2f} {last.eval_success:.0%}"
        rows.append(row)
    table = pd.DataFrame(rows).fillna("—")
    table.to_csv(out / f"{name}.csv", index=False)
    return markdown_table(table, missing="—")


def final_means(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Table 5: per seed, the mean of the final iteration's context distribution."""
    (case,) = exp.cases
    target = run_target(case, runs[case])
    dim = len(target.mean)
    rows = []
    for teacher in exp.teachers:
        row: dict[str, object] = {"Algorithm": _label(teacher)}
        for r in sorted((r for r in runs[case] if r.teacher == teacher), key=lambda r: r.seed):
            if r.finished:
                last = r.metrics.iloc[-1]
                row[f"Seed {r.seed}"] = " ".join(
                    f"{last[f'teacher_mean_{i}']:.2f}" for i in range(dim)
                )
        rows.append(row)
    table = pd.DataFrame(rows).fillna("—")
    table.to_csv(out / f"{name}.csv", index=False)
    goal = ", ".join(f"{m:g}" for m in target.mean)
    return f"{markdown_table(table, missing='—')}\nThe target distribution's mean is ({goal}).\n"


EXPERIMENTS = {
    "fig2": Experiment("Figure 2, two-door", ("two_door",), ALL_METHODS, (curves, welch)),
    "fig3": Experiment(
        "Figure 3, swimmer", ("swimmer",), ALL_METHODS, (curves, welch), ("eval_return",)
    ),
    "fig4": Experiment("Figure 4, half-cheetah", ("halfcheetah",), ALL_METHODS, (curves, welch)),
    "fig5": Experiment(
        "Figure 5, self-paced curricula", ("swimmer", "halfcheetah"), SELF_PACED, (curricula,)
    ),
    "table4": Experiment(
        "Table 4, half-cheetah: final policies",
        ("halfcheetah",),
        ("rm_sprl", "intermediate_sprl"),
        (final_table,),
    ),
    "table5": Experiment(
        "Table 5, half-cheetah: final curriculum means",
        ("halfcheetah",),
        ("rm_sprl", "intermediate_sprl"),
        (final_means,),
    ),
    "compare_published": Experiment(
        "RM-guided SPRL against its published variant, two-door",
        ("two_door",),
        ("rm_sprl", "rm_sprl_published", "intermediate_sprl", "default_star"),
        (curves, curricula, curriculum_summary, welch),
        ("eval_success", "eval_return"),
        x="env_steps",
    ),
}


# ----------------------------------------------------------------------------- launching


def launch(
    exp: Experiment,
    budget: str,
    seeds: Sequence[int],
    runs_root: Path,
    overrides: Sequence[str],
    hydra_args: Sequence[str],
) -> None:
    """Run every unfinished (case, teacher, seed) of ``exp``: one multirun per case."""
    for case in exp.cases:
        todo = find_runs(runs_root, case, exp.teachers, budget, seeds, overrides)
        if all(r.finished for r in todo):
            log.info("%s: all %d runs finished, reusing them", case, len(todo))
            continue
        teachers = sorted({r.teacher for r in todo if not r.finished}, key=exp.teachers.index)
        command = [
            sys.executable,
            "-m",
            "rmsprl",
            "-m",
            f"case={case}",
            f"teacher={','.join(teachers)}",
            f"seed={','.join(str(s) for s in seeds)}",
            f"budget={budget}",
            "runner.progress_bar=false",
            f"hydra.sweep.dir={runs_root}",
            *overrides,
            *hydra_args,
        ]
        log.info(
            "%s: %d of %d runs to do: %s",
            case,
            sum(not r.finished for r in todo),
            len(todo),
            " ".join(command[2:]),
        )
        # A failed job does not stop the others; what finished is reported below.
        subprocess.run(command, check=False)


# ----------------------------------------------------------------------------- report


def _run_commits(runs: Sequence[Run]) -> str:
    """The commits the runs were started at (from their provenance.json)."""
    commits = sorted({r.commit for r in runs if r.commit})
    unrecorded = sum(r.commit is None for r in runs)
    if not commits:
        return "Their commit is not recorded"
    text = "Runs started at commit " + ", ".join(f"`{c}`" for c in commits)
    return text + (f" ({unrecorded} without a record)" if unrecorded else "")


def make_products(
    name: str,
    budget: str,
    seeds: Sequence[int],
    runs_root: Path,
    out: Path,
    overrides: Sequence[str] = (),
) -> str:
    """Read the runs of experiment ``name`` and write its figures and tables; return its section."""
    exp = EXPERIMENTS[name]
    out.mkdir(parents=True, exist_ok=True)
    runs = {
        case: find_runs(runs_root, case, exp.teachers, budget, seeds, overrides)
        for case in exp.cases
    }
    every = [r for case_runs in runs.values() for r in case_runs]
    finished = [r for r in every if r.finished]
    lines = [
        f"## {exp.title}\n",
        f"Budget `{budget}`, seeds {', '.join(map(str, seeds))}; "
        f"{len(finished)} of {len(every)} runs finished. {_run_commits(finished)}; this "
        f"section made {dt.date.today()} at commit `{git_commit()}`"
        + (f"; overrides `{' '.join(overrides)}`" if overrides else "")
        + ".\n",
        f"Reproduce: `make {name} BUDGET={budget} SEEDS={len(seeds)}`.\n",
    ]
    if finished:
        lines += [product(exp, name, runs, out) for product in exp.products]
    unfinished = [r for r in every if not r.finished]
    if unfinished:
        lines.append("Runs left out (not finished):\n")
        lines += [
            f"- `{r.path}`: {r.status}{f' ({r.detail})' if r.detail else ''}" for r in unfinished
        ]
        lines.append("")
    section = "\n".join(lines) + "\n"
    (out / f"{name}.md").write_text(section)
    return section


def write_report(out: Path, budget: str) -> Path:
    """``README.md`` in ``out``: every experiment section made so far, in the supplement's order."""
    sections = [(out / f"{n}.md").read_text() for n in EXPERIMENTS if (out / f"{n}.md").exists()]
    tables = sorted(out.glob("table[123].md"))
    header = (
        f"# rmsprl results, budget `{budget}`\n\n"
        "Every figure shows the median across seeds, the shaded band the interquartile range. "
        "Each section names the seeds and the commit it was made at; `make <section> "
        f"BUDGET={budget}` remakes it, reusing finished runs.\n\n"
    )
    if tables:
        header += "Tables 1–3 (the configs): " + ", ".join(f"[{t.stem}]({t.name})" for t in tables)
        header += "\n\n"
    out.mkdir(parents=True, exist_ok=True)
    path = out / "README.md"
    path.write_text(header + "\n".join(sections))
    return path


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    rest: list[str] = []
    if "--" in argv:
        rest = argv[argv.index("--") + 1 :]
        argv = argv[: argv.index("--")]
    parser = argparse.ArgumentParser(
        description="Launch the runs of a figure or table of the supplement, then plot them.",
        epilog="Arguments after -- go to the multirun: hydra.* ones choose the launcher, the "
        "others are overrides of every run (and part of its directory).",
    )
    parser.add_argument("experiments", nargs="+", help=f"any of {', '.join(EXPERIMENTS)}")
    parser.add_argument("--budget", default="paper", help="quick, long or paper (conf/budget/)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 1..SEEDS (default 3)")
    parser.add_argument("--runs", type=Path, default=Path("outputs"), help="run root")
    parser.add_argument("--out", type=Path, default=None, help="default results/<budget>")
    parser.add_argument("--no-launch", action="store_true", help="only aggregate existing runs")
    args = parser.parse_args(argv)
    unknown = [e for e in args.experiments if e not in EXPERIMENTS]
    if unknown:
        parser.error(
            f"experiments: unknown {', '.join(unknown)}; allowed: {', '.join(EXPERIMENTS)}"
        )
    budgets = sorted(p.stem for p in (CONF_DIR / "budget").glob("*.yaml"))
    if args.budget not in budgets:
        parser.error(f"--budget: {args.budget!r} is not one of {', '.join(budgets)}")
    if args.seeds < 1:
        parser.error(f"--seeds: {args.seeds} is not a positive number of seeds")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    hydra_args = [a for a in rest if a.startswith("hydra")]
    overrides = [a for a in rest if not a.startswith("hydra")]
    seeds = list(range(1, args.seeds + 1))
    out = args.out or Path("results") / args.budget
    for name in args.experiments:
        exp = EXPERIMENTS[name]
        if not args.no_launch:
            launch(exp, args.budget, seeds, args.runs, overrides, hydra_args)
        elif not any(
            r.finished
            for case in exp.cases
            for r in find_runs(args.runs, case, exp.teachers, args.budget, seeds, overrides)
        ):
            log.info("%s: no finished run yet, left out of the report", name)
            continue
        make_products(name, args.budget, seeds, args.runs, out, overrides)
        log.info("%s: wrote %s", name, out / f"{name}.md")
    log.info("report: %s", write_report(out, args.budget))
    return 0


if __name__ == "__main__":
    sys.exit(main())
