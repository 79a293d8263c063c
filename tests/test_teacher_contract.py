"""What every teacher promises, tested for each config in conf/teacher/ (as SB3's
tests/test_save_load.py runs one test over MODEL_LIST): its samples stay inside the context
bounds, the same seed gives the same samples, its state survives teacher.json's JSON and a
checkpoint's resume exactly, and a bad value names its field. The maths of each teacher is in
its own file (test_self_paced.py, test_alp_gmm.py, test_goal_gan.py).

Each teacher is built as the app builds it (``build_runner``): from the composed config, on
the two-door case's context space and mapping.
"""

from __future__ import annotations

import csv
import functools
import json
import pickle
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import (
    CONF,
    TINY,
    compose_overrides,
    metrics_rows,
    resumable,
    resumed_after_interruption,
)
from hydra.utils import instantiate

from rmsprl.app.build import build_runner
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.errors import ConfigError
from rmsprl.rundir.layout import metric_columns
from rmsprl.teachers import ALPGMMTeacher, GoalGANTeacher, Teacher
from rmsprl.teachers.episodes import Episode

SELF_PACED = ("spdl", "intermediate_sprl", "rm_sprl", "rm_sprl_published")
# Fewer GAN iterations where a test needs the machinery, not a well-trained GAN.
FAST_GAN = ("teacher.pretrain_iterations=30", "teacher.train_iterations=30")


@dataclass(frozen=True)
class TeacherCase:
    """A teacher config, and how its contract tests drive it."""

    config: str  # conf/teacher/<config>.yaml
    overrides: tuple[str, ...] = ()  # what makes it adapt within a few dozen episodes
    per_iteration: int = 20  # synthetic episodes per iteration (one teacher.update each)
    same_seed_episodes: int = 60
    saved_after: int = 60  # episodes before its state is saved (an iteration boundary) …
    then: int = 60  # … and after
    learnt: tuple[str, ...] = ()  # the attributes that hold what it has learnt

    def __str__(self) -> str:
        return self.config


# The self-paced teachers update from the first iteration on (K_OFFSET = K_α = 0).
SELF_PACED_NOW = ("case.self_paced.k_offset=0", "case.self_paced.k_alpha=0")
CASES = [
    TeacherCase("default"),
    TeacherCase("default_star"),
    *(
        TeacherCase(name, SELF_PACED_NOW, per_iteration=30, learnt=("distribution", "n_updates"))
        for name in SELF_PACED
    ),
    # Two fits, a full history of 80, a fit window half full when the state is saved.
    TeacherCase(
        "alp_gmm",
        ("teacher.n_rollout=50", "teacher.buffer_size=80"),
        same_seed_episodes=150,
        saved_after=120,
        then=100,
        learnt=("means", "n_fits"),
    ),
    # Two refits, a third window half full, a goal pending when the state is saved.
    TeacherCase(
        "goal_gan",
        ("teacher.n_rollout=40", *FAST_GAN),
        per_iteration=5,
        same_seed_episodes=100,
        saved_after=95,
        then=60,
        learnt=("generator", "n_fits"),
    ),
]


def test_every_teacher_config_has_a_contract_case():
    assert sorted(c.config for c in CASES) == sorted(
        p.stem for p in (CONF / "teacher").glob("*.yaml")
    )


@functools.cache
def composed(config: str, overrides: tuple[str, ...]):
    cfg = compose_overrides(f"teacher={config}", *overrides)
    base = instantiate(cfg.env)().unwrapped
    return cfg, base.context_space, instantiate(cfg.mapping)(env=base)


def build(config: str, overrides: tuple[str, ...] = (), seed: int = 0, **arguments: Any) -> Teacher:
    """The teacher of ``conf/teacher/<config>.yaml`` as ``build_runner`` makes it; ``arguments``
    replace the config's (and the runtime context space)."""
    cfg, context_space, mapping = composed(config, tuple(overrides))
    runtime = {"context_space": context_space, "mapping": mapping, "seed": seed}
    return instantiate(cfg.teacher)(**{**runtime, **arguments})


def success_probability(contexts: np.ndarray) -> np.ndarray:
    """1 within radius 1 of the origin, falling linearly to 0 at radius 3."""
    return np.clip((3.0 - np.linalg.norm(contexts, axis=-1)) / 2.0, 0.0, 1.0)


def success_task(context: np.ndarray, t: int, rng: np.random.Generator) -> tuple[float, bool]:
    """Synthetic task: success drawn from ``success_probability``, its return 1."""
    success = bool(rng.random() < success_probability(context))
    return float(success), success


