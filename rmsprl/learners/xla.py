"""XLA on one thread, as torch here (``torch_threads``): on small shared machines a second
thread competes with the env and the other runs.

The flag must be in ``XLA_FLAGS`` before JAX is first imported, so the JAX learners
(:mod:`rmsprl.learners.sbx_sac`, :mod:`rmsprl.learners.batched_sac`) call :func:`one_thread` before
they import JAX; flags the user set are kept. This module does not import JAX.
"""

from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger(__name__)

ONE_THREAD_FLAGS = {"--xla_cpu_multi_thread_eigen": "false"}


def one_thread(importer: str) -> None:
    """Add the one-thread flags to ``XLA_FLAGS``; warn if JAX was imported before ``importer``."""
    current = os.environ.get("XLA_FLAGS", "")
    extra = [f"{k}={v}" for k, v in ONE_THREAD_FLAGS.items() if k not in current]
    os.environ["XLA_FLAGS"] = " ".join([current, *extra]).strip()
    if extra and "jax" in sys.modules:
        log.warning("JAX was imported before %s: XLA may use more than one thread", importer)


def unrolled_threefry() -> None:
    """Lower JAX's threefry2x32 (every ``jax.random`` draw) on the CPU unrolled, as JAX lowers it
    on accelerators: the same bits, without the 5-iteration loop JAX emits on the CPU to keep
    programs small. Each iteration of that loop is a dozen tiny kernels, which dominate a
    seed group's action call (``bench/seed_group.py``: about 30 % of it). Imports JAX; does
    nothing (and logs why) where this JAX lacks the private names it replaces.
    """
    try:
        from jax._src.interpreters import mlir
        from jax._src.random import threefry2x32 as threefry

        mlir.register_lowering(
            threefry.threefry2x32_p, threefry._threefry2x32_lowering_rule, platform="cpu"
        )
    except (ImportError, AttributeError) as err:
        log.info("threefry2x32 keeps JAX's CPU lowering: %s", err)
