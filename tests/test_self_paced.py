"""The self-paced teacher's maths and behaviour on synthetic tasks whose answer is known."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import two_door_teacher

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.envs.two_door import TWO_DOOR_MACHINE, TWO_DOOR_MAPPING
from rmsprl.reward_machines import ContextMapping
from rmsprl.teachers import SelfPacedTeacher, self_paced
from rmsprl.teachers.episodes import Episode, EpisodeBatch

TRANSITIONS = TWO_DOOR_MACHINE.rm_transitions


def make_teacher(**overrides) -> SelfPacedTeacher:
    args = dict(
        initial=GaussianContextDistribution.from_covariance([0.0, 0.0], 0.25 * np.eye(2)),
        target=GaussianContextDistribution.from_covariance([2.0, 2.0], np.eye(2)),
        estimator="rm",
        epsilon=0.05,
        zeta=1.0,
        k_alpha=0,
        k_offset=0,
        sigma_lb=[0.004, 0.004],
        kl_lb=8000.0,
        gamma=0.98,
        optimizer={
            "method": "trust-constr",
            "options": {"gtol": 1e-4, "xtol": 1e-6, "maxiter": 300},
        },
    )
    return two_door_teacher(SelfPacedTeacher, **{**args, **overrides})


def episodes_from(contexts: np.ndarray, transition_returns: np.ndarray) -> list[Episode]:
    return [
        Episode(c, float(r.sum()), r, length=10, success=False)
        for c, r in zip(contexts, transition_returns, strict=True)
    ]


def random_batch(teacher: SelfPacedTeacher, n: int = 64, seed: int = 0) -> EpisodeBatch:
    rng = np.random.default_rng(seed)
    contexts = teacher.distribution.sample(rng, n, teacher.low, teacher.high)
    transition_returns = rng.exponential(1.0, size=(n, len(TRANSITIONS)))
    transition_returns *= rng.random((n, len(TRANSITIONS))) < 0.5
    return EpisodeBatch.from_episodes(
        episodes_from(contexts, transition_returns), 2, len(TRANSITIONS)
    )


def optimiser_point(teacher: SelfPacedTeacher, x: np.ndarray) -> np.ndarray:
    """The packed parameters ``x`` in the optimiser's units (it starts at 0 from the current
    distribution), for a stand-in ``minimize`` that returns a chosen point."""
    start = teacher.distribution
    return (x - self_paced.pack(start)) / self_paced.optimisation_scale(start)


def gradient(fn, x: np.ndarray) -> np.ndarray:
    xt = torch.tensor(x, dtype=torch.float64, requires_grad=True)
    (grad,) = torch.autograd.grad(fn(*self_paced.unpack(xt, 2)), xt)
    return grad.numpy()


def finite_differences(fn, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    out = np.zeros_like(x)
    for i in range(x.size):
        step = np.zeros_like(x)
        step[i] = h
        plus = float(fn(*self_paced.unpack(torch.tensor(x + step), 2)))
        minus = float(fn(*self_paced.unpack(torch.tensor(x - step), 2)))
        out[i] = (plus - minus) / (2 * h)
    return out


def test_rm_estimate_gradient_is_nonzero_and_matches_finite_differences():
    teacher = make_teacher(estimator="rm")
    batch = random_batch(teacher)
    j_rm = self_paced.rm_return_estimate(batch, teacher.distribution, TWO_DOOR_MAPPING)
    # At the sampling distribution itself (where the published code's gradient was exactly 0)
    # and at a nearby point.
    x0 = self_paced.pack(teacher.distribution)
    for x in (x0, x0 + np.array([0.1, -0.05, 0.05, -0.1, 0.02])):
        grad = gradient(j_rm, x)
        assert np.linalg.norm(grad) > 1e-2
        np.testing.assert_allclose(grad, finite_differences(j_rm, x), rtol=1e-5, atol=1e-8)


def test_rm_estimate_with_every_coordinate_equals_the_episode_estimate():
    full = ContextMapping.full(TWO_DOOR_MACHINE, 2)
    teacher = make_teacher(mapping=full)
    batch = random_batch(teacher, seed=1)
    j = self_paced.episode_return_estimate(batch, teacher.distribution, full)
    j_rm = self_paced.rm_return_estimate(batch, teacher.distribution, full)
    x = self_paced.pack(teacher.distribution) + np.array([0.2, 0.1, -0.1, 0.05, 0.1])
    mean, chol = self_paced.unpack(torch.tensor(x), 2)
    assert float(j_rm(mean, chol)) == pytest.approx(float(j(mean, chol)), rel=1e-12)
    np.testing.assert_allclose(gradient(j_rm, x), gradient(j, x), rtol=1e-10)


def test_rm_estimate_differs_from_episode_estimate_with_the_expert_mapping():
    teacher = make_teacher()
    batch = random_batch(teacher, seed=2)
    j = self_paced.episode_return_estimate(batch, teacher.distribution, TWO_DOOR_MAPPING)
    j_rm = self_paced.rm_return_estimate(batch, teacher.distribution, TWO_DOOR_MAPPING)
    x = self_paced.pack(teacher.distribution) + 0.1
    # Both are unbiased at the old distribution: equal to the batch mean return there.
    mean0, chol0 = teacher.distribution.tensors()
    assert float(j_rm(mean0, chol0)) == pytest.approx(batch.returns.mean())
    assert float(j(mean0, chol0)) == pytest.approx(batch.returns.mean())
    assert not np.allclose(gradient(j_rm, x), gradient(j, x))


def run_synthetic(teacher: SelfPacedTeacher, return_of, updates: int, n: int = 200):
    """Feed the teacher ``updates`` iterations whose returns are ``return_of(contexts)``.

    Every return is attributed to the RM transition (3, 4), whose F is ∅ for the two-door map,
    or to (3, 3), whose F is both coordinates, depending on ``return_of``'s second output.
    """
    history = []
    for _ in range(updates):
        old = teacher.distribution
        contexts = np.stack([teacher.sample() for _ in range(n)])
        returns, transition = return_of(contexts)
        transition_returns = np.zeros((n, len(TRANSITIONS)))
        transition_returns[:, TWO_DOOR_MACHINE.transition_index[transition]] = returns
        report = teacher.update(episodes_from(contexts, transition_returns))
        history.append((old, teacher.distribution, report))
    return history


@pytest.mark.parametrize("estimator", ["episode", "rm"])
def test_reaches_the_target_and_respects_the_trust_region(estimator):
    teacher = make_teacher(estimator=estimator, zeta=1.0)
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=40)
    for old, new, report in history:
        assert report["update_ok"] == 1.0
        assert new.kl(old) <= teacher.epsilon + 1e-12
    kl_to_target = [new.kl(teacher.target) for _, new, _ in history]
    # Stated bound: within 40 updates of ε = 0.05 the distribution is at the target.
    assert kl_to_target[-1] < 0.05
    assert kl_to_target[0] > 4.0
    np.testing.assert_allclose(teacher.distribution.mean, [2.0, 2.0], atol=0.1)


def test_without_penalty_follows_the_return():
    teacher = make_teacher(estimator="rm", k_alpha=10_000)  # α = 0 throughout
    peak = np.array([1.0, -1.0])

    def bump(contexts):
        return np.exp(-np.sum((contexts - peak) ** 2, axis=1)), (3, 3)

    history = run_synthetic(teacher, bump, updates=15)
    assert all(report["alpha"] == 0.0 for _, _, report in history)
    assert np.linalg.norm(teacher.distribution.mean - peak) < 0.5 * np.linalg.norm(peak)


def test_offset_and_k_alpha_schedule():
    teacher = make_teacher(k_offset=3, k_alpha=2)
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=7, n=50)
    reports = [r for _, _, r in history]
    assert reports[:3] == [{}, {}, {}]  # no update in the first K_OFFSET iterations
    assert [r["alpha"] for r in reports[3:5]] == [0.0, 0.0]  # α = 0 for the first K_α updates
    assert all(r["alpha"] > 0 for r in reports[5:])
    assert history[2][1] == teacher.initial if hasattr(teacher, "initial") else True
    assert history[0][0] == history[2][1]


def test_alpha_is_zeta_times_discounted_performance_over_kl():
    teacher = make_teacher(zeta=0.5)
    teacher.n_updates = 1
    batch = random_batch(teacher, seed=3)
    expected = 0.5 * 0.98 * batch.returns.mean() / teacher.distribution.kl(teacher.target)
    assert teacher.alpha(batch) == pytest.approx(expected)


def test_failed_optimisation_keeps_the_old_distribution(monkeypatch, caplog):
    teacher = make_teacher()

    def broken(*args, **kwargs):
        raise ValueError("singular matrix")

    monkeypatch.setattr(self_paced, "minimize", broken)
    before = teacher.distribution
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=2, n=20)
    assert teacher.distribution == before
    assert [r["update_ok"] for _, _, r in history] == [0.0, 0.0]
    assert history[-1][2]["failed_updates"] == 2.0
    assert "singular matrix" in caplog.text


def test_an_update_that_worsens_the_objective_is_refused(monkeypatch):
    teacher = make_teacher(k_alpha=10_000)

    class Result:
        x = optimiser_point(
            teacher, self_paced.pack(teacher.distribution) + np.array([-0.1, -0.1, 0, 0, 0])
        )
        message = "forced"

    monkeypatch.setattr(self_paced, "minimize", lambda *a, **k: Result())
    before = teacher.distribution
    # All return sits at high c: moving the mean down lowers Ĵ.
    run_synthetic(
        teacher, lambda c: (np.maximum(c.sum(axis=1), 0.0) + 1.0, (3, 3)), updates=1, n=100
    )
    assert teacher.distribution == before
    assert teacher.failed_updates == 1


def test_empty_iteration_is_skipped_and_counted():
    teacher = make_teacher()
    report = teacher.update([])
    assert report["update_ok"] == 0.0 and report["skipped_updates"] == 1.0
    assert teacher.n_updates == 0


def test_std_floor_holds_while_far_from_a_narrow_target():
    narrow = GaussianContextDistribution.from_covariance([2.0, 2.0], 1.6e-7 * np.eye(2))
    teacher = make_teacher(target=narrow, sigma_lb=[0.3, 0.3], kl_lb=10.0, epsilon=0.5)
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=8)
    for old, new, _ in history:
        if old.kl(narrow) > 10.0:
            assert np.all(new.std >= 0.3 - 1e-9)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_returns_skip_the_update(bad):
    teacher = make_teacher()
    before = teacher.distribution
    returns = np.zeros((30, len(TRANSITIONS)))
    returns[3, TWO_DOOR_MACHINE.transition_index[(0, 1)]] = bad
    contexts = np.stack([teacher.sample() for _ in range(30)])
    report = teacher.update(episodes_from(contexts, returns))
    assert teacher.distribution == before
    assert report["update_ok"] == 0.0 and report["skipped_updates"] == 1.0


def test_near_singular_covariance_is_refused(monkeypatch, caplog):
    teacher = make_teacher()

    class Result:
        # Σ = L Lᵀ with L = [[0.5, 0], [0.5, 1e-6]]: the two coordinates almost equal.
        x = optimiser_point(teacher, np.array([0.0, 0.0, np.log(0.5), np.log(1e-6), 0.5]))
        message = "forced"

    monkeypatch.setattr(self_paced, "minimize", lambda *a, **k: Result())
    monkeypatch.setattr(teacher, "epsilon", 1e6)  # let the forced point pass the trust region
    monkeypatch.setattr(teacher, "k_alpha", 10**6)  # α = 0: a constant objective, no worse
    before = teacher.distribution
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=1, n=50)
    assert teacher.distribution == before
    assert history[0][2]["update_ok"] == 0.0 and teacher.failed_updates == 1
    assert "near-singular covariance" in caplog.text


def test_published_rm_estimate_has_its_value_but_no_gradient():
    teacher = make_teacher(estimator="rm_published")
    batch = random_batch(teacher, seed=4)
    published = self_paced.rm_published_return_estimate(
        batch, teacher.distribution, TWO_DOOR_MAPPING
    )
    corrected = self_paced.rm_return_estimate(batch, teacher.distribution, TWO_DOOR_MAPPING)
    x = self_paced.pack(teacher.distribution) + 0.05
    mean, chol = self_paced.unpack(torch.tensor(x), 2)
    assert float(published(mean, chol)) == pytest.approx(float(corrected(mean, chol)))
    xt = torch.tensor(x, requires_grad=True)
    value = published(*self_paced.unpack(xt, 2))
    assert not value.requires_grad  # the return term is a constant for the optimiser
    assert np.linalg.norm(gradient(corrected, x)) > 1e-2


def test_published_variant_does_not_move_while_alpha_is_zero():
    """As measured on the published code: the mean stays put for the first K_α updates."""
    teacher = make_teacher(estimator="rm_published", k_alpha=3)
    peak = np.array([1.0, -1.0])

    def bump(contexts):
        return np.exp(-np.sum((contexts - peak) ** 2, axis=1)), (3, 3)

    history = run_synthetic(teacher, bump, updates=5)
    for _, new, report in history[:3]:
        assert report["alpha"] == 0.0
        np.testing.assert_allclose(new.mean, [0.0, 0.0], atol=1e-9)
    assert np.linalg.norm(history[-1][1].mean) > 0.05  # α > 0: it heads for the target
    assert history[-1][1].kl(teacher.target) < history[2][1].kl(teacher.target)


HALF_CHEETAH_SPACE = gym.spaces.Box(
    np.array([0.5, 2.0, 3.5]), np.array([4.0, 7.0, 10.0]), dtype=np.float64
)


def half_cheetah_teacher(mean, std, **overrides) -> SelfPacedTeacher:
    """A teacher on Case 3's context box and mapping, aiming at its narrow target."""
    from rmsprl.envs.half_cheetah import HALF_CHEETAH_MAPPING

    args = dict(
        initial=GaussianContextDistribution.from_covariance(mean, np.diag(np.square(std))),
        target=GaussianContextDistribution.from_covariance([4.0, 7.0, 10.0], 1.6e-5 * np.eye(3)),
        context_space=HALF_CHEETAH_SPACE,
        mapping=HALF_CHEETAH_MAPPING,
        sigma_lb=[0.004] * 3,
        gamma=0.99,
    )
    args.update(overrides)
    return make_teacher(**args)


