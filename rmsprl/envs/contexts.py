"""The context of an episode, as every env of the package takes it at reset."""

from __future__ import annotations

from typing import Any

import numpy as np


def context_from_options(
    options: dict[str, Any] | None, low: np.ndarray, high: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """``options["context"]`` checked against ``[low, high]``, or a uniform draw if absent.

    Raises a one-line ValueError naming ``options['context']`` and what is allowed.
    """
    low = np.asarray(low, dtype=np.float64)
    high = np.asarray(high, dtype=np.float64)
    if options is None or options.get("context") is None:
        return rng.uniform(low, high)
    raw = options["context"]
    try:
        context = np.array(raw, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"options['context']: got {raw!r}; {_allowed(low, high)}") from None
    if context.shape != low.shape or not (
        np.isfinite(context).all() and (context >= low).all() and (context <= high).all()
    ):
        raise ValueError(
            f"options['context']: got {np.array2string(context, separator=', ')} "
            f"of shape {context.shape}; {_allowed(low, high)}"
        )
    return context


def _allowed(low: np.ndarray, high: np.ndarray) -> str:
    """What ``options['context']`` may be, for an error's message (made only for one: every
    reset checks its context)."""
    bounds = " × ".join(f"[{a:g}, {b:g}]" for a, b in zip(low, high, strict=True))
    return f"allowed: shape ({low.size},), finite, in {bounds}"
