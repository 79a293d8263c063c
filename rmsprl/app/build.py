"""Every object of a run built from its config: the teacher, the envs, the evaluator, the
learner and the runner, for one seed or for a group of seeds (``learner=batched_sac``).

This is where the app's heavy imports are (torch, SB3, the envs, JAX): :mod:`rmsprl.__main__`
imports it only once a config has passed the checks that need none of them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, cast

import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from rmsprl import schema
from rmsprl.app.tracking import RunLabels, Tracker
from rmsprl.config_errors import config_section
from rmsprl.errors import ConfigError
from rmsprl.learners import devices
from rmsprl.loop.driver import Driver, Runner, SeedRun
from rmsprl.loop.seed_group import SeedGroupRunner
from rmsprl.rundir import layout
from rmsprl.rundir.hydra_run import run_labels
from rmsprl.teachers.episodes import CurriculumWrapper


def build_seed_run(
    cfg: DictConfig, output_dir: str | Path
) -> tuple[SeedRun, Callable[..., Any], Callable[..., Any]]:
    """Every object of a run but its learner and runner, built from its config, and the
    partials that build those two; raises :class:`ConfigError` on bad input.

    Nothing is written to ``output_dir``.
    """
    schema.check(cfg)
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
        devices.check_device(cfg.learner._target_, cfg.learner.get("device"))
        make_learner = instantiate(cfg.learner)
    with config_section("evaluation"):
        evaluator = instantiate(cfg.evaluation)(
            make_env=make_env, target=target, context_space=context_space, gamma=gamma
        )
    with config_section("runner"):
        make_runner = instantiate(cfg.runner)
    run = SeedRun(
        seed=seed,
        teacher=teacher,
        train_env=train_env,
        evaluator=evaluator,
        output_dir=Path(output_dir),
        run_config=run_config(cfg),
        labels=run_labels(cfg),
    )
    return run, make_learner, make_runner


def run_config(cfg: DictConfig) -> dict[str, Any]:
    """The run's own config, resolved: what ``run_config.yaml`` records and a start compares.
    ``tracking`` is not part of it: where a run is reported changes neither its results nor
    its directory, so a run started untracked resumes tracked."""
    config = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    config.pop("tracking", None)
    return config


def build_tracker(cfg: DictConfig) -> Tracker:
    """The run's tracking backend (``tracking=``); raises :class:`ConfigError` when its
    package is not installed, so that the start is refused before any work."""
    with config_section("tracking"):
        tracker = instantiate(cfg.tracking)
    tracker.require()
    return tracker


def tracking_labels(cfg: DictConfig, output_dir: Path) -> RunLabels:
    """The run's method, case, budget, protocol, seed, setting and run root, from Hydra's
    choices and overrides of this job (``unknown`` outside a Hydra app).

    The setting is what the seeds of one setting share: ``<case>/<method>/<budget>``, then the
    job's other overrides as its run directory's last part has them, less ``seed``. The run
    root is the sweep's directory in a multirun; in a single run, the directory the run's
    path (:func:`rmsprl.rundir.layout.run_path`) lies under, else the run directory's parent.
    """
    hydra = HydraConfig.get() if HydraConfig.initialized() else None
    labels = run_labels(cfg)
    case, method, budget, protocol = (
        labels.get(name, "unknown") for name in ("case", "method", "budget", "protocol")
    )
    output_dir = Path(output_dir)
    parts, root = [case, method, budget], output_dir.parent
    if hydra is not None:
        excluded = {*hydra.job.config.override_dirname.exclude_keys, "seed"}
        kept = sorted(
            o for o in hydra.overrides.task if o.split("=", 1)[0].lstrip("+~") not in excluded
        )
        parts += [",".join(kept)] if kept else []
        if hydra.mode == RunMode.MULTIRUN:
            root = Path(hydra.sweep.dir)
        else:
            path = layout.run_path(case, method, budget, cfg.seed, hydra.job.override_dirname)
            text = output_dir.as_posix()
            root = Path(text[: -len(path) - 1]) if text.endswith(f"/{path}") else root
    return RunLabels(
        method, case, budget, protocol, int(cfg.seed), "/".join(parts), root.absolute()
    )


def groups_seeds(cfg: DictConfig) -> bool:
    """Whether the config's driver runs a multirun's seeds in lockstep groups
    (``learner=batched_sac``), as its runner class declares (:class:`rmsprl.loop.driver.Driver`)."""
    driver: Driver = get_class(cfg.runner._target_)
    return driver.groups_seeds


def _driver(make_runner: Callable[..., Any]) -> Driver:
    """The runner class of the partial the config's ``runner`` instantiates."""
    return make_runner.func


def build_group(cfgs: Sequence[DictConfig], output_dirs: Sequence[Path]) -> SeedGroupRunner:
    """The seed group of ``cfgs`` (one per seed, equal but for ``seed``), each seed's run in
    its directory of ``output_dirs``; raises :class:`ConfigError` on bad input (the field
    named as in a single run's config)."""
    return group_runner([build_seed_run(c, d) for c, d in zip(cfgs, output_dirs, strict=True)])


def group_runner(
    parts: Sequence[tuple[SeedRun, Callable[..., Any], Callable[..., Any]]],
) -> SeedGroupRunner:
    """:func:`runner_of` where the config's driver groups seeds; raises :class:`ConfigError`
    naming ``runner._target_`` where it does not, before any learner is built."""
    driver = _driver(parts[0][2])
    if not driver.groups_seeds:
        raise ConfigError(
            "runner._target_",
            f"{driver.__name__} runs one seed; allowed: a driver that groups seeds "
            "(learner=batched_sac)",
        )
    return cast(SeedGroupRunner, runner_of(parts))


def runner_of(parts: Sequence[tuple[SeedRun, Callable[..., Any], Callable[..., Any]]]) -> Runner:
    """The runner of :func:`build_seed_run`'s answers for its seeds, by the driver the config
    names (``runner._target_``); raises :class:`ConfigError` on a bad learner or runner
    setting."""
    runs = [run for run, _, _ in parts]
    _, make_learner, make_runner = parts[0]
    with config_section("learner"):
        learner = _driver(make_runner).learner_for(runs, make_learner)
    with config_section("runner"):
        return make_runner(runs, make_learner, learner=learner)


def build_runner(cfg: DictConfig, output_dir: str | Path) -> Runner:
    """Every object of a run, built from its config; raises :class:`ConfigError` on bad input.

    Nothing is written to ``output_dir``. With the lockstep driver (``learner=batched_sac``)
    the one seed is a group of one.
    """
    return runner_of([build_seed_run(cfg, output_dir)])
