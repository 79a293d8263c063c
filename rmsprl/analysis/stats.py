"""Statistics over arrays: pure functions, no run directories, no pandas, no plotting.

What the figures, tables and the sweep report compute from their numbers: a median and its
interquartile range across seeds, Welch's t-test between methods, when a curve reaches or
settles at a level, and the area under a curve.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats as scipy_stats


def median_iqr(values: ArrayLike) -> tuple[float, float, float]:
    """The median, first and third quartile of ``values`` (linear interpolation)."""
    v = np.asarray(values, dtype=float)
    q25, median, q75 = np.quantile(v, [0.25, 0.5, 0.75])
    return float(median), float(q25), float(q75)


def nan_median(values: ArrayLike) -> float:
    """The median of the values that are not NaN; NaN when there are none (and no warning)."""
    v = np.asarray(values, dtype=float)
    v = v[~np.isnan(v)]
    return float(np.median(v)) if v.size else math.nan


def first_at_or_below(x: ArrayLike, values: ArrayLike, threshold: float) -> float:
    """The first ``x`` where ``values`` is at or below ``threshold`` (a NaN value never is);
    NaN if there is none."""
    hits = np.flatnonzero(np.asarray(values, dtype=float) <= threshold)
    return float(np.asarray(x)[hits[0]]) if len(hits) else math.nan


def settled_at(x: ArrayLike, curve: ArrayLike, threshold: float) -> float:
    """The first ``x`` from which ``curve`` stays at or above ``threshold``; NaN if never.

    Unlike a first crossing, a curve that touches the threshold and falls back has not settled.
    """
    x, curve = np.asarray(x), np.asarray(curve, dtype=float)
    below = np.flatnonzero(curve < threshold)
    if len(below) == 0:
        return float(x[0])
    if below[-1] == len(curve) - 1:
        return math.nan
    return float(x[below[-1] + 1])


def normalized_area(x: ArrayLike, curve: ArrayLike) -> float:
    """The area under the curve (trapezoids) divided by its span: its mean over ``x``.

    Dividing by the span compares curves measured over different spans; a curve of one point,
    or over no span, is its plain mean.
    """
    x, curve = np.asarray(x, dtype=float), np.asarray(curve, dtype=float)
    if len(x) < 2 or x[-1] == x[0]:
        return float(curve.mean())
    return float(np.trapezoid(curve, x) / (x[-1] - x[0]))


def welch_test(reference: ArrayLike, values: ArrayLike) -> tuple[float, float, str]:
    """Welch's t-test (unequal variances) of ``reference`` against ``values``: (t, p, note).

    Where the test is undefined, t and p are NaN and the note says why: fewer than 2 values on
    a side, or both sides constant (``equal`` or ``both constant, different values``).
    """
    ref, v = np.asarray(reference, dtype=float), np.asarray(values, dtype=float)
    if len(v) < 2 or len(ref) < 2:
        return math.nan, math.nan, "fewer than 2 seeds"
    if np.ptp(v) == 0 and np.ptp(ref) == 0:
        return math.nan, math.nan, "equal" if v[0] == ref[0] else "both constant, different values"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        test = scipy_stats.ttest_ind(ref, v, equal_var=False)
    return float(test.statistic), float(test.pvalue), ""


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


def welch_tests(finals: Mapping[str, Sequence[float]], reference: str) -> list[WelchResult]:
    """:func:`welch_test` of ``reference`` against every other method, in ``finals`` order.

    The reference's own row carries its mean and std, with t and p NaN.
    """
    ref = finals.get(reference, [])
    results = []
    for teacher, values in finals.items():
        v = np.asarray(values, dtype=float)
        std = float(v.std(ddof=1)) if len(v) > 1 else math.nan
        if teacher == reference:
            t, p, note = math.nan, math.nan, "reference"
        else:
            t, p, note = welch_test(ref, v)
        results.append(WelchResult(teacher, len(v), float(v.mean()), std, t, p, note))
    return results
