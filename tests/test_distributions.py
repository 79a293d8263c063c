import numpy as np
import pytest
import torch
from scipy.stats import multivariate_normal, norm

from rmsprl.distributions import GaussianContextDistribution, log_box_probability
from rmsprl.errors import ConfigError


@pytest.fixture
def dist() -> GaussianContextDistribution:
    return GaussianContextDistribution.from_covariance(
        [0.5, -1.0, 2.0], [[1.0, 0.3, 0.1], [0.3, 0.5, -0.2], [0.1, -0.2, 2.0]]
    )


def test_log_prob_matches_scipy(dist):
    x = np.random.default_rng(0).normal(size=(50, 3))
    expected = multivariate_normal(dist.mean, dist.covariance).logpdf(x)
    np.testing.assert_allclose(dist.log_prob(x), expected, rtol=1e-10)


def test_kl_closed_form_matches_monte_carlo(dist):
    other = GaussianContextDistribution.from_covariance([0.0, 0.0, 1.0], np.diag([2.0, 1.0, 0.5]))
    x = dist.sample(np.random.default_rng(1), 400_000)
    monte_carlo = np.mean(dist.log_prob(x) - other.log_prob(x))
    assert dist.kl(other) == pytest.approx(monte_carlo, rel=0.01)
    assert dist.kl(dist) == pytest.approx(0.0, abs=1e-12)


def test_kl_one_dimensional_formula():
    p = GaussianContextDistribution.from_covariance([1.0], [[4.0]])
    q = GaussianContextDistribution.from_covariance([-1.0], [[1.0]])
    expected = np.log(1.0 / 2.0) + (4.0 + 4.0) / 2.0 - 0.5
    assert p.kl(q) == pytest.approx(expected, rel=1e-12)


def test_marginal_takes_the_sub_mean_and_sub_covariance(dist):
    m = dist.marginal([0, 2])
    np.testing.assert_allclose(m.mean, dist.mean[[0, 2]])
    np.testing.assert_allclose(m.covariance, dist.covariance[np.ix_([0, 2], [0, 2])], atol=1e-12)
    x = np.random.default_rng(2).normal(size=(20, 2))
    expected = multivariate_normal(dist.mean[[0, 2]], dist.covariance[np.ix_([0, 2], [0, 2])])
    np.testing.assert_allclose(m.log_prob(x), expected.logpdf(x), rtol=1e-10)


def test_samples_stay_inside_the_bounds():
    low, high = np.array([-1.0, 0.0]), np.array([1.0, 0.5])
    edge = GaussianContextDistribution.from_covariance([1.0, 0.5], np.eye(2))
    x = edge.sample(np.random.default_rng(3), 2000, low, high)
    assert x.shape == (2000, 2)
    assert np.all((x >= low) & (x <= high))
    # Rejection sampling keeps the shape of the distribution inside the box, not a pile-up at
    # the boundary: few samples sit exactly on it.
    assert np.mean(np.any((x == low) | (x == high), axis=1)) < 0.01
    far = GaussianContextDistribution.from_covariance([50.0, 50.0], 1e-4 * np.eye(2))
    clipped = far.sample(np.random.default_rng(4), 10, low, high, max_rounds=5)
    np.testing.assert_array_equal(clipped, np.tile(high, (10, 1)))


def test_sampling_is_seeded(dist):
    a = dist.sample(np.random.default_rng(7), 5, -np.ones(3), np.ones(3))
    b = dist.sample(np.random.default_rng(7), 5, -np.ones(3), np.ones(3))
    np.testing.assert_array_equal(a, b)


def test_state_dict_round_trip(dist):
    restored = GaussianContextDistribution.from_state_dict(dist.state_dict())
    assert restored == dist
    np.testing.assert_array_equal(restored.cholesky, dist.cholesky)


def test_box_probability_is_the_product_of_the_marginals_for_a_diagonal_covariance():
    mean, std = np.array([0.5, -3.9]), np.array([0.3, 0.05])
    low, high = np.array([0.0, -4.0]), np.array([1.0, 4.0])
    expected = np.prod(norm.cdf((high - mean) / std) - norm.cdf((low - mean) / std))
    got = log_box_probability(*(torch.as_tensor(v) for v in (mean, np.diag(std), low, high)))
    assert float(got) == pytest.approx(np.log(expected), rel=1e-12)
    rng = np.random.default_rng(0)
    draws = mean + rng.standard_normal((200_000, 2)) * std
    inside = np.all((draws >= low) & (draws <= high), axis=1).mean()
    assert inside == pytest.approx(expected, abs=0.005)


def test_box_probability_stays_finite_with_the_mean_far_outside():
    mean = torch.tensor([30.0], dtype=torch.float64, requires_grad=True)
    value = log_box_probability(
        mean, torch.tensor([[1.0]]), torch.tensor([0.0]), torch.tensor([1.0])
    )
    expected = np.log(norm.sf(29.0) - norm.sf(30.0))
    assert float(value) == pytest.approx(expected, rel=1e-9)
    value.backward()
    assert torch.isfinite(mean.grad).all() and float(mean.grad) < 0


@pytest.mark.parametrize(
    ("mean", "cov", "field"),
    [
        ([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]], "covariance"),
        ([0.0, 0.0], [[1.0, 0.0, 0.0]], "covariance"),
        ([0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]], "covariance"),
        ([], [], "mean"),
    ],
)
def test_invalid_parameters_are_refused(mean, cov, field):
    with pytest.raises(ConfigError, match=f"^{field}: "):
        GaussianContextDistribution.from_covariance(mean, cov)


def test_torch_kl_is_differentiable(dist):
    from rmsprl.distributions import kl_divergence

    mean, chol = (t.clone().requires_grad_(True) for t in dist.tensors())
    other = GaussianContextDistribution.from_covariance([0.0, 0.0, 0.0], np.eye(3))
    kl = kl_divergence(mean, chol, *other.tensors())
    kl.backward()
    np.testing.assert_allclose(mean.grad.numpy(), np.linalg.solve(np.eye(3), dist.mean))
    assert torch.all(torch.isfinite(chol.grad))