def half_cheetah_episodes(teacher, returns_of, n: int = 200, seed: int = 0):
    """``n`` episodes drawn by ``teacher``, every reward on the transition (0, 1), F = {0}."""
    rng = np.random.default_rng(seed)
    contexts = np.stack([teacher.sample() for _ in range(n)])
    machine = teacher.mapping.machine
    transition_returns = np.zeros((n, len(machine.rm_transitions)))
    transition_returns[:, machine.transition_index[(0, 1)]] = returns_of(contexts, rng)
    return episodes_from(contexts, transition_returns)


@pytest.mark.parametrize("estimator", ["episode", "rm"])
def test_the_std_floor_does_not_freeze_the_curriculum(estimator):
    """Fault 1: std at σ_LB, far from the narrow target (KL > D_KL-LB), α > 0. Each update
    used to end marginally outside the std constraint and, stepped back to the start, report
    success without moving (4 of 6 updates on the half-cheetah target). Now every update
    moves almost to the trust region's edge and the floor holds on the Cholesky diagonal."""
    teacher = half_cheetah_teacher([2.0, 5.0, 8.0], [0.004] * 3, estimator=estimator)
    for k in range(6):
        old = teacher.distribution
        assert old.kl(teacher.target) > teacher.kl_lb
        episodes = half_cheetah_episodes(teacher, lambda c, rng: 10.0 + rng.random(len(c)), seed=k)
        report = teacher.update(episodes)
        new = teacher.distribution
        assert 0.5 * teacher.epsilon < new.kl(old) <= teacher.epsilon + 1e-12, k
        assert np.all(np.diag(new.cholesky) >= 0.004) and np.all(new.std >= 0.004)
        assert report["alpha"] > 0 and report["update_ok"] == 1.0
        assert report["update_kl"] == pytest.approx(new.kl(old))


