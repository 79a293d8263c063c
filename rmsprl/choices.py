"""A self-paced teacher's choices, each a type (``teacher.estimator``, …).

:mod:`rmsprl.schema` types the teacher's config keys with them, so Hydra refuses any other
value as it composes the config, naming the allowed ones; the teacher
(:class:`rmsprl.teachers.SelfPacedTeacher`) dispatches on the members. Where the published
code and the supplement's text differ, ``conf/protocol/<name>.yaml`` sets the choice. Pure
Python: the teachers and the schema both import it, and the teachers import no Hydra.
"""

from __future__ import annotations

from enum import StrEnum


class Estimator(StrEnum):
    """``teacher.estimator``: the return estimate the update maximises."""

    episode = "episode"  # Ĵ, the episode returns importance-weighted (SPDL, Intermediate SPRL)
    rm = "rm"  # Ĵ_RM, the RM-decomposed returns, with their gradient (RM-guided SPRL)
    rm_published = "rm_published"  # Ĵ_RM held constant in the optimisation, as published


class AlphaPerformance(StrEnum):
    """``teacher.alpha_performance``: how α reads the mean return."""

    clip = "clip"  # max(0, ·): the supplement, the published RM-guided teacher
    abs = "abs"  # |·|: the published SPDL and Intermediate SPRL teacher


class AlphaOffset(StrEnum):
    """``teacher.alpha_offset``: the first update with α > 0."""

    after_k_alpha = "after_k_alpha"  # update K_α + 1 (the supplement)
    at_k_alpha = "at_k_alpha"  # update K_α (the published alpha function)


class TrustRegionKL(StrEnum):
    """``teacher.trust_region_kl``: which way the trust region's KL runs."""

    new_old = "new_old"  # KL(ρ_new ‖ ρ_old) ≤ ε (the supplement)
    old_new = "old_new"  # KL(ρ_old ‖ ρ_new) ≤ ε (the published old_kl_con)


class WarmupEpisodes(StrEnum):
    """``teacher.warmup_episodes``: the episodes of the iterations before K_OFFSET."""

    drop = "drop"  # unused; the first update, at K_OFFSET + 1, sees that iteration's
    keep = "keep"  # held; the first update, at the end of K_OFFSET, sees every one (published)


class WeightDensity(StrEnum):
    """``teacher.importance_weights``: the densities in the importance weights."""

    truncated = "truncated"  # the Gaussians truncated to the context box, as contexts are drawn
    gaussian = "gaussian"  # the untruncated Gaussians (the published code)


CHOICES: dict[str, type[StrEnum]] = {
    "estimator": Estimator,
    "alpha_performance": AlphaPerformance,
    "alpha_offset": AlphaOffset,
    "trust_region_kl": TrustRegionKL,
    "warmup_episodes": WarmupEpisodes,
    "importance_weights": WeightDensity,
}
