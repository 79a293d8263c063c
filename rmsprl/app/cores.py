"""A CPU core of its own for a process that runs a seed group beside others.

XLA keeps a pool of threads in every process. Two seed groups side by side on two cores, each
free to run anywhere, spend much of their time in each other's way: measured here, two Case-1
groups made 11 100 env steps/s between them unpinned and 16 100 pinned, two Case-3 groups 660
and 1 360 (``bench/two_groups.py``). :func:`claimed_core` gives the calling process the
lowest core no other process holds (a lock file per core, so that separate launches share the
cores too) and pins all its threads to it; without a free core it pins nothing.
"""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

log = logging.getLogger(__name__)

LOCK_DIR = Path(tempfile.gettempdir()) / "rmsprl-cores"


def pin_threads(cores: set[int]) -> None:
    """Every thread of this process (XLA's pool included) on ``cores``."""
    for task in Path("/proc/self/task").iterdir():
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.sched_setaffinity(int(task.name), cores)
    os.sched_setaffinity(0, cores)  # threads started from now on inherit it


@contextlib.contextmanager
def claimed_core() -> Iterator[int | None]:
    """Pin this process to a core no other claimant holds, for the ``with`` block; the core
    (None where every core of this process's affinity is held, or there is only one)."""
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) < 2:
        yield None
        return
    LOCK_DIR.mkdir(exist_ok=True)
    for core in allowed:
        lock = open(LOCK_DIR / f"core{core}.lock", "w")  # noqa: SIM115  (held by the block)
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        try:
            pin_threads({core})
            log.info("pinned to core %d", core)
            yield core
        finally:
            pin_threads(set(allowed))
            lock.close()
        return
    log.info("every core is held by another group: not pinned")
    yield None
