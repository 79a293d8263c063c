"""A run directory never lies: faults injected into real runs (write errors and SIGKILLs at
named points, by strace; damaged, truncated and swapped files) end in a whole run or a visibly
unfinished one, and a refused start leaves the directory exactly as it was."""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import (
    NO_STRACE,
    REPO,
    STRACE,
    compose_overrides,
    interrupt_after,
    metrics_rows,
    resumable,
    strace,
)

from rmsprl.app.build import build_runner
from rmsprl.rundir.layout import FAILED, FINISHED, read_metrics, run_status

# Three iterations of 203 steps: checkpoints after iterations 1 and 2, the final files after
# iteration 3.
ITERATIONS = 3
TRIAL = resumable(ITERATIONS)


def app(run_dir: Path, *overrides: str, prefix: tuple[str, ...] = (), env=None):
    """``python -m rmsprl`` on ``run_dir`` with the trial's budget (under ``prefix``)."""
    command = [*prefix, sys.executable, "-m", "rmsprl", f"hydra.run.dir={run_dir}"]
    return subprocess.run(
        [*command, *TRIAL, *overrides],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )


def snapshot(run_dir: Path) -> dict[str, bytes]:
    """Every file under ``run_dir``, by relative path (the lock file aside: a start creates it,
    empty, before it can know whether it will be refused)."""
    return {
        str(p.relative_to(run_dir)): p.read_bytes()
        for p in sorted(run_dir.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


def assert_whole(run_dir: Path, reference: list[dict]) -> None:
    """The run ended as the uninterrupted one and its final files are whole and final."""
    from stable_baselines3 import SAC

    assert metrics_rows(run_dir) == reference
    SAC.load(run_dir / "policy.zip")
    assert "rng" in json.loads((run_dir / "teacher.json").read_text())
    assert run_status(run_dir, read_metrics(run_dir / "metrics.csv"))[0] == FINISHED
    # The final checkpoint alone stays (runner.iterations may grow from it).
    assert [p.name for p in (run_dir / "checkpoints").iterdir()] == [f"iteration_{ITERATIONS:06d}"]
    assert not [p for p in run_dir.rglob(".incomplete-*")]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> list[dict]:
    run_dir = tmp_path_factory.mktemp("reference")
    build_runner(compose_overrides(*TRIAL), run_dir).run()
    return metrics_rows(run_dir)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    """A finished run made by the app (with its .hydra/, log and lock)."""
    run_dir = tmp_path_factory.mktemp("finished") / "run"
    result = app(run_dir)
    assert result.returncode == 0, result.stderr[-2000:]
    return run_dir


@pytest.fixture(scope="module")
def interrupted_run(tmp_path_factory) -> Path:
    """A run stopped after iteration 3's row, before its final files: checkpoints 1 and 2."""
    run_dir = tmp_path_factory.mktemp("interrupted") / "run"
    runner = build_runner(compose_overrides(*TRIAL), run_dir)
    with pytest.raises(KeyboardInterrupt):
        runner.run(writers=interrupt_after(3))
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == [
        "iteration_000001",
        "iteration_000002",
    ]
    return run_dir


def rerun_is_whole(run_dir: Path, reference: list[dict], *said: str) -> None:
    """The next start on ``run_dir`` succeeds, says each of ``said`` and leaves the whole run."""
    again = app(run_dir)
    assert again.returncode == 0, again.stderr[-2000:]
    for words in said:
        assert words in again.stdout
    assert_whole(run_dir, reference)


def refused_in_one_line(run_dir: Path) -> str:
    """The next start on ``run_dir`` is refused (exit 2) in one "cannot resume" line, without a
    traceback, and leaves the directory exactly as it was; returns the line."""
    before = snapshot(run_dir)
    result = app(run_dir)
    output = result.stdout + result.stderr
    assert result.returncode == 2, output[-2000:]
    assert "Traceback" not in output
    [line] = [line for line in output.splitlines() if "cannot resume" in line]
    assert snapshot(run_dir) == before
    return line


def copy_of(run_dir: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy, symlinks=True)
    return copy


# --- Final results: written atomically, finished only by the marker written last ------------


@pytest.mark.parametrize(
    ("name", "action"),
    [
        ("policy.zip", "error=ENOSPC"),
        ("teacher.json", "error=ENOSPC"),
        ("policy.zip", "signal=KILL"),
        ("teacher.json", "signal=KILL"),
    ],
    ids=["policy-disk-full", "teacher-disk-full", "policy-killed", "teacher-killed"],
)
def test_a_fault_while_a_final_file_is_written_resumes_to_the_whole_run(
    tmp_path, reference, name, action
):
    run_dir = tmp_path / "run"
    paths = (run_dir / name, run_dir / f".incomplete-{name}")  # the file, or its temporary
    first = app(run_dir, prefix=strace("write", action, *paths))
    if action == "signal=KILL":
        assert first.returncode == -signal.SIGKILL, first.stderr[-2000:]
    else:
        assert first.returncode == 3, first.stderr[-2000:]
        assert f"cannot write {run_dir / name} (No space left on device)" in first.stdout
        assert "rerun the same command to resume" in first.stdout
    assert run_status(run_dir, read_metrics(run_dir / "metrics.csv"))[0] != FINISHED
    rerun_is_whole(run_dir, reference, "resuming from")


def test_a_kill_while_the_final_checkpoint_prunes_the_others_resumes_from_it(tmp_path, reference):
    run_dir = tmp_path / "run"
    # SIGKILL at the first file removed from the previous checkpoint, once the final one is
    # written: the marker is not, so the next start resumes from the final checkpoint.
    first = app(
        run_dir, prefix=strace("unlinkat", "signal=KILL", run_dir / "checkpoints/iteration_000002")
    )
    assert first.returncode == -signal.SIGKILL, first.stderr[-2000:]
    assert (run_dir / f"checkpoints/iteration_{ITERATIONS:06d}").exists()
    assert not (run_dir / "finished.json").exists()
    rerun_is_whole(run_dir, reference, f"resuming from {run_dir / 'checkpoints'}")


def test_a_kill_while_a_checkpoint_is_written_leaves_a_leftover_the_next_start_removes(
    tmp_path, reference
):
    run_dir = tmp_path / "run"
    leftover = run_dir / "checkpoints" / ".incomplete-iteration_000002"
    first = app(run_dir, prefix=strace("write", "signal=KILL", leftover / "state.pkl"))
    assert first.returncode == -signal.SIGKILL, first.stderr[-2000:]
    assert (leftover / "learner.zip").exists()  # killed half-way through the checkpoint
    rerun_is_whole(run_dir, reference, f"removed {leftover}", "resuming from", "iteration 1 of 3")


def test_every_checkpoint_file_is_fsynced_before_the_rename_and_the_directory_after(tmp_path):
    run_dir = tmp_path / "run"
    trace = tmp_path / "trace"
    assert STRACE is not None, NO_STRACE
    command = [
        STRACE,
        "-f",
        "-y",  # descriptors as paths
        "-qq",
        "-o",
        str(trace),
        "-e",
        "trace=fsync,rename,renameat,renameat2",
        sys.executable,
        "-m",
        "rmsprl",
        f"hydra.run.dir={run_dir}",
        *TRIAL,
    ]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    calls = [line for line in trace.read_text().splitlines() if "= 0" in line]
    checkpoints = run_dir / "checkpoints"
    for k in (1, 2):
        tmp = checkpoints / f".incomplete-iteration_{k:06d}"
        rename = next(i for i, c in enumerate(calls) if "rename" in c and f'"{tmp}"' in c)
        before, after = calls[:rename], calls[rename + 1 :]
        for name in ("learner.zip", "replay_buffer.pkl", "state.pkl", "manifest.json", ""):
            synced = f"<{tmp / name}>" if name else f"<{tmp}>"
            assert any("fsync(" in c and synced in c for c in before), (k, name)
        assert any("fsync(" in c and f"<{checkpoints}>" in c for c in after[:5]), k
    for name in ("metrics.csv", "policy.zip", "teacher.json", "finished.json"):
        tmp = run_dir / f".incomplete-{name}"
        rename = max(i for i, c in enumerate(calls) if "rename" in c and f'"{tmp}"' in c)
        assert any("fsync(" in c and f"<{tmp}>" in c for c in calls[:rename]), name
        assert any("fsync(" in c and f"<{run_dir}>" in c for c in calls[rename + 1 :]), name


def test_a_finished_runs_damaged_file_is_recovered_from_its_final_checkpoint(
    tmp_path, finished_run, reference
):
    run_dir = copy_of(finished_run, tmp_path)
    policy = run_dir / "policy.zip"
    policy.write_bytes(policy.read_bytes()[:500])
    result = app(run_dir)
    assert result.returncode == 0, result.stderr[-2000:]
    notes = [line for line in result.stdout.splitlines() if "recovering from" in line]
    assert len(notes) == 1 and "policy.zip: 500 bytes where" in notes[0]
    assert_whole(run_dir, reference)


@pytest.mark.parametrize(
    ("damage", "problem"),
    [
        ("cut metrics.csv mid-row", "metrics.csv: "),
        ("drop the last row", "metrics.csv: "),
        ("empty teacher.json", "teacher.json: 0 bytes where"),
        ("garbage policy.zip", "policy.zip: not the content that was written"),
    ],
)
def test_a_finished_run_with_a_damaged_file_and_no_checkpoint_is_refused_and_kept(
    tmp_path, finished_run, damage, problem
):
    run_dir = copy_of(finished_run, tmp_path)
    shutil.rmtree(run_dir / "checkpoints")  # as a run finished before rmsprl kept one
    metrics = run_dir / "metrics.csv"
    text = metrics.read_text()
    if damage == "cut metrics.csv mid-row":
        metrics.write_text(text[: len(text) - 40])
    elif damage == "drop the last row":
        metrics.write_text("".join(text.splitlines(keepends=True)[:-1]))
    elif damage == "empty teacher.json":
        (run_dir / "teacher.json").write_text("")
    else:
        policy = run_dir / "policy.zip"
        policy.write_bytes(os.urandom(policy.stat().st_size))
    line = refused_in_one_line(run_dir)
    assert f"{run_dir}: the finished run's {problem}" in line
    assert "no checkpoint is left to recover from" in line
    status, detail = run_status(run_dir, read_metrics(metrics))
    assert status == FAILED and detail.startswith(f"damaged: {problem}")


def test_a_run_finished_before_markers_existed_is_recognised_and_marked(tmp_path, finished_run):
    run_dir = copy_of(finished_run, tmp_path)
    marker = run_dir / "finished.json"
    written = json.loads(marker.read_text())
    marker.unlink()  # as a run finished by an rmsprl without markers leaves it
    shutil.rmtree(run_dir / "checkpoints")
    assert run_status(run_dir, read_metrics(run_dir / "metrics.csv"))[0] == FINISHED
    result = app(run_dir)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "already holds this finished run" in result.stdout
    assert json.loads(marker.read_text())["files"] == written["files"]
    # The same run, its policy cut short before markers existed: not finished, and refused.
    marker.unlink()
    policy = run_dir / "policy.zip"
    policy.write_bytes(policy.read_bytes()[:-100])
    assert run_status(run_dir, read_metrics(run_dir / "metrics.csv"))[0] == FAILED
    result = app(run_dir)
    assert result.returncode == 2
    assert "policy.zip: not a readable zip archive" in result.stderr


# --- A refused start leaves the directory exactly as it was -------------------------------


@pytest.mark.parametrize(
    "refused",
    [
        ["teacher.epsilon=0.1"],  # another config
        ["seed=-1"],  # a bad value
        ["teacher.epsilon=0"],  # a bad value found by the teacher
        ["learner.batch_size=0"],
    ],
    ids=lambda o: o[0],
)
def test_a_refused_start_leaves_a_finished_run_exactly_as_it_was(tmp_path, finished_run, refused):
    run_dir = copy_of(finished_run, tmp_path)
    before = snapshot(run_dir)
    result = app(run_dir, *refused)
    output = result.stdout + result.stderr
    assert result.returncode == 2, output[-2000:]
    assert len([line for line in output.splitlines() if "invalid config: " in line]) == 1
    assert snapshot(run_dir) == before  # no failure.json, .hydra/ and log untouched
    assert run_status(run_dir, read_metrics(run_dir / "metrics.csv"))[0] == FINISHED


@pytest.mark.parametrize("which", ["finished", "interrupted"])
def test_another_config_is_refused_when_run_config_yaml_is_gone(
    tmp_path, finished_run, interrupted_run, which
):
    run_dir = copy_of(finished_run if which == "finished" else interrupted_run, tmp_path)
    (run_dir / "run_config.yaml").unlink()
    before = snapshot(run_dir)
    result = app(run_dir, "teacher.epsilon=0.1")
    assert result.returncode == 2, result.stderr[-2000:]
    [line] = [line for line in result.stderr.splitlines() if "invalid config" in line]
    assert "teacher.epsilon: 0.05 there, 0.1 here" in line
    source = (
        "finished.json" if which == "finished" else "checkpoints/iteration_000002/manifest.json"
    )
    assert f"recorded in {source}" in line
    assert snapshot(run_dir) == before


@pytest.mark.parametrize(
    ("damage", "file"),
    [
        ("state.pkl of the checkpoint before", "state.pkl"),
        ("garbage learner.zip", "learner.zip"),
        ("truncated replay_buffer.pkl", "replay_buffer.pkl"),
        ("manifest.json of the checkpoint before", "manifest.json"),
    ],
)
def test_a_damaged_checkpoint_is_refused_in_one_line_before_it_is_loaded(
    tmp_path, interrupted_run, reference, damage, file
):
    run_dir = copy_of(interrupted_run, tmp_path)
    newest, older = (run_dir / "checkpoints" / f"iteration_00000{k}" for k in (2, 1))
    if damage.endswith("of the checkpoint before"):
        shutil.copy(older / file, newest / file)
    elif damage.startswith("garbage"):
        (newest / file).write_bytes(os.urandom((newest / file).stat().st_size))
    else:
        data = (newest / file).read_bytes()
        (newest / file).write_bytes(data[: len(data) // 2])
    assert str(newest / file) in refused_in_one_line(run_dir)
    # Deleting the damaged checkpoint, as the line says, resumes from the one before.
    shutil.rmtree(newest)
    result = app(run_dir)
    assert result.returncode == 0, result.stderr[-2000:]
    assert metrics_rows(run_dir) == reference


@pytest.mark.parametrize(
    "found",
    [
        {"metrics.csv": "mine\n", "teacher.json": "{}", ".incomplete-draft.txt": "draft"},
        {"notes.txt": "mine", "mydata/a.csv": "1,2\n"},
    ],
    ids=["run-files-without-run_config", "a-users-files"],
)
def test_a_start_where_no_run_was_started_touches_nothing_it_did_not_write(tmp_path, found):
    """A directory that holds no run (no ``run_config.yaml``, which a start writes first) but
    files rmsprl did not write there is refused in one line naming them; none is removed."""
    run_dir = tmp_path / "run"
    for name, text in found.items():
        (run_dir / name).parent.mkdir(parents=True, exist_ok=True)
        (run_dir / name).write_text(text)
    result = app(run_dir)
    output = result.stdout + result.stderr
    assert result.returncode == 2, output[-2000:]
    [line] = [line for line in output.splitlines() if "invalid config: " in line]
    assert "hydra.run.dir" in line and "which no start of rmsprl wrote" in line
    for name in found:
        assert name.split("/")[0] in line
    assert {n: (run_dir / n).read_text() for n in found} == found
    assert not (run_dir / "run_config.yaml").exists() and not (run_dir / "failure.json").exists()
