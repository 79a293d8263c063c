"""A core of its own for each seed-group process (rmsprl/app/cores.py)."""

import os
import subprocess
import sys
import threading

import pytest

from rmsprl.app import cores

CORES = sorted(os.sched_getaffinity(0))
pytestmark = pytest.mark.skipif(len(CORES) < 2, reason="pinning needs two cores")


def claim_elsewhere(lock_dir):
    """The core another process (started on every core) claims."""
    code = (
        "import sys; from pathlib import Path; from rmsprl.app import cores; "
        "cores.LOCK_DIR = Path(sys.argv[1]); "
        "with_claim = cores.claimed_core(); core = with_claim.__enter__(); print(core)"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, str(lock_dir)],
        capture_output=True,
        text=True,
        check=True,
        preexec_fn=lambda: os.sched_setaffinity(0, set(CORES)),  # started unpinned
    )
    return result.stdout.strip()


def test_each_claim_gets_its_own_core_and_pins_every_thread(tmp_path, monkeypatch):
    monkeypatch.setattr(cores, "LOCK_DIR", tmp_path)
    started, stop = threading.Event(), threading.Event()

    def wait():
        started.set()
        stop.wait()

    thread = threading.Thread(target=wait)
    thread.start()  # a thread from before the claim, as XLA's pool is
    started.wait()
    try:
        with cores.claimed_core() as first:
            assert first == CORES[0]
            assert os.sched_getaffinity(0) == {first}
            assert os.sched_getaffinity(thread.native_id) == {first}
            assert claim_elsewhere(tmp_path) == str(CORES[1])
        assert os.sched_getaffinity(0) == set(CORES)
        assert os.sched_getaffinity(thread.native_id) == set(CORES)
        with cores.claimed_core() as again:
            assert again == CORES[0]  # released
    finally:
        stop.set()
        thread.join()


def test_with_every_core_held_nothing_is_pinned(tmp_path, monkeypatch):
    monkeypatch.setattr(cores, "LOCK_DIR", tmp_path)
    import fcntl

    tmp_path.mkdir(exist_ok=True)
    held = [open(tmp_path / f"core{c}.lock", "w") for c in CORES]  # noqa: SIM115
    try:
        for lock in held:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        assert claim_elsewhere(tmp_path) == "None"
    finally:
        for lock in held:
            lock.close()