def test_an_update_that_does_not_move_when_it_could_is_reported(monkeypatch, caplog):
    """An optimiser that returns its start although the objective has a clear slope: the
    update is counted as failed (update_ok 0), not as a success with no step."""
    teacher = make_teacher()

    class Result:
        x = np.zeros(5)  # the start, in the optimiser's units
        message = "forced"

    monkeypatch.setattr(self_paced, "minimize", lambda *a, **k: Result())
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=1)
    ((_, new, report),) = history
    assert report["alpha"] > 0  # the target pulls: a step towards it improves the objective
    assert report["update_ok"] == 0.0 and report["update_kl"] == 0.0
    assert teacher.failed_updates == 1 and "stalled" in caplog.text


def test_the_mean_stays_inside_the_context_box_with_negative_returns():
    """Fault 2: before the first flag every return is a control cost, α = 0, and Ĵ rewards
    moving density away from the samples. The mean of c[0] sat on the box's lower edge, 0.5,
    and used to leave the box (−0.26 measured), after which every sample was the same
    clipped point. Now the mean stays inside, however the returns push."""
    teacher = half_cheetah_teacher([0.5, 2.5, 4.0], [0.05, 0.3, 0.3], k_alpha=10_000)
    for k in range(8):
        episodes = half_cheetah_episodes(
            teacher, lambda c, rng: -1.0 - 0.1 * rng.random(len(c)) - (c[:, 0] - 0.5), seed=k
        )
        teacher.update(episodes)
        assert np.all(teacher.distribution.mean >= teacher.low), k
        assert np.all(teacher.distribution.mean <= teacher.high), k


