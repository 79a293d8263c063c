"""The run directory's files: their names, where a run's directory is, and reading a run back.

This module owns the layout of a run directory; the runner, the entry point, the start checks
(:mod:`rmsprl.rundir.planning`), the checkpoints and the reports (:mod:`rmsprl.analysis`) take
the names and the decisions from here. It needs only the standard library, PyYAML and pandas,
so the reports read runs without importing any training code.

``finished.json`` is the one marker that says a directory holds a finished run. Written last,
after the final files (``metrics.csv``, ``policy.zip``, ``teacher.json``) are in place and on
the disk, it names each of them with its size and sha256, the number of iterations and the
config the run was made with. A run is finished when its marker is readable and every file it
names is still the file that was written; anything else is visibly not finished
(:func:`run_status`). Runs finished before the marker existed hold ``policy.zip`` and no
checkpoint; they count as finished when their files pass :func:`legacy_problem`'s checks (the
next start writes their marker).
"""

from __future__ import annotations

import csv
import json
import logging
import math
import zipfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from rmsprl import CONF_DIR
from rmsprl.rundir import atomic

log = logging.getLogger(__name__)

METRICS_FILE = "metrics.csv"  # one row per iteration (MetricsWriter, below)
POLICY_FILE = "policy.zip"  # the final learner, SB3's format
TEACHER_FILE = "teacher.json"  # the final teacher's state
MARKER_FILE = "finished.json"  # written last: the run is finished
RUN_CONFIG_FILE = "run_config.yaml"  # the resolved config, written at the first start
PROVENANCE_FILE = "provenance.json"  # the commit that started the run
FAILURE_FILE = "failure.json"  # why the last attempt failed
LOCK_FILE = ".lock"  # flock-ed by the process running the run (rmsprl.app.jobs.exclusive)
PRUNED_FILE = "pruned.json"  # a tuning study stopped this run early (rmsprl.tuning.tuner)
TRACKING_FILE = (
    "tracking.json"  # the run's MLflow / W&B run, continued on resume (rmsprl.app.tracking)
)
CHECKPOINTS_DIR = "checkpoints"  # rmsprl.rundir.checkpoint: iteration_<k>/ each
CHECKPOINT_PREFIX = "iteration_"
# A checkpoint directory's files (rmsprl.rundir.checkpoint).
LEARNER_FILE = "learner.zip"
REPLAY_BUFFER_FILE = "replay_buffer.pkl"
STATE_FILE = "state.pkl"
MANIFEST_FILE = "manifest.json"  # written last: the checkpoint is complete
# A tuning study's files in its sweep directory (rmsprl.tuning.tuner).
TUNING_DIR = "tuning"  # <sweep dir>/tuning/<study>/: trials.csv, report/
TRIALS_FILE = "trials.csv"
# Its trials' user attributes in the study (rmsprl.tuning.tuner writes them, a resumed study and the
# study's report read them back).
RUN_DIRS, ENV_STEPS, SAME_AS, ERROR = "run_dirs", "env_steps", "same_as", "error"
ROUND_START = "round_start"  # each run's env steps when the trial's current rung was launched
HYDRA_DIR = ".hydra"  # config.yaml, hydra.yaml, overrides.yaml (rmsprl.rundir.hydra_run)
TENSORBOARD_DIR = "tensorboard"  # SB3's logger's events
LOG_SUFFIX = ".log"  # <job name>.log (rmsprl.rundir.hydra_run)
FINAL_FILES = (METRICS_FILE, POLICY_FILE, TEACHER_FILE)
# What a run writes; a directory holding none of these holds no run.
RUN_FILES = (RUN_CONFIG_FILE, MARKER_FILE, *FINAL_FILES, CHECKPOINTS_DIR)
# What a start writes before it records the run's config (a directory that holds only these,
# or nothing, is a place where a run may start).
BEFORE_A_RUN = (HYDRA_DIR, LOCK_FILE, PROVENANCE_FILE, FAILURE_FILE, TRACKING_FILE)
# Every name rmsprl writes in a run directory: nothing else there is touched (or taken).
RUN_DIRECTORY_NAMES = (*RUN_FILES, *BEFORE_A_RUN, PRUNED_FILE, TENSORBOARD_DIR)
FORMAT_VERSION = 1
# What every model SB3 saves holds (``BaseAlgorithm.save``); sbx's SAC keeps its parameters in
# ``data`` and writes no ``policy.pth``.
_SB3_MEMBERS = {"data"}
FINISHED, INCOMPLETE, FAILED, MISSING = "finished", "incomplete", "failed", "missing"
PRUNED = "pruned"  # finished at the iteration a tuning study stopped it: a shortened run


