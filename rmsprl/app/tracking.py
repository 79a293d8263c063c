"""Experiment tracking: a run's config, its rows and its final files in MLflow or W&B.

``tracking=none`` (the default) tracks nothing: the run directory holds everything.
``tracking=mlflow`` and ``tracking=wandb`` send, for each run (each seed of a seed group is its
own run):

- its parameters: the run's own resolved config as recorded in ``run_config.yaml``, flattened
  (``teacher.zeta``, lists as text), and ``method``, ``case``, ``budget``, ``protocol``,
  ``seed`` by name;
- its metrics: every column of ``metrics.csv``, at ``step = iteration``;
- its final files: ``policy.zip`` and ``teacher.json``, as artifacts.

The seeds of one setting are grouped by the tag ``setting`` (W&B: the run's ``group``): the
run's case, method, budget and other overrides, as its directory's path without the seed part
(``two_door/rm_sprl/quick``). A resumed run continues its tracked run, named in the run
directory's ``tracking.json``, and logs only the rows its tracked run does not hold yet, so
that no iteration is logged twice. The backends are imported only when a run starts (they take
seconds); :meth:`Tracker.require` refuses a backend that is not installed before any work.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import math
import os
import secrets
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rmsprl.errors import ConfigError
from rmsprl.extras import install_hint
from rmsprl.rundir import atomic, layout

log = logging.getLogger(__name__)

# MLflow's limits on one parameter's value and on one log_batch call.
_MAX_PARAM_LENGTH = 6000
_PARAMS_PER_BATCH = 100
_METRICS_PER_BATCH = 1000


@dataclass(frozen=True)
class RunLabels:
    """What names a run among others: its method, case, budget, protocol and seed, its
    setting (the run's directory below its root without the seed part) and that root."""

    method: str
    case: str
    budget: str
    protocol: str
    seed: int
    setting: str
    root: Path

    @property
    def name(self) -> str:
        return f"{self.setting}/seed{self.seed}"

    def params(self) -> dict[str, str]:
        return {
            "method": self.method,
            "case": self.case,
            "budget": self.budget,
            "protocol": self.protocol,
            "seed": str(self.seed),
        }


def flat_params(config: dict[str, Any], labels: RunLabels) -> dict[str, str]:
    """The run's config flattened to ``a.b.c: text`` (lists and None as text), then the
    labels by name (they win over a config key of the same name)."""
    out: dict[str, str] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict) and node:
            for key, value in node.items():
                walk(value, f"{prefix}{key}.")
        else:
            out[prefix[:-1]] = str(node)[:_MAX_PARAM_LENGTH]

    walk(config, "")
    return {**out, **labels.params()}


def row_metrics(row: dict[str, Any]) -> dict[str, float]:
    """A row's finite numbers (a metrics.csv column without a value is not logged)."""
    return {
        k: float(v)
        for k, v in row.items()
        if isinstance(v, int | float) and math.isfinite(float(v))
    }


# ------------------------------------------------------------------- tracking.json, the record


def read_record(run_dir: Path) -> dict[str, Any]:
    """The run directory's tracked runs, by backend (``{}`` when none, or unreadable)."""
    path = Path(run_dir) / layout.TRACKING_FILE
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) else {}


def write_record(run_dir: Path, backend: str, entry: dict[str, Any]) -> None:
    """Record ``backend``'s tracked run in ``tracking.json``, atomically."""
    record = {**read_record(run_dir), backend: entry}
    path = Path(run_dir) / layout.TRACKING_FILE
    with atomic.writing(path):
        atomic.write_text(path, json.dumps(record, indent=1) + "\n")


# ---------------------------------------------------------------------------------- the API


class TrackedRun:
    """One run's tracked run: :meth:`write` is a row writer (``runner.run(writers=...)``),
    :meth:`finish` logs the final files and closes it, :meth:`end` closes it unfinished."""

    def write(self, row: dict[str, Any]) -> None:
        """Log ``row``, unless its iteration is logged already."""

    def finish(self, rows: Sequence[dict[str, Any]], run_dir: Path) -> None:
        """Log the rows not logged yet and the final files of ``run_dir``; close the run."""

    def end(self, failed: bool) -> None:
        """Close the run unfinished (failed, or interrupted: it resumes)."""


