"""Statistics over arrays: pure functions, no run directories, no pandas, no plotting.

What the figures, tables and the sweep report compute from their numbers: a median and its
interquartile range across seeds, the interquartile mean with a bootstrap interval (rliable's
convention for final performance), Welch's t-test between methods, Mann–Whitney's rank test
with the Hodges–Lehmann shift and its distribution-free interval, Holm's correction across a
family of tests, when a curve reaches or settles at a level, whether one method gets there
sooner than another or as often, and the area under a curve.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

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


def first_at_or_above(x: ArrayLike, values: ArrayLike, threshold: float) -> float:
    """The first ``x`` where ``values`` is at or above ``threshold`` (a NaN value never is);
    NaN if there is none."""
    hits = np.flatnonzero(np.asarray(values, dtype=float) >= threshold)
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
    a side (the reference's side named first), or both sides constant (``equal`` or
    ``both constant, different values``).
    """
    ref, v = np.asarray(reference, dtype=float), np.asarray(values, dtype=float)
    if len(ref) < 2:
        return math.nan, math.nan, "fewer than 2 seeds of the reference"
    if len(v) < 2:
        return math.nan, math.nan, "fewer than 2 seeds"
    if np.ptp(v) == 0 and np.ptp(ref) == 0:
        return math.nan, math.nan, "equal" if v[0] == ref[0] else "both constant, different values"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        test = scipy_stats.ttest_ind(ref, v, equal_var=False)
    return float(test.statistic), float(test.pvalue), ""


def welch_interval(
    reference: ArrayLike, values: ArrayLike, level: float = 0.95
) -> tuple[float, float, float]:
    """The difference of means ``values − reference`` and its Welch confidence interval:
    (difference, low, high); NaN bounds where :func:`welch_test` is undefined. A test that
    finds no difference says little with few seeds; the interval says how large a difference
    the seeds leave possible."""
    ref, v = np.asarray(reference, dtype=float), np.asarray(values, dtype=float)
    diff = float(v.mean() - ref.mean()) if len(v) and len(ref) else math.nan
    if len(v) < 2 or len(ref) < 2 or (np.ptp(v) == 0 and np.ptp(ref) == 0):
        return diff, math.nan, math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ci = scipy_stats.ttest_ind(v, ref, equal_var=False).confidence_interval(level)
    return diff, float(ci.low), float(ci.high)


def interquartile_mean(values: ArrayLike, axis: int | None = None) -> float | np.ndarray:
    """The mean of the middle half of ``values``: a quarter cut from each end, as rliable's IQM
    (``scipy.stats.trim_mean(values, 0.25)``). Less swayed by one failed seed than the mean,
    less coarse than the median over few seeds. With ``axis``, one per slice along it."""
    iqm = scipy_stats.trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)
    return float(iqm) if axis is None else iqm


