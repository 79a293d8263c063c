"""A scheduler's warning signal (USR1/USR2) that comes while a run-directory file is written
is delivered once the file is in place (rundir.signals, used by rundir.atomic.replacing):
submitit's handler requeues and exits from where the signal lands, and inside a checkpoint's
write that turned a requeue into a failed job."""

import os
import signal

import pytest

from rmsprl.rundir import atomic, signals


@pytest.fixture
def handler():
    """A USR2 handler that records, each time it runs, what the file ``seen`` names holds."""
    calls: list[bytes | None] = []
    seen = {}

    def record(signum, frame):
        path = seen["path"]
        calls.append(path.read_bytes() if path.exists() else None)

    previous = signal.signal(signal.SIGUSR2, record)
    yield calls, seen
    signal.signal(signal.SIGUSR2, previous)


def test_a_signal_sent_inside_a_write_is_handled_once_the_file_is_complete(tmp_path, handler):
    calls, seen = handler
    path = seen["path"] = tmp_path / "checkpoint.pt"
    path.write_bytes(b"old")
    with atomic.replacing(path) as tmp:
        with tmp.open("wb") as f:
            f.write(b"new ")
            os.kill(os.getpid(), signal.SIGUSR2)
            os.kill(os.getpid(), signal.SIGUSR2)  # the same signal twice: one delivery
            f.write(b"content")
        assert calls == []  # held back while the file is written
    assert calls == [b"new content"]
    # The handler is back: a signal outside a write is handled at once.
    os.kill(os.getpid(), signal.SIGUSR2)
    assert calls == [b"new content"] * 2


def test_a_handler_that_exits_leaves_the_new_file_in_place(tmp_path):
    """submitit's handler ends with sys.exit: the write it interrupts is finished first."""

    def exit_like_submitit(signum, frame):
        raise SystemExit(-1)

    previous = signal.signal(signal.SIGUSR1, exit_like_submitit)
    path = tmp_path / "metrics.csv"
    try:
        with pytest.raises(SystemExit), atomic.replacing(path) as tmp:
            tmp.write_text("iteration\n")
            os.kill(os.getpid(), signal.SIGUSR1)
            tmp.write_text("iteration\n1\n")
    finally:
        signal.signal(signal.SIGUSR1, previous)
    assert path.read_text() == "iteration\n1\n"
    assert not atomic.temporary_path(path).exists()


def test_nested_deferral_delivers_after_the_outer_block(handler, tmp_path):
    calls, seen = handler
    seen["path"] = tmp_path / "none"
    with signals.deferred():
        with signals.deferred():
            os.kill(os.getpid(), signal.SIGUSR2)
        assert calls == []
    assert calls == [None]


def test_default_and_ignored_signals_are_left_alone():
    previous = signal.signal(signal.SIGUSR1, signal.SIG_IGN)
    try:
        with signals.deferred():
            assert signal.getsignal(signal.SIGUSR1) is signal.SIG_IGN
            os.kill(os.getpid(), signal.SIGUSR1)  # ignored, as without the deferral
    finally:
        signal.signal(signal.SIGUSR1, previous)
