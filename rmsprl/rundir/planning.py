"""What a start finds in a run directory, decided before anything is written there.

:func:`plan_start` only reads: the config the directory's run was made with (``run_config.yaml``,
the finished marker, the newest checkpoint's manifest: each one present is compared), whether
the run is finished (:mod:`rmsprl.rundir.layout`), and the newest checkpoint, checked against its
manifest. It returns what the start will do, or raises one :class:`~rmsprl.errors.ConfigError`
and the directory stays exactly as it was. :func:`prepare` then makes the directory ready for
that plan. This module writes ``run_config.yaml``.
"""

from __future__ import annotations

import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from rmsprl.errors import ConfigError
from rmsprl.rundir import atomic, layout
from rmsprl.rundir.checkpoint import (
    Checkpoint,
    CheckpointError,
    checkpoint_root,
    latest_checkpoint,
    read_checkpoint,
    read_manifest,
)

log = logging.getLogger(__name__)

# Keys that may change between a run and its resumption without changing its results.
VOLATILE_KEYS = ("runner.progress_bar",)
# A key that may grow between a run and its next start: the run then continues where it ended
# (a finished run from the final checkpoint it keeps), to the new number of iterations.
ITERATIONS_KEY = "runner.iterations"
FRESH, RESUME, FINISHED = "fresh", "resume", "finished"


@dataclass
class StartPlan:
    """What a start will do: ``fresh``, ``resume`` (from ``checkpoint``) or ``finished``."""

    kind: str
    checkpoint: Checkpoint | None = None
    adopt: bool = False  # a run finished before markers existed: write its marker
    note: str = ""  # what was found that the start repairs, in one line


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def comparable(config: dict[str, Any]) -> dict[str, Any]:
    """The flattened config, without the :data:`VOLATILE_KEYS`, callables by their names today
    (:func:`rmsprl.rundir.layout.with_current_targets`)."""
    return {
        k: v
        for k, v in _flat(layout.with_current_targets(config)).items()
        if k not in VOLATILE_KEYS and k != ITERATIONS_KEY
    }


def recorded_iterations(config: dict[str, Any]) -> int | None:
    """The iterations a recorded config asked for (None in a config without a runner)."""
    return _flat(config).get(ITERATIONS_KEY)


def check_no_shrink(recorded: dict[str, Any], iterations: int, run_dir: Path, source: str) -> None:
    """Refuse fewer iterations than ``recorded`` asked for: a run can grow, not shrink."""
    before = recorded_iterations(recorded)
    if before is not None and iterations < before:
        raise ConfigError(
            ITERATIONS_KEY,
            f"{run_dir} holds a run of {before} iterations (recorded in {source}), and a run "
            f"can grow, not shrink: got {iterations}; allowed: >= {before}, or another "
            "hydra.run.dir",
        )


