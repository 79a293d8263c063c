"""Keep runs in the repository, and bring them back: results that outlive the machine.

    python -m rmsprl.rundir.keep RUN_ROOT KEPT_ROOT [--checkpoint] [--update] [--only GLOB]
    python -m rmsprl.rundir.keep --restore KEPT_ROOT RUN_ROOT [--only GLOB]        # put them back

A kept run is its finished run directory without ``checkpoints/`` and the lock, at the same
path under ``KEPT_ROOT`` as under ``RUN_ROOT``: ``metrics.csv``, ``policy.zip``,
``teacher.json``, ``finished.json``, the config, the provenance and the TensorBoard events
(about 0.3 MB for a two-door run). It is still a finished run: the reports read a kept root
as they read ``outputs/`` (``python -m rmsprl.analysis.figures … --runs KEPT_ROOT
--no-launch``), and ``rmsprl-play`` replays it.

``--checkpoint`` also keeps the run's final checkpoint (a finished run keeps exactly one),
compressed into ``checkpoint.tar.xz``: a two-door run's 15 MB checkpoint, mostly its replay
buffer, packs into about 1 MB. Restored, such a run grows exactly as if it had never left
the machine (``runner.iterations`` may grow): this is how a study longer than a session goes
on in the next one.

Finished runs are kept; with ``--checkpoint`` so are unfinished ones that have a checkpoint,
with their newest: restored, such a run resumes where it stopped, and until then it is what it
was, visibly unfinished (no marker), so no report counts it. A run that failed, was pruned or
is being run (its lock held) is listed and left alone. Nothing is overwritten: a kept run, or a
restored one, whose place already holds a run is refused — except, with ``--update``, a kept
copy of the same run that has gone on since (its rows are the first rows of the run's) — and
every copy is checked (the marker's sha256s, the checkpoint's manifest) before it takes its
place. Only rmsprl's files travel (:func:`rmsprl.rundir.layout.foreign_entries`); a place that holds
anything else, two roots inside one another and symbolic links are refused, and a copy takes
its place by rename (:func:`rmsprl.rundir.atomic.replacing`), so a kill leaves the old copy or the
new one and a leftover is never taken for a run.
"""

from __future__ import annotations

import argparse
import fcntl
import fnmatch
import logging
import os
import shutil
import sys
import tarfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from rmsprl.rundir import atomic
from rmsprl.rundir.checkpoint import CheckpointError, read_checkpoint
from rmsprl.rundir.layout import (
    CHECKPOINTS_DIR,
    FINISHED,
    INCOMPLETE,
    LOCK_FILE,
    METRICS_FILE,
    RUN_DIRECTORY_NAMES,
    TIMING_COLUMNS,
    checkpoint_directories,
    foreign_entries,
    listed,
    read_metrics,
    read_rows,
    run_status,
)
from rmsprl.rundir.planning import holds_a_run

log = logging.getLogger(__name__)

CHECKPOINT_ARCHIVE = "checkpoint.tar.xz"  # the final checkpoint of a run kept with --checkpoint
LEFT_BEHIND = (CHECKPOINTS_DIR, LOCK_FILE)


class KeepError(ValueError):
    """A run that cannot be kept or restored, with why."""


@dataclass(frozen=True)
class Outcome:
    """What happened to one run directory."""

    path: Path  # relative to the root it was found under
    done: bool
    why: str = ""


def run_directories(root: Path, only: str = "*") -> list[Path]:
    """Every directory below ``root`` that holds a run (its ``metrics.csv``) and whose path
    relative to ``root`` matches the glob ``only`` (``*`` matches ``/`` too), sorted. The
    leftovers of an interrupted copy (:func:`rmsprl.rundir.atomic.is_leftover`) are never runs."""
    return sorted(
        p.parent
        for p in Path(root).rglob(METRICS_FILE)
        if CHECKPOINTS_DIR not in (rel := p.relative_to(root)).parts
        and not atomic.is_leftover(rel)
        and fnmatch.fnmatchcase(str(rel.parent), only)
    )


def symbolic_links(root: Path) -> list[Path]:
    """Every symbolic link below ``root`` (not followed), sorted: a kept run holds only its own
    files, so a link is never copied, nor its target's content."""
    found = []
    for directory, dirs, files in os.walk(root):
        found += [Path(directory, n) for n in dirs + files if Path(directory, n).is_symlink()]
    return sorted(found)


def check_roots(source: Path, dest: Path) -> None:
    """Refuse two roots inside one another: a kept root inside the run root would be kept
    into itself at each keep."""
    a, b = Path(source).resolve(), Path(dest).resolve()
    if a == b or a in b.parents or b in a.parents:
        raise KeepError(f"{dest} and {source} are inside one another; choose a place outside")


