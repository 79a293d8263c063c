"""Checkpoints written at iteration boundaries: everything needed to continue a run exactly.

A checkpoint is a directory ``checkpoints/iteration_<k>/`` holding the learner (SB3's zip:
networks, optimisers, counters, the last observation), its replay buffer, ``state.pkl`` (the
training env chain as it stands mid-episode, the teacher's state, the global torch and NumPy
generators, and the metrics rows so far) and ``manifest.json``: the iteration, the config the
run was made with, and the size and sha256 of each of the other files. Every file is fsynced,
the directory is written under a temporary name (``.incomplete-iteration_<k>``), renamed when
complete, and the parent directory fsynced, so a run killed at any moment leaves its last
complete checkpoint intact; only the newest ``keep`` are kept.

The manifest is plain JSON and is checked before anything is unpickled: a checkpoint whose
files were swapped (from another iteration or another run), truncated or replaced is refused in
one line instead of loaded. It does not make a checkpoint from someone else safe to load: the
pickles in it run code when loaded (docs/security.md).
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rmsprl.errors import ConfigError
from rmsprl.rundir import atomic
from rmsprl.rundir.layout import (
    CHECKPOINT_PREFIX,
    CHECKPOINTS_DIR,
    LEARNER_FILE,
    MANIFEST_FILE,
    REPLAY_BUFFER_FILE,
    STATE_FILE,
    checkpoint_directories,
    current_module,
)

FORMAT_VERSION = 2
DATA_FILES = (LEARNER_FILE, REPLAY_BUFFER_FILE, STATE_FILE)
_DELETE_HINT = "delete this checkpoint directory to resume from the one before"


class CheckpointError(ConfigError):
    """A checkpoint that cannot be read back."""


@dataclass
class Checkpoint:
    """What :func:`read_checkpoint` returns: the paths of the learner files and the state."""

    path: Path
    iteration: int
    state: dict[str, Any]

    @property
    def learner_path(self) -> Path:
        return self.path / LEARNER_FILE

    @property
    def replay_buffer_path(self) -> Path:
        return self.path / REPLAY_BUFFER_FILE


def checkpoint_root(run_dir: Path) -> Path:
    return Path(run_dir) / CHECKPOINTS_DIR


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The newest complete checkpoint of ``run_dir``, if any (temporary ones are ignored)."""
    complete = checkpoint_directories(run_dir)
    return complete[-1] if complete else None


def write_checkpoint(
    run_dir: Path,
    iteration: int,
    learner: Any,
    state: dict[str, Any],
    config: dict[str, Any],
    keep: int = 2,
) -> Path:
    """Write one checkpoint atomically and durably, then prune all but the newest ``keep``."""
    root = checkpoint_root(run_dir)
    root.mkdir(parents=True, exist_ok=True)
    final = root / f"{CHECKPOINT_PREFIX}{iteration:06d}"
    with atomic.replacing(final) as tmp:
        tmp.mkdir()
        learner.save(tmp / LEARNER_FILE)
        learner.save_replay_buffer(tmp / REPLAY_BUFFER_FILE)
        with (tmp / STATE_FILE).open("wb") as f:
            pickle.dump({"version": FORMAT_VERSION, "iteration": iteration, **state}, f)
        files = {}
        for name in DATA_FILES:
            atomic.fsync_path(tmp / name)
            files[name] = atomic.file_record(tmp / name)
        manifest = {
            "version": FORMAT_VERSION,
            "iteration": iteration,
            "config": config,
            "files": files,
        }
        with (tmp / MANIFEST_FILE).open("w") as f:
            json.dump(manifest, f, indent=1)
            f.flush()
            os.fsync(f.fileno())
    for old in checkpoint_directories(run_dir)[:-keep]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def read_manifest(path: Path) -> dict[str, Any]:
    """The manifest of the checkpoint at ``path`` (JSON only: nothing is unpickled)."""
    manifest_path = path / MANIFEST_FILE
    if not manifest_path.is_file():
        raise CheckpointError(
            str(path),
            f"has no {MANIFEST_FILE} (an incomplete checkpoint, or one written by an rmsprl "
            f"before checkpoint format {FORMAT_VERSION}); {_DELETE_HINT}",
        )
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as err:
        raise CheckpointError(
            str(manifest_path), f"unreadable ({type(err).__name__}: {err}); {_DELETE_HINT}"
        ) from None
    name = path.name
    expected = (
        int(name.removeprefix(CHECKPOINT_PREFIX)) if name.startswith(CHECKPOINT_PREFIX) else None
    )
    if (
        not isinstance(manifest, dict)
        or manifest.get("version") != FORMAT_VERSION
        or not isinstance(manifest.get("files"), dict)
        or not isinstance(manifest.get("config"), dict)
        or set(manifest["files"]) != set(DATA_FILES)
    ):
        raise CheckpointError(
            str(manifest_path), f"not a version-{FORMAT_VERSION} rmsprl manifest; {_DELETE_HINT}"
        )
    if manifest.get("iteration") != expected:
        raise CheckpointError(
            str(manifest_path),
            f"is the manifest of iteration {manifest.get('iteration')!r}, in the directory of "
            f"iteration {expected}; {_DELETE_HINT}",
        )
    return manifest


class _StateUnpickler(pickle.Unpickler):
    """Reads a state pickled before a module moved: its classes by their module's name today
    (:func:`rmsprl.rundir.layout.current_module`), so a checkpoint outlives the move."""

    def find_class(self, module: str, name: str) -> Any:
        return super().find_class(current_module(module), name)


def read_checkpoint(path: Path) -> Checkpoint:
    """Check a checkpoint's files against its manifest, then read ``state.pkl``.

    Raises :class:`CheckpointError` naming the first file that is missing, of another size or
    of another content than the manifest records.
    """
    manifest = read_manifest(path)
    for name in DATA_FILES:
        problem = atomic.mismatch(path / name, manifest["files"][name])
        if problem is not None:
            raise CheckpointError(str(path / name), f"unreadable: {problem}; {_DELETE_HINT}")
    try:
        with (path / STATE_FILE).open("rb") as f:
            state = _StateUnpickler(f).load()
    except Exception as err:  # cannot happen to a file that matches its hash, but for a bug
        raise CheckpointError(
            str(path / STATE_FILE), f"unreadable ({type(err).__name__}: {err}); {_DELETE_HINT}"
        ) from None
    if (
        not isinstance(state, dict)
        or state.get("version") != FORMAT_VERSION
        or state.get("iteration") != manifest["iteration"]
    ):
        raise CheckpointError(
            str(path / STATE_FILE),
            f"not the version-{FORMAT_VERSION} state of iteration {manifest['iteration']}",
        )
    return Checkpoint(path, manifest["iteration"], state)
