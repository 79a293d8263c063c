"""XLA on one thread, as torch here (``torch_threads``): on small shared machines a second
thread competes with the env and the other runs.

The flag must be in ``XLA_FLAGS`` before JAX is first imported, so the JAX learners
(:mod:`rmsprl.sbx_sac`, :mod:`rmsprl.batched_sac`) call :func:`one_thread` before they import
JAX; flags the user set are kept. This module does not import JAX.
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
