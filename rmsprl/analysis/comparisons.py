"""Methods compared over seeds: each test with its effect and interval, Holm's correction across
the family of tests behind one claim.

A *family* is one reference method against the methods a claim compares it with ("RM-guided
SPRL reaches 90 % success sooner than every other method" is six tests on Figure 2). Holm's
correction is made across a family, so that a verdict built on several tests holds at the level
it states. Each comparison carries its effect — the shift of the method against the reference
with a 95 % interval — besides its p-value, because with five seeds "not significant" says
little without the size of difference the seeds leave possible.

Pure functions over arrays of per-seed values (:mod:`~rmsprl.analysis.stats` does the
statistics); the figures turn the rows into tables and sentences.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike
from scipy import stats as scipy_stats

from rmsprl.analysis.stats import hodges_lehmann, holm, rank_test, welch_interval

ALPHA = 0.05  # a comparison is significant when its Holm-adjusted p is below this
RANK_TEST = "Mann–Whitney, exact; Hodges–Lehmann shift"
WELCH = "Welch; difference of means"


@dataclass(frozen=True)
class Family:
    """The tests behind one claim: ``reference`` against each of ``methods``."""

    reference: str
    methods: tuple[str, ...]


def families(teachers: Sequence[str], references: Sequence[str]) -> list[Family]:
    """Each reference in ``teachers`` against every teacher that is not a reference, then the
    references against each other (a family of its own: it is not part of the claims about the
    other methods)."""
    refs = [r for r in references if r in teachers]
    others = tuple(t for t in teachers if t not in references)
    found = [Family(r, others) for r in refs if others]
    found += [Family(refs[0], (r,)) for r in refs[1:]]
    return found


@dataclass(frozen=True)
class Effect:
    """One test of a method's seeds against the reference's: the method's shift against the
    reference (method − reference) with its 95 % interval, and the test's p-values: two-sided,
    and one-sided that the method is higher or lower."""

    test: str
    shift: float
    low: float
    high: float
    p: float
    p_higher: float
    p_lower: float


def rank_effect(reference: ArrayLike, values: ArrayLike) -> Effect:
    """Mann–Whitney's exact test and the Hodges–Lehmann shift with Moses's interval: for
    values with ties or no variance (success rates, times to a level with +inf for never)."""
    shift, low, high = hodges_lehmann(reference, values)
    p = {alt: rank_test(values, reference, alt) for alt in ("two-sided", "greater", "less")}
    return Effect(RANK_TEST, shift, low, high, p["two-sided"], p["greater"], p["less"])


def mean_effect(reference: ArrayLike, values: ArrayLike) -> Effect:
    """Welch's test and the difference of means with its Welch interval, for continuous values
    (returns); the rank test where a side has no variance, for which Welch's is no test."""
    ref, v = np.asarray(reference, dtype=float), np.asarray(values, dtype=float)
    if min(len(ref), len(v)) < 2 or np.ptp(ref) == 0 or np.ptp(v) == 0:
        return rank_effect(ref, v)
    diff, low, high = welch_interval(ref, v)
    p = {
        alt: float(scipy_stats.ttest_ind(v, ref, equal_var=False, alternative=alt).pvalue)
        for alt in ("two-sided", "greater", "less")
    }
    return Effect(WELCH, diff, low, high, p["two-sided"], p["greater"], p["less"])


@dataclass(frozen=True)
class Comparison:
    """A method against a family's reference, with the family's Holm-adjusted p-values."""

    reference: str
    method: str
    reference_seeds: int
    method_seeds: int
    effect: Effect
    p_holm: float  # two-sided
    p_higher_holm: float  # one-sided: the method is higher
    p_lower_holm: float  # one-sided: the method is lower

    @property
    def direction(self) -> int:
        """+1 where the method is significantly higher than the reference (two-sided, Holm
        p < ALPHA), −1 where significantly lower, 0 where the seeds do not tell them apart."""
        if not self.p_holm < ALPHA or not self.effect.shift or math.isnan(self.effect.shift):
            return 0
        return 1 if self.effect.shift > 0 else -1

    @property
    def one_sided_direction(self) -> int:
        """As :attr:`direction`, by the one-sided tests: for a claim with a direction, each
        side tested on its own (+1: the method significantly higher, −1: lower)."""
        if self.p_higher_holm < ALPHA:
            return 1
        return -1 if self.p_lower_holm < ALPHA else 0


def compare(
    values: Mapping[str, ArrayLike],
    family: Family,
    effect: Callable[[ArrayLike, ArrayLike], Effect] = rank_effect,
) -> list[Comparison]:
    """Every method of ``family`` that has seeds in ``values`` against its reference, each
    p-value Holm-adjusted across them; empty when the reference has no seed."""
    ref = np.asarray(values.get(family.reference, []), dtype=float)
    methods = [m for m in family.methods if len(values.get(m, []))]
    if not len(ref) or not methods:
        return []
    effects = [effect(ref, np.asarray(values[m], dtype=float)) for m in methods]
    adjusted = [holm([getattr(e, k) for e in effects]) for k in ("p", "p_higher", "p_lower")]
    return [
        Comparison(
            family.reference, m, len(ref), len(values[m]), e, *(float(a[i]) for a in adjusted)
        )
        for i, (m, e) in enumerate(zip(methods, effects, strict=True))
    ]


def comparison_table(
    comparisons: Sequence[Comparison],
    label: Callable[[str], str],
    scale: float = 1.0,
    unit: str = "",
    words: tuple[str, str, str] = ("higher", "lower", "no significant difference"),
    one_sided: bool = False,
) -> pd.DataFrame:
    """The comparisons as rows: reference, method, seeds, the test, the shift and its interval
    (divided by ``scale``, in ``unit``), p, Holm's p, and in ``words`` whether the method is
    significantly higher, lower, or neither. ``one_sided``: each direction's p and Holm's p in
    place of the two-sided ones, the verdict by :attr:`Comparison.one_sided_direction`."""
    suffix = f" ({unit})" if unit else ""
    table = pd.DataFrame(
        [
            {
                "reference": label(c.reference),
                "method": label(c.method),
                "seeds (method, reference)": f"{c.method_seeds}, {c.reference_seeds}",
                "test": c.effect.test,
                f"shift, method − reference{suffix}": c.effect.shift / scale,
                "95 % CI low": c.effect.low / scale,
                "95 % CI high": c.effect.high / scale,
                "p": c.effect.p,
                "p (Holm)": c.p_holm,
                "p (method higher)": c.effect.p_higher,
                "p (method higher, Holm)": c.p_higher_holm,
                "p (method lower)": c.effect.p_lower,
                "p (method lower, Holm)": c.p_lower_holm,
                "method vs reference": {1: words[0], -1: words[1], 0: words[2]}[
                    c.one_sided_direction if one_sided else c.direction
                ],
            }
            for c in comparisons
        ],
        columns=[
            "reference",
            "method",
            "seeds (method, reference)",
            "test",
            f"shift, method − reference{suffix}",
            "95 % CI low",
            "95 % CI high",
            "p",
            "p (Holm)",
            "p (method higher)",
            "p (method higher, Holm)",
            "p (method lower)",
            "p (method lower, Holm)",
            "method vs reference",
        ],
    )
    if one_sided:
        return table.drop(columns=["p", "p (Holm)"])
    return table.drop(columns=[c for c in table.columns if c.startswith("p (method")])