# ------------------------------------------------------------------ where a run's directory is


def excluded_override_keys() -> frozenset[str]:
    """The overrides that are not part of a run directory's suffix (they are in its path)."""
    config = yaml.safe_load((CONF_DIR / "config.yaml").read_text())
    return frozenset(config["hydra"]["job"]["config"]["override_dirname"]["exclude_keys"])


def override_suffix(overrides: Iterable[str]) -> str:
    """The run directory's last part for these overrides, as Hydra's ``override_dirname``.

    Hydra sorts the overrides' text and joins it with commas, leaving out the excluded keys.
    """
    excluded = excluded_override_keys()
    kept = sorted(o for o in overrides if o.split("=", 1)[0].lstrip("+~") not in excluded)
    return ",".join(kept)


def run_path(case: str, teacher: str, budget: str, seed: int, suffix: str = "") -> str:
    """A run's directory below the outputs root: ``<case>/<teacher>/<budget>/seed<seed>``, then
    ``suffix`` (the overrides, :func:`override_suffix`) when there is one. ``conf/config.yaml``
    makes ``hydra.run.dir`` and ``hydra.sweep.subdir`` with it (resolver ``rmsprl_run_path``)."""
    for field, value in (("seed", f"seed{seed}"), *_override_items(suffix)):
        if ".." in Path(value).parts:
            raise RunPathError(
                f"{field}: {value.removeprefix('seed') if field == 'seed' else value!r} would "
                "put the run's directory outside its root; allowed: a value without a '..' part"
            )
    path = f"{case}/{teacher}/{budget}/seed{seed}"
    return f"{path}/{suffix}" if suffix else path


class RunPathError(ValueError):
    """An override whose value would move a run's directory out of its root (``seed=../x``)."""


def _override_items(suffix: str) -> list[tuple[str, str]]:
    """``"a=1,+b=../x"`` → ``[("a", "1"), ("+b", "../x")]`` (the override_dirname's items)."""
    items = [item.partition("=") for item in suffix.split(",")] if suffix else []
    return [(key, value) for key, _, value in items]


def run_directory(
    root: Path, case: str, teacher: str, budget: str, seed: int, overrides: Sequence[str] = ()
) -> Path:
    """Where ``python -m rmsprl case=<case> teacher=<teacher> budget=<budget> seed=<seed>``
    runs, with ``root`` for ``outputs``."""
    return root / run_path(case, teacher, budget, seed, override_suffix(overrides))


def checkpoint_directories(run_dir: Path) -> list[Path]:
    """The complete checkpoints of ``run_dir``, oldest first (temporary ones are not)."""
    root = Path(run_dir) / CHECKPOINTS_DIR
    if not root.is_dir():
        return []
    return sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith(CHECKPOINT_PREFIX))


# ----------------------------------------------------------------------- metrics.csv, written

BASE_COLUMNS = (
    "iteration",
    "env_steps",
    "wall_s",
    "n_episodes",
    "train_return",
    "train_success",
    "eval_success",
    "eval_return",
    "kl_to_target",
    "alpha",
    "update_ok",
    "failed_updates",
    "skipped_updates",
    "teacher_update_s",
    "eval_s",
)
# Wall-clock columns: they vary run to run; everything else is a function of config and seed.
TIMING_COLUMNS = ("wall_s", "teacher_update_s", "eval_s")


