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