def test_truncated_weights_estimate_the_return_of_the_contexts_as_they_are_drawn():
    """Contexts are drawn from the Gaussian truncated to the box. Near an edge the truncated
    weights estimate the expected return under the new distribution's contexts; the
    untruncated ones (as published) are off by the ratio of the two boxes' probabilities."""
    teacher = half_cheetah_teacher([0.6, 4.0, 6.0], [0.1, 0.5, 0.5])
    rng = np.random.default_rng(1)
    old = teacher.distribution
    contexts = old.sample(rng, 200_000, teacher.low, teacher.high)
    returns = 1.0 + contexts[:, 0]
    batch = EpisodeBatch.from_episodes(episodes_from(contexts, np.zeros((len(contexts), 8))), 3, 8)
    batch = dataclasses.replace(batch, returns=returns)
    new = GaussianContextDistribution(old.mean - [0.08, 0, 0], old.cholesky)
    drawn = new.sample(rng, 200_000, teacher.low, teacher.high)
    expected = float(np.mean(1.0 + drawn[:, 0]))
    box = (teacher.low, teacher.high)
    truncated = self_paced.episode_return_estimate(batch, old, TWO_DOOR_MAPPING, box)
    untruncated = self_paced.episode_return_estimate(batch, old, TWO_DOOR_MAPPING)
    at_new = new.tensors()
    assert float(truncated(*at_new)) == pytest.approx(expected, rel=0.01)
    assert abs(float(untruncated(*at_new)) - expected) > 0.1
