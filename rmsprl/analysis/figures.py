"""Figures 2–5 and Tables 4–5 of the supplement, and the published-variant comparison, from runs.

``python -m rmsprl.analysis.figures fig2 --budget quick --seeds 3 -- hydra/launcher=joblib``
launches the runs an experiment needs (every method × seed, one Hydra multirun per case: the
arguments after ``--`` go to it), waits for them, and then reads every run back, aggregates
across seeds (median and interquartile range) and writes, under ``results/<budget>/``:

- ``<experiment>*.png``: the figures;
- ``<experiment>.md``: the experiment's section — figures, tables, the tests of RM-guided SPRL
  (as corrected and as published) against every other method (:mod:`~rmsprl.analysis.comparisons`),
  the verdicts on the paper's claims, and which runs it used;
- ``README.md``: the report page, every experiment done so far with the budget, the seeds and
  the commit they came from.

Runs live where single runs live (``outputs/<case>/<teacher>/<budget>/seed<n>``), so finished
runs are reused and unfinished ones resume: an interrupted ``make fig2`` picks up where it
stopped. ``--no-launch`` only aggregates what is there.

This module is the registry (:data:`EXPERIMENTS`: each experiment's runs and products) and its
command line; the runs are read by :mod:`~rmsprl.analysis.runs`, launched by
:mod:`~rmsprl.analysis.launch`, summarised by :mod:`~rmsprl.analysis.stats`, drawn by
:mod:`~rmsprl.analysis.plots` and written up by :mod:`~rmsprl.analysis.markdown`.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import functools
import logging
import shlex
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rmsprl import CONF_DIR, schema
from rmsprl.analysis import plots
from rmsprl.analysis.comparisons import (
    ALPHA,
    Comparison,
    Family,
    compare,
    comparison_table,
    families,
    mean_effect,
    rank_effect,
)
from rmsprl.analysis.cost import (
    NOT_CONFIRMED,
    STEPS_PER_S,
    confirmed,
    unfinished_cost,
    with_learner,
)
from rmsprl.analysis.launch import launch_runs
from rmsprl.analysis.markdown import bullet_list, image, link, markdown_table, section
from rmsprl.analysis.paper import CLAIMS, SUPPLEMENT_ROW, TABLE4, TABLE5, SupplementTable
from rmsprl.analysis.runs import Run, final_values, find_runs, run_target, seed_quantiles
from rmsprl.analysis.stats import (
    binomial_interval,
    bootstrap_interval,
    count_test,
    first_at_or_above,
    first_at_or_below,
    holm,
    interquartile_mean,
    median_reached,
    nan_median,
)
from rmsprl.rundir.layout import MISSING, saved_config, saved_learner
from rmsprl.rundir.provenance import git_commit

log = logging.getLogger(__name__)

# Where the app's runs are (conf/config.yaml's hydra.sweep.dir), relative to where it runs.
DEFAULT_RUNS = Path("outputs")

# The paper's method, as corrected here and as the published code ran it: each is compared
# with every other method (the claims are about the paper's method, which made its numbers with
# the published estimator).
REFERENCES = ("rm_sprl", "rm_sprl_published")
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
STYLES = plots.method_styles(METHODS)
CASE_NAMES = {"two_door": "two-door", "swimmer": "swimmer", "halfcheetah": "half-cheetah"}
ALL_METHODS = tuple(m for m in METHODS if m != "rm_sprl_published")
SELF_PACED = ("spdl", "intermediate_sprl", "rm_sprl")
METRICS = {
    "eval_success": "success rate on target contexts",
    "eval_return": "expected discounted return on target contexts",
}
AXES = {"iteration": "curriculum iteration", "env_steps": "environment steps"}
SUCCESS_LIMITS = (-0.03, 1.03)  # a success rate's axis, a little beyond [0, 1]


@dataclass(frozen=True)
class Experiment:
    """A figure or table: the runs it needs and what it makes of them."""

    title: str
    cases: tuple[str, ...]
    teachers: tuple[str, ...]
    products: tuple[Callable[[Experiment, str, dict[str, list[Run]], Path], str], ...]
    metrics: tuple[str, ...] = ("eval_success", "eval_return")  # curves and final tests
    x: str = "iteration"
    curriculum_teachers: tuple[str, ...] | None = None  # whose curricula are drawn; None: all


# ----------------------------------------------------------------------------- products
# Each product writes its files under ``out`` and returns the Markdown that shows them.


def _label(teacher: str) -> str:
    return METHODS.get(teacher, teacher)


def curves(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """One panel per metric: median across seeds over ``exp.x``, the IQR shaded."""
    (case,) = exp.cases
    fig, axes = plots.figure_grid(1, len(exp.metrics), (6.4, 4.6))
    for ax, metric in zip(axes[0], exp.metrics, strict=True):
        plots.plot_seed_bands(
            seed_quantiles(runs[case], metric, exp.x),
            exp.x,
            exp.teachers,
            STYLES,
            xlabel=AXES[exp.x],
            ylabel=METRICS[metric],
            ylim=SUCCESS_LIMITS if metric == "eval_success" else None,
            ax=ax,
        )
    title = f"{exp.title}: median and interquartile range across seeds"
    path = plots.save_figure(fig, out / f"{name}.png", title, legend_from=axes[0, 0])
    return image(exp.title, path)


def curricula(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Per case: the curricula's mean and variance per coordinate over iterations, target dashed."""
    teachers = exp.curriculum_teachers or exp.teachers
    parts = []
    for panel, case in zip("abcdefgh", exp.cases, strict=False):
        target = run_target(case, runs[case])
        dim = len(target.mean)
        fig, axes = plots.figure_grid(2, dim, (4.2, 3.3))
        with_variance = [_with_variance(r, dim) for r in runs[case]]
        for i in range(dim):
            for row, (column, label, goal) in enumerate(
                [
                    (f"teacher_mean_{i}", f"mean of c[{i}]", target.mean[i]),
                    (f"teacher_var_{i}", f"variance of c[{i}]", target.covariance[i][i]),
                ]
            ):
                plots.plot_seed_bands(
                    seed_quantiles(with_variance, column, "iteration"),
                    "iteration",
                    teachers,
                    STYLES,
                    xlabel="curriculum iteration",
                    ylabel=label,
                    target=goal,
                    log_y=row == 1,
                    ax=axes[row, i],
                )
        case_name = CASE_NAMES.get(case, case)
        # Figure 5's panels a, b; a comparison's curricula beside its curves.
        path = out / (f"{name}{panel}.png" if len(exp.cases) > 1 else f"{name}_curricula.png")
        title = f"Curricula, {case_name}: median and IQR across seeds"
        plots.save_figure(fig, path, title, legend_from=axes[0, 0])
        parts.append(image(f"Curricula, {case_name}", path))
    return "\n".join(parts)


