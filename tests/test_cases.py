"""Each case config carries the supplement's numbers (Tables 1–3, B.1) for every method, and
``protocol=published`` (the default) the published code's where the two differ."""

import numpy as np
import pytest
import torch
from hydra.utils import instantiate

# The supplement's Tables 1–3 and B.1, written out independently of conf/. Cases 2 and 3 (the
# MuJoCo envs) share all but Table 1's numbers, the distributions and the iterations.
MUJOCO = dict(
    zeta={"rm_sprl": 1.0, "intermediate_sprl": 4.0, "spdl": 4.0},
    gamma=0.99,
    goal_gan=(0.1, 100, 0.3),
    alp_gmm=(0.3, 200, 1000),
    sac=dict(buffer_size=500_000, batch_size=256, learning_starts=10_000, train_freq=8),
    net=([256, 256], "torch.nn.ReLU"),
    learning_rate=1e-3,
)
SUPPLEMENT = {
    "two_door": dict(
        epsilon=0.05,
        k_offset=70,
        k_alpha=10,
        zeta={"rm_sprl": 0.96, "intermediate_sprl": 1.2, "spdl": 1.2},
        gamma=0.98,
        initial=([0, 0], [0.25, 0.25]),
        target=([2, 2], [1, 1]),
        goal_gan=(0.1, 100, 0.3),
        alp_gmm=(0.2, 200, 1000),
        sac=dict(buffer_size=150_000, batch_size=64, learning_starts=500, train_freq=5),
        net=([64, 64], "torch.nn.Tanh"),
        learning_rate=3e-4,
        iterations=350,
    ),
    "swimmer": dict(
        MUJOCO,
        initial=([0, 1], [0.1, 0.1]),
        target=([-0.6, 1.6], [1.6e-7, 1.6e-7]),
        epsilon=0.1,
        k_offset=10,
        k_alpha=5,
        iterations=200,
    ),
    "halfcheetah": dict(
        MUJOCO,
        initial=([1, 4, 7], [0.25, 0.25, 0.25]),
        target=([4, 7, 10], [1.6e-7, 1.6e-7, 1.6e-7]),
        epsilon=0.05,
        k_offset=80,
        k_alpha=0,
        iterations=250,
    ),
}


def diag(matrix) -> list[float]:
    return [matrix[i][i] for i in range(len(matrix))]


@pytest.mark.parametrize("case", sorted(SUPPLEMENT))
@pytest.mark.parametrize("teacher", ["rm_sprl", "intermediate_sprl", "spdl"])
def test_self_paced_numbers(compose_config, case, teacher):
    paper = SUPPLEMENT[case]
    cfg = compose_config(f"case={case}", f"teacher={teacher}", "budget=paper", "protocol=paper")
    t = cfg.teacher
    assert (t.epsilon, t.k_offset, t.k_alpha, t.zeta) == (
        paper["epsilon"],
        paper["k_offset"],
        paper["k_alpha"],
        paper["zeta"][teacher],
    )
    dim = len(paper["initial"][0])
    assert list(t.sigma_lb) == [0.004] * dim and t.kl_lb == 8000 and t.gamma == paper["gamma"]
    assert list(t.initial.mean) == paper["initial"][0]
    assert diag(t.initial.covariance) == paper["initial"][1]
    assert list(t.target.mean) == paper["target"][0]
    assert diag(t.target.covariance) == paper["target"][1]
    assert cfg.runner.n_step == 16384 and cfg.runner.iterations == paper["iterations"]
    assert cfg.env.product is (teacher != "spdl")


@pytest.mark.parametrize("case", sorted(SUPPLEMENT))
def test_learner_and_other_methods_numbers(compose_config, case):
    paper = SUPPLEMENT[case]
    cfg = compose_config(f"case={case}", "budget=paper", "protocol=paper")
    learner = cfg.learner
    assert {k: learner[k] for k in paper["sac"]} == paper["sac"]
    assert learner.gamma == paper["gamma"] and learner.learning_rate == paper["learning_rate"]
    assert learner.ent_coef == "auto"
    net_arch, activation = paper["net"]
    assert list(learner.policy_kwargs.net_arch) == net_arch
    assert instantiate(learner.policy_kwargs.activation_fn) is getattr(torch.nn, activation[9:])
    gg, ag = cfg.case.goal_gan, cfg.case.alp_gmm
    assert (gg.noise, gg.n_rollout, gg.p_success) == paper["goal_gan"]
    assert (ag.p_rand, ag.n_rollout, ag.buffer_size) == paper["alp_gmm"]


