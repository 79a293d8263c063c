"""Kept runs (rmsprl/rundir/keep.py): finished runs copied out of the machine, and back, grow
exactly."""

import fcntl
import logging
import shutil
import signal
import subprocess
import sys
import tarfile

import pytest
from conftest import interrupt_after, metrics_rows, resumable

from rmsprl.analysis.runs import find_runs
from rmsprl.app.build import build_runner
from rmsprl.rundir import keep
from rmsprl.rundir.layout import FINISHED, run_directory


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A root with a finished 4-iteration run and an interrupted one, as the app lays them out
    (shared by the tests, which only read it)."""
    from conftest import compose_overrides as compose_config

    root = tmp_path_factory.mktemp("runs") / "outputs"
    finished = run_directory(root, "two_door", "rm_sprl", "quick", 1)
    build_runner(compose_config(*resumable(4)), finished).run()
    stopped = run_directory(root, "two_door", "rm_sprl", "quick", 2)
    with pytest.raises(KeyboardInterrupt):
        build_runner(compose_config(*resumable(4), "seed=2"), stopped).run(
            writers=interrupt_after(2)
        )
    return root, finished, stopped


def files_of(directory):
    return {p.relative_to(directory): p.read_bytes() for p in directory.rglob("*") if p.is_file()}


def test_a_kept_run_is_a_finished_run_and_restored_it_grows_exactly(compose_config, tmp_path, runs):
    root, finished, stopped = runs
    kept = tmp_path / "kept"
    outcomes = {o.path: o for o in keep.keep_all(root, kept, checkpoint=True)}
    rel, rel_stopped = finished.relative_to(root), stopped.relative_to(root)
    assert outcomes[rel].done and outcomes[rel_stopped].done
    kept_run = kept / rel
    assert not (kept_run / "checkpoints").exists() and not (kept_run / ".lock").exists()
    with tarfile.open(kept_run / keep.CHECKPOINT_ARCHIVE) as archive:
        assert {n.split("/")[1] for n in archive.getnames() if "/" in n} == {"iteration_000004"}
    # The reports read the kept root as they read outputs/; the stopped run is still unfinished.
    found = find_runs(kept, "two_door", ["rm_sprl"], "quick", [1, 2])
    assert [(r.status, len(r.metrics)) for r in found] == [(FINISHED, 4), ("incomplete", 2)]

    restored = tmp_path / "restored"
    assert [o.done for o in keep.restore_all(kept, restored)] == [True, True]
    back = restored / rel
    # every file of the run, its final checkpoint included, byte for byte; not its lock
    assert files_of(back) == {p: b for p, b in files_of(finished).items() if p.name != ".lock"}
    # Grown to 6 iterations, it has the rows of a run of 6 made in one go; the stopped run
    # resumes to the rows of an uninterrupted one.
    build_runner(compose_config(*resumable(6)), back).run()
    reference = tmp_path / "reference"
    build_runner(compose_config(*resumable(6)), reference).run()
    assert metrics_rows(back) == metrics_rows(reference)
    # The grown run replaces its kept copy only when asked to, and no other run does.
    with pytest.raises(keep.KeepError, match="already holds a run"):
        keep.keep_run(back, kept_run, checkpoint=True)
    with pytest.raises(keep.KeepError, match=r"holds another run \(its 2 rows .* this one's 4"):
        keep.keep_run(finished, kept / rel_stopped, update=True)
    keep.keep_run(back, kept_run, checkpoint=True, update=True)
    (run,) = find_runs(kept, "two_door", ["rm_sprl"], "quick", [1])
    assert run.status == FINISHED and len(run.metrics) == 6
    build_runner(compose_config(*resumable(4), "seed=2"), restored / rel_stopped).run()
    build_runner(compose_config(*resumable(4), "seed=2"), tmp_path / "reference2").run()
    assert metrics_rows(restored / rel_stopped) == metrics_rows(tmp_path / "reference2")


def test_a_kept_seed_group_grows_exactly(compose_config, tmp_path, caplog):
    """A seed group's runs (learner=batched_sac, per-seed .npz checkpoints) kept and restored
    grow, as a group, to the rows of a longer group made in one go."""
    pytest.importorskip("rmsprl.learners.batched_sac", exc_type=ImportError)  # the sbx extra
    from rmsprl.app.build import build_group

    def group(iterations, dirs):
        cfgs = [compose_config(*resumable(iterations), "learner=batched_sac", f"seed={s}")
                for s in (1, 2)]  # fmt: skip
        build_group(cfgs, dirs).run_all()

    root = tmp_path / "outputs"
    dirs = [run_directory(root, "two_door", "rm_sprl", "quick", s) for s in (1, 2)]
    group(4, dirs)
    assert all(o.done for o in keep.keep_all(root, tmp_path / "kept", checkpoint=True))
    assert all(o.done for o in keep.restore_all(tmp_path / "kept", tmp_path / "restored"))
    back = [tmp_path / "restored" / d.relative_to(root) for d in dirs]
    with caplog.at_level(logging.INFO, logger="rmsprl.loop.seed_group"):
        group(6, back)
    assert "resuming seeds [1, 2] from iteration 4 of 6" in caplog.text  # not started again
    straight = [tmp_path / "straight" / f"seed{s}" for s in (1, 2)]
    group(6, straight)
    for grown, reference in zip(back, straight, strict=True):
        assert len(metrics_rows(grown)) == 6 and metrics_rows(grown) == metrics_rows(reference)


def test_nothing_is_overwritten_and_a_damaged_copy_is_refused(tmp_path, runs):
    root, finished, _ = runs
    kept = tmp_path / "kept"
    outcomes = {o.path: o for o in keep.keep_all(root, kept)}
    kept_run = kept / finished.relative_to(root)
    assert not (kept_run / keep.CHECKPOINT_ARCHIVE).exists()  # only with checkpoint=True
    (left,) = [o for o in outcomes.values() if not o.done]  # unfinished: only with a checkpoint
    assert left.path.name == "seed2" and left.why.startswith("it is incomplete (2 of 4")
    before = files_of(kept)
    again = {o.path: o for o in keep.keep_all(root, kept)}
    assert "already holds a run" in again[finished.relative_to(root)].why
    assert files_of(kept) == before

    # restoring onto the run itself would overwrite it
    with pytest.raises(keep.KeepError, match="already holds a run"):
        keep.restore_run(kept_run, finished)
    metrics = kept_run / "metrics.csv"
    metrics.write_text(metrics.read_text().replace("\n2,", "\n2,1", 1))
    with pytest.raises(keep.KeepError, match=r"the kept run is failed \(damaged: metrics.csv"):
        keep.restore_run(kept_run, tmp_path / "elsewhere")
    assert not (tmp_path / "elsewhere").exists()


def test_a_run_being_run_is_left_alone(tmp_path, runs):
    root, finished, _ = runs
    with (finished / keep.LOCK_FILE).open("a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(keep.KeepError, match="being run"):
            keep.keep_run(finished, tmp_path / "kept" / "run")
    assert not (tmp_path / "kept").exists()


def test_the_command_line(tmp_path, runs, caplog):
    root, finished, _ = runs
    kept, back = tmp_path / "kept", tmp_path / "back"
    caplog.set_level(logging.INFO)
    assert keep.main([str(root), str(kept), "--checkpoint"]) == 0
    assert "2 of 2 runs kept" in caplog.text
    assert keep.main(["--restore", str(kept), str(back)]) == 0
    assert (back / finished.relative_to(root) / "checkpoints").is_dir()
    with pytest.raises(SystemExit):
        keep.main([str(tmp_path / "nowhere"), str(kept)])
    with pytest.raises(SystemExit):  # no run matches
        keep.main([str(root), str(tmp_path / "other"), "--only", "*seed9*"])
    assert keep.main([str(root), str(tmp_path / "one"), "--only", "*seed1"]) == 0
    assert [p.parent.name for p in (tmp_path / "one").rglob("metrics.csv")] == ["seed1"]


# --- Nothing keep or --restore did not write is deleted; a kill leaves a copy whole ---------


def test_a_place_holding_what_rmsprl_did_not_write_is_refused_and_kept(tmp_path, runs):
    root, finished, _ = runs
    rel = finished.relative_to(root)
    kept_run = tmp_path / "kept" / rel
    kept_run.mkdir(parents=True)
    (kept_run / "README.md").write_text("mine")
    for update in (False, True):
        with pytest.raises(keep.KeepError, match=r"holds README\.md, which rmsprl did not write"):
            keep.keep_run(finished, kept_run, update=update)
    assert [p.name for p in kept_run.iterdir()] == ["README.md"]

    keep.keep_run(finished, tmp_path / "good" / rel)
    back = tmp_path / "back" / rel
    (back / "mydata").mkdir(parents=True)
    (back / "notes.txt").write_text("mine")
    (back / "mydata" / "a.csv").write_text("1,2\n")
    (outcome,) = keep.restore_all(tmp_path / "good", tmp_path / "back")
    assert not outcome.done and "holds mydata, notes.txt, which rmsprl did not write" in outcome.why
    assert sorted(str(p.relative_to(back)) for p in back.rglob("*")) == [
        "mydata",
        "mydata/a.csv",
        "notes.txt",
    ]
    assert keep.main(["--restore", str(tmp_path / "good"), str(tmp_path / "back")]) == 1


def _killed(tmp_path, code: str, *args: str) -> None:
    """``python -m rmsprl.rundir.keep *args`` SIGKILLed where ``code`` (run first) says."""
    script = tmp_path / "killed.py"
    script.write_text(
        "import os, signal, sys, shutil, tarfile\n"
        "from rmsprl.rundir import keep\n"
        "def die():\n    os.kill(os.getpid(), signal.SIGKILL)\n"
        f"{code}\n"
        "keep.main(sys.argv[1:])\n"
    )
    result = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
    assert result.returncode == -signal.SIGKILL, result.stderr[-2000:]


def test_an_update_killed_between_its_renames_leaves_the_old_copy(tmp_path, runs):
    """``--update`` moves the old copy aside, then renames the new one in: killed in between,
    the next keep or restore puts the old copy back, never the unfinished new one."""
    root, finished, _ = runs
    rel = finished.relative_to(root)
    kept, grown = tmp_path / "kept", tmp_path / "grown"
    keep.keep_run(finished, kept / rel)
    before = files_of(kept / rel)
    shutil.copytree(root, grown)  # the same runs, their kept copies replaced by --update
    (grown / rel / "rmsprl.log").write_text("gone on\n")
    _killed(
        tmp_path,
        "real = os.replace\n"
        "def replace(a, b):\n    real(a, b)\n"
        "    if os.path.basename(b).startswith('.replaced-'):\n        die()\n"
        "os.replace = replace",
        str(grown),
        str(kept),
        "--update",
        "--only",
        str(rel),
    )
    assert not (kept / rel).exists() and (kept / rel).with_name(".replaced-" + rel.name).is_dir()
    (outcome,) = keep.restore_all(kept, tmp_path / "back")
    assert outcome.done and files_of(tmp_path / "back" / rel) == {
        p: b for p, b in before.items() if p.name != "checkpoint.tar.xz"
    }
    assert files_of(kept / rel) == before
    assert not list(kept.rglob(".replaced-*"))


def test_a_keep_killed_while_it_copies_leaves_nothing_taken_for_a_run(tmp_path, runs):
    from rmsprl.analysis.sweep_report import find_jobs

    root, _, stopped = runs
    kept = tmp_path / "kept"
    _killed(tmp_path, "tarfile.open = lambda *a, **k: die()", str(root), str(kept), "--checkpoint")
    [leftover] = [p for p in kept.rglob(".incomplete-*")]
    assert (leftover / "metrics.csv").exists()
    assert keep.run_directories(kept) == [] and find_jobs(kept) == []
    with pytest.raises(SystemExit):  # no run to restore, in one line
        keep.main(["--restore", str(kept), str(tmp_path / "back")])
    assert not (tmp_path / "back").exists()
    # Kept again, the leftover is replaced by the whole copy.
    assert {o.done for o in keep.keep_all(root, kept, checkpoint=True)} == {True}
    assert not list(kept.rglob(".incomplete-*")) and len(keep.run_directories(kept)) == 2


def test_a_kept_root_inside_the_run_root_and_symbolic_links_are_refused(tmp_path, runs):
    root, finished, _ = runs
    copy = tmp_path / "outputs"
    shutil.copytree(root, copy)
    with pytest.raises(keep.KeepError, match="inside one another"):
        keep.keep_all(copy, copy / "kept")
    with pytest.raises(SystemExit):
        keep.main([str(copy), str(copy / "kept")])
    with pytest.raises(keep.KeepError, match="inside one another"):
        keep.restore_all(copy, copy / "back")
    assert not (copy / "kept").exists() and not (copy / "back").exists()

    rel = finished.relative_to(root)
    (copy / "linked").symlink_to(copy / rel, target_is_directory=True)
    secret = tmp_path / "secret.txt"
    secret.write_text("not the run's")
    (copy / rel / "notes.txt").symlink_to(secret)
    outcomes = {str(o.path): o for o in keep.keep_all(copy, tmp_path / "kept")}
    assert not outcomes["linked"].done and "a symbolic link to" in outcomes["linked"].why
    assert not outcomes[str(rel)].done and "symbolic link, notes.txt" in outcomes[str(rel)].why
    assert not any(p.read_bytes() == b"not the run's" for p in (tmp_path / "kept").rglob("*.txt"))


def test_an_unwritable_destination_is_one_line_per_run(tmp_path, runs, caplog):
    root, _, _ = runs
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    caplog.set_level(logging.INFO)
    assert keep.main([str(root), str(blocker / "kept")]) == 1
    assert "cannot write" in caplog.text and "0 of 2 runs kept" in caplog.text
    assert blocker.read_text() == "not a directory"
