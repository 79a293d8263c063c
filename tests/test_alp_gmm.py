"""ALP-GMM on synthetic tasks whose answer is known: where it samples, its learning progress.

Its bounds, seeding, state, bad values, config and app runs: test_teacher_contract.py.
"""

import numpy as np
import pytest
from conftest import two_door_teacher

from rmsprl.teachers import ALPGMMTeacher
from rmsprl.teachers.episodes import Episode


def make_teacher(**overrides) -> ALPGMMTeacher:
    """A teacher with conf/teacher/alp_gmm.yaml's values and the two-door case's numbers."""
    args = dict(
        p_rand=0.2,
        n_rollout=200,
        buffer_size=1000,
        components_min=2,
        components_max=10,
        criterion="aic",
        em_inits=1,
    )
    return two_door_teacher(ALPGMMTeacher, **{**args, **overrides})


def episode(context, episode_return: float) -> Episode:
    return Episode(np.asarray(context, dtype=np.float64), episode_return, np.zeros(1), 1, False)


def in_progress_region(contexts: np.ndarray) -> float:
    """Share of ``contexts`` in [1, 3]², where the return grows: 6.25 % of the space."""
    return float(np.mean(np.all((contexts >= 1.0) & (contexts <= 3.0), axis=1)))


def play(teacher: ALPGMMTeacher, episodes: int, start: int = 0) -> list[np.ndarray]:
    """Synthetic task: the return grows with time inside [1, 3]², is constant 0.5 outside."""
    contexts = []
    for t in range(start, start + episodes):
        context = teacher.sample()
        inside = in_progress_region(context[None]) == 1.0
        teacher.on_episode_end(episode(context, t / 1000 if inside else 0.5))
        contexts.append(context)
    return contexts


def test_samples_concentrate_where_the_learning_progress_is():
    teacher = make_teacher()
    bootstrap = np.array(play(teacher, 200))  # uniform until the first fit
    assert teacher.n_fits == 1
    assert in_progress_region(bootstrap) < 0.15
    play(teacher, 400, start=200)  # two more fits
    assert teacher.n_fits == 3
    samples = np.array([teacher.sample() for _ in range(2000)])
    # About 0.7 measured; p_RAND = 0.2 of uniform draws alone would give 0.0125.
    assert in_progress_region(samples) >= 0.5
    # The arm most likely to be picked is a Gaussian centred in the region.
    best = teacher.means[np.argmax(teacher.arm_probabilities()), :-1]
    assert np.all((best >= 0.5) & (best <= 3.5))


def test_alp_is_the_return_change_against_the_nearest_earlier_context():
    teacher = make_teacher(buffer_size=3, n_rollout=100)
    assert teacher.learning_progress(np.zeros(2), 1.0) == 0.0  # empty history
    for context, ret in [([0, 0], 1.0), ([2, 2], 5.0), ([-3, 1], 0.0), ([3, 3], 2.0)]:
        teacher.on_episode_end(episode(context, ret))
    alps = np.array(teacher._fit_points)[:, -1]
    np.testing.assert_allclose(alps, [0.0, 4.0, 1.0, 3.0])  # against -, (0,0), (0,0), (2,2)
    # (0, 0) has left the history of 3: the nearest to (-1, 0.5) is now (-3, 1), return 0.
    assert teacher.learning_progress(np.array([-1.0, 0.5]), 1.0) == pytest.approx(1.0)
    assert teacher.learning_progress(np.array([2.1, 2.0]), 1.0) == pytest.approx(4.0)