class Tracker:
    """A tracking backend: :meth:`start` opens (or continues) a run's tracked run."""

    def require(self) -> None:
        """Raise a one-line :class:`ConfigError` when the backend is not installed."""

    def start(
        self,
        run_dir: Path,
        config: dict[str, Any],
        labels: RunLabels,
        rows: Sequence[dict[str, Any]] = (),
    ) -> TrackedRun:
        """The tracked run of the run in ``run_dir`` (made with ``config``), continued if the
        directory names one; ``rows`` (a resumed run's, so far) are logged where missing."""
        return TrackedRun()


class NoTracking(Tracker):
    """``tracking=none``: nothing is sent anywhere."""


def _require(module: str, name: str) -> None:
    if importlib.util.find_spec(module) is None:
        raise ConfigError(
            "tracking",
            f"{name} is not installed; install it: {install_hint('tracking')}; or tracking=none",
        )


class _Rows(TrackedRun):
    """What both backends share: rows logged once each, in order of iteration."""

    def __init__(self, logged: int) -> None:
        self.logged = logged  # the last iteration the tracked run holds

    def log_rows(self, rows: Sequence[dict[str, Any]]) -> None:
        new = [r for r in rows if int(r["iteration"]) > self.logged]
        if new:
            self._log(new)
            self.logged = int(new[-1]["iteration"])

    def write(self, row: dict[str, Any]) -> None:
        self.log_rows([row])

    def _log(self, rows: list[dict[str, Any]]) -> None:
        raise NotImplementedError


def _final_files(run_dir: Path) -> list[Path]:
    files = (Path(run_dir) / layout.POLICY_FILE, Path(run_dir) / layout.TEACHER_FILE)
    return [p for p in files if p.is_file()]


# -------------------------------------------------------------------------------------- MLflow


class MLflowTracker(Tracker):
    """``tracking=mlflow``: one MLflow run per run, in ``experiment``.

    The store is ``tracking_uri``, else ``MLFLOW_TRACKING_URI``, else a file store under the
    run root (``<root>/mlruns``). MLflow 3 keeps its file store for existing users only
    (``MLFLOW_ALLOW_FILE_STORE``): rmsprl sets that for a ``file:`` store unless it is set.
    """

    def __init__(
        self, tracking_uri: str | None = None, experiment: str = "rmsprl", artifacts: bool = True
    ) -> None:
        self.tracking_uri = tracking_uri
        self.experiment = experiment
        self.artifacts = artifacts

    def require(self) -> None:
        _require("mlflow", "mlflow")

    def uri(self, labels: RunLabels) -> str:
        """The store this run is tracked in."""
        return (
            self.tracking_uri
            or os.environ.get("MLFLOW_TRACKING_URI")
            or (labels.root / "mlruns").resolve().as_uri()
        )

    def start(
        self,
        run_dir: Path,
        config: dict[str, Any],
        labels: RunLabels,
        rows: Sequence[dict[str, Any]] = (),
    ) -> TrackedRun:
        uri = self.uri(labels)
        if uri.startswith("file:"):
            os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
        from mlflow.exceptions import MlflowException
        from mlflow.tracking import MlflowClient

        client = MlflowClient(tracking_uri=uri)
        recorded = read_record(run_dir).get("mlflow") or {}
        run_id = recorded.get("run_id") if recorded.get("tracking_uri") == uri else None
        if run_id is not None:
            try:
                client.get_run(run_id)
            except MlflowException:
                log.warning("MLflow run %s is not in %s: a new run is started", run_id, uri)
                run_id = None
        if run_id is None:
            run_id = self._create(client, config, labels)
            write_record(run_dir, "mlflow", {"tracking_uri": uri, "run_id": run_id})
            logged = 0
        else:
            client.update_run(run_id, status="RUNNING")
            history = client.get_metric_history(run_id, "iteration")
            logged = max((int(m.step) for m in history), default=0)
            log.info("continuing MLflow run %s after iteration %d", run_id, logged)
        tracked = _MLflowRun(client, run_id, logged, self.artifacts)
        tracked.log_rows(rows)
        return tracked

    def _create(self, client: Any, config: dict[str, Any], labels: RunLabels) -> str:
        from mlflow.entities import Param
        from mlflow.exceptions import MlflowException

        experiment = client.get_experiment_by_name(self.experiment)
        if experiment is None:
            try:
                experiment_id = client.create_experiment(self.experiment)
            except MlflowException:  # another job created it meanwhile
                experiment_id = client.get_experiment_by_name(self.experiment).experiment_id
        else:
            experiment_id = experiment.experiment_id
        tags = {"setting": labels.setting, **labels.params()}
        run = client.create_run(experiment_id, run_name=labels.name, tags=tags)
        params = [Param(k, v) for k, v in flat_params(config, labels).items()]
        for i in range(0, len(params), _PARAMS_PER_BATCH):
            client.log_batch(run.info.run_id, params=params[i : i + _PARAMS_PER_BATCH])
        log.info("MLflow run %s (%s) in %s", run.info.run_id, labels.name, client.tracking_uri)
        return run.info.run_id


