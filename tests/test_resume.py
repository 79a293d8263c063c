"""Runs survive interruption (SIGKILL, full or read-only disks) and resume exactly."""

import csv
import fcntl
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import TINY, interrupt_after, metrics_rows, resumable

from rmsprl.app.build import build_runner
from rmsprl.errors import RunError
from rmsprl.rundir import layout
from rmsprl.rundir.checkpoint import CheckpointError, latest_checkpoint, read_checkpoint

REPO = Path(__file__).resolve().parent.parent
RESUMABLE = resumable(6)


@pytest.fixture
def reference(compose_config, tmp_path_factory) -> list[dict]:
    run_dir = tmp_path_factory.mktemp("reference")
    build_runner(compose_config(*RESUMABLE), run_dir).run()
    return metrics_rows(run_dir)


def test_interrupted_run_resumes_to_the_same_rows_and_values(compose_config, tmp_path, reference):
    runner = build_runner(compose_config(*RESUMABLE), tmp_path)
    with pytest.raises(KeyboardInterrupt):
        runner.run(writers=interrupt_after(4))
    # Killed after iteration 4's row, before its checkpoint: the newest is iteration 3, and
    # only two are kept.
    names = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert names == ["iteration_000002", "iteration_000003"]
    rows = build_runner(compose_config(*RESUMABLE), tmp_path).run()
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert metrics_rows(tmp_path) == reference
    # A finished run keeps its final files and one checkpoint, of its last iteration.
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == ["iteration_000006"]


def test_a_finished_run_grows_to_the_rows_of_a_longer_run(compose_config, tmp_path, reference):
    build_runner(compose_config(*resumable(4)), tmp_path).run()
    assert sorted(p.name for p in (tmp_path / "checkpoints").iterdir()) == ["iteration_000004"]
    rows = build_runner(compose_config(*resumable(6)), tmp_path).run()
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert metrics_rows(tmp_path) == reference
    assert "iterations: 6" in (tmp_path / "run_config.yaml").read_text()
    assert build_runner(compose_config(*resumable(6)), tmp_path).plan().kind == "finished"


def test_runner_iterations_is_not_part_of_the_run_directory():
    assert layout.override_suffix(["runner.iterations=400", "teacher.epsilon=0.1"]) == (
        "teacher.epsilon=0.1"
    )


def test_a_run_cannot_shrink(tmp_path):
    run_dir = tmp_path / "run"
    assert subprocess.run(app(*resumable(3), run_dir=run_dir), cwd=REPO).returncode == 0
    before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    result = subprocess.run(
        app(*resumable(2), run_dir=run_dir), cwd=REPO, capture_output=True, text=True
    )
    assert result.returncode == 2
    output = result.stdout + result.stderr
    (line,) = [ln for ln in output.splitlines() if "invalid config" in ln]
    assert "runner.iterations: " in line and "holds a run of 3 iterations" in line
    assert "can grow, not shrink: got 2; allowed: >= 3" in line
    assert {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()} == before


def test_a_finished_run_without_its_final_checkpoint_cannot_grow(compose_config, tmp_path):
    build_runner(compose_config(*resumable(2)), tmp_path).run()
    shutil.rmtree(tmp_path / "checkpoints")  # as a run finished before rmsprl kept one
    with pytest.raises(CheckpointError, match="finished at 2 iterations and kept no checkpoint"):
        build_runner(compose_config(*resumable(3)), tmp_path).plan()


def test_finished_run_is_recognised_not_rerun(compose_config, tmp_path):
    build_runner(compose_config(*RESUMABLE), tmp_path).run()
    stamp = (tmp_path / "policy.zip").stat().st_mtime_ns
    rows = build_runner(compose_config(*RESUMABLE), tmp_path).run()
    assert len(rows) == 6 and (tmp_path / "policy.zip").stat().st_mtime_ns == stamp


