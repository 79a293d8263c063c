"""Durable, all-or-nothing file writes: the way every file of a run directory is written.

A file is written under a temporary name beside its final one (``.incomplete-<name>``), flushed
to the disk (fsync), renamed over the final name, and the directory is fsynced so that the
rename itself survives a power cut. A kill or a full disk at any moment leaves the old file or
the new one, whole, and at worst a ``.incomplete-*`` leftover that the next start removes
(:func:`remove_leftovers`). Nothing here decides *what* is written; the owners of the formats
(:mod:`rmsprl.rundir.checkpoint`, :mod:`rmsprl.rundir.layout`, :mod:`rmsprl.rundir.planning`) do.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path

from rmsprl.rundir import signals

# The prefix of every temporary file or directory of a run directory.
INCOMPLETE_PREFIX = ".incomplete-"
# The prefix of a directory's old content while its new content takes its place.
REPLACED_PREFIX = ".replaced-"
_CHUNK = 1 << 20


def temporary_path(path: Path) -> Path:
    """Where the new content of ``path`` is written before it replaces ``path``."""
    return path.with_name(f"{INCOMPLETE_PREFIX}{path.name}")


def replaced_path(path: Path) -> Path:
    """Where the old content of the directory ``path`` waits while the new one takes its place."""
    return path.with_name(f"{REPLACED_PREFIX}{path.name}")


def is_leftover(path: Path) -> bool:
    """Whether ``path`` lies in a write's temporary or replaced content (never a result)."""
    return any(part.startswith((INCOMPLETE_PREFIX, REPLACED_PREFIX)) for part in Path(path).parts)


def fsync_path(path: Path) -> None:
    """Flush ``path`` (a file, or a directory's entries) to the disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


class WriteError(OSError):
    """A write of ``path`` failed (a full or read-only disk, …): the OS error, with the file of
    the run directory it was writing, so that one place can say what survives."""

    def __init__(self, path: Path, cause: OSError) -> None:
        super().__init__(cause.errno, cause.strerror or str(cause))
        self.path = Path(path)


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Report an OS error raised inside as a :class:`WriteError` of ``path``."""
    try:
        yield
    except WriteError:
        raise
    except OSError as err:
        raise WriteError(path, err) from err


@contextlib.contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """Yield the temporary path to write ``path``'s new content to; then make it ``path``.

    On a normal exit the temporary file (or directory, whose files the caller has fsynced) is
    fsynced and renamed over ``path``, and the parent directory fsynced. On an exception it is
    removed and ``path`` is left as it was.

    A directory is renamed onto an empty one; a non-empty one is first renamed aside
    (:func:`replaced_path`) and removed once the new one is in place, so a kill in between
    leaves the old content whole, which :func:`recover` puts back (the callers that replace
    directories, :mod:`rmsprl.rundir.keep`, recover before they look at ``path``).

    A scheduler's warning signal that comes meanwhile is delivered once ``path`` is in place
    (:func:`rmsprl.rundir.signals.deferred`): submitit's handler exits the job from where it lands.
    """
    with signals.deferred():
        yield from _replacing(path)


def _replacing(path: Path) -> Iterator[Path]:
    tmp = temporary_path(path)
    _remove(tmp)
    aside = False
    try:
        yield tmp
        fsync_path(tmp)
        aside = tmp.is_dir() and path.is_dir() and any(path.iterdir())
        if aside:  # os.replace renames a directory only onto an empty one
            os.replace(path, replaced_path(path))
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        if aside:
            recover(path)
        raise
    fsync_path(path.parent)
    if aside:
        _remove(replaced_path(path))


def recover(path: Path) -> Path | None:
    """Finish a directory replacement of ``path`` that a kill interrupted: the old content
    goes back when the new one never took its place, and is removed when it did. Returns the
    old content's path when it went back."""
    old = replaced_path(path)
    if not old.is_dir() or old.is_symlink():
        return None
    if path.exists():
        _remove(old)
        return None
    os.replace(old, path)
    fsync_path(path.parent)
    return old


def recover_all(root: Path) -> list[Path]:
    """:func:`recover` every interrupted directory replacement below ``root``; returns the
    directories whose old content went back."""
    if not Path(root).is_dir():
        return []
    back = []
    for old in sorted(p for p in Path(root).rglob(f"{REPLACED_PREFIX}*") if p.is_dir()):
        target = old.with_name(old.name[len(REPLACED_PREFIX) :])
        if recover(target) is not None:
            back.append(target)
    return back


def write_bytes(path: Path, data: bytes) -> None:
    """Replace ``path`` by ``data``, atomically and durably."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` (UTF-8), atomically and durably."""
    write_bytes(path, text.encode())


def file_record(path: Path) -> dict[str, int | str]:
    """``{"size": <bytes>, "sha256": <hex>}`` of the file at ``path``: what a manifest holds."""
    digest = hashlib.sha256()
    size = 0
    with path.open("rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
            size += len(chunk)
    return {"size": size, "sha256": digest.hexdigest()}


def mismatch(path: Path, record: dict[str, int | str]) -> str | None:
    """Why the file at ``path`` is not the one ``record`` describes, or None when it is."""
    if not path.is_file():
        return "missing"
    size = path.stat().st_size
    if size != record.get("size"):
        return f"{size} bytes where {record.get('size')} were written"
    if file_record(path)["sha256"] != record.get("sha256"):
        return "not the content that was written (its sha256 differs)"
    return None


def remove_leftovers(directory: Path, names: Iterable[str] | None = None) -> list[Path]:
    """Remove the ``.incomplete-*`` files and directories a killed write left in ``directory``:
    only those of ``names`` when given (a directory that may hold files someone else wrote)."""
    if not directory.is_dir():
        return []
    wanted = None if names is None else {temporary_path(Path(n)).name for n in names}
    found = sorted(
        p
        for p in directory.iterdir()
        if p.name.startswith(INCOMPLETE_PREFIX) and (wanted is None or p.name in wanted)
    )
    for path in found:
        _remove(path)
    return found