def metric_columns(context_dim: int) -> list[str]:
    """The header of ``metrics.csv`` for a context space of ``context_dim`` coordinates (a
    teacher's own diagnostics follow these)."""
    per_coordinate = [f"teacher_mean_{i}" for i in range(context_dim)]
    per_coordinate += [f"teacher_std_{i}" for i in range(context_dim)]
    return [*BASE_COLUMNS, *per_coordinate]


class MetricsWriter:
    """``metrics.csv``, one row per iteration, as SB3's ``CSVOutputFormat`` writes its file.

    Opening writes the header and ``rows`` (those of a resumed run) atomically; each
    :meth:`write` appends one row and flushes it; :meth:`rewrite` replaces the whole file
    atomically and durably (the final file of a run). A value that is not a finite number, or a
    column a row does not have, is an empty field. Write errors are :class:`atomic.WriteError`
    naming the file.
    """

    def __init__(self, path: Path, columns: Sequence[str], rows: Iterable[dict] = ()) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.rewrite(rows)
        with atomic.writing(self.path):
            self._file = self.path.open("a", newline="")
        self._writer = self._dict_writer(self._file)

    def write(self, row: dict[str, Any]) -> None:
        with atomic.writing(self.path):
            self._writer.writerow(_csv_row(row))
            self._file.flush()

    def rewrite(self, rows: Iterable[dict[str, Any]]) -> None:
        with (
            atomic.writing(self.path),
            atomic.replacing(self.path) as tmp,
            tmp.open("w", newline="") as f,
        ):
            writer = self._dict_writer(f)
            writer.writeheader()
            writer.writerows(_csv_row(row) for row in rows)

    def close(self) -> None:
        self._file.close()

    def _dict_writer(self, f: Any) -> csv.DictWriter:
        return csv.DictWriter(f, self.columns, restval="", extrasaction="ignore")


def _csv_row(row: dict[str, Any]) -> dict[str, Any]:
    return {k: "" if _non_finite(v) else v for k, v in row.items()}


def _non_finite(value: Any) -> bool:
    return isinstance(value, float) and not math.isfinite(value)


def read_rows(path: Path) -> list[dict[str, int | float]]:
    """The rows of the ``metrics.csv`` at ``path`` as numbers (empty fields left out), as the
    runner returns them; [] when there is no file."""
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: _number(v) for k, v in row.items() if v != ""} for row in csv.DictReader(f)]


def _number(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)


# ------------------------------------------------------------------- callables that moved

# A run recorded a callable by the name it had then; under its new name it is the same run.
MOVED_TARGETS = {
    "rmsprl.check_mapping.expert_mapping": "rmsprl.reward_machines.derive.expert_mapping",
    "rmsprl.check_mapping.derived_mapping": "rmsprl.reward_machines.derive.derived_mapping",
}
# Modules that moved into the subpackages (issue 38), old name -> new: every callable in them.
MOVED_MODULES = {
    "rmsprl.atomic": "rmsprl.rundir.atomic",
    "rmsprl.checkpoint": "rmsprl.rundir.checkpoint",
    "rmsprl.run_files": "rmsprl.rundir.layout",
    "rmsprl.run_directory": "rmsprl.rundir.planning",
    "rmsprl.keep": "rmsprl.rundir.keep",
    "rmsprl.provenance": "rmsprl.rundir.provenance",
    "rmsprl.hydra_run": "rmsprl.rundir.hydra_run",
    "rmsprl.signals": "rmsprl.rundir.signals",
    "rmsprl.curriculum": "rmsprl.loop.curriculum",
    "rmsprl.runner": "rmsprl.loop.runner",
    "rmsprl.callbacks": "rmsprl.loop.callbacks",
    "rmsprl.evaluation": "rmsprl.loop.evaluation",
    "rmsprl.episodes": "rmsprl.teachers.episodes",
    "rmsprl.seed_group": "rmsprl.loop.seed_group",
    "rmsprl.sbx_sac": "rmsprl.learners.sbx_sac",
    "rmsprl.batched_sac": "rmsprl.learners.batched_sac",
    "rmsprl.xla": "rmsprl.learners.xla",
    "rmsprl.devices": "rmsprl.learners.devices",
    "rmsprl.jobs": "rmsprl.app.jobs",
    "rmsprl.seed_group_jobs": "rmsprl.app.seed_group_jobs",
    "rmsprl.build": "rmsprl.app.build",
    "rmsprl.cli_help": "rmsprl.app.cli_help",
    "rmsprl.hydra_callbacks": "rmsprl.app.hydra_callbacks",
    "rmsprl.play": "rmsprl.app.play",
    "rmsprl.check_mapping": "rmsprl.app.check_mapping",
    "rmsprl.tracking": "rmsprl.app.tracking",
    "rmsprl.cores": "rmsprl.app.cores",
    "rmsprl.tuning": "rmsprl.tuning.tuner",
    # Moved again so that no two folders import each other.
    "rmsprl.loop.episodes": "rmsprl.teachers.episodes",
}


