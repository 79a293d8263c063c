"""``finished.json``: the one marker that says a run directory holds a finished run.

Written last, after the final files (``metrics.csv``, ``policy.zip``, ``teacher.json``) are in
place and on the disk, it names each of them with its size and sha256, the number of
iterations and the config the run was made with. A run is finished when its marker is readable
and every file it names is still the file that was written; anything else is visibly not
finished. The runner (:mod:`rmsprl.runner`) and the reports (:mod:`rmsprl.analysis.runs`) ask
this module, and only this module, whether a run is finished.

Runs finished before the marker existed hold ``policy.zip`` and no checkpoint; they count as
finished when their files pass :func:`legacy_problem`'s checks (the next start writes their
marker).
"""

from __future__ import annotations

import csv
import json
import zipfile
from pathlib import Path
from typing import Any

from rmsprl import atomic

MARKER_FILE = "finished.json"
METRICS_FILE = "metrics.csv"
POLICY_FILE = "policy.zip"
TEACHER_FILE = "teacher.json"
FINAL_FILES = (METRICS_FILE, POLICY_FILE, TEACHER_FILE)
FORMAT_VERSION = 1
# What every model SB3 saves holds (``BaseAlgorithm.save``); sbx's SAC keeps its parameters in
# ``data`` and writes no ``policy.pth``.
_SB3_MEMBERS = {"data"}


class MarkerError(ValueError):
    """``finished.json`` exists but cannot be read as a marker (damaged or foreign)."""


def write_marker(run_dir: Path, iterations: int, config: dict[str, Any]) -> None:
    """Record the final files as they are now; call once they are written and fsynced."""
    marker = {
        "version": FORMAT_VERSION,
        "iterations": iterations,
        "config": config,
        "files": {name: atomic.file_record(run_dir / name) for name in FINAL_FILES},
    }
    atomic.write_text(run_dir / MARKER_FILE, json.dumps(marker, indent=1) + "\n")


def read_marker(run_dir: Path) -> dict[str, Any] | None:
    """The marker of ``run_dir``, None when there is none; :class:`MarkerError` if unreadable."""
    path = run_dir / MARKER_FILE
    if not path.exists():
        return None
    try:
        marker = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise MarkerError(f"{MARKER_FILE} is unreadable ({type(err).__name__})") from None
    if (
        not isinstance(marker, dict)
        or marker.get("version") != FORMAT_VERSION
        or not isinstance(marker.get("files"), dict)
        or set(marker["files"]) != set(FINAL_FILES)
        or not isinstance(marker.get("config"), dict)
        or not isinstance(marker.get("iterations"), int)
    ):
        raise MarkerError(f"{MARKER_FILE} is not a version-{FORMAT_VERSION} rmsprl marker")
    return marker


def marker_problem(run_dir: Path, marker: dict[str, Any]) -> str | None:
    """Why the final files of ``run_dir`` are not those ``marker`` names, or None."""
    for name in FINAL_FILES:
        problem = atomic.mismatch(run_dir / name, marker["files"][name])
        if problem is not None:
            return f"{name}: {problem}"
    return None


def legacy_problem(run_dir: Path, iterations: int) -> str | None:
    """For a run finished before markers existed: why its final files are not whole, or None.

    Whole means: ``metrics.csv`` parses and holds exactly the rows of iterations 1..N,
    ``policy.zip`` is a zip archive whose members pass their CRC checks, and ``teacher.json``
    is a JSON object.
    """
    try:
        with (run_dir / METRICS_FILE).open(newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
        numbers = [row.get("iteration") for row in rows]
        if numbers != [str(k) for k in range(1, iterations + 1)]:
            return f"{METRICS_FILE}: {len(rows)} rows, not the rows of iterations 1..{iterations}"
        if any(None in row or None in row.values() for row in rows):
            return f"{METRICS_FILE}: a row has another number of fields than the header"
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        return f"{METRICS_FILE}: unreadable ({type(err).__name__})"
    try:
        with zipfile.ZipFile(run_dir / POLICY_FILE) as archive:
            bad = archive.testzip()
            # A cut archive can still open as the zip of its last member (a .pth is a zip).
            missing = sorted(_SB3_MEMBERS - set(archive.namelist()))
        if bad is not None:
            return f"{POLICY_FILE}: the member {bad} is damaged"
        if missing:
            return f"{POLICY_FILE}: not a readable zip archive of an SB3 model (no {missing[0]})"
    except (OSError, zipfile.BadZipFile) as err:
        return f"{POLICY_FILE}: not a readable zip archive ({type(err).__name__})"
    try:
        if not isinstance(json.loads((run_dir / TEACHER_FILE).read_text()), dict):
            return f"{TEACHER_FILE}: not a JSON object"
    except (OSError, ValueError) as err:
        return f"{TEACHER_FILE}: unreadable ({type(err).__name__})"
    return None