def play(
    teacher: Teacher,
    start: int,
    stop: int,
    per_iteration: int,
    task: Callable = success_task,
    seed: int = 100,
) -> list[np.ndarray]:
    """Episodes ``start`` … ``stop - 1`` of a synthetic run, as the runner feeds a teacher: each
    episode to ``on_episode_end``, each iteration's to ``update``. An episode's outcome depends
    on its context and on (``seed``, its index) only, so a resumed run replays it exactly."""
    machine = teacher.mapping.machine
    goal = next(t for t in machine.rm_transitions if t[1] in machine.goal_states)
    contexts, iteration = [], []
    for t in range(start, stop):
        context = teacher.sample()
        episode_return, success = task(context, t, np.random.default_rng([seed, t]))
        transition_returns = np.zeros(len(machine.rm_transitions))
        transition_returns[machine.transition_index[goal]] = episode_return
        episode = Episode(context, episode_return, transition_returns, 1, success)
        teacher.on_episode_end(episode)
        iteration.append(episode)
        contexts.append(context)
        if (t + 1) % per_iteration == 0:
            teacher.update(iteration)
            iteration = []
    return contexts


def assert_same_learnt_state(a: Teacher, b: Teacher, case: TeacherCase) -> None:
    for name in case.learnt:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, torch.nn.Module):
            for p, q in zip(x.state_dict().values(), y.state_dict().values(), strict=True):
                assert torch.equal(p, q), name
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert x == y, name
    assert a.metrics() == b.metrics()


# --- Samples stay inside the context bounds --------------------------------------------------


def corner_progress_task(context, t, rng) -> tuple[float, bool]:
    """Learning progress in the corner [3, 4]² only: ALP-GMM's Gaussians there spill over."""
    return (t / 100 if np.all(context >= 3.0) else 0.0), False


@dataclass(frozen=True)
class BoundsCase:
    """A run that pushes a teacher's proposals over the bounds, and what else it must show."""

    overrides: tuple[str, ...] = ()
    arguments: Callable[[], dict] = dict  # replaced config values (a smaller context space …)
    task: Callable = success_task
    episodes: int = 90
    check: Callable[[Teacher, np.ndarray], None] = lambda teacher, samples: None


def alp_gmm_samples_pile_up_in_the_corner(teacher, samples) -> None:
    assert np.mean(np.all(samples >= 2.5, axis=1)) > 0.3


def goal_gan_tried_each_refit(teacher, samples) -> None:
    assert teacher.n_fits + teacher.n_skipped_fits == 6


SMALL_SPACE = gym.spaces.Box(np.array([-1.0, 0.0]), np.array([1.0, 0.5]), dtype=np.float64)
BOUNDS = {
    "alp_gmm": BoundsCase(
        ("teacher.n_rollout=100", "teacher.p_rand=0.0"),
        task=corner_progress_task,
        episodes=300,
        check=alp_gmm_samples_pile_up_in_the_corner,
    ),
    "goal_gan": BoundsCase(
        # Noise std half the range, the initial goals at the corner: many raw proposals
        # fall outside.
        ("teacher.noise=0.5", "teacher.n_rollout=50", *FAST_GAN),
        arguments=lambda: dict(
            context_space=SMALL_SPACE,
            initial=GaussianContextDistribution.from_covariance([0.9, 0.45], np.eye(2)),
        ),
        episodes=300,
        check=goal_gan_tried_each_refit,
    ),
}


@pytest.mark.parametrize("case", CASES, ids=str)
def test_contexts_stay_inside_the_bounds(case):
    bounds = BOUNDS.get(case.config, BoundsCase(case.overrides))
    teacher = build(case.config, bounds.overrides, **bounds.arguments())
    played = np.array(play(teacher, 0, bounds.episodes, case.per_iteration, bounds.task))
    samples = np.array([teacher.sample() for _ in range(2000)])
    for contexts in (played, samples):
        assert np.all(contexts >= teacher.context_space.low)
        assert np.all(contexts <= teacher.context_space.high)
    bounds.check(teacher, samples)


# --- Seeding, state, resume -------------------------------------------------------------------


@pytest.mark.parametrize("case", CASES, ids=str)
def test_same_seed_gives_the_same_samples(case):
    def contexts(seed: int) -> np.ndarray:
        teacher = build(case.config, case.overrides, seed=seed)
        return np.array(play(teacher, 0, case.same_seed_episodes, case.per_iteration))

    first = contexts(3)
    np.testing.assert_array_equal(contexts(3), first)
    assert not np.array_equal(contexts(4), first)