def current_target(name: str) -> str:
    """The name today of a callable a run recorded as ``name`` (:data:`MOVED_TARGETS`, then
    the module it was in, :data:`MOVED_MODULES`); ``name`` itself when it did not move."""
    if name in MOVED_TARGETS:
        return MOVED_TARGETS[name]
    module, _, attribute = name.rpartition(".")
    return f"{current_module(module)}.{attribute}" if module else name


def current_module(name: str) -> str:
    """The name today of the module once named ``name`` (or inside one that moved)."""
    parts = name.split(".")
    for end in range(len(parts), 1, -1):  # the longest moved module the name is inside
        if (module := ".".join(parts[:end])) in MOVED_MODULES:
            return ".".join([MOVED_MODULES[module], *parts[end:]])
    return name


def with_current_targets(node: Any) -> Any:
    """``node`` (a recorded config, or part of one) with every ``_target_`` by its name today."""
    if isinstance(node, dict):
        return {
            k: current_target(v)
            if k == "_target_" and isinstance(v, str)
            else with_current_targets(v)
            for k, v in node.items()
        }
    if isinstance(node, list):
        return [with_current_targets(v) for v in node]
    return node


# ------------------------------------------------------------------------- reading a run back


def read_metrics(path: Path) -> pd.DataFrame | None:
    """``metrics.csv`` at ``path``, or None when it is absent or unreadable."""
    if not path.exists():
        return None
    try:
        return pd.read_csv(path)
    except (pd.errors.EmptyDataError, pd.errors.ParserError) as err:
        log.warning("%s: unreadable (%s)", path, err)
        return None


def saved_config(run_dir: Path) -> dict[str, Any] | None:
    """The config the run was made with: ``run_config.yaml`` (resolved), else Hydra's
    ``.hydra/config.yaml`` (as composed), its callables by their names today; None when neither
    is readable."""
    for path in (run_dir / RUN_CONFIG_FILE, run_dir / HYDRA_DIR / "config.yaml"):
        try:
            config = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError):
            continue
        if isinstance(config, dict):
            return with_current_targets(config)
    return None


def saved_learner(run_dir: Path) -> str | None:
    """What trained the run: its saved config's ``learner._target_`` (for example
    ``stable_baselines3.SAC`` or ``rmsprl.learners.batched_sac.from_policy_kwargs``), by its name
    today; None if unrecorded."""
    learner = (saved_config(run_dir) or {}).get("learner")
    target = learner.get("_target_") if isinstance(learner, dict) else None
    return target if isinstance(target, str) else None


def expected_iterations(run_dir: Path) -> int | None:
    """The run's ``runner.iterations``, from its saved config."""
    try:
        return int(saved_config(run_dir)["runner"]["iterations"])  # type: ignore[index]
    except (TypeError, KeyError, ValueError) as err:  # the job counts as incomplete
        log.warning("%s: cannot read runner.iterations from its config (%r)", run_dir, err)
        return None


