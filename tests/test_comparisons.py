"""Methods compared over seeds: the rank test, the Hodges–Lehmann shift and its interval,
Holm's correction, and the families and verdict rows built from them."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from rmsprl.analysis import comparisons, stats
from rmsprl.analysis.comparisons import Family, compare, families, mean_effect, rank_effect


def test_holm_adjusts_step_down_and_leaves_missing_tests_out():
    # sorted: 0.005 × 4, 0.01 × 3, 0.03 × 2, 0.04 × 1, made non-decreasing
    adjusted = stats.holm([0.01, 0.04, 0.03, 0.005])
    assert adjusted == pytest.approx([0.03, 0.06, 0.06, 0.02])
    with_nan = stats.holm([0.01, math.nan, 0.04])  # a family of 2
    assert with_nan[0] == pytest.approx(0.02) and with_nan[2] == pytest.approx(0.04)
    assert math.isnan(with_nan[1])
    assert stats.holm([0.6, 0.9]).tolist() == [1.0, 1.0]  # capped at 1
    assert stats.holm([]).size == 0


@pytest.mark.parametrize(("m", "n"), [(1, 1), (3, 4), (5, 5), (4, 6)])
def test_the_exact_null_distribution_of_u_counts_every_split(m, n):
    pooled = range(m + n)
    counts = np.zeros(m * n + 1)
    for left in itertools.combinations(pooled, m):
        right = [v for v in pooled if v not in left]
        counts[sum(a > b for a in left for b in right)] += 1
    assert stats._mann_whitney_null(m, n).tolist() == counts.tolist()


def test_hodges_lehmann_shift_and_moses_interval():
    # Every difference of 6..10 minus 1..5 lies in 1..9; P(U ≤ 2) = 4/252 ≤ 0.025 < P(U ≤ 3),
    # so the interval runs from the 3rd smallest difference (2) to the 3rd largest (8).
    assert stats.hodges_lehmann([1, 2, 3, 4, 5], [6, 7, 8, 9, 10]) == (5.0, 2.0, 8.0)
    assert stats.hodges_lehmann([6, 7, 8, 9, 10], [1, 2, 3, 4, 5]) == (-5.0, -8.0, -2.0)
    # 3 against 3: the smallest tail, 1/20 each side, is above 0.025: no finite bound
    assert stats.hodges_lehmann([1, 2, 3], [6, 7, 8]) == (5.0, -math.inf, math.inf)
    # a seed that never reached a level is +inf: 10 of the 25 differences are +inf
    assert stats.hodges_lehmann([1, 2, 3, 4, 5], [6, 7, 8, math.inf, math.inf]) == (6, 2, math.inf)
    # two never-reached seeds tie (difference 0); three finite − inf are −inf, the 3rd smallest
    assert stats.hodges_lehmann([1, 2, 3, 4, math.inf], [6, 7, 8, math.inf, math.inf]) == (
        5.0,
        -math.inf,
        math.inf,
    )
    assert all(math.isnan(v) for v in stats.hodges_lehmann([], [1.0]))


def test_moses_interval_covers_a_known_shift_at_its_level():
    """Seeded draws of 5 against 5 seeds shifted by 1.5: the 95 % interval holds the true
    shift in about 1 − 2 · 4/252 = 96.8 % of them (the exact level of the C = 3 interval)."""
    rng = np.random.default_rng(7)
    hits = []
    for _ in range(1000):
        a, b = rng.normal(size=5), rng.normal(size=5) + 1.5
        _, low, high = stats.hodges_lehmann(a, b)
        hits.append(low <= 1.5 <= high)
    assert 0.95 <= np.mean(hits) <= 0.985


def test_the_rank_test_is_exact_with_ties_and_no_variance():
    assert stats.rank_test([1.0] * 5, [0.0] * 5) == pytest.approx(2 / 252)
    assert stats.rank_test([1.0] * 5, [0.0] * 5, "greater") == pytest.approx(1 / 252)
    assert stats.rank_test([1.0, 1.0, 1.0], [1.0, 1.0, 1.0]) == 1.0
    assert math.isnan(stats.rank_test([], [1.0])) and math.isnan(stats.rank_test([1.0], [2.0, 3.0]))
    never = [math.inf] * 4
    assert stats.rank_test([1, 2, 3, 4], never, "less") == pytest.approx(1 / 70)


def test_families_are_each_reference_against_the_other_methods_then_each_other():
    teachers = ("default", "spdl", "rm_sprl", "rm_sprl_published")
    found = families(teachers, ("rm_sprl", "rm_sprl_published"))
    assert found == [
        Family("rm_sprl", ("default", "spdl")),
        Family("rm_sprl_published", ("default", "spdl")),
        Family("rm_sprl", ("rm_sprl_published",)),
    ]
    assert families(("default", "rm_sprl"), ("rm_sprl", "rm_sprl_published")) == [
        Family("rm_sprl", ("default",))
    ]


def test_compare_adjusts_across_the_family_and_gives_the_direction():
    values = {
        "ref": [5.0, 6.0, 7.0, 8.0, 9.0],
        "sooner": [1.0, 2.0, 3.0, 4.0, 4.5],
        "same": [5.5, 6.5, 7.5, 8.5, 4.0],
        "empty": [],
    }
    rows = compare(values, Family("ref", ("sooner", "same", "empty")))
    assert [c.method for c in rows] == ["sooner", "same"]  # no seed, no test
    sooner, same = rows
    assert sooner.effect.p == pytest.approx(2 / 252)
    assert sooner.p_holm == pytest.approx(2 * 2 / 252)  # the smallest of 2, times 2
    assert sooner.p_lower_holm == pytest.approx(2 / 252)
    assert (sooner.direction, sooner.one_sided_direction) == (-1, -1)
    assert (same.direction, same.one_sided_direction) == (0, 0)
    assert compare({"x": [1.0]}, Family("ref", ("x",))) == []


def test_mean_effect_is_welch_where_both_sides_vary_and_the_rank_test_where_not():
    ref, v = [1.0, 1.2, 0.9, 1.1], [2.0, 2.5, 1.9, 2.2]
    e = mean_effect(ref, v)
    welch = scipy_stats.ttest_ind(v, ref, equal_var=False)
    assert e.test == comparisons.WELCH and e.p == pytest.approx(welch.pvalue)
    assert e.shift == pytest.approx(np.mean(v) - np.mean(ref)) and e.low < e.shift < e.high
    assert e.p_higher == pytest.approx(welch.pvalue / 2)
    constant = mean_effect([1.0, 1.0, 1.0], [0.5, 0.7, 0.6])  # success rates at 100 %
    assert constant.test == comparisons.RANK_TEST
    assert constant == rank_effect([1.0, 1.0, 1.0], [0.5, 0.7, 0.6])
