"""GoalGAN on synthetic tasks whose answer is known, its bounds, seeding, state and config."""

import csv
import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import TINY

from rmsprl.__main__ import build_runner
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.envs.two_door import TWO_DOOR_MAPPING
from rmsprl.episodes import Episode
from rmsprl.errors import ConfigError
from rmsprl.runner import TIMING_COLUMNS, metric_columns
from rmsprl.teachers import GoalGANTeacher

SPACE = gym.spaces.Box(-4.0, 4.0, (2,), np.float64)
# Fewer GAN iterations where a test only needs the machinery, not a well-trained GAN.
FAST = dict(pretrain_iterations=30, train_iterations=30)


def make_teacher(**overrides) -> GoalGANTeacher:
    """A teacher with conf/teacher/goal_gan.yaml's values and the two-door case's numbers."""
    args = dict(
        initial=GaussianContextDistribution.from_covariance([0.0, 0.0], 0.25 * np.eye(2)),
        noise=0.1,
        n_rollout=100,
        p_success=0.3,
        goal_rollouts=2,
        intermediate_band=[0.25, 0.75],
        generator_layers=[256, 256],
        discriminator_layers=[128, 128],
        latent_size=None,
        learning_rate=1e-3,
        batch_size=64,
        pretrain_samples=1000,
        pretrain_uniform_share=0.1,
        pretrain_iterations=500,
        train_iterations=250,
        generator_target=0.0,
        buffer_min_distance=0.01,
        context_space=SPACE,
        mapping=TWO_DOOR_MAPPING,
        seed=0,
    )
    args.update(overrides)
    return GoalGANTeacher(**args)


def success_probability(contexts: np.ndarray) -> np.ndarray:
    """1 within radius 1 of the origin, falling linearly to 0 at radius 3."""
    return np.clip((3.0 - np.linalg.norm(contexts, axis=-1)) / 2.0, 0.0, 1.0)


def in_band(contexts: np.ndarray) -> float:
    """Share of ``contexts`` whose success probability lies in [0.25, 0.75]: 1.5 <= r <= 2.5.

    That annulus covers 19.6 % of the context space and 1 % of the initial distribution.
    """
    radius = np.linalg.norm(contexts, axis=1)
    return float(np.mean((radius >= 1.5) & (radius <= 2.5)))


def play(teacher: GoalGANTeacher, episodes: int, seed: int = 100) -> list[np.ndarray]:
    """Run ``episodes`` synthetic episodes: success drawn from ``success_probability``."""
    env_rng = np.random.default_rng(seed)
    contexts = []
    for _ in range(episodes):
        context = teacher.sample()
        success = bool(env_rng.random() < success_probability(context))
        teacher.on_episode_end(Episode(context, float(success), np.zeros(1), 1, success))
        contexts.append(context)
    return contexts


def test_pretraining_concentrates_the_goals_on_the_initial_distribution():
    """The pretraining set has about 3 % of its goals in the band (1 % of the initial
    distribution's, 19.6 % of the uniform tenth's). A GAN does not fit it on every seed: measured
    on seeds 0..4, 30 %, 1.8 %, 41 %, 0.15 % and 0.1 % of the generated goals fall in the band,
    so the median over seeds is what is asserted, against uniform sampling's 19.6 %."""
    shares = [in_band(make_teacher(seed=seed).generate(2000)) for seed in range(5)]
    assert np.median(shares) < 0.1, shares


def test_goals_concentrate_in_the_intermediate_difficulty_band():
    teacher = make_teacher()
    before = in_band(teacher.generate(2000))
    play(teacher, 300)  # three refits
    assert teacher.n_fits == 3
    after = in_band(teacher.generate(2000))
    # Measured on seeds 0..5: from 0.1-41 % in the band after pretraining to 56-97 % after the
    # refits; uniform sampling gives 19.6 %.
    assert after >= 0.5, after
    assert after >= before + 0.25, (before, after)
    # What the learner is handed includes δ_NOISE and replays of mastered goals (30 %).
    assert in_band(np.array(teacher._recent)) >= 0.25
    # The replay buffer holds mastered goals: all well inside the band's inner edge, r < 2.5.
    buffer = np.array(teacher._success_buffer)
    assert len(buffer) > 0 and np.all(success_probability(buffer) > 0.0)


def test_each_goal_is_tried_goal_rollouts_times_then_labelled():
    teacher = make_teacher(p_success=0.0, n_rollout=1000, **FAST)
    first, again, new = teacher.sample(), teacher.sample(), teacher.sample()
    assert np.array_equal(first, again) and not np.array_equal(first, new)
    for success in (True, False):  # success rate 0.5: intermediate
        teacher.on_episode_end(Episode(first, 0.0, np.zeros(1), 1, success))
    for _ in range(2):  # success rate 1: mastered, into the replay buffer
        teacher.on_episode_end(Episode(new, 0.0, np.zeros(1), 1, True))
    assert teacher._labels == [True, False]
    assert len(teacher._success_buffer) == 1 and np.array_equal(teacher._success_buffer[0], new)


def test_a_share_p_success_of_contexts_replays_mastered_goals():
    teacher = make_teacher(p_success=0.3, noise=0.0, **FAST)
    goal = np.array([3.0, -3.0])
    teacher._success_buffer = [goal]
    draws = []
    for _ in range(1000):
        if teacher._queue:  # hand out the GAN goals' repeats, as the learner would
            teacher.sample()
        draws.append(teacher.sample())
    replayed = np.mean([np.array_equal(c, goal) for c in draws])
    assert 0.2 < replayed < 0.4