def run_status(run_dir: Path, metrics: pd.DataFrame | None) -> tuple[str, str]:
    """Failed (``failure.json``, or final files that are not those its marker names),
    finished (the marker and every file it names, intact) or incomplete, with why it failed
    or how far it got."""
    failure = run_dir / FAILURE_FILE
    if failure.exists():
        try:
            record = json.loads(failure.read_text())
            return FAILED, f"exit {record.get('exit_code')}: {record.get('error')}"
        except (OSError, ValueError):
            return FAILED, f"{FAILURE_FILE} unreadable"
    try:
        marker = read_marker(run_dir)
    except MarkerError as err:
        return FAILED, f"damaged: {err}"
    if marker is not None:
        problem = marker_problem(run_dir, marker)
        if problem is not None:
            return FAILED, f"damaged: {problem}"
        pruned = read_pruned(run_dir)
        if pruned is not None and pruned.get("iterations") == marker["iterations"]:
            return PRUNED, f"stopped at iteration {pruned['iterations']} by {pruned.get('by')}"
        return FINISHED, ""
    iterations = expected_iterations(run_dir)
    rows = 0 if metrics is None else len(metrics)
    legacy = (run_dir / POLICY_FILE).exists() and not checkpoint_directories(run_dir)
    if legacy and iterations is not None:  # finished before markers existed
        problem = legacy_problem(run_dir, iterations)
        return (FINISHED, "") if problem is None else (FAILED, f"damaged: {problem}")
    return INCOMPLETE, f"{rows} of {iterations} iterations"


def _written_by_rmsprl(name: str, names: Iterable[str]) -> bool:
    if name.startswith(atomic.INCOMPLETE_PREFIX):
        name = name[len(atomic.INCOMPLETE_PREFIX) :]
    return name in names or (name.endswith(LOG_SUFFIX) and not name.startswith("."))


def listed(names: Sequence[str], at_most: int = 3) -> str:
    """``a, b, c and 2 more``: names for a one-line message."""
    more = len(names) - at_most
    return ", ".join(names[:at_most]) + (f" and {more} more" if more > 0 else "")


def foreign_entries(directory: Path, names: Iterable[str] = RUN_DIRECTORY_NAMES) -> list[str]:
    """The entries of ``directory`` that rmsprl did not write (a name outside ``names``, the
    job's log and their interrupted writes), sorted: the files a start, ``keep`` and
    ``--restore`` must leave alone, so they refuse the place."""
    if not directory.is_dir():
        return []
    names = tuple(names)
    return sorted(p.name for p in directory.iterdir() if not _written_by_rmsprl(p.name, names))


def provenance_commit(run_dir: Path) -> str | None:
    """The commit of the code that started the run, if it was recorded."""
    try:
        return json.loads((run_dir / PROVENANCE_FILE).read_text()).get("commit")
    except (OSError, ValueError, AttributeError):
        return None


# ---------------------------------------------------------------------- the finished marker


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


def write_pruned(run_dir: Path, iterations: int, by: str, value: float) -> None:
    """Record that a tuning study stopped the run finished at ``iterations`` early (pruned).

    The record holds while the run stays at ``iterations``: a run grown past it is finished
    again (:func:`run_status` then ignores the record; the tuner removes it before growing).
    """
    record = {"version": FORMAT_VERSION, "iterations": iterations, "by": by, "value": value}
    atomic.write_text(run_dir / PRUNED_FILE, json.dumps(record, indent=1) + "\n")


def read_pruned(run_dir: Path) -> dict[str, Any] | None:
    """The pruned record of ``run_dir`` (:func:`write_pruned`), None when there is none or it
    cannot be read (then the run counts by its marker alone)."""
    try:
        record = json.loads((run_dir / PRUNED_FILE).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        log.warning("%s: %s is unreadable (%r); ignored", run_dir, PRUNED_FILE, err)
        return None
    return record if isinstance(record, dict) else None


def remove_pruned(run_dir: Path) -> None:
    """Forget that the run was pruned (before it grows)."""
    path = run_dir / PRUNED_FILE
    if path.exists():
        path.unlink()
        atomic.fsync_path(run_dir)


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
