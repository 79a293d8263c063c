"""Signals that wait until a file is in place: a scheduler's warning never lands inside a write.

Slurm warns a job before its time limit, or before it is preempted, with a signal (submitit
asks for ``USR2``; ``USR1`` is the other common choice), and submitit's handler checkpoints,
requeues the job and exits from inside whatever the job was doing. Landing inside
``torch.save`` or the rename of a checkpoint, that exit turned a requeue into a failed job.
:func:`deferred` holds these signals back while a file is written and delivers them, to the
handler that was set, as soon as it is in place.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

# The signals a scheduler warns with before it stops a job.
WARNING_SIGNALS = (signal.SIGUSR1, signal.SIGUSR2)

_deferring = False


@contextlib.contextmanager
def deferred(signums: tuple[signal.Signals, ...] = WARNING_SIGNALS) -> Iterator[None]:
    """Hold ``signums`` back inside the block; deliver those that came, once, after it.

    Python runs signal handlers in the main thread only, so outside it (and inside an outer
    :func:`deferred`) this changes nothing. A signal whose handler is the default or ignored
    is not touched: only a handler a program set can act in the middle of a write.
    """
    global _deferring
    if _deferring or threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        if signum not in pending:
            pending.append(signum)

    previous = {}
    for signum in signums:
        handler = signal.getsignal(signum)
        if callable(handler):
            previous[signum] = handler
            signal.signal(signum, hold)
    _deferring = True
    try:
        yield
    finally:
        _deferring = False
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in pending:
            signal.raise_signal(signum)