def _with_variance(run: Run, dim: int) -> Run:
    if f"teacher_std_{dim - 1}" not in run.metrics:
        return run
    extra = {f"teacher_var_{i}": run.metrics[f"teacher_std_{i}"] ** 2 for i in range(dim)}
    return dataclasses.replace(run, metrics=run.metrics.assign(**extra))


def _write_table(table: pd.DataFrame, path: Path) -> str:
    """``table`` as CSV at ``path``; returned as Markdown, ``—`` where a value is missing."""
    table.to_csv(path, index=False)
    return markdown_table(table, missing="—")


def final_tests(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Each reference method (RM-guided SPRL as corrected and as published) against every other
    method on each final metric: the shift and its interval, the test's p, Holm's p across the
    reference's comparisons on the metric. Success rates get the rank test (they tie at 0 and 1,
    and often have no variance), returns Welch's where both sides vary."""
    (case,) = exp.cases
    tables = []
    for metric in exp.metrics:
        finals = final_values(runs[case], metric)
        effect = rank_effect if metric == "eval_success" else mean_effect
        for family in families(exp.teachers, REFERENCES):
            rows = comparison_table(compare(finals, family, effect), _label)
            tables.append(rows.assign(metric=metric)[["metric", *rows.columns]])
    if not tables:  # no reference has finished: the columns, no rows
        empty = comparison_table([], _label)
        tables = [empty.assign(metric=[])[["metric", *empty.columns]]]
    table = pd.concat(tables, ignore_index=True)
    text = _write_table(table, out / f"{name}_final_tests.csv")
    note = (
        "\nTwo-sided tests; the shift is the method's final value minus the reference's "
        "(Hodges–Lehmann: the median of every seed-pair difference, with Moses's "
        "distribution-free 95 % interval; Welch: the difference of means and its interval). "
        f"Holm's correction across each reference's comparisons on a metric; \"higher\" and "
        f'"lower" need its p below {ALPHA:g}. No Welch test where a side has no variance.\n'
    )
    title = "Final values: each method against RM-guided SPRL, as corrected and as published"
    return section(title, text + note, 4)


# The success levels whose first crossing a milestone table reports, and the one a sooner test
# compares methods at.
MILESTONES = (0.5, 0.9)
SOONER_LEVEL = 0.9
BOOTSTRAP_REPS = 2000


def _finished(runs: Sequence[Run], teacher: str) -> list[Run]:
    return sorted((r for r in runs if r.teacher == teacher and r.finished), key=lambda r: r.seed)


def _reached(run: Run, level: float, x: str = "env_steps") -> float:
    """The ``x`` at which ``run``'s evaluation success first reached ``level`` (NaN: never)."""
    m = run.metrics.dropna(subset=["eval_success"])
    return first_at_or_above(m[x], m.eval_success, level)


def _steps(value: float) -> str:
    return "not reached" if not np.isfinite(value) else f"{value / 1e6:.3g} M"