class _MLflowRun(_Rows):
    def __init__(self, client: Any, run_id: str, logged: int, artifacts: bool) -> None:
        super().__init__(logged)
        self.client = client
        self.run_id = run_id
        self.artifacts = artifacts

    def _log(self, rows: list[dict[str, Any]]) -> None:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        metrics = [
            Metric(k, v, now, int(row["iteration"]))
            for row in rows
            for k, v in row_metrics(row).items()
        ]
        for i in range(0, len(metrics), _METRICS_PER_BATCH):
            self.client.log_batch(self.run_id, metrics=metrics[i : i + _METRICS_PER_BATCH])

    def finish(self, rows: Sequence[dict[str, Any]], run_dir: Path) -> None:
        self.log_rows(rows)
        if self.artifacts:
            for path in _final_files(run_dir):
                self.client.log_artifact(self.run_id, str(path))
        self.client.set_terminated(self.run_id, "FINISHED")

    def end(self, failed: bool) -> None:
        self.client.set_terminated(self.run_id, "FAILED" if failed else "KILLED")


# ------------------------------------------------------------------------------ Weights & Biases


class WandbTracker(Tracker):
    """``tracking=wandb``: one W&B run per run, in ``project``, grouped by setting.

    ``mode`` null: ``WANDB_MODE``, else ``offline`` (``wandb sync <root>/wandb/offline-run-*``
    uploads later); the runs' files are under the run root (``<root>/wandb``). An offline run
    does not know, when resumed, what it logged: ``tracking.json`` records the last iteration
    logged.
    """

    def __init__(
        self, project: str = "rmsprl", entity: str | None = None, mode: str | None = None
    ) -> None:
        self.project = project
        self.entity = entity
        self.mode = mode

    def require(self) -> None:
        _require("wandb", "wandb")

    def start(
        self,
        run_dir: Path,
        config: dict[str, Any],
        labels: RunLabels,
        rows: Sequence[dict[str, Any]] = (),
    ) -> TrackedRun:
        import wandb

        recorded = read_record(run_dir).get("wandb") or {}
        run_id = recorded.get("run_id") or secrets.token_hex(6)  # W&B: [a-z0-9]
        logged = int(recorded.get("logged_iteration", 0))
        labels.root.mkdir(parents=True, exist_ok=True)
        run = wandb.init(
            project=self.project,
            entity=self.entity,
            dir=str(labels.root),
            id=run_id,
            resume="allow",
            group=labels.setting,
            name=labels.name,
            tags=[labels.method, labels.case, labels.budget],
            mode=self.mode or os.environ.get("WANDB_MODE") or "offline",
            reinit="create_new",  # a seed group's runs are open at once, in one process
            settings=wandb.Settings(silent=True),
        )
        run.config.update(flat_params(config, labels), allow_val_change=True)
        tracked = _WandbRun(run, run_dir, logged)
        tracked.record()
        tracked.log_rows(rows)
        return tracked


class _WandbRun(_Rows):
    def __init__(self, run: Any, run_dir: Path, logged: int) -> None:
        super().__init__(logged)
        self.run = run
        self.run_dir = Path(run_dir)

    def record(self) -> None:
        entry = {
            "run_id": self.run.id,
            "project": self.run.project,
            "logged_iteration": self.logged,
        }
        write_record(self.run_dir, "wandb", entry)

    def _log(self, rows: list[dict[str, Any]]) -> None:
        for row in rows:
            self.run.log(row_metrics(row), step=int(row["iteration"]))
        self.logged = int(rows[-1]["iteration"])
        self.record()

    def finish(self, rows: Sequence[dict[str, Any]], run_dir: Path) -> None:
        import wandb

        self.log_rows(rows)
        files = _final_files(run_dir)
        if files:
            artifact = wandb.Artifact(f"run-{self.run.id}-final", type="model")
            for path in files:
                artifact.add_file(str(path))
            self.run.log_artifact(artifact)
        self.run.finish(exit_code=0)

    def end(self, failed: bool) -> None:
        self.run.finish(exit_code=1 if failed else 255)