# The published code's values where it differs from the supplement, read by hand from
# cevahir-koprulu/rm-guided-sprl (66bb40e): deep_sprl/experiments/*_experiment.py and
# deep_sprl/environments/two_door/*.py. Variances are (std)², as the experiments write them.
PUBLISHED = {
    "two_door": dict(
        initial=([0, 0], [0.5**2, 0.5**2]),
        target=([2, 2], [1.0, 1.0]),
        goal_gan_n_rollout=100,
        env=dict(action_map="rounded", box={"x": [10, 15], "y": [15, 20]}),
    ),
    "swimmer": dict(
        initial=([0, 1], [0.1**2, 0.1**2]),
        target=([-0.6, 1.6], [4e-3**2, 4e-3**2]),
        goal_gan_n_rollout=200,
        env={},
    ),
    "halfcheetah": dict(
        initial=([0.5, 2, 4], [0.5**2] * 3),
        target=([4, 7, 10], [4e-3**2] * 3),
        goal_gan_n_rollout=200,
        env={},
    ),
}
# alpha_functions.py and the two teachers: |mean R| for SPDL and Intermediate SPRL (use of
# np.abs), max(0, mean R) for RM-guided, no γ factor, α <= 1e5, α = 0 while update < K_α.
PUBLISHED_ALPHA = {"rm_sprl": "clip", "rm_sprl_published": "clip"}


@pytest.mark.parametrize("case", sorted(PUBLISHED))
@pytest.mark.parametrize("teacher", ["rm_sprl", "rm_sprl_published", "intermediate_sprl", "spdl"])
def test_published_protocol_numbers(compose_config, case, teacher):
    published = PUBLISHED[case]
    cfg = compose_config(f"case={case}", f"teacher={teacher}", "budget=paper")
    assert cfg.protocol.name == "published"
    t = cfg.teacher
    assert list(t.initial.mean) == pytest.approx(published["initial"][0])
    assert diag(t.initial.covariance) == pytest.approx(published["initial"][1])
    assert list(t.target.mean) == pytest.approx(published["target"][0])
    assert diag(t.target.covariance) == pytest.approx(published["target"][1])
    assert t.alpha_performance == PUBLISHED_ALPHA.get(teacher, "abs")
    assert (t.alpha_discount, t.alpha_max, t.alpha_offset) == (False, 1e5, "at_k_alpha")
    assert (t.trust_region_kl, t.warmup_episodes) == ("old_new", "keep")
    for key, value in published["env"].items():
        assert cfg.env[key] == value
    # Table 1's numbers are the published experiments' too.
    paper = SUPPLEMENT[case]
    assert (t.epsilon, t.k_offset, t.k_alpha) == (
        paper["epsilon"],
        paper["k_offset"],
        paper["k_alpha"],
    )


@pytest.mark.parametrize("case", sorted(PUBLISHED))
def test_published_goal_gan_pretrains_uniformly_with_the_published_refit_rate(compose_config, case):
    cfg = compose_config(f"case={case}", "teacher=goal_gan", "budget=paper")
    assert cfg.teacher.n_rollout == PUBLISHED[case]["goal_gan_n_rollout"]
    assert cfg.teacher.pretrain_uniform_share == 1.0
    paper = compose_config(f"case={case}", "teacher=goal_gan", "protocol=paper")
    assert (paper.teacher.n_rollout, paper.teacher.pretrain_uniform_share) == (100, 0.1)


@pytest.mark.parametrize("case", sorted(PUBLISHED))
def test_each_published_item_can_be_mixed_into_the_paper_protocol(compose_config, case):
    """Every item is an option of its own: the paper protocol with one published value."""
    cfg = compose_config(
        f"case={case}", "protocol=paper", "teacher.warmup_episodes=keep", "teacher.alpha_max=1e5"
    )
    assert (cfg.teacher.warmup_episodes, cfg.teacher.alpha_max) == ("keep", 1e5)
    assert cfg.teacher.trust_region_kl == "new_old"
    if case == "two_door":
        mixed = compose_config("protocol=paper", "env.action_map=rounded")
        assert (mixed.env.action_map, mixed.env.box.x) == ("rounded", [15, 19])


@pytest.mark.parametrize("protocol", ["published", "paper"])
@pytest.mark.parametrize("case", sorted(PUBLISHED))
def test_each_protocol_builds_its_distributions_and_env(compose_config, case, protocol):
    """The objects a run is built from, not only the config's numbers."""
    from hydra.utils import instantiate

    cfg = compose_config(f"case={case}", f"protocol={protocol}")
    values = PUBLISHED[case] if protocol == "published" else SUPPLEMENT[case]
    for name in ("initial", "target"):
        built = instantiate(cfg.case[name])
        np.testing.assert_allclose(built.mean, values[name][0])
        np.testing.assert_allclose(np.diag(built.covariance), values[name][1])
    env = instantiate(cfg.env)().unwrapped
    if case == "two_door":
        published = protocol == "published"
        assert type(env.action_map).__name__ == ("RoundedActions" if published else "EqualBins")
        box = PUBLISHED[case]["env"]["box"] if published else {"x": [15, 19], "y": [20, 24]}
        assert (env.layout.box_x, env.layout.box_y) == (
            range(box["x"][0], box["x"][1] + 1),
            range(box["y"][0], box["y"][1] + 1),
        )
    env.close()
