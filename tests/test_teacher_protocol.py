"""The self-paced teacher's options that tell the published code from the supplement's text.

Each expected value is derived by hand from the published code (cevahir-koprulu/rm-guided-sprl,
deep_sprl/teachers/spl/: alpha_functions.py, self_paced_teacher.py,
rm_guided_self_paced_teacher.py, self_paced_wrapper.py), never copied from it.
"""

import numpy as np
import pytest
from test_self_paced import TRANSITIONS, episodes_from, make_teacher, run_synthetic

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.teachers.episodes import EpisodeBatch

PUBLISHED_ALPHA = dict(alpha_discount=False, alpha_max=1e5, alpha_offset="at_k_alpha")


def batch_with_returns(teacher, returns) -> EpisodeBatch:
    contexts = np.stack([teacher.sample() for _ in range(len(returns))])
    transition_returns = np.zeros((len(returns), len(TRANSITIONS)))
    transition_returns[:, 0] = returns
    episodes = episodes_from(contexts, transition_returns)
    return EpisodeBatch.from_episodes(episodes, 2, len(TRANSITIONS))


NEGATIVE = [-2.0, -1.0, -0.5, 0.5]  # mean −0.75


@pytest.mark.parametrize(
    ("options", "expected_numerator"),
    [
        ({}, 0.0),  # the supplement: ζ · max(0, γ · mean R)
        ({"alpha_performance": "abs", **PUBLISHED_ALPHA}, 0.75),  # SPDL, Intermediate: |mean R|
        ({"alpha_performance": "clip", **PUBLISHED_ALPHA}, 0.0),  # RM-guided: max(0, mean R)
    ],
)
def test_alpha_on_a_batch_with_a_negative_mean_return(options, expected_numerator):
    teacher = make_teacher(zeta=0.5, k_alpha=1, **options)
    teacher.n_updates = 2
    batch = batch_with_returns(teacher, NEGATIVE)
    kl = teacher.distribution.kl(teacher.target)
    assert teacher.alpha(batch) == pytest.approx(0.5 * expected_numerator / kl)


def test_published_alpha_has_no_gamma_and_is_capped_at_1e5():
    teacher = make_teacher(zeta=0.5, alpha_performance="abs", **PUBLISHED_ALPHA)
    teacher.n_updates = 1
    batch = batch_with_returns(teacher, [1.0, 2.0, 3.0])
    kl = teacher.distribution.kl(teacher.target)
    assert teacher.alpha(batch) == pytest.approx(0.5 * 2.0 / kl)  # no γ = 0.98 factor
    teacher.distribution = teacher.target  # KL 0: ζ · 2 / 1e-8 would be 1e8
    assert teacher.alpha(batch) == 1e5
    supplement = make_teacher(zeta=0.5)
    supplement.n_updates = 1
    assert supplement.alpha(batch) == pytest.approx(0.5 * 0.98 * 2.0 / kl)


@pytest.mark.parametrize(("offset", "zero_updates"), [("after_k_alpha", 3), ("at_k_alpha", 2)])
def test_k_alpha_counts_the_updates_with_alpha_zero(offset, zero_updates):
    """The published alpha function returns 0 while its update count (1-based) is < K_α."""
    teacher = make_teacher(k_alpha=3, alpha_offset=offset)
    history = run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), updates=5, n=40)
    alphas = [report["alpha"] for _, _, report in history]
    assert alphas[:zero_updates] == [0.0] * zero_updates
    assert all(a > 0 for a in alphas[zero_updates:])


def test_kept_warmup_episodes_make_the_first_update_at_k_offset():
    """The published wrapper buffers every episode from the start; its step counter allows the
    first update at step K_OFFSET · n_STEP, the end of iteration K_OFFSET, which reads and
    empties the buffer. After that, each update sees its own iteration's episodes."""
    seen = []
    teacher = make_teacher(k_offset=3, warmup_episodes="keep")
    teacher.alpha = lambda batch: seen.append(len(batch)) or 0.0
    reports = [r for _, _, r in run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), 5, 10)]
    assert reports[:2] == [{}, {}]
    assert "update_ok" in reports[2]  # iteration 3 = K_OFFSET
    assert seen == [30, 10, 10]
    dropping = make_teacher(k_offset=3)
    dropping.alpha = lambda batch: seen.append(len(batch)) or 0.0
    reports = [r for _, _, r in run_synthetic(dropping, lambda c: (np.ones(len(c)), (3, 4)), 5, 10)]
    assert reports[:3] == [{}, {}, {}] and seen[3:] == [10, 10]


def test_kept_warmup_episodes_survive_a_state_round_trip():
    a = make_teacher(k_offset=3, warmup_episodes="keep")
    run_synthetic(a, lambda c: (np.arange(len(c), dtype=float), (3, 3)), updates=2, n=7)
    b = make_teacher(k_offset=3, warmup_episodes="keep", seed=99)
    b.load_state_dict(a.state_dict())
    assert len(b.held) == 14
    for x, y in zip(a.held, b.held, strict=True):
        np.testing.assert_array_equal(x.context, y.context)
        np.testing.assert_array_equal(x.transition_returns, y.transition_returns)
        assert (x.discounted_return, x.length, x.success) == (
            y.discounted_return,
            y.length,
            y.success,
        )
    ra = run_synthetic(a, lambda c: (np.ones(len(c)), (3, 3)), updates=2, n=7)
    rb = run_synthetic(b, lambda c: (np.ones(len(c)), (3, 3)), updates=2, n=7)
    assert [r for *_, r in ra] == [r for *_, r in rb]
    assert a.distribution == b.distribution


@pytest.mark.parametrize("direction", ["new_old", "old_new"])
def test_the_trust_region_bounds_the_kl_in_its_direction(direction):
    teacher = make_teacher(trust_region_kl=direction, epsilon=0.2)
    for old, new, report in run_synthetic(teacher, lambda c: (np.ones(len(c)), (3, 4)), 4):
        kl = new.kl(old) if direction == "new_old" else old.kl(new)
        assert report["update_ok"] == 1.0 and kl <= 0.2 + 1e-12
        assert kl > 0.1  # the target pulls it to the edge


def test_untruncated_weights_are_the_gaussian_ratios():
    teacher = make_teacher(importance_weights="gaussian", estimator="episode")
    batch = batch_with_returns(teacher, [1.0, 2.0, 3.0, 4.0])
    moved = GaussianContextDistribution(
        teacher.distribution.mean + 0.3, teacher.distribution.cholesky
    )
    objective = teacher.objective(batch, alpha=0.0)
    weights = np.exp(moved.log_prob(batch.contexts) - teacher.distribution.log_prob(batch.contexts))
    assert float(objective(*moved.tensors())) == pytest.approx(
        np.mean(weights * batch.transition_returns.sum(1))
    )