def _check_place(place: Path, holds_run: str) -> None:
    """Refuse a place that holds what rmsprl did not write (nothing there is deleted); an
    absent or empty place is fine, and a run's place only where ``holds_run`` is empty."""
    found = foreign_entries(place, (*RUN_DIRECTORY_NAMES, CHECKPOINT_ARCHIVE))
    if found:
        raise KeepError(
            f"{place} holds {listed(found)}, which rmsprl did not write; nothing replaced"
        )
    if holds_run and _holds_a_run(place):
        raise KeepError(f"{place} already holds a run{holds_run}")


def _being_run(run_dir: Path) -> bool:
    lock = run_dir / LOCK_FILE
    if not lock.exists():
        return False
    with lock.open("a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def _holds_a_run(path: Path) -> bool:
    return holds_a_run(path) or (path / CHECKPOINT_ARCHIVE).exists()


def _status(run_dir: Path) -> tuple[str, str]:
    status, detail = run_status(run_dir, read_metrics(run_dir / METRICS_FILE))
    return status, f"{status}{f' ({detail})' if detail else ''}"


def _check_status(run_dir: Path, what: str, allowed: tuple[str, ...]) -> str:
    status, described = _status(run_dir)
    if status not in allowed:
        raise KeepError(f"{what} is {described}")
    return status


def keep_run(run_dir: Path, kept_dir: Path, checkpoint: bool = False, update: bool = False) -> None:
    """Copy the run in ``run_dir`` to ``kept_dir`` (see the module's docstring). With
    ``update`` a kept copy of the same run that has gone on since (its rows the first rows of
    the run's) is replaced; any other run in ``kept_dir`` is refused."""
    if _being_run(run_dir):
        raise KeepError("it is being run (its lock is held)")
    status = _check_status(run_dir, "it", (FINISHED, INCOMPLETE) if checkpoint else (FINISHED,))
    final = checkpoint_directories(run_dir)
    if checkpoint and not final:
        raise KeepError(f"it is {_status(run_dir)[1]} and has no checkpoint to keep")
    if links := symbolic_links(run_dir):
        raise KeepError(f"it holds a symbolic link, {links[0].relative_to(run_dir)}; not kept")
    atomic.recover(kept_dir)
    _check_place(kept_dir, "" if update else " (--update replaces an older copy)")
    if _holds_a_run(kept_dir):
        _check_continues(kept_dir, run_dir)
    kept_dir.parent.mkdir(parents=True, exist_ok=True)
    foreign = foreign_entries(run_dir)
    if foreign:
        log.warning("%s: left behind %s (not rmsprl's files)", run_dir, ", ".join(foreign))
    with atomic.replacing(kept_dir) as tmp:
        shutil.copytree(
            run_dir,
            tmp,
            ignore=lambda d, names: [
                n for n in names if n in LEFT_BEHIND or (d == str(run_dir) and n in foreign)
            ],
        )
        if checkpoint:
            with tarfile.open(tmp / CHECKPOINT_ARCHIVE, "w:xz") as archive:
                archive.add(final[-1], arcname=f"{CHECKPOINTS_DIR}/{final[-1].name}")
            atomic.fsync_path(tmp / CHECKPOINT_ARCHIVE)
        _check_status(tmp, "the copy", (status,))


def _check_continues(kept_dir: Path, run_dir: Path) -> None:
    """Refuse unless the kept run's rows are the first rows of ``run_dir``'s: the same run,
    gone on since it was kept. Wall-clock columns are left out: a run resumed from a
    checkpoint older than its last row writes that row again, at another time."""
    kept, now = (
        [
            {k: v for k, v in row.items() if k not in TIMING_COLUMNS}
            for row in read_rows(d / METRICS_FILE)
        ]
        for d in (kept_dir, run_dir)
    )
    if not kept or now[: len(kept)] != kept:
        raise KeepError(
            f"{kept_dir} holds another run (its {len(kept)} rows are not the first rows of "
            f"this one's {len(now)}); not replaced"
        )


def restore_run(kept_dir: Path, run_dir: Path) -> None:
    """Put the kept run in ``kept_dir`` back at ``run_dir``, its checkpoint unpacked."""
    archive = kept_dir / CHECKPOINT_ARCHIVE
    allowed = (FINISHED, INCOMPLETE) if archive.exists() else (FINISHED,)
    status = _check_status(kept_dir, "the kept run", allowed)
    if links := symbolic_links(kept_dir):
        raise KeepError(f"it holds a symbolic link, {links[0].relative_to(kept_dir)}; not restored")
    _check_place(run_dir, " (a restore never replaces a run)")
    if run_dir.exists() and any(run_dir.iterdir()):
        raise KeepError(f"{run_dir} is not empty; a run is restored into an empty place")
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    with atomic.replacing(run_dir) as tmp:
        shutil.copytree(kept_dir, tmp, ignore=shutil.ignore_patterns(CHECKPOINT_ARCHIVE))
        if archive.exists():
            with tarfile.open(archive, "r:xz") as packed:
                packed.extractall(tmp, filter="data")
            _check_checkpoint(tmp)
        _check_status(tmp, "the restored run", (status,))


def _check_checkpoint(run_dir: Path) -> None:
    complete = checkpoint_directories(run_dir)
    if not complete:
        raise KeepError(f"{CHECKPOINT_ARCHIVE} holds no complete checkpoint")
    try:
        read_checkpoint(complete[-1])  # every file against its manifest, as a resume does
    except CheckpointError as err:
        raise KeepError(f"{CHECKPOINT_ARCHIVE}: {err}") from None


def keep_all(
    root: Path, kept_root: Path, checkpoint: bool = False, only: str = "*", update: bool = False
) -> list[Outcome]:
    """:func:`keep_run` for every run below ``root`` (matching ``only``); a run that cannot be
    kept, and a symbolic link, is reported."""
    copy = lambda run_dir, kept: keep_run(run_dir, kept, checkpoint, update)  # noqa: E731
    return _each_run(root, kept_root, kept_root, only, copy)


def restore_all(kept_root: Path, root: Path, only: str = "*") -> list[Outcome]:
    """:func:`restore_run` for every kept run below ``kept_root`` (matching ``only``)."""
    return _each_run(kept_root, root, kept_root, only, restore_run)


def _each_run(
    source: Path,
    destination: Path,
    kept_root: Path,
    only: str,
    copy: Callable[[Path, Path], None],
) -> list[Outcome]:
    """``copy`` every run below ``source`` (matching ``only``) to the same place below
    ``destination``, after putting back what an interrupted ``--update`` of ``kept_root`` (one
    of the two) moved; each run's outcome, and each symbolic link left, in order."""
    check_roots(source, destination)
    for back in atomic.recover_all(kept_root):
        log.warning("%s: put the kept copy back that an interrupted --update had moved", back)
    runs = run_directories(source, only)
    outcomes = _links(source, runs, only)
    for run_dir in runs:
        rel = run_dir.relative_to(source)
        try:
            copy(run_dir, destination / rel)
            outcomes.append(Outcome(rel, True))
        except KeepError as err:
            outcomes.append(Outcome(rel, False, str(err)))
        except OSError as err:  # an unwritable or full destination: nothing of it kept
            outcomes.append(Outcome(rel, False, f"cannot write {destination / rel} ({_why(err)})"))
    return outcomes


def _why(err: OSError) -> str:
    return err.strerror or type(err).__name__


def _links(root: Path, runs: Sequence[Path], only: str) -> list[Outcome]:
    """The symbolic links below ``root`` outside any of its ``runs``, each reported as left
    (the runs that hold one refuse themselves)."""
    return [
        Outcome(link.relative_to(root), False, f"a symbolic link to {os.readlink(link)}, not kept")
        for link in symbolic_links(root)
        if not any(r == link or r in link.parents for r in runs)
        and not atomic.is_leftover(link.relative_to(root))
        and fnmatch.fnmatchcase(str(link.relative_to(root)), only)
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rmsprl.rundir.keep", description=__doc__.splitlines()[0]
    )
    parser.add_argument("source", type=Path, help="RUN_ROOT (with --restore: KEPT_ROOT)")
    parser.add_argument("dest", type=Path, help="KEPT_ROOT (with --restore: RUN_ROOT)")
    parser.add_argument(
        "--checkpoint",
        action="store_true",
        help="also keep each run's final checkpoint, compressed, so that it can grow later",
    )
    parser.add_argument(
        "--update",
        action="store_true",
        help="replace kept copies of the same runs that have gone on since they were kept",
    )
    parser.add_argument("--restore", action="store_true", help="put kept runs back")
    parser.add_argument(
        "--only",
        default="*",
        metavar="GLOB",
        help="only the runs whose path below the source matches, e.g. '*learner=sac'",
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if not args.source.is_dir():
        parser.error(f"{args.source}: not a directory")
    if args.restore and (args.checkpoint or args.update):
        flag = "--checkpoint" if args.checkpoint else "--update"
        parser.error(f"{flag}: only when keeping (a restore never replaces a run)")
    try:
        if args.restore:
            outcomes = restore_all(args.source, args.dest, args.only)
        else:
            outcomes = keep_all(args.source, args.dest, args.checkpoint, args.only, args.update)
    except KeepError as err:
        parser.error(str(err))
    if not outcomes:
        parser.error(f"{args.source}: no run below it matches --only {args.only}")
    verb = "restored" if args.restore else "kept"
    for o in outcomes:
        log.info("%s %s%s", verb if o.done else "left", o.path, "" if o.done else f": {o.why}")
    done = sum(o.done for o in outcomes)
    log.info("%d of %d runs %s in %s", done, len(outcomes), verb, args.dest)
    return 0 if done else 1


if __name__ == "__main__":
    sys.exit(main())
