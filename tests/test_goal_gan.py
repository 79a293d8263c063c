"""GoalGAN on synthetic tasks whose answer is known: its pretraining, goals, labels and replays.

Its bounds, seeding, state, bad values, config and app runs: test_teacher_contract.py.
"""

import numpy as np
import torch
from conftest import two_door_teacher

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.teachers import GoalGANTeacher
from rmsprl.teachers.episodes import Episode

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
    )
    return two_door_teacher(GoalGANTeacher, **{**args, **overrides})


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


def test_leaves_torch_global_generator_alone():
    state = torch.get_rng_state()
    play(make_teacher(n_rollout=20, **FAST), 40)
    assert torch.equal(torch.get_rng_state(), state)
