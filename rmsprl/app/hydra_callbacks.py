"""Hydra callbacks: checks that must run before Hydra itself writes anything."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import InterpolationResolutionError

from rmsprl.errors import cause_of
from rmsprl.rundir.layout import RunPathError


def _writable_or_exit(field: str, directory: Path) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        print(
            f"rmsprl: invalid config: {field}: cannot write to {directory} "
            f"({err.strerror or err}); allowed: a directory this user can create and write",
            file=sys.stderr,
        )
        sys.exit(2)


def _directory(config: DictConfig, key: str) -> Path:
    """``hydra.run.dir`` or ``hydra.sweep.dir`` resolved: the app's default directory reads
    ``${hydra:runtime.choices...}``, which needs the HydraConfig that Hydra itself sets only
    later, once the run starts; it is set here from the same config. An override that would
    move it out of its root stops the app in one line
    (:class:`~rmsprl.rundir.layout.RunPathError`)."""
    HydraConfig.instance().set_config(config)
    try:
        return Path(OmegaConf.select(config, key))
    except InterpolationResolutionError as err:
        if (cause := cause_of(err, RunPathError)) is not None:
            print(f"rmsprl: invalid config: {cause}", file=sys.stderr)
            sys.exit(2)
        raise


class OutputDirectoryCheck(Callback):
    """Stop with one line, before Hydra creates it, if the run's directory cannot be written.

    Hydra makes the output directory before the app runs and reports a failure with a stack
    trace; this check runs first.
    """

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        _writable_or_exit("hydra.run.dir", _directory(config, "hydra.run.dir"))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        _writable_or_exit("hydra.sweep.dir", _directory(config, "hydra.sweep.dir"))