def test_contexts_stay_inside_the_bounds():
    space = gym.spaces.Box(np.array([-1.0, 0.0]), np.array([1.0, 0.5]), dtype=np.float64)
    teacher = make_teacher(
        context_space=space,
        initial=GaussianContextDistribution.from_covariance([0.9, 0.45], np.eye(2)),
        noise=0.5,  # noise std half the range: many raw proposals fall outside
        n_rollout=50,
        **FAST,
    )
    contexts = np.array(play(teacher, 300))
    assert teacher.n_fits + teacher.n_skipped_fits == 6
    assert np.all(contexts >= space.low) and np.all(contexts <= space.high)


def test_same_seed_gives_the_same_contexts():
    def contexts(seed: int) -> np.ndarray:
        return np.array(play(make_teacher(seed=seed, n_rollout=40, **FAST), 100))

    first = contexts(3)
    np.testing.assert_array_equal(contexts(3), first)
    assert not np.array_equal(contexts(4), first)


def test_state_dict_round_trip_continues_identically():
    teacher = make_teacher(n_rollout=40, **FAST)
    play(teacher, 95)  # two refits, a third window half full, a goal pending
    state = json.loads(json.dumps(teacher.state_dict()))  # teacher.json is JSON
    fresh = make_teacher(n_rollout=40, seed=7, **FAST)
    fresh.load_state_dict(state)
    np.testing.assert_array_equal(play(fresh, 60, seed=5), play(teacher, 60, seed=5))
    for a, b in zip(
        fresh.generator.state_dict().values(), teacher.generator.state_dict().values(), strict=True
    ):
        assert torch.equal(a, b)
    assert fresh.metrics() == teacher.metrics()


def test_leaves_torch_global_generator_alone():
    state = torch.get_rng_state()
    play(make_teacher(n_rollout=20, **FAST), 40)
    assert torch.equal(torch.get_rng_state(), state)


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ({"p_success": 1.5}, "p_success"),
        ({"noise": -0.1}, "noise"),
        ({"n_rollout": 0}, "n_rollout"),
        ({"intermediate_band": [0.8, 0.2]}, "intermediate_band"),
        ({"generator_layers": [0]}, "generator_layers"),
    ],
)
def test_bad_values_name_their_field(override, field):
    with pytest.raises(ConfigError) as err:
        make_teacher(**override)
    assert err.value.field == field


def test_config_has_the_case_numbers_and_override_names(compose_config, tmp_path):
    cfg = compose_config("teacher=goal_gan", "budget=paper")
    assert cfg.env.product is False
    t = cfg.teacher
    assert (t.noise, t.n_rollout, t.p_success) == (0.1, 100, 0.3)  # supplement Table 3
    cfg = compose_config(
        "teacher=goal_gan",
        "teacher.noise=0.05",
        "teacher.n_rollout=50",
        "teacher.p_success=0.2",
        "teacher.pretrain_iterations=1",
    )
    teacher = build_runner(cfg, tmp_path).teacher
    assert isinstance(teacher, GoalGANTeacher)
    assert (teacher.noise, teacher.n_rollout, teacher.p_success) == (0.05, 50, 0.2)
    assert teacher.initial.mean.tolist() == [0.0, 0.0]  # the case's initial distribution


def test_app_run_refits_and_writes_its_diagnostics(compose_config, tmp_path):
    overrides = ["teacher.n_rollout=2", "teacher.pretrain_iterations=20"]
    runner = build_runner(
        compose_config("teacher=goal_gan", *TINY, *overrides, "teacher.train_iterations=20"),
        tmp_path,
    )
    rows = runner.run()
    with (tmp_path / "metrics.csv").open() as f:
        table = list(csv.DictReader(f))
    names = runner.teacher.extra_metric_names()
    assert list(table[0]) == metric_columns(2) + names
    assert all(r[n] != "" for r in table for n in names if n != "goal_gan_good_share")
    last = rows[-1]
    assert last["goal_gan_fits"] + last["goal_gan_skipped_fits"] >= 1
    assert "generator" in json.loads((tmp_path / "teacher.json").read_text())


def test_interrupted_app_run_resumes_to_the_same_rows(compose_config, tmp_path):
    overrides = [
        "teacher=goal_gan",
        *(o for o in TINY if not o.startswith("runner.")),
        "runner.n_step=203",
        "runner.iterations=5",
        "runner.eval_every=2",
        "runner.progress_bar=false",
        "teacher.n_rollout=1",
        "teacher.pretrain_iterations=10",
        "teacher.train_iterations=10",
    ]
    build_runner(compose_config(*overrides), tmp_path / "reference").run()
    runner = build_runner(compose_config(*overrides), tmp_path / "run")
    end_iteration = runner.end_iteration

    def interrupted(steps):
        end_iteration(steps)
        if runner.iteration == 4:
            raise KeyboardInterrupt

    runner.end_iteration = interrupted
    with pytest.raises(KeyboardInterrupt):
        runner.run()
    build_runner(compose_config(*overrides), tmp_path / "run").run()
    reference, resumed = (read_metrics(tmp_path / d) for d in ("reference", "run"))
    assert len(resumed) == 5 and resumed == reference
    assert int(reference[-1]["goal_gan_fits"]) + int(reference[-1]["goal_gan_skipped_fits"]) > 2


def read_metrics(run_dir) -> list[dict]:
    with (run_dir / "metrics.csv").open() as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in csv.DictReader(f)]
