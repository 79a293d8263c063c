"""Durable, all-or-nothing file writes: the way every file of a run directory is written.

A file is written under a temporary name beside its final one (``.incomplete-<name>``), flushed
to the disk (fsync), renamed over the final name, and the directory is fsynced so that the
rename itself survives a power cut. A kill or a full disk at any moment leaves the old file or
the new one, whole, and at worst a ``.incomplete-*`` leftover that the next start removes
(:func:`remove_leftovers`). Nothing here decides *what* is written; the owners of the formats
(:mod:`rmsprl.checkpoint`, :mod:`rmsprl.run_files`, :mod:`rmsprl.run_directory`) do.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

# The prefix of every temporary file or directory of a run directory.
INCOMPLETE_PREFIX = ".incomplete-"
_CHUNK = 1 << 20


def temporary_path(path: Path) -> Path:
    """Where the new content of ``path`` is written before it replaces ``path``."""
    return path.with_name(f"{INCOMPLETE_PREFIX}{path.name}")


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
    """
    tmp = temporary_path(path)
    _remove(tmp)
    try:
        yield tmp
        fsync_path(tmp)
        if tmp.is_dir() and path.is_dir():
            shutil.rmtree(path)  # os.replace renames a directory only onto an empty one
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise
    fsync_path(path.parent)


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


def remove_leftovers(directory: Path) -> list[Path]:
    """Remove the ``.incomplete-*`` files and directories a killed write left in ``directory``."""
    if not directory.is_dir():
        return []
    found = sorted(p for p in directory.iterdir() if p.name.startswith(INCOMPLETE_PREFIX))
    for path in found:
        _remove(path)
    return found