def bootstrap_interval(
    values: ArrayLike,
    statistic: Callable[..., Any] = interquartile_mean,
    reps: int = 2000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """The percentile bootstrap interval of ``statistic`` over ``values`` (seeds resampled with
    replacement ``reps`` times, a generator seeded with ``seed``): (low, high). ``statistic``
    takes an array and ``axis=1``, as ``np.mean`` does, so that all resamples go in one call.

    With one task this is rliable's stratified bootstrap. NaN, NaN for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    draws = v[rng.integers(0, len(v), size=(reps, len(v)))]
    low, high = np.quantile(statistic(draws, axis=1), [(1 - level) / 2, (1 + level) / 2])
    return float(low), float(high)


def median_reached(times: ArrayLike) -> float:
    """The median time to reach a level over seeds, NaN (never reached) counted as later than
    every finite time: +inf when half or more never reached it."""
    t = np.asarray(times, dtype=float)
    return float(np.median(np.where(np.isnan(t), math.inf, t))) if t.size else math.nan


def reach_time_test(a: ArrayLike, b: ArrayLike, alternative: str = "two-sided") -> float:
    """Mann–Whitney's U test of two sets of seeds' times to reach a level: the p-value. A seed
    that never reached it (NaN) ranks after every seed that did, and ties with the others that
    did not; NaN when a side has no seed, or no seed on either side reached it. ``alternative``
    is scipy's: ``"less"`` tests that ``a``'s times are earlier (:func:`rank_test`)."""
    a, b = (np.asarray(v, dtype=float) for v in (a, b))
    if not len(a) or not len(b) or np.isnan(np.concatenate([a, b])).all():
        return math.nan
    return rank_test(*(np.where(np.isnan(v), math.inf, v) for v in (a, b)), alternative)


def rank_test(a: ArrayLike, b: ArrayLike, alternative: str = "two-sided") -> float:
    """Mann–Whitney's U test of ``a`` against ``b``: the p-value, NaN when a side has fewer
    than 2 values (no permutation test; one seed against five cannot reach p < 0.3 anyway).
    ``alternative`` is scipy's (``"less"``: ``a`` tends lower). Values may be infinite.

    The p-value is a permutation test's, exact over every split of the pooled seeds when there
    are at most ``EXACT_SPLITS`` of them (else 9999 seeded resamples): it holds with ties (seeds
    that never reached a level, success rates of 0 or 1), where the normal approximation scipy
    uses with ties is too small for a handful of seeds; two constant sides that are equal give
    p = 1. Unlike Welch's test it needs no variance, so it is the one for success rates."""
    a, b = (np.asarray(v, dtype=float) for v in (a, b))
    if min(len(a), len(b)) < 2:
        return math.nan
    exact = math.comb(len(a) + len(b), len(a)) <= EXACT_SPLITS
    method = scipy_stats.PermutationMethod(n_resamples=math.inf if exact else 9999, rng=0)
    return float(scipy_stats.mannwhitneyu(a, b, alternative=alternative, method=method).pvalue)


def _pairwise_differences(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Every ``b_j − a_i``, sorted; two infinities of one sign differ by 0 (a tie)."""
    with np.errstate(invalid="ignore"):
        d = b[None, :] - a[:, None]
    same = np.isinf(a)[:, None] & np.isinf(b)[None, :] & (np.sign(a)[:, None] == np.sign(b))
    return np.sort(np.where(same, 0.0, d), axis=None)


def _mann_whitney_null(m: int, n: int) -> np.ndarray:
    """How many of the C(m+n, m) splits give each U = 0..m·n (no ties): the exact null
    distribution of Mann–Whitney's U, by the recurrence f(m, n) = f(m−1, n) shifted by n
    + f(m, n−1)."""
    f = [[np.ones(1, dtype=float) for _ in range(n + 1)] for _ in range(m + 1)]
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            counts = np.zeros(i * j + 1)
            counts[j : j + len(f[i - 1][j])] += f[i - 1][j]
            counts[: len(f[i][j - 1])] += f[i][j - 1]
            f[i][j] = counts
    return f[m][n]


def hodges_lehmann(a: ArrayLike, b: ArrayLike, level: float = 0.95) -> tuple[float, float, float]:
    """The Hodges–Lehmann shift of ``b`` against ``a`` — the median of every ``b_j − a_i`` —
    and its distribution-free ``level`` interval (Moses's: between the C-th smallest and the
    C-th largest difference, C from Mann–Whitney's exact null distribution): (shift, low,
    high). Values may be infinite (a seed that never reached a level, as +inf); so may the shift
    and the bounds. Where the seeds are too few for the level, the bounds are −inf and +inf;
    NaN everywhere when a side is empty. With ties the interval's level is approximate."""
    a, b = (np.asarray(v, dtype=float) for v in (a, b))
    if not len(a) or not len(b):
        return math.nan, math.nan, math.nan
    d = _pairwise_differences(a, b)
    null = _mann_whitney_null(len(a), len(b))
    below = np.cumsum(null) / null.sum()  # P(U ≤ u)
    c = int(np.searchsorted(below, (1 - level) / 2, side="right"))  # P(U ≤ c − 1) ≤ α/2
    if c == 0:
        return float(np.median(d)), -math.inf, math.inf
    return float(np.median(d)), float(d[c - 1]), float(d[len(d) - c])


def holm(p_values: ArrayLike) -> np.ndarray:
    """Holm's step-down adjusted p-values of a family of tests, in the given order: the k-th
    smallest p times (m − k + 1), made non-decreasing, at most 1. A test is significant at
    level α across the family when its adjusted p is below α. NaN p-values (tests that could
    not be made) stay NaN and do not count in the family's size m."""
    p = np.asarray(p_values, dtype=float)
    adjusted = np.full(p.shape, math.nan)
    made = np.flatnonzero(~np.isnan(p))
    order = made[np.argsort(p[made], kind="stable")]
    scaled = p[order] * (len(order) - np.arange(len(order)))
    adjusted[order] = np.minimum(np.maximum.accumulate(scaled), 1.0)
    return adjusted


def binomial_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper–Pearson) ``level`` interval of a success probability from ``k``
    successes in ``n`` trials — seeds that succeeded of the seeds run: (low, high); NaN, NaN
    for no trial."""
    if n < 1:
        return math.nan, math.nan
    ci = scipy_stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def count_test(k_a: int, n_a: int, k_b: int, n_b: int, alternative: str = "two-sided") -> float:
    """Fisher's exact test of ``k_a`` successes in ``n_a`` against ``k_b`` in ``n_b``: the
    p-value (``alternative="greater"``: that ``a`` succeeds more often); NaN when a side has no
    trial."""
    if n_a < 1 or n_b < 1:
        return math.nan
    table = [[k_a, k_b], [n_a - k_a, n_b - k_b]]
    return float(scipy_stats.fisher_exact(table, alternative=alternative).pvalue)


def reached_count_test(a: ArrayLike, b: ArrayLike) -> float:
    """Fisher's exact test, two-sided, of how many seeds of each side reached a level (a finite
    time; NaN is never): the p-value, NaN when a side has no seed. For an outcome that is all or
    nothing per seed this is the test that asks whether the two reach it as often."""
    a, b = (np.asarray(v, dtype=float) for v in (a, b))
    return count_test(int(np.isfinite(a).sum()), len(a), int(np.isfinite(b).sum()), len(b))


def reached_count_power(
    rate_a: float, rate_b: float, seeds: int, draws: int = 2000, seed: int = 0, alpha: float = 0.05
) -> float:
    """How often :func:`reached_count_test` finds a difference (p < ``alpha``) between two
    learners whose seeds reach a level with probabilities ``rate_a`` and ``rate_b``, ``seeds``
    each: simulated over ``draws`` pairs of binomial counts. What a study of an all-or-nothing
    outcome can see at its number of seeds."""
    rng = np.random.default_rng(seed)
    hits_a, hits_b = rng.binomial(seeds, rate_a, draws), rng.binomial(seeds, rate_b, draws)
    p = [
        scipy_stats.fisher_exact([[a, b], [seeds - a, seeds - b]]).pvalue
        for a, b in zip(hits_a, hits_b, strict=True)
    ]
    return float(np.mean(np.asarray(p) < alpha))


EXACT_SPLITS = 20_000  # 5 seeds against 10 is 3003 splits, 10 against 10 is 184 756