@pytest.mark.parametrize("case", CASES, ids=str)
def test_state_dict_round_trip_continues_identically(case):
    teacher = build(case.config, case.overrides)
    play(teacher, 0, case.saved_after, case.per_iteration)
    state = json.loads(json.dumps(teacher.state_dict()))  # teacher.json is JSON
    fresh = build(case.config, case.overrides, seed=9)
    fresh.load_state_dict(state)
    assert_same_learnt_state(fresh, teacher, case)
    end = case.saved_after + case.then
    np.testing.assert_array_equal(
        play(fresh, case.saved_after, end, case.per_iteration, seed=5),
        play(teacher, case.saved_after, end, case.per_iteration, seed=5),
    )
    assert_same_learnt_state(fresh, teacher, case)


@pytest.mark.parametrize("case", CASES, ids=str)
def test_resume_after_interruption_equals_uninterrupted(case):
    """A checkpoint's teacher state at an iteration boundary, the run killed half-way through
    the next iteration, resumed by a teacher built afresh (another seed): from the checkpoint on,
    the same contexts and the same final state as the run never interrupted."""
    saved, end = case.saved_after, case.saved_after + case.then
    uninterrupted = build(case.config, case.overrides)
    expected = play(uninterrupted, 0, end, case.per_iteration)

    interrupted = build(case.config, case.overrides)
    before = play(interrupted, 0, saved, case.per_iteration)
    checkpoint = interrupted.state_dict()  # not copied: the snapshot must not change with the run
    play(interrupted, saved, saved + case.per_iteration // 2, case.per_iteration)  # lost
    resumed = build(case.config, case.overrides, seed=7)
    resumed.load_state_dict(pickle.loads(pickle.dumps(checkpoint)))  # as state.pkl keeps it
    after = play(resumed, saved, end, case.per_iteration)

    np.testing.assert_array_equal(before + after, expected)
    assert_same_learnt_state(resumed, uninterrupted, case)
    assert json.dumps(resumed.state_dict()) == json.dumps(uninterrupted.state_dict())


# --- A bad value names its field --------------------------------------------------------------

SELF_PACED_BAD = [
    ({"epsilon": 0.0}, "epsilon"),
    ({"zeta": -1.0}, "zeta"),
    ({"sigma_lb": [0.1]}, "sigma_lb"),
    ({"k_alpha": 1.5}, "k_alpha"),
    ({"estimator": "magic"}, "estimator"),
    ({"target": GaussianContextDistribution.from_covariance([5.0, 0.0], np.eye(2))}, "target.mean"),
    ({"initial": GaussianContextDistribution.from_covariance([0.0], np.eye(1))}, "initial"),
    # The options that tell the published code from the supplement's text.
    ({"alpha_performance": "square"}, "alpha_performance"),
    ({"alpha_offset": "never"}, "alpha_offset"),
    ({"trust_region_kl": "both"}, "trust_region_kl"),
    ({"warmup_episodes": "some"}, "warmup_episodes"),
    ({"importance_weights": "uniform"}, "importance_weights"),
    ({"alpha_max": 0.0}, "alpha_max"),
]
DEFAULT_BAD = [
    ({"target": GaussianContextDistribution.from_covariance([5.0, 0.0], np.eye(2))}, "target.mean"),
    ({"target": GaussianContextDistribution.from_covariance([0.0], np.eye(1))}, "target"),
]
BAD_VALUES = {
    "default": DEFAULT_BAD,
    "default_star": DEFAULT_BAD,
    **dict.fromkeys(SELF_PACED, SELF_PACED_BAD),
    "alp_gmm": [
        ({"p_rand": -0.1}, "p_rand"),
        ({"buffer_size": 0}, "buffer_size"),
        ({"components_max": 1}, "components_max"),
        ({"n_rollout": 1}, "components_min"),
        ({"criterion": "likelihood"}, "criterion"),
    ],
    "goal_gan": [
        ({"p_success": 1.5}, "p_success"),
        ({"noise": -0.1}, "noise"),
        ({"n_rollout": 0}, "n_rollout"),
        ({"intermediate_band": [0.8, 0.2]}, "intermediate_band"),
        ({"generator_layers": [0]}, "generator_layers"),
    ],
}


def test_every_teacher_config_has_bad_values():
    assert sorted(BAD_VALUES) == sorted(c.config for c in CASES)


@pytest.mark.parametrize(
    ("config", "arguments", "field"),
    [
        pytest.param(config, arguments, field, id=f"{config}-{field}")
        for config, cases in BAD_VALUES.items()
        for arguments, field in cases
    ],
)
def test_bad_values_name_their_field(config, arguments, field):
    with pytest.raises(ConfigError, match=f"^{field}: ") as err:
        build(config, **arguments)
    assert err.value.field == field


# --- Teachers with diagnostics of their own, through the app -----------------------------------


@dataclass(frozen=True)
class DiagnosticsCase:
    """A teacher that writes extra metrics.csv columns, and what its runs must show."""

    config: str
    cls: type
    paper: dict  # its numbers in the case config (supplement Table 3)
    override: dict  # other values for them, as overrides
    extra_overrides: tuple[str, ...]  # with the overrides above, for a config test
    initial_mean: list | None  # the case's initial distribution, if it has one
    refit: tuple[str, ...]  # overrides that make it refit within TINY
    filled_rows: slice  # the rows whose diagnostics cannot be blank …
    may_be_blank: frozenset[str]  # … but for these
    state_key: str  # in teacher.json
    resume: tuple[str, ...]  # overrides that make it refit several times in a resumed run
    fit_columns: tuple[str, ...]  # the fits (tried) …
    fits_after_resume: int  # … at least this many by the end of the resumed run

    def __str__(self) -> str:
        return self.config


DIAGNOSTICS = [
    DiagnosticsCase(
        "alp_gmm",
        ALPGMMTeacher,
        paper={"p_rand": 0.2, "n_rollout": 200, "buffer_size": 1000},
        override={"p_rand": 0.3, "n_rollout": 100, "buffer_size": 2000},
        extra_overrides=(),
        initial_mean=None,
        refit=("teacher.n_rollout=2", "teacher.components_max=2"),
        filled_rows=slice(-1, None),
        may_be_blank=frozenset(),
        state_key="history_returns",
        resume=("teacher.n_rollout=2", "teacher.components_max=2"),
        fit_columns=("alp_gmm_fits",),
        fits_after_resume=2,
    ),
    DiagnosticsCase(
        "goal_gan",
        GoalGANTeacher,
        paper={"noise": 0.1, "n_rollout": 100, "p_success": 0.3},
        override={"noise": 0.05, "n_rollout": 50, "p_success": 0.2},
        extra_overrides=("teacher.pretrain_iterations=1",),
        initial_mean=[0.0, 0.0],
        refit=(
            "teacher.n_rollout=2",
            "teacher.pretrain_iterations=20",
            "teacher.train_iterations=20",
        ),
        filled_rows=slice(None),
        may_be_blank=frozenset({"goal_gan_good_share"}),  # NaN until a refit labels goals
        state_key="generator",
        resume=(
            "teacher.n_rollout=1",
            "teacher.pretrain_iterations=10",
            "teacher.train_iterations=10",
        ),
        fit_columns=("goal_gan_fits", "goal_gan_skipped_fits"),
        fits_after_resume=3,
    ),
]


@pytest.mark.parametrize("case", DIAGNOSTICS, ids=str)
def test_config_has_the_case_numbers_and_override_names(compose_config, tmp_path, case):
    cfg = compose_config(f"teacher={case.config}", "budget=paper")
    assert cfg.env.product is False
    assert {k: cfg.teacher[k] for k in case.paper} == case.paper
    overrides = [f"teacher.{k}={v}" for k, v in case.override.items()]
    cfg = compose_config(f"teacher={case.config}", *overrides, *case.extra_overrides)
    teacher = build_runner(cfg, tmp_path).teacher
    assert isinstance(teacher, case.cls)
    assert {k: getattr(teacher, k) for k in case.override} == case.override
    initial = getattr(teacher, "initial", None)
    assert (None if initial is None else initial.mean.tolist()) == case.initial_mean


@pytest.mark.parametrize("case", DIAGNOSTICS, ids=str)
def test_app_run_refits_and_writes_its_diagnostics(compose_config, tmp_path, case):
    runner = build_runner(compose_config(f"teacher={case.config}", *TINY, *case.refit), tmp_path)
    rows = runner.run()
    with (tmp_path / "metrics.csv").open() as f:
        table = list(csv.DictReader(f))
    names = runner.teacher.extra_metric_names()
    assert list(table[0]) == metric_columns(2) + names
    filled = [n for n in names if n not in case.may_be_blank]
    assert all(r[n] != "" for r in table[case.filled_rows] for n in filled)
    assert sum(rows[-1][c] for c in case.fit_columns) >= 1
    assert case.state_key in json.loads((tmp_path / "teacher.json").read_text())


@pytest.mark.parametrize("case", DIAGNOSTICS, ids=str)
def test_interrupted_app_run_resumes_to_the_same_rows(compose_config, tmp_path, case):
    overrides = [f"teacher={case.config}", *resumable(5), *case.resume]
    build_runner(compose_config(*overrides), tmp_path / "reference").run()
    resumed_after_interruption(overrides, tmp_path / "run", 4)
    reference, resumed = (metrics_rows(tmp_path / d) for d in ("reference", "run"))
    assert len(resumed) == 5 and resumed == reference
    assert sum(int(reference[-1][c]) for c in case.fit_columns) >= case.fits_after_resume