def milestones(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Per method, the env steps at which evaluation success first reached 50 % and 90 %:
    how many seeds reached it, the median over seeds (a seed that never did counts as later than
    every one that did) and the range."""
    (case,) = exp.cases
    rows = []
    for teacher in exp.teachers:
        done = _finished(runs[case], teacher)
        if not done:
            continue
        row: dict[str, object] = {"method": _label(teacher), "seeds": len(done)}
        for level in MILESTONES:
            times = np.array([_reached(r, level) for r in done])
            reached = times[np.isfinite(times)]
            row[f"reached {level:.0%} (seeds)"] = len(reached)
            row[f"{level:.0%}: median"] = _steps(median_reached(times))
            row[f"{level:.0%}: first"] = _steps(reached.min()) if len(reached) else "not reached"
            row[f"{level:.0%}: last"] = (
                _steps(times.max()) if len(reached) == len(done) else ("not reached")
            )
        rows.append(row)
    table = _write_table(pd.DataFrame(rows), out / f"{name}_milestones.csv")
    note = (
        "\nEnv steps per seed at the first evaluation with success at or above the level "
        "(median, first and last seed over the seeds that finished); a seed that never reached "
        "it counts as later than every seed that did, so the median is `not reached` when half "
        "of the seeds or more never reached it.\n"
    )
    return section("Env steps to 50 % and 90 % success", table + note, 4)


def _reach_times(
    runs: Sequence[Run], teachers: Sequence[str], x: str = "env_steps"
) -> dict[str, np.ndarray]:
    """Per teacher with finished runs, each seed's ``x`` at 90 % success, +inf where never."""
    times = {
        t: np.array([_reached(r, SOONER_LEVEL, x) for r in _finished(runs, t)]) for t in teachers
    }
    return {t: np.where(np.isnan(v), np.inf, v) for t, v in times.items() if len(v)}


SOONER_WORDS = ("reference sooner", "method sooner", "no significant difference")


def _later(table: pd.DataFrame) -> pd.DataFrame:
    """A one-sided comparison table of times: a method "higher" is later, "lower" sooner."""
    return table.rename(columns=lambda c: c.replace("higher", "later").replace("lower", "sooner"))


def sooner(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Does RM-guided SPRL (as corrected and as published) reach 90 % success sooner than each
    other method? Mann–Whitney's test on the seeds' env steps to the level (never
    reached: later than all), one-sided each way, the Hodges–Lehmann shift, Holm across each
    reference's tests."""
    (case,) = exp.cases
    times = _reach_times(runs[case], exp.teachers)
    comparisons = [c for f in families(exp.teachers, REFERENCES) for c in compare(times, f)]
    if not comparisons:
        return ""
    table = _later(comparison_table(comparisons, _label, 1e6, "M env steps", SOONER_WORDS, True))
    medians = {t: _steps(median_reached(v)) for t, v in times.items()}
    reached = {t: int(np.isfinite(v).sum()) for t, v in times.items()}
    table.insert(
        3, f"reached {SOONER_LEVEL:.0%} (method)", [reached[c.method] for c in comparisons]
    )
    table.insert(
        4, f"reached {SOONER_LEVEL:.0%} (reference)", [reached[c.reference] for c in comparisons]
    )
    table.insert(5, "median (method)", [medians[c.method] for c in comparisons])
    table.insert(6, "median (reference)", [medians[c.reference] for c in comparisons])
    text = _write_table(table, out / f"{name}_sooner.csv")
    return section(
        f"Who reaches {SOONER_LEVEL:.0%} success sooner?",
        text + "\nMann–Whitney's exact test of the seeds' env steps to the level, one-sided each "
        "way (the paper's claim has a direction: the reference sooner; the other side is the "
        "test of the opposite); a seed that never reached it ranks after every seed that did "
        "(its time is +inf, so a shift or bound can be infinite). The shift is the method's "
        "time minus the reference's (Hodges–Lehmann, Moses's 95 % interval): positive where "
        "the reference is sooner. Holm's correction across each reference's comparisons, each "
        f"direction a family; a side is sooner where its Holm p is below {ALPHA:g}.\n",
        4,
    )


def final_intervals(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Per method and metric, the final value's interquartile mean over seeds with its 95 %
    percentile bootstrap interval (rliable's convention), the mean and the median."""
    (case,) = exp.cases
    rows = []
    for metric in exp.metrics:
        for teacher, values in final_values(runs[case], metric).items():
            v = np.asarray(values)
            low, high = bootstrap_interval(v, interquartile_mean, BOOTSTRAP_REPS)
            rows.append(
                {
                    "metric": metric,
                    "method": _label(teacher),
                    "seeds": len(v),
                    "IQM": interquartile_mean(v),
                    "95 % CI low": low,
                    "95 % CI high": high,
                    "mean": v.mean(),
                    "median": float(np.median(v)),
                }
            )
    table = _write_table(pd.DataFrame(rows), out / f"{name}_final.csv")
    return section(
        "Final values: interquartile mean and 95 % bootstrap interval over seeds",
        table + f"\nPercentile bootstrap over seeds, {BOOTSTRAP_REPS} resamples, seed 0.\n",
        4,
    )


def beside_the_paper(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """The paper's claim about this figure, the published code's reference curves, and whether
    this reproduction agrees: which method reaches 90 % success first (seed medians), and
    whether the paper's method — as corrected and as published — is significantly sooner than
    each other method."""
    claim = CLAIMS[name]
    (case,) = exp.cases
    reached = _reach_times(runs[case], exp.teachers, "iteration")
    lines = [f"The paper: {claim.claim} ({claim.source}).\n"]
    if claim.reference:
        iterations = sorted({i for c in claim.reference for i, _ in c.success})
        table = pd.DataFrame(
            {"iteration": iterations}
            | {
                c.label: [dict(c.success).get(i, np.nan) for i in iterations]
                for c in claim.reference
            }
        )
        lines.append(
            f"The published code's runs ({claim.reference[0].settings}), evaluation success:\n\n"
            + markdown_table(table, missing="—")
            + "\n"
        )
    order = sorted(reached, key=lambda t: median_reached(reached[t]))
    rows = [
        {
            "method": _label(t),
            "seeds": len(reached[t]),
            f"reached {SOONER_LEVEL:.0%} (seeds)": int(np.isfinite(reached[t]).sum()),
            f"iteration at {SOONER_LEVEL:.0%}, median": median_reached(reached[t]),
        }
        for t in order
    ]
    if rows:
        lines.append(
            f"This reproduction, the first iteration at {SOONER_LEVEL:.0%} success, methods in "
            "order (`inf`: half of the seeds or more never reached it):\n\n"
            + markdown_table(pd.DataFrame(rows))
            + "\n"
        )
        lines += [_verdict(method, reached) + "\n" for method in claim.fastest]
    if claim.never_succeed:
        lines.append(f"The paper: {claim.never_succeed_claim}.\n")
        lines.append(_never_succeed_verdict(claim.never_succeed, runs[case]) + "\n")
    return section("Beside the paper", "\n".join(lines), 4)


def _never_succeed_verdict(teachers: Sequence[str], runs: Sequence[Run]) -> str:
    """Whether the methods the paper says never accomplish the task stayed below the first
    milestone (50 % success) at every evaluation of every finished seed, with the highest
    evaluation success each reached."""
    level = MILESTONES[0]
    best, crossed, missing = [], [], []
    for teacher in teachers:
        done = _finished(runs, teacher)
        if not done:
            missing.append(_label(teacher))
            continue
        highs = [float(r.metrics.eval_success.max()) for r in done]
        best.append(f"{_label(teacher)} {max(highs):.0%} ({len(done)} seeds)")
        k = sum(h >= level for h in highs)
        if k:
            crossed.append(f"{_label(teacher)} in {k} of {len(done)} seeds")
    if not best:
        return f"**Not answered**: no finished run of {', '.join(missing)}."
    text = (
        "This reproduction, the highest evaluation success over every evaluation of every "
        f"seed: {', '.join(best)}. "
    )
    if crossed:
        text += f"**Disagrees**: {level:.0%} success was reached by {', '.join(crossed)}."
    else:
        text += f"**Agrees**: no seed of theirs reached {level:.0%} success."
    if missing:
        text += f" Not answered for {', '.join(missing)}: no finished run."
    return text


def _compared(c: Comparison, reached: dict[str, np.ndarray], p: float) -> str:
    """One comparison in words: the method's median, the shift with its interval, Holm's p."""
    e = c.effect
    return (
        f"{_label(c.method)} (median {median_reached(reached[c.method]):g}, shift "
        f"{e.shift:+g} [{e.low:+g}, {e.high:+g}], Holm p = {p:.2g})"
    )


def _verdict(fastest: str, reached: dict[str, np.ndarray]) -> str:
    """Whether ``fastest`` reaches the level sooner than every other method (not the
    references), in plain sentences: *agrees* where it is significantly sooner than each
    (one-sided Mann–Whitney on the seeds' iterations, Holm across the comparisons), *disagrees*
    where a method is significantly sooner than it (the one-sided test the other way),
    *inconclusive* otherwise — with the
    Hodges–Lehmann shift (the method's iteration minus ``fastest``'s) and its 95 % interval."""
    if fastest not in reached:
        return f"**Not answered**: no finished run of {_label(fastest)}."
    comparisons = compare(
        reached, Family(fastest, tuple(t for t in reached if t not in REFERENCES))
    )
    if not comparisons:
        return f"**Not answered**: no finished run of a method to compare {_label(fastest)} with."
    head = f"{_label(fastest)} (median iteration {median_reached(reached[fastest]):g})"
    later = [_label(c.method) for c in comparisons if c.one_sided_direction > 0]
    ahead = [
        _compared(c, reached, c.p_lower_holm) for c in comparisons if c.one_sided_direction < 0
    ]
    untold = [
        _compared(c, reached, c.p_higher_holm) for c in comparisons if not c.one_sided_direction
    ]
    how = (
        f"one-sided Mann–Whitney on the seeds' iterations at {SOONER_LEVEL:.0%} success, Holm "
        f"across the {len(comparisons)} comparisons; shifts are the method's iteration minus "
        f"{_label(fastest)}'s, with 95 % intervals"
    )
    if ahead:
        return f"**Disagrees**: significantly sooner than {head}: {'; '.join(ahead)} ({how})."
    if not untold:
        return f"**Agrees**: {head} is significantly sooner than each other method ({how})."
    shown = f"significantly sooner than {', '.join(later)}; " if later else ""
    return f"**Inconclusive**: {head} is {shown}not told apart from {'; '.join(untold)} ({how})."


# A curriculum has "reached" the target once KL(ρ‖φ) falls below this (nats).
REACHED_KL = 0.01


def _medians(last: pd.DataFrame, prefix: str) -> str:
    """The seeds' median of every ``<prefix><i>`` column, as ``(a, b, …)``."""
    columns = [c for c in last.columns if c.startswith(prefix)]
    return "(" + ", ".join(f"{last[c].median():.2f}" for c in columns) + ")"


def curriculum_summary(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Per method: when the curricula reached the target, and where they ended (seed medians)."""
    (case,) = exp.cases
    teachers = exp.curriculum_teachers or exp.teachers
    columns = [
        "method",
        "seeds",
        f"reached KL ≤ {REACHED_KL:g} (seeds)",
        "at iteration (median)",
        "final KL to target (median)",
        "final mean (median)",
        "final std (median)",
        "failed updates (all seeds)",
    ]
    rows = []
    for teacher in teachers:
        done = [r for r in runs[case] if r.teacher == teacher and r.finished]
        if not done:
            continue
        reached = [
            first_at_or_below(r.metrics.iteration, r.metrics.kl_to_target, REACHED_KL) for r in done
        ]
        last = pd.DataFrame([r.metrics.iloc[-1] for r in done])
        failed = int(last.failed_updates.fillna(0).sum()) if "failed_updates" in last else 0
        rows.append(
            [
                _label(teacher),
                len(done),
                int(np.isfinite(reached).sum()),
                nan_median(reached),
                float(last.kl_to_target.median()),
                _medians(last, "teacher_mean_"),
                _medians(last, "teacher_std_"),
                failed,
            ]
        )
    table = _write_table(pd.DataFrame(rows, columns=columns), out / f"{name}_curricula.csv")
    if not rows:
        table = f"No run of {', '.join(_label(t) for t in teachers)} has finished yet.\n"
    return section("The curricula", table, 4) + _curricula_reach(teachers, runs[case], name, out)


def _curricula_reach(teachers: Sequence[str], runs: Sequence[Run], name: str, out: Path) -> str:
    """Whether RM-guided SPRL's curricula (as corrected and as published) reach the target
    (KL ≤ ``REACHED_KL``) sooner than the other self-paced methods': the seeds' iterations
    compared one-sided each way (never reached: +inf), Holm across each reference's
    comparisons; what is
    significant, said in words with the seeds' ranges."""
    reached = {}
    for teacher in teachers:
        done = _finished(runs, teacher)
        at = [
            first_at_or_below(r.metrics.iteration, r.metrics.kl_to_target, REACHED_KL) for r in done
        ]
        if at:
            reached[teacher] = np.where(np.isnan(at), np.inf, at)
    comparisons = [c for f in families(teachers, REFERENCES) for c in compare(reached, f)]
    if not comparisons:
        return ""
    table = _later(comparison_table(comparisons, _label, 1, "iterations", SOONER_WORDS, True))
    text = _write_table(table, out / f"{name}_curricula_reach.csv")

    def span(teacher: str) -> str:
        v = reached[teacher]
        return f"{v.min():g}–{v.max():g}"

    def said_of(c: Comparison) -> str:
        first, then = (
            (c.reference, c.method) if c.one_sided_direction > 0 else (c.method, c.reference)
        )
        p = c.p_higher_holm if c.one_sided_direction > 0 else c.p_lower_holm
        return (
            f"{_label(first)}'s curricula reached it significantly sooner than {_label(then)}'s "
            f"(iterations {span(first)} vs {span(then)}, Holm p = {p:.2g})"
        )

    shown = [said_of(c) for c in comparisons if c.one_sided_direction]
    said = (
        "What the curricula show: " + "; ".join(shown) + "."
        if shown
        else "No curriculum reached the target significantly sooner than another's."
    )
    return section(
        f"When the curricula reach the target (KL ≤ {REACHED_KL:g})",
        text + "\nThe first iteration with KL(ρ‖φ) ≤ "
        f"{REACHED_KL:g} per seed (never: +inf); Mann–Whitney's exact test, one-sided each way, "
        "the Hodges–Lehmann shift (the method's iteration minus the reference's) with Moses's "
        "95 % interval, Holm across each reference's comparisons, each direction a family."
        f"\n\n{said}\n",
        4,
    )


# A run succeeded when its final policy's evaluation success is at least this (Table 4); its
# curriculum converged when the final mean is within this of the target's in every coordinate
# (Table 5: the supplement's converged runs are within 0.06, its failed one 6.3 away).
SUCCEEDED = 0.9
CONVERGED = 0.1
# The iteration the supplement's tables read: the published code saves its model and teacher
# every 10 iterations from iteration 0, so of its 250 the last saved is after 240, and its
# plotting scripts take that one as final. A run shorter than this is read at its last row.
TABLE_ITERATION = 240


def _table_row(r: Run, subset: str | None = None) -> pd.Series:
    """The row of ``r`` the tables read: at ``TABLE_ITERATION``, or the last one before it
    (with ``subset``, the last with that column measured)."""
    m = r.metrics if subset is None else r.metrics.dropna(subset=[subset])
    return m[m.iteration <= TABLE_ITERATION].iloc[-1]


SUPPLEMENT = "the supplement (published code)"


def _paper_label(teacher: str) -> str:
    """The supplement's name for the method of ``teacher``'s supplement row: its RM-guided SPRL
    is the published estimator."""
    row = SUPPLEMENT_ROW.get(teacher, teacher)
    return _label("rm_sprl" if row == "rm_sprl_published" else row)


# Per (method, source) row of Tables 4 and 5: (seed, value) in seed order.
PerSeedRows = dict[tuple[str, str], list[tuple[int, tuple[float, ...]]]]


def _per_seed(
    exp: Experiment,
    runs: Sequence[Run],
    table: SupplementTable,
    value: Callable[[Run], tuple[float, ...]],
) -> PerSeedRows:
    """Per (method, source) row, each seed's value: the supplement's row before the first of
    this reproduction's teachers set beside it, then each teacher's finished runs."""
    rows: PerSeedRows = {}
    for teacher in exp.teachers:
        paper = SUPPLEMENT_ROW.get(teacher)
        if paper in table.rows and (_paper_label(teacher), SUPPLEMENT) not in rows:
            rows[(_paper_label(teacher), SUPPLEMENT)] = list(enumerate(table.rows[paper], 1))
        rows[(_label(teacher), "rmsprl")] = [(r.seed, value(r)) for r in _finished(runs, teacher)]
    return rows


def _per_seed_table(rows: PerSeedRows, cell: Callable[[tuple], str], path: Path) -> str:
    """The rows as a table: Algorithm, Source, a column ``Seed <n>`` per seed."""
    table = pd.DataFrame(
        [
            {"Algorithm": method, "Source": source}
            | {f"Seed {seed}": cell(v) for seed, v in values}
            for (method, source), values in rows.items()
        ]
    )
    seed_columns = sorted(
        (c for c in table.columns if c.startswith("Seed ")), key=lambda c: int(c[5:])
    )
    return _write_table(table[["Algorithm", "Source", *seed_columns]].fillna("—"), path)


def _counts(
    rows: PerSeedRows,
    ok: Callable[[tuple], bool],
    what: str,
    path: Path,
) -> tuple[str, dict[tuple[str, str], tuple[int, int]]]:
    """How many seeds of each row are ``ok``, with the exact binomial 95 % interval of the
    share; the table as Markdown, and the counts."""
    counts = {
        key: (sum(ok(v) for _, v in values), len(values)) for key, values in rows.items() if values
    }
    records = []
    for (method, source), (k, n) in counts.items():
        low, high = binomial_interval(k, n)
        records.append(
            {
                "Algorithm": method,
                "Source": source,
                "seeds": n,
                what: k,
                "share": k / n,
                "95 % CI low (exact)": low,
                "95 % CI high (exact)": high,
            }
        )
    return _write_table(pd.DataFrame(records), path), counts


def _count_verdicts(
    exp: Experiment, counts: dict[tuple[str, str], tuple[int, int]], what: str
) -> str:
    """Each teacher's count beside the supplement's: *disagrees* where Fisher's exact test
    (two-sided) finds them different, *agrees* where the pattern is the supplement's (every
    seed, or not every seed), *inconclusive* otherwise; then whether RM-guided SPRL does it
    more often than Intermediate SPRL (one-sided Fisher, Holm across the two estimators)."""
    lines = []
    for teacher in exp.teachers:
        ours, paper = (_label(teacher), "rmsprl"), (_paper_label(teacher), SUPPLEMENT)
        if ours not in counts or paper not in counts:
            continue
        (k, n), (kp, np_) = counts[ours], counts[paper]
        p = count_test(k, n, kp, np_)
        if p < ALPHA:
            word = "Disagrees"
        elif (k == n) == (kp == np_):
            word = "Agrees"
        else:
            word = "Inconclusive"
        lines.append(
            f"**{word}** ({_label(teacher)}): {k} of {n} seeds {what} here, {kp} of {np_} in "
            f"the supplement (Fisher's exact test, two-sided, p = {p:.2g})."
        )
    refs = [r for r in REFERENCES if (_label(r), "rmsprl") in counts]
    other = (_label("intermediate_sprl"), "rmsprl")
    if refs and other in counts:
        k_o, n_o = counts[other]
        more = holm([count_test(*counts[(_label(r), "rmsprl")], k_o, n_o, "greater") for r in refs])
        less = holm([count_test(*counts[(_label(r), "rmsprl")], k_o, n_o, "less") for r in refs])
        said = []
        for r, p_more, p_less in zip(refs, more, less, strict=True):
            word = (
                "agrees" if p_more < ALPHA else ("disagrees" if p_less < ALPHA else "inconclusive")
            )
            k, n = counts[(_label(r), "rmsprl")]
            said.append(f"{_label(r)} {k} of {n}, Holm p = {p_more:.2g}: *{word}*")
        said = "; ".join(said)
        paper_p = ""
        rm, inter = ((_paper_label(t), SUPPLEMENT) for t in ("rm_sprl", "intermediate_sprl"))
        if rm in counts and inter in counts:
            pp = count_test(*counts[rm], *counts[inter], "greater")
            paper_p = (
                f" The supplement's own seeds, {counts[rm][0]} of {counts[rm][1]} against "
                f"{counts[inter][0]} of {counts[inter][1]}, give p = {pp:.2g}: they do not show "
                "a difference either way."
                if pp >= ALPHA
                else f" The supplement's: p = {pp:.2g}."
            )
        lines.append(
            f"Whether RM-guided SPRL's seeds {what} more often than Intermediate SPRL's "
            f"({k_o} of {n_o}), one-sided Fisher, Holm across the estimators: {said}.{paper_p}"
        )
    return "\n\n".join(lines) + "\n" if lines else ""


def final_table(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Table 4: per seed, the final policy's discounted return and success rate, beside the
    supplement's; how many seeds succeeded (final success ≥ ``SUCCEEDED``), with exact binomial
    intervals, and the verdicts on the supplement's counts."""
    (case,) = exp.cases

    def final(r: Run) -> tuple[float, float]:
        row = _table_row(r, "eval_return")
        return float(row.eval_return), float(row.eval_success)

    rows = _per_seed(exp, runs[case], TABLE4, final)
    table = _per_seed_table(rows, lambda v: f"{v[0]:.2f} {v[1]:.0%}", out / f"{name}.csv")
    what = "succeeded"
    counts_table, counts = _counts(
        rows, lambda v: v[1] >= SUCCEEDED, what, out / f"{name}_counts.csv"
    )
    episodes, gamma = (_case_values(runs[case], key) for key in ("eval_episodes", "gamma"))
    note = (
        f"\nEach cell: the expected discounted return (γ = {gamma}) and the success "
        f"rate of the policy at iteration {TABLE_ITERATION} (the last the published code saves, "
        "which its tables read), stochastic actions, one episode on each of "
        f"{episodes} contexts from the target distribution — as the published code evaluates "
        "at its final commit (10 contexts, one episode each, `deterministic=False`, the "
        "discounted return from t = 0). The supplement's 99 % (RM-guided seed 5) needs 100 "
        "episodes or more: its runs were evaluated on more contexts than that commit's 10, "
        "so its shares are finer-grained than ours.\n\n"
        f"Seeds whose final policy succeeds (evaluation success ≥ {SUCCEEDED:.0%}), with the "
        "exact (Clopper–Pearson) 95 % interval of the share:\n\n"
    )
    claim = f"\nThe supplement: {TABLE4.claim}.\n\n"
    return table + note + counts_table + claim + _count_verdicts(exp, counts, what)


def final_means(exp: Experiment, name: str, runs: dict[str, list[Run]], out: Path) -> str:
    """Table 5: per seed, the mean of the final iteration's context distribution, beside the
    supplement's; how many curricula converged (every coordinate within ``CONVERGED`` of the
    target's mean), with exact binomial intervals, and the verdicts on the supplement's counts."""
    (case,) = exp.cases
    target = np.asarray(run_target(case, runs[case]).mean)

    def mean(r: Run) -> tuple[float, ...]:
        row = _table_row(r)
        return tuple(float(row[f"teacher_mean_{i}"]) for i in range(len(target)))

    rows = _per_seed(exp, runs[case], TABLE5, mean)
    table = _per_seed_table(rows, lambda v: " ".join(f"{x:.2f}" for x in v), out / f"{name}.csv")
    what = "converged"
    counts_table, counts = _counts(
        rows,
        lambda v: bool(np.max(np.abs(np.asarray(v) - target)) <= CONVERGED),
        what,
        out / f"{name}_counts.csv",
    )
    goal = ", ".join(f"{m:g}" for m in target)
    note = (
        f"\nThe mean at iteration {TABLE_ITERATION} (the last the published code saves). "
        f"The target distribution's mean is ({goal}). Curricula whose mean is within "
        f"{CONVERGED:g} of it in every coordinate, with the exact (Clopper–Pearson) 95 % "
        "interval of the share:\n\n"
    )
    claim = f"\nThe supplement: {TABLE5.claim}.\n\n"
    return table + note + counts_table + claim + _count_verdicts(exp, counts, what)


def _case_values(runs: Sequence[Run], key: str) -> str:
    """The values of ``case.<key>`` the finished runs' configs name, or ``?`` where none does."""
    values = {(saved_config(r.path) or {}).get("case", {}).get(key) for r in runs if r.finished}
    values.discard(None)
    return ", ".join(f"{v:g}" for v in sorted(values)) or "?"


EXPERIMENTS = {
    "fig2": Experiment(
        "Figure 2, two-door",
        ("two_door",),
        (*ALL_METHODS, "rm_sprl_published"),
        (
            curves,
            curricula,
            curriculum_summary,
            milestones,
            final_intervals,
            final_tests,
            sooner,
            beside_the_paper,
        ),
        x="env_steps",
        curriculum_teachers=(*SELF_PACED, "rm_sprl_published"),
    ),
    "fig3": Experiment(
        "Figure 3, swimmer", ("swimmer",), ALL_METHODS, (curves, final_tests), ("eval_return",)
    ),
    "fig4": Experiment(
        "Figure 4, half-cheetah",
        ("halfcheetah",),
        (*ALL_METHODS, "rm_sprl_published"),
        (curves, curriculum_summary, milestones, final_intervals, final_tests, sooner),
        curriculum_teachers=(*SELF_PACED, "rm_sprl_published"),
    ),
    "fig5": Experiment(
        "Figure 5, self-paced curricula",
        ("swimmer", "halfcheetah"),
        (*SELF_PACED, "rm_sprl_published"),
        (curricula,),
    ),
    "table4": Experiment(
        "Table 4, half-cheetah: final policies",
        ("halfcheetah",),
        ("rm_sprl", "rm_sprl_published", "intermediate_sprl"),
        (final_table,),
    ),
    "table5": Experiment(
        "Table 5, half-cheetah: final curriculum means",
        ("halfcheetah",),
        ("rm_sprl", "rm_sprl_published", "intermediate_sprl"),
        (final_means,),
    ),
    "compare_published": Experiment(
        "RM-guided SPRL against its published variant, two-door",
        ("two_door",),
        ("rm_sprl", "rm_sprl_published", "intermediate_sprl", "default_star"),
        (curves, curricula, curriculum_summary, final_tests),
        ("eval_success", "eval_return"),
        x="env_steps",
    ),
}


# ----------------------------------------------------------------------------- report


def _run_commits(runs: Sequence[Run]) -> str:
    """The commits the runs were started at (from their provenance.json)."""
    commits = sorted({r.commit for r in runs if r.commit})
    unrecorded = sum(r.commit is None for r in runs)
    if not commits:
        return "Their commit is not recorded"
    text = "Runs started at commit " + ", ".join(f"`{c}`" for c in commits)
    return text + (f" ({unrecorded} without a record)" if unrecorded else "")


def _run_learners(runs: Sequence[Run]) -> str:
    """What trained the runs, as the option that chooses it (``learner=batched_sac``; the
    configs' ``learner._target_`` where no option of conf/learner/ has it), with how many runs
    each."""
    options = learner_options()
    learners = pd.Series(
        [
            f"learner={options[t]}" if t in options else (t or "not recorded")
            for t in (saved_learner(r.path) for r in runs)
        ]
    )
    counts = learners.value_counts(sort=False)
    return "Learner: " + ", ".join(
        f"`{name}` ({n} run{'' if n == 1 else 's'})" for name, n in counts.items()
    )


@functools.cache
def learner_options() -> dict[str, str]:
    """Each ``learner._target_`` of conf/learner/'s options → the option's name."""
    names = sorted(p.stem for p in (CONF_DIR / "learner").glob("*.yaml"))
    return {
        str(schema.compose_config([f"learner={name}"]).learner._target_): name for name in names
    }


def experiment_runs(
    exp: Experiment,
    budget: str,
    seeds: Sequence[int],
    runs_root: Path,
    overrides: Sequence[str] = (),
) -> dict[str, list[Run]]:
    """Every run ``exp`` needs, finished or not, per case."""
    return {
        case: find_runs(runs_root, case, exp.teachers, budget, seeds, overrides)
        for case in exp.cases
    }


def reproduce_command(
    name: str,
    budget: str,
    seeds: Sequence[int],
    runs_root: Path,
    out: Path,
    overrides: Sequence[str] = (),
) -> str:
    """The command that remakes experiment ``name`` from the same runs: ``make`` where the run
    root and the output folder are the Makefile's, this module's command line otherwise; the
    runs' overrides in both."""
    if list(seeds) != list(range(1, len(seeds) + 1)):
        raise ValueError(f"seeds must be 1..N, got {list(seeds)}")
    if Path(runs_root) == DEFAULT_RUNS and Path(out) == Path("results") / budget:
        args = f" ARGS={shlex.quote(' '.join(overrides))}" if overrides else ""
        return f"make {name} BUDGET={budget} SEEDS={len(seeds)}{args}"
    command = ["python", "-m", "rmsprl.analysis.figures", name, "--budget", budget]
    command += ["--seeds", str(len(seeds)), "--runs", str(runs_root), "--out", str(out)]
    return shlex.join([*command, *(["--", *overrides] if overrides else [])])


def _seed_ranges(seeds: Sequence[int]) -> str:
    """``[1, 2, 3, 5]`` as ``1–3, 5``."""
    spans: list[list[int]] = []
    for seed in sorted(seeds):
        if spans and seed == spans[-1][1] + 1:
            spans[-1][1] = seed
        else:
            spans.append([seed, seed])
    return ", ".join(f"{a}–{b}" if b > a else f"{a}" for a, b in spans)


def _not_run(runs: dict[str, list[Run]]) -> list[str]:
    """Per case and teacher, the seeds that have no run directory, as one line each."""
    lines = []
    for case, case_runs in runs.items():
        for teacher in dict.fromkeys(r.teacher for r in case_runs):
            seeds = [r.seed for r in case_runs if r.teacher == teacher and r.status == MISSING]
            if seeds:
                lines.append(
                    f"{CASE_NAMES.get(case, case)}, {_label(teacher)} (`{teacher}`): "
                    f"seed{'s' if len(seeds) > 1 else ''} {_seed_ranges(seeds)}"
                )
    return lines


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
    runs = experiment_runs(exp, budget, seeds, runs_root, overrides)
    every = [r for case_runs in runs.values() for r in case_runs]
    finished = [r for r in every if r.finished]
    lines = [
        f"Budget `{budget}`, seeds {', '.join(map(str, seeds))}; "
        f"{len(finished)} of {len(every)} runs finished. {_run_commits(finished)}. "
        f"{_run_learners(finished)}; this "
        f"section made {dt.date.today()} at commit `{git_commit()}`"
        + (f"; overrides `{' '.join(overrides)}`" if overrides else "")
        + ".\n",
        f"Reproduce: `{reproduce_command(name, budget, seeds, runs_root, out, overrides)}`.\n",
    ]
    if finished:
        lines += [product(exp, name, runs, out) for product in exp.products]
    started = [r for r in every if not r.finished and r.status != MISSING]
    if started:
        lines.append("Runs left out (not finished):\n")
        lines.append(
            bullet_list(
                f"`{r.path}`: {r.status}{f' ({r.detail})' if r.detail else ''}" for r in started
            )
        )
    not_run = _not_run(runs)
    if not_run:
        lines.append(f"Not run (no run directory under `{runs_root}`):\n")
        lines.append(bullet_list(not_run))
    text = section(exp.title, "\n".join(lines) + "\n", 2)
    (out / f"{name}.md").write_text(text)
    return text


def write_report(out: Path, budget: str) -> Path:
    """``README.md`` in ``out``: every experiment section made so far, in the supplement's order."""
    sections = [(out / f"{n}.md").read_text() for n in EXPERIMENTS if (out / f"{n}.md").exists()]
    tables = sorted(out.glob("table[123].md"))
    header = section(
        f"rmsprl results, budget `{budget}`",
        "Every figure shows the median across seeds, the shaded band the interquartile range. "
        "Each section names the seeds and the commit it was made at; `make <section> "
        f"BUDGET={budget}` remakes it, reusing finished runs.\n\n",
        1,
    )
    if tables:
        header += "Tables 1–3 (the configs): " + ", ".join(link(t.stem, t.name) for t in tables)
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
    parser.add_argument("--runs", type=Path, default=DEFAULT_RUNS, help="run root")
    parser.add_argument("--out", type=Path, default=None, help="default results/<budget>")
    parser.add_argument("--no-launch", action="store_true", help="only aggregate existing runs")
    parser.add_argument(
        "--confirm",
        action="store_true",
        help="start paper-budget runs (without it, their number and cost are printed and "
        "nothing starts)",
    )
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
    if args.budget == "paper" and not args.no_launch:
        runs = [
            r
            for name in args.experiments
            for case_runs in experiment_runs(
                EXPERIMENTS[name], args.budget, seeds, args.runs, overrides
            ).values()
            for r in case_runs
        ]
        todo = unfinished_cost(runs, overrides)
        others = [unfinished_cost(runs, with_learner(overrides, name)) for name in STEPS_PER_S]
        if todo.runs and not confirmed(" ".join(args.experiments), todo, args.confirm, others):
            return NOT_CONFIRMED
    for name in args.experiments:
        exp = EXPERIMENTS[name]
        if not args.no_launch:
            launch_runs(
                exp.cases, exp.teachers, args.budget, seeds, args.runs, overrides, hydra_args
            )
        elif not any(
            r.finished
            for runs in experiment_runs(exp, args.budget, seeds, args.runs, overrides).values()
            for r in runs
        ):
            log.info("%s: no finished run yet, left out of the report", name)
            continue
        make_products(name, args.budget, seeds, args.runs, out, overrides)
        log.info("%s: wrote %s", name, out / f"{name}.md")
    log.info("report: %s", write_report(out, args.budget))
    return 0


if __name__ == "__main__":
    sys.exit(main())