def holds_a_run(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds anything a run wrote (so a refused start must not write)."""
    return any((run_dir / name).exists() for name in layout.RUN_FILES)


def read_run_config(run_dir: Path) -> dict[str, Any] | None:
    """``run_config.yaml`` of ``run_dir``, None when absent."""
    path = run_dir / layout.RUN_CONFIG_FILE
    if not path.exists():
        return None
    try:
        saved = OmegaConf.to_container(OmegaConf.load(path))
    except Exception as err:  # any YAML or OmegaConf error: a damaged file
        raise ConfigError(
            "hydra.run.dir",
            f"{path} is unreadable ({type(err).__name__}); restore it, or delete the directory "
            "to start over",
        ) from None
    if not isinstance(saved, dict):
        raise ConfigError("hydra.run.dir", f"{path} does not hold a config")
    return saved


def check_same_config(
    config: dict[str, Any], recorded: dict[str, Any], run_dir: Path, source: str
) -> None:
    """Refuse a start whose config differs from the one ``source`` recorded for ``run_dir``."""
    current, saved = comparable(config), comparable(recorded)
    differing = sorted(k for k in current.keys() | saved.keys() if current.get(k) != saved.get(k))
    if differing:
        key = differing[0]
        raise ConfigError(
            "hydra.run.dir",
            f"{run_dir} holds a run started with another config ({key}: {saved.get(key)!r} "
            f"there, {current.get(key)!r} here; {len(differing)} keys differ; recorded in "
            f"{source}); choose another hydra.run.dir, or delete that directory to start over",
        )


def plan_start(run_dir: Path, config: dict[str, Any], iterations: int) -> StartPlan:
    """Decide, reading only, what a start of ``config`` in ``run_dir`` does; raise if refused."""
    run_dir = Path(run_dir)
    saved = read_run_config(run_dir)
    if saved is not None:
        check_same_config(config, saved, run_dir, layout.RUN_CONFIG_FILE)
        check_no_shrink(saved, iterations, run_dir, layout.RUN_CONFIG_FILE)
    try:
        marker, problem = layout.read_marker(run_dir), None
    except layout.MarkerError as err:
        marker, problem = None, str(err)
    if marker is not None:
        check_same_config(config, marker["config"], run_dir, layout.MARKER_FILE)
        check_no_shrink(marker["config"], iterations, run_dir, layout.MARKER_FILE)
        problem = layout.marker_problem(run_dir, marker)
        if problem is None and marker["iterations"] == iterations:
            return StartPlan(FINISHED)
        if problem is None:
            return _grow(run_dir, config, int(marker["iterations"]), iterations)
    latest = latest_checkpoint(run_dir)
    if latest is not None:
        manifest = read_manifest(latest)  # JSON: compared before anything is unpickled
        check_same_config(
            config, manifest["config"], run_dir, f"checkpoints/{latest.name}/manifest.json"
        )
        checkpoint = read_checkpoint(latest)
        note = f"{run_dir}: the finished run's {problem}; recovering from {latest.name}"
        return StartPlan(RESUME, checkpoint, note=note if problem else "")
    if problem is not None:
        raise CheckpointError(
            str(run_dir),
            f"the finished run's {problem}, and no checkpoint is left to recover from; "
            "restore that file, or delete the directory to start over",
        )
    if (run_dir / layout.POLICY_FILE).exists():  # finished before markers existed
        problem = layout.legacy_problem(run_dir, iterations)
        if problem is None:
            return StartPlan(FINISHED, adopt=True)
        raise CheckpointError(
            str(run_dir),
            f"holds policy.zip but no {layout.MARKER_FILE} and no checkpoint, and its "
            f"{problem}; restore that file, or delete the directory to start over",
        )
    _check_a_place_to_start(run_dir)
    return StartPlan(FRESH)


def _check_a_place_to_start(run_dir: Path) -> None:
    """Refuse a fresh start in a directory that holds what no start of rmsprl wrote there: a
    directory without ``run_config.yaml`` (which a start writes first) may hold only what a
    start writes before it (:data:`~rmsprl.rundir.layout.BEFORE_A_RUN`, the job's log)."""
    if (run_dir / layout.RUN_CONFIG_FILE).exists():
        return
    found = layout.foreign_entries(run_dir, layout.BEFORE_A_RUN)
    if found:
        raise ConfigError(
            "hydra.run.dir",
            f"{run_dir} holds {layout.listed(found)}, which no start of rmsprl wrote, and no "
            f"{layout.RUN_CONFIG_FILE}; nothing there is touched: allowed: an empty or absent "
            "directory, or one of rmsprl's runs",
        )


def _grow(run_dir: Path, config: dict[str, Any], finished: int, iterations: int) -> StartPlan:
    """A finished run of ``finished`` iterations asked for more: resume from its final
    checkpoint (the one of its last iteration, which a finished run keeps)."""
    latest = latest_checkpoint(run_dir)
    if latest is None or read_manifest(latest)["iteration"] != finished:
        raise CheckpointError(
            str(run_dir),
            f"finished at {finished} iterations and kept no checkpoint of its last one (it "
            f"finished before rmsprl kept one), so it cannot grow to {iterations}; run it in "
            "another hydra.run.dir, or delete the directory to start over",
        )
    check_same_config(
        config, read_manifest(latest)["config"], run_dir, f"checkpoints/{latest.name}/manifest.json"
    )
    note = f"{run_dir}: the finished run grows from {finished} to {iterations} iterations"
    return StartPlan(RESUME, read_checkpoint(latest), note=note)


def prepare(run_dir: Path, plan: StartPlan, config: dict[str, Any], iterations: int) -> None:
    """Make ``run_dir`` ready for ``plan`` (an accepted start): tidy, record, or adopt."""
    for leftover in [
        *atomic.remove_leftovers(run_dir, layout.RUN_DIRECTORY_NAMES),
        *atomic.remove_leftovers(checkpoint_root(run_dir)),
    ]:
        log.info("removed %s, left by a write that was interrupted", leftover)
    if plan.note:
        log.warning("%s", plan.note)
    if plan.kind == FINISHED:
        if plan.adopt:
            layout.write_marker(run_dir, iterations, config)
            log.info("%s: recorded its finished files in %s", run_dir, layout.MARKER_FILE)
        for leftover in layout.checkpoint_directories(run_dir)[:-1]:  # the final one stays
            shutil.rmtree(leftover)
            log.info("removed %s, a checkpoint a finished run had left", leftover.name)
        return
    # Not finished: no marker and no final file may stay from an earlier, broken finish.
    for name in (layout.MARKER_FILE, *layout.FINAL_FILES[1:]):
        (run_dir / name).unlink(missing_ok=True)
    atomic.fsync_path(run_dir)
    saved = read_run_config(run_dir)
    if saved is None or recorded_iterations(saved) != recorded_iterations(config):
        atomic.write_text(run_dir / layout.RUN_CONFIG_FILE, OmegaConf.to_yaml(config))
