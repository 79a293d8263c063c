"""What the paper and the published code reported, for a report to set beside its reproduction.

The supplement's figures carry no numbers in its text, so a claim is the sentence the paper
makes about a figure; the published code's own runs (cevahir-koprulu/rm-guided-sprl, "UAI final
version" 66bb40e, as measured in the issue that asked for ``protocol=published``) give reference
points on a curve. Both are data, kept here so that every report quotes them the same way.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ReferenceCurve:
    """A curve the published code produced: evaluation success at some iterations."""

    label: str
    teacher: str  # the rmsprl teacher that runs the same estimator
    settings: str  # how its run differs from the reproduction's, in words
    success: tuple[tuple[int, float], ...]  # (iteration, success rate)


@dataclass(frozen=True)
class PaperClaim:
    """What the paper says a figure shows, and the published code's reference curves."""

    claim: str
    source: str
    fastest: tuple[str, ...]  # the method the paper says is first: as corrected, as published
    reference: tuple[ReferenceCurve, ...] = ()
    never_succeed: tuple[str, ...] = ()  # the teachers the paper says never accomplish the task
    never_succeed_claim: str = ""  # what the paper says of them, and where


_PUBLISHED_SETTINGS = (
    "the published code, seed 1, K_OFFSET 20 (Table 1: 70), 30 target contexts every 10 iterations"
)

CLAIMS = {
    "fig2": PaperClaim(
        claim=(
            "RM-guided SPRL reaches high success on the wide two-door target in fewer curriculum "
            "updates than every other method (it converges fastest)"
        ),
        source="the paper's main text; the supplement's Figure 2 and B.2.1",
        fastest=("rm_sprl", "rm_sprl_published"),
        reference=(
            ReferenceCurve(
                "published code, RM-guided SPRL (constant weights)",
                "rm_sprl_published",
                _PUBLISHED_SETTINGS,
                ((60, 0.0), (100, 0.03), (120, 0.33), (130, 0.93), (140, 1.0)),
            ),
            ReferenceCurve(
                "published code, Intermediate SPRL",
                "intermediate_sprl",
                _PUBLISHED_SETTINGS,
                ((60, 0.0), (100, 0.33), (120, 0.93), (130, 1.0), (140, 0.97)),
            ),
        ),
        never_succeed=("goal_gan", "alp_gmm"),
        never_succeed_claim=(
            "GoalGAN and ALP-GMM fail to accomplish the task in every experiment, with every "
            "combination of their grid searches' values (the supplement, B.1, before its Table 3)"
        ),
    ),
}


@dataclass(frozen=True)
class SupplementTable:
    """A supplement table of one entry per seed and method, as printed: what the published
    code's runs ended with. Its rows are keyed by the rmsprl teacher that runs the same
    estimator (the paper's RM-guided SPRL is ``rm_sprl_published``)."""

    title: str
    claim: str  # what the supplement says the table shows
    rows: dict[str, tuple[tuple[float, ...], ...]]  # teacher → per seed, seeds 1..10


# Each rmsprl teacher and the supplement row it is set beside: the corrected estimator beside
# the published one's numbers, since the paper has no other.
SUPPLEMENT_ROW = {
    "rm_sprl": "rm_sprl_published",
    "rm_sprl_published": "rm_sprl_published",
    "intermediate_sprl": "intermediate_sprl",
}

TABLE4 = SupplementTable(
    title="the supplement's Table 4: the final policies' expected discounted return and success",
    claim=(
        "RM-guided SPRL's final policies succeed in every run; in the last run of Intermediate "
        "SPRL the agent fails to learn a policy that completes the task (B.2.3)"
    ),
    rows={
        "rm_sprl_published": (
            (455.37, 1.00), (472.31, 1.00), (479.13, 1.00), (506.75, 1.00), (446.76, 0.99),
            (472.85, 1.00), (501.31, 1.00), (467.63, 1.00), (507.10, 1.00), (499.94, 1.00),
        ),
        "intermediate_sprl": (
            (475.57, 1.00), (488.74, 1.00), (467.48, 1.00), (475.58, 1.00), (492.25, 1.00),
            (509.89, 1.00), (485.06, 1.00), (493.68, 1.00), (492.13, 1.00), (-0.47, 0.00),
        ),
    },
)  # fmt: skip

TABLE5 = SupplementTable(
    title="the supplement's Table 5: the final iteration's context distribution mean",
    claim=(
        "every RM-guided SPRL curriculum reaches the target's mean (4, 7, 10); in the last run "
        "of Intermediate SPRL the curriculum does not converge to the target (B.2.3)"
    ),
    rows={
        "rm_sprl_published": (
            (3.99, 7.00, 9.99), (3.99, 6.99, 9.99), (4.00, 6.99, 9.99), (4.00, 7.00, 9.99),
            (4.00, 6.99, 9.99), (4.00, 7.00, 9.99), (4.00, 7.00, 9.99), (3.99, 6.99, 9.997),
            (3.99, 6.99, 10.00), (3.99, 7.00, 9.99),
        ),
        "intermediate_sprl": (
            (3.98, 6.98, 9.98), (3.99, 6.98, 9.99), (3.96, 6.97, 9.94), (3.95, 6.96, 9.96),
            (3.99, 6.99, 9.99), (3.98, 6.97, 9.98), (3.98, 6.99, 9.99), (3.98, 6.97, 9.97),
            (3.98, 6.98, 9.99), (0.11, 1.44, 3.74),
        ),
    },
)  # fmt: skip