def app(*overrides: str, run_dir: Path) -> list[str]:
    return [sys.executable, "-m", "rmsprl", f"hydra.run.dir={run_dir}", *overrides]


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killed_in_the_middle_of_an_iteration_then_resumed(tmp_path, reference, signum):
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(app(*RESUMABLE, run_dir=run_dir), cwd=REPO, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600  # generous: the machine may be busy
    while proc.poll() is None and time.time() < deadline:
        metrics = run_dir / "metrics.csv"
        lines = metrics.read_text().count("\n") if metrics.exists() else 0
        if lines >= 3 and latest_checkpoint(run_dir) is not None:  # header + 2 rows
            time.sleep(0.3)  # into the next iteration
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    assert latest_checkpoint(run_dir) is not None, "no checkpoint within the deadline"
    os.kill(proc.pid, signum)
    proc.wait()
    assert len(metrics_rows(run_dir)) < 6, "the run finished before it could be killed"
    resumed = subprocess.run(
        app(*RESUMABLE, run_dir=run_dir), cwd=REPO, capture_output=True, text=True
    )
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming from" in resumed.stdout + resumed.stderr
    assert metrics_rows(run_dir) == reference


def test_a_different_config_in_the_same_directory_is_refused(tmp_path):
    run_dir = tmp_path / "run"
    first = subprocess.run(app(*RESUMABLE, run_dir=run_dir), cwd=REPO, capture_output=True)
    assert first.returncode == 0
    before = (run_dir / "metrics.csv").read_bytes()
    second = subprocess.run(
        app(*RESUMABLE, "teacher.epsilon=0.1", run_dir=run_dir),
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert second.returncode == 2
    assert "teacher.epsilon: 0.05 there, 0.1 here" in second.stdout + second.stderr
    assert (run_dir / "metrics.csv").read_bytes() == before


def test_corrupt_checkpoint_gets_one_line_and_nothing_is_lost(compose_config, tmp_path):
    runner = build_runner(compose_config(*RESUMABLE), tmp_path)
    with pytest.raises(KeyboardInterrupt):
        runner.run(writers=interrupt_after(3))
    newest = latest_checkpoint(tmp_path)
    state = newest / "state.pkl"
    state.write_bytes(state.read_bytes()[:100])
    files = {
        p: p.read_bytes()
        for p in tmp_path.rglob("*")
        if p.is_file() and "tensorboard" not in p.parts
    }
    result = subprocess.run(
        app(*RESUMABLE, run_dir=tmp_path), cwd=REPO, capture_output=True, text=True
    )
    output = result.stdout + result.stderr
    assert result.returncode == 2
    assert f"cannot resume: {state}: unreadable" in output
    assert "Traceback" not in output
    for path, content in files.items():
        if path.name != "run_config.yaml":
            assert path.read_bytes() == content, path


def test_unwritable_output_directory_is_refused_before_hydra_writes(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    result = subprocess.run(app(run_dir=blocker / "run"), cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"rmsprl: invalid config: hydra.run.dir: cannot write to {blocker / 'run'} (Not a "
        "directory); allowed: a directory this user can create and write"
    ]


def test_the_default_run_directory_is_checked_without_a_warning(tmp_path):
    """The default directory (outputs/<case>/...) reads Hydra's runtime choices; the check
    that it can be written resolved it before Hydra had set them, warned and checked nothing."""
    overrides = [o for o in TINY if not o.startswith("runner.iterations=")]
    overrides.append("runner.iterations=1")
    default = [sys.executable, "-m", "rmsprl", *overrides]
    result = subprocess.run(default, cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "Warning" not in result.stderr and "HydraConfig was not set" not in result.stderr
    (tmp_path / "outputs").rename(tmp_path / "finished")
    (tmp_path / "outputs").write_text("")  # the default directory cannot be made
    result = subprocess.run(default, cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "rmsprl: invalid config: hydra.run.dir: cannot write to outputs/two_door/rm_sprl/quick/"
        f"seed1/{layout.override_suffix(overrides)} (Not a directory); "
        "allowed: a directory this user can create and write"
    ]


@pytest.fixture
def small_filesystem(tmp_path):
    mount_point = tmp_path / "fs"
    mount_point.mkdir()
    subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(mount_point)], check=True
    )
    try:
        yield mount_point
    finally:
        repair(mount_point)
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


def fill(directory: Path) -> None:
    with (directory / "filler").open("wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass


def make_read_only(directory: Path) -> None:
    """Immutable directories refuse new files even to root (a plain chmod would not)."""
    run_dir = directory / "run"
    for path in (run_dir, run_dir / "checkpoints"):
        subprocess.run(["chattr", "+i", str(path)], check=True)


def repair(directory: Path) -> None:
    run_dir = directory / "run"
    for path in (run_dir, run_dir / "checkpoints"):
        subprocess.run(["chattr", "-i", str(path)], check=False)
    (directory / "filler").unlink(missing_ok=True)


@pytest.mark.parametrize("fault", [fill, make_read_only], ids=["disk-full", "read-only"])
def test_disk_fault_stops_clearly_and_keeps_the_last_checkpoint(
    compose_config, small_filesystem, tmp_path, fault
):
    run_dir = small_filesystem / "run"
    overrides = [*RESUMABLE, "case.sac.buffer_size=5000"]  # small checkpoints
    build_runner(compose_config(*overrides), tmp_path / "reference").run()
    reference_buffer_5000 = metrics_rows(tmp_path / "reference")
    runner = build_runner(compose_config(*overrides), run_dir)
    # After iteration 3's row the disk fails: iteration 3's checkpoint cannot be written.

    def failing(row):
        if row["iteration"] == 3:
            fault(small_filesystem)

    with pytest.raises(RunError) as err:
        runner.run(writers=[failing])
    message = str(err.value)
    assert "\n" not in message
    assert "the last complete checkpoint, iteration_000002, is intact" in message
    assert read_checkpoint(latest_checkpoint(run_dir)).iteration == 2
    # Repair the disk; the same run resumes and ends as if nothing had happened.
    repair(small_filesystem)
    build_runner(compose_config(*overrides), run_dir).run()
    assert metrics_rows(run_dir) == reference_buffer_5000


def test_a_mujoco_run_resumes_mid_episode_to_the_same_values(compose_config, tmp_path):
    """The HalfCheetah's MuJoCo state is checkpointed with the env, mid-episode."""
    overrides = [
        "case=halfcheetah",
        *RESUMABLE,
        "case.sac.buffer_size=5000",
        "env.max_episode_steps=300",  # episodes run across iteration boundaries
    ]
    build_runner(compose_config(*overrides), tmp_path / "reference").run()
    runner = build_runner(compose_config(*overrides), tmp_path / "run")
    with pytest.raises(KeyboardInterrupt):
        runner.run(writers=interrupt_after(3))
    build_runner(compose_config(*overrides), tmp_path / "run").run()
    assert metrics_rows(tmp_path / "run") == metrics_rows(tmp_path / "reference")


def test_a_second_process_on_the_same_run_waits_for_the_first(tmp_path):
    """Two launches needing one run (two figure targets): the second waits for the lock."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    command = [sys.executable, "-m", "rmsprl", f"hydra.run.dir={run_dir}", *TINY]
    # The wait is logged to the console: the run's log file is opened once the start is
    # accepted, after the lock.
    log = tmp_path / "second.out"
    with (run_dir / ".lock").open("a") as lock, log.open("w") as out:
        fcntl.flock(lock, fcntl.LOCK_EX)  # this test is the first process
        second = subprocess.Popen(command, cwd=REPO, stdout=out)
        deadline = time.monotonic() + 120
        while "waiting for it" not in log.read_text():
            assert second.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(0.5)
        assert second.poll() is None and not (run_dir / "metrics.csv").exists()
        fcntl.flock(lock, fcntl.LOCK_UN)
    assert second.wait(timeout=300) == 0
    with (run_dir / "metrics.csv").open() as f:
        assert [r["iteration"] for r in csv.DictReader(f)] == ["1", "2", "3"]


def test_a_run_recorded_with_a_moved_target_is_the_same_run(compose_config, tmp_path):
    """conf/mapping's builders moved from rmsprl.check_mapping: older runs still resume."""
    from omegaconf import OmegaConf

    from rmsprl.errors import ConfigError
    from rmsprl.rundir.planning import check_same_config

    config = OmegaConf.to_container(compose_config(*RESUMABLE), resolve=True)
    assert config["mapping"]["_target_"] == "rmsprl.reward_machines.derive.expert_mapping"
    recorded = {**config, "mapping": {**config["mapping"]}}
    recorded["mapping"]["_target_"] = "rmsprl.check_mapping.expert_mapping"
    check_same_config(config, recorded, tmp_path, "run_config.yaml")
    recorded["mapping"]["_target_"] = "rmsprl.check_mapping.derived_mapping"
    with pytest.raises(ConfigError, match="mapping._target_"):
        check_same_config(config, recorded, tmp_path, "run_config.yaml")


def _old_module(module_name: str) -> str | None:
    """The name a module had before issue 38's move (None for one that did not move)."""
    for old, new in layout.MOVED_MODULES.items():
        if module_name == new or module_name.startswith(new + "."):
            return old + module_name[len(new) :]
    return None


def _as_recorded_target(line: str) -> str:
    """A ``_target_: <name>`` line of a config with the name before the move."""
    key, _, target = line.partition(": ")
    module, _, attribute = target.rpartition(".")
    old = _old_module(module) if key.strip() == "_target_" else None
    return f"{key}: {old}.{attribute}" if old else line


def _as_recorded_before_the_move(state_file: Path) -> None:
    """Pickle ``state_file`` again as the code before the move would have: each class and
    function of a moved module under the module's old name."""
    import pickle

    moved = {m: old for m in list(sys.modules) if (old := _old_module(m)) is not None}
    renamed = [
        (value, name)
        for name in moved
        for value in vars(sys.modules[name]).values()
        if getattr(value, "__module__", None) == name
    ]
    with state_file.open("rb") as f:
        state = pickle.load(f)
    sys.modules.update({old: sys.modules[name] for name, old in moved.items()})
    try:
        for value, name in renamed:
            value.__module__ = moved[name]
        data = pickle.dumps(state)
    finally:
        for value, name in renamed:
            value.__module__ = name
        for old in moved.values():
            del sys.modules[old]
    state_file.write_bytes(data)


def test_a_run_started_before_the_modules_moved_resumes_to_the_same_rows(
    compose_config, tmp_path, reference
):
    """Its config names the callables by their old modules (rmsprl.loop.runner was
    rmsprl.runner, …) and its checkpoint pickled its classes under them: the run resumes."""
    import json

    from rmsprl.rundir import atomic

    with pytest.raises(KeyboardInterrupt):
        build_runner(compose_config(*RESUMABLE), tmp_path).run(writers=interrupt_after(4))
    config = tmp_path / layout.RUN_CONFIG_FILE
    text = "\n".join(_as_recorded_target(line) for line in config.read_text().splitlines())
    assert "_target_: rmsprl.runner.CurriculumRunner" in text
    assert "_target_: rmsprl.loop.evaluation" not in text
    config.write_text(text)
    checkpoint = latest_checkpoint(tmp_path)
    state_file = checkpoint / layout.STATE_FILE
    _as_recorded_before_the_move(state_file)
    data = state_file.read_bytes()
    assert b"rmsprl.episodes" in data and b"rmsprl.teachers.episodes" not in data
    manifest = json.loads((checkpoint / layout.MANIFEST_FILE).read_text())
    manifest["files"][layout.STATE_FILE] = atomic.file_record(state_file)
    (checkpoint / layout.MANIFEST_FILE).write_text(json.dumps(manifest))
    rows = build_runner(compose_config(*RESUMABLE), tmp_path).run()
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert metrics_rows(tmp_path) == reference
