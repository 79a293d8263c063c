"""Entry point: ``python -m rmsprl case=two_door teacher=rm_sprl budget=quick seed=1``.

Validate → instantiate everything → run → say where the results are. Nothing below this
module reads the config object: the runner, teachers, envs and learner get plain objects.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from rmsprl import schema
from rmsprl.checkpoint import CheckpointError
from rmsprl.episodes import CurriculumWrapper
from rmsprl.errors import ConfigError, RunError, config_section
from rmsprl.provenance import git_commit
from rmsprl.runner import CurriculumRunner

log = logging.getLogger("rmsprl")

# Used by hydra.run.dir: the overrides not already in the path, as a last path component.
OmegaConf.register_new_resolver(
    "rmsprl_suffix", lambda overrides: f"/{overrides}" if overrides else "", replace=True
)


def build_runner(cfg: DictConfig, output_dir: str | Path) -> CurriculumRunner:
    """Build every object of a run from its config; raises :class:`ConfigError` on bad input."""
    with config_section(""):
        schema.validate(cfg)
    seed = cfg.seed
    torch.set_num_threads(cfg.torch_threads)

    with config_section("env"):
        make_env = instantiate(cfg.env)
        probe = make_env()
    base = probe.unwrapped
    context_space = base.context_space
    with config_section("mapping"):
        build_mapping = instantiate(cfg.mapping)
    with config_section(""):  # the builders name the field at fault (case.mapping, mapping.probe)
        mapping = build_mapping(env=base)
    probe.close()
    with config_section("case"):
        gamma = float(cfg.case.gamma)
        instantiate(cfg.case.initial)  # validated here, so that errors name case.initial
        target = instantiate(cfg.case.target)
    with config_section("teacher"):
        teacher = instantiate(cfg.teacher)(context_space=context_space, mapping=mapping, seed=seed)
    train_env = CurriculumWrapper(
        make_env(), teacher.sample, mapping.machine, gamma, on_episode_end=teacher.on_episode_end
    )
    with config_section("learner"):
        learner = instantiate(cfg.learner)(env=train_env, seed=seed)
    with config_section("evaluation"):
        evaluator = instantiate(cfg.evaluation)(
            make_env=make_env, target=target, context_space=context_space, gamma=gamma
        )
    with config_section("runner"):
        return instantiate(cfg.runner)(
            learner=learner,
            teacher=teacher,
            train_env=train_env,
            evaluator=evaluator,
            output_dir=output_dir,
        )


# Keys that may change between a run and its resumption without changing its results.
VOLATILE_KEYS = ("runner.progress_bar",)


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(node, dict):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(_flat(value, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: node}


def _comparable(container: Any) -> dict[str, Any]:
    return {k: v for k, v in _flat(container).items() if k not in VOLATILE_KEYS}


def check_same_run(cfg: DictConfig, output_dir: Path) -> None:
    """Refuse to resume, in ``output_dir``, a run that was started with another config.

    The first start writes ``run_config.yaml``; later starts in the same directory must
    compose to the same values (but for :data:`VOLATILE_KEYS`).
    """
    container = OmegaConf.to_container(cfg, resolve=True)
    saved_path = output_dir / "run_config.yaml"
    if not saved_path.exists():
        tmp = saved_path.with_name(".run_config.yaml.tmp")
        tmp.write_text(OmegaConf.to_yaml(container))
        os.replace(tmp, saved_path)
        # The code that started the run, for the reports made from it (rmsprl.analysis).
        (output_dir / PROVENANCE_FILE).write_text(json.dumps({"commit": git_commit()}) + "\n")
        return
    current = _comparable(container)
    saved = _comparable(OmegaConf.to_container(OmegaConf.load(saved_path)))
    differing = sorted(k for k in current.keys() | saved.keys() if current.get(k) != saved.get(k))
    if differing:
        key = differing[0]
        raise ConfigError(
            "hydra.run.dir",
            f"{output_dir} holds a run started with another config ({key}: {saved.get(key)!r} "
            f"there, {current.get(key)!r} here; {len(differing)} keys differ); choose another "
            "hydra.run.dir, or delete that directory to start over",
        )


class RunFailed(Exception):
    """A run stopped on bad input (exit code 2) or on a run error (exit code 3).

    A single run exits with ``code``; in a multirun the exception is the job's result, so that
    Hydra's launchers record the job as failed and run the others (``sys.exit`` would end the
    whole sweep).
    """

    def __init__(self, code: int, message: str) -> None:
        super().__init__(code, message)  # both in ``args``: submitit pickles job results
        self.code = code

    def __str__(self) -> str:
        return str(self.args[1])


# Locked (flock) by the process running the run.
LOCK_FILE = ".lock"
# Written in the run directory at its first start: the commit of the code that started it.
PROVENANCE_FILE = "provenance.json"
# Written in the run directory when a run fails, removed when it starts again; the sweep report
# (rmsprl.analysis.sweep_report) lists such a job as failed, with this file's error.
FAILURE_FILE = "failure.json"


def run(cfg: DictConfig, output_dir: Path) -> float:
    """Build and run (or resume, or find finished) one run; return its final evaluation return.

    The return value is what a sweeper that optimises (Optuna) records for the job.
    """
    choices = HydraConfig.get().runtime.choices
    try:
        runner = build_runner(cfg, output_dir)
        check_same_run(cfg, output_dir)
    except ConfigError as err:
        raise RunFailed(2, f"invalid config: {err}") from None
    log.info(
        "case %s | teacher %s | %s MDP | seed %s | %d iterations x %d steps -> %s",
        choices.get("case"),
        choices.get("teacher"),
        "product" if cfg.env.get("product") else "plain",
        cfg.seed,
        runner.iterations,
        runner.n_step,
        output_dir,
    )
    try:
        rows = runner.run()
    except CheckpointError as err:
        raise RunFailed(2, f"cannot resume: {err}") from None
    except RunError as err:
        raise RunFailed(3, f"run stopped: {err}") from None
    return float(rows[-1].get("eval_return", float("nan"))) if rows else float("nan")


def _record_failure(output_dir: Path, code: int, error: str) -> None:
    with contextlib.suppress(OSError):  # an unwritable directory is already the error reported
        (output_dir / FAILURE_FILE).write_text(json.dumps({"exit_code": code, "error": error}))


@contextlib.contextmanager
def exclusive(output_dir: Path) -> Iterator[None]:
    """Hold the run directory's lock: a second process on the same run waits for the first.

    Two figure targets (or two launches of one) can need the same run; the second then finds
    it finished, or resumes it, instead of writing into it at the same time.
    """
    with (output_dir / LOCK_FILE).open("a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log.info("%s is being run by another process; waiting for it", output_dir)
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@hydra.main(version_base=None, config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float:
    output_dir = Path(HydraConfig.get().runtime.output_dir)
    with exclusive(output_dir):
        return _main(cfg, output_dir)


def _main(cfg: DictConfig, output_dir: Path) -> float:
    with contextlib.suppress(OSError):
        (output_dir / FAILURE_FILE).unlink(missing_ok=True)  # this attempt's outcome replaces it
    try:
        return run(cfg, output_dir)
    except RunFailed as err:
        log.error("%s", err)
        _record_failure(output_dir, err.code, str(err))
        if HydraConfig.get().mode == RunMode.MULTIRUN:
            raise  # the launcher records this job as failed and goes on with the others
        sys.exit(err.code)
    except Exception as err:
        _record_failure(output_dir, 1, f"{type(err).__name__}: {err}")
        raise


if __name__ == "__main__":
    main()
