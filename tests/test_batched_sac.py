"""The seed-batched SAC (learners/batched_sac/): actions, seed independence, exact resumption,
learning on Pendulum (slow), bad settings."""

from __future__ import annotations

import copy

import numpy as np
import pytest

batched_sac = pytest.importorskip("rmsprl.learners.batched_sac", exc_type=ImportError)
gym = pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402

from rmsprl.errors import ConfigError  # noqa: E402
from rmsprl.loop.collect import collect_step  # noqa: E402
from rmsprl.loop.lockstep import LockstepEnvs  # noqa: E402

SeedBatchedSAC = batched_sac.SeedBatchedSAC
OBS = spaces.Box(-5.0, 5.0, shape=(3,), dtype=np.float32)
ACT = spaces.Box(np.array([-2.0, 0.0], np.float32), np.array([2.0, 1.0], np.float32))
SMALL = {
    "buffer_size": 300,
    "batch_size": 16,
    "learning_starts": 40,
    "train_freq": 2,
    "gradient_steps": 2,
    "net_arch": [8, 8],
    "activation_fn": "torch.nn.Tanh",
    "gamma": 0.98,
    "learning_rate": 1e-3,
}


def make(seeds, **overrides):
    return SeedBatchedSAC(OBS, ACT, len(seeds), seeds, **{**SMALL, **overrides})


class SyntheticEnvs:
    """One deterministic stand-in env per seed: its observations come from its seed alone, the
    reward from the action; episodes end (terminated or truncated) on a fixed schedule."""

    def __init__(self, seeds):
        self.rngs = [np.random.default_rng(1000 + s) for s in seeds]
        self.t = 0
        self.obs = self._draw()

    def _draw(self):
        return np.stack([rng.normal(size=3).astype(np.float32) for rng in self.rngs])

    def step(self, actions):
        self.t += 1
        next_obs = self._draw()
        rewards = -np.square(actions[:, 0] - 0.5 * next_obs[:, 0]) - actions[:, 1]
        n = len(self.rngs)
        terminated = np.full(n, self.t % 23 == 0)
        truncated = np.full(n, self.t % 31 == 0)
        self.obs = next_obs  # an ended episode goes on from its final observation
        return next_obs, rewards, terminated, truncated


def drive(learner, envs, steps):
    for _ in range(steps):
        collect_step(learner, envs)
        if learner.train_due():
            learner.train()


def leaves(tree):
    import jax

    return jax.tree.leaves(tree)


def same(a, b):
    return all(np.array_equal(x, y) for x, y in zip(leaves(a), leaves(b), strict=True))


def _dense(tree, i):
    """Layer ``i`` of a flax parameter tree as torch's (weight, bias)."""
    import torch

    layer = tree["params"][f"_Linear_{i}"]["Dense_0"]
    return torch.tensor(layer["kernel"].T), torch.tensor(layer["bias"])


def _sb3_layers(model):
    """SB3 SAC's linear layers in the order of the learner's flax layers, per network."""
    import torch

    def linears(module):
        return [m for m in module.modules() if isinstance(m, torch.nn.Linear)]

    def critic(module):
        return linears(module.q_networks[0]) + linears(module.q_networks[1])

    return {
        "actor": linears(model.actor.latent_pi) + [model.actor.mu, model.actor.log_std],
        "critic": critic(model.critic),
        "critic_target": critic(model.critic_target),
    }


def copy_weights_into(model, params):
    """One seed's actor, critics and target critics (``learner.params(i)``) into SB3's SAC."""
    import torch

    with torch.no_grad():
        for name, layers in _sb3_layers(model).items():
            for i, linear in enumerate(layers):
                weight, bias = _dense(params[name], i)
                linear.weight.copy_(weight)
                linear.bias.copy_(bias)


def assert_same_weights(model, params, **tolerance):
    for name, layers in _sb3_layers(model).items():
        for i, linear in enumerate(layers):
            weight, bias = _dense(params[name], i)
            np.testing.assert_allclose(linear.weight.detach(), weight, **tolerance)
            np.testing.assert_allclose(linear.bias.detach(), bias, **tolerance)


def test_actions_in_bounds_and_uniform_before_learning_starts():
    from scipy import stats

    learner = make([0, 1], learning_starts=400)
    obs = np.zeros((2, 3), np.float32)
    drawn = []
    for _ in range(400):
        actions = learner.act(obs)
        assert actions.shape == (2, 2) and actions.dtype == np.float32
        drawn.append(actions)
        learner.store(obs, actions, np.zeros(2), obs, np.zeros(2), np.zeros(2))
    drawn = np.stack(drawn)  # [steps, seeds, dims]
    assert np.all(drawn >= ACT.low) and np.all(drawn <= ACT.high)
    for dim, (low, high) in enumerate(zip(ACT.low, ACT.high, strict=True)):
        for seed in range(2):
            sample = drawn[:, seed, dim]
            assert stats.kstest(sample, "uniform", args=(low, high - low)).pvalue > 1e-3
    assert not np.array_equal(drawn[:, 0], drawn[:, 1])  # each seed its own stream
    # Past learning_starts the policy acts: deterministic actions are seed 0's predict.
    policy = learner.act(obs, deterministic=True)
    view, _ = learner.seed_view(0).predict(obs[:1], deterministic=True)
    np.testing.assert_allclose(policy[0], view[0], rtol=1e-6)
    assert np.all(policy >= ACT.low) and np.all(policy <= ACT.high)
    single, _ = learner.seed_view(1).predict(obs[0], deterministic=False)
    assert single.shape == (2,)


def test_truncated_step_bootstraps():
    learner = make([0])
    obs, final = np.ones((1, 3)), np.full((1, 3), 2.0)
    learner.store(obs, np.array([[2.0, 1.0]]), [1.0], final, [False], [True])
    learner.store(obs, np.array([[-2.0, 0.0]]), [1.0], final, [True], [False])
    b = learner.buffers
    assert b["dones"][0, :2].tolist() == [0.0, 1.0]
    assert np.array_equal(b["next_observations"][0, 0], final[0])
    assert b["actions"][0, :2].tolist() == [[1.0, 1.0], [-1.0, -1.0]]  # scaled to [-1, 1]


@pytest.mark.parametrize("seed_axis", ["map", "vmap"])
def test_seed_behaves_the_same_in_any_group(seed_axis):
    """Seed 3 alone, in a group of 5 and in one of 10, bit-identical after training (each
    seed's random stream comes from its own seed only). With vmap in lanes of 4: alone in a
    padded chunk, in lane 3 of the first of two chunks, in lane 3 of the first of three."""
    settings = {"seed_axis": seed_axis, "lanes": 4}
    groups = {seeds: make(seeds, **settings) for seeds in ((3,), tuple(range(5)), tuple(range(10)))}
    for seeds, learner in groups.items():
        drive(learner, SyntheticEnvs(seeds), 120)
        assert learner.n_updates > 0
    alone = groups[(3,)].params(0)
    assert same(alone, groups[tuple(range(5))].params(3))
    assert same(alone, groups[tuple(range(10))].params(3))
    assert not same(alone, groups[tuple(range(10))].params(4))
    assert alone["log_ent_coef"] != 0.0  # α learned ('auto'), from log(1.0)
    obs = np.ones((10, 3), np.float32)
    evaluation = groups[tuple(range(10))].predict_all(obs[:, None], deterministic=False)
    assert np.array_equal(groups[(3,)].predict_all(obs[3:4, None], False)[0], evaluation[3])


def test_vmap_and_map_learn_alike():
    """The two seed axes run the same SAC: seed 3's warm-up actions bit-identical, its
    parameters after training equal to float rounding (their kernels differ)."""
    seeds = tuple(range(5))
    mapped, batched = make(seeds, seed_axis="map"), make(seeds, seed_axis="vmap", lanes=3)
    drive(mapped, SyntheticEnvs(seeds), 120)
    drive(batched, SyntheticEnvs(seeds), 120)
    warm_up = SMALL["learning_starts"]
    a, b = mapped.buffers["actions"][3, :warm_up], batched.buffers["actions"][3, :warm_up]
    assert np.array_equal(a, b)
    for a, b in zip(leaves(mapped.params(3)), leaves(batched.params(3)), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)


def test_state_round_trip_continues_identically(tmp_path):
    seeds = (0, 7)
    uninterrupted, envs_a = make(seeds, ent_coef=0.05), SyntheticEnvs(seeds)
    drive(uninterrupted, envs_a, 330)  # past a full buffer: the ring's position wraps
    assert uninterrupted.full
    path = tmp_path / "learner.npz"
    uninterrupted.save(path)
    restored = make(seeds, ent_coef=0.05)
    restored.load(path)
    envs_b = copy.deepcopy(envs_a)  # the envs' own state, as a checkpoint would restore it
    drive(uninterrupted, envs_a, 60)
    drive(restored, envs_b, 60)
    a, b = uninterrupted.state_dict(), restored.state_dict()
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    assert np.allclose(uninterrupted.params(0)["log_ent_coef"], np.log(0.05))  # α held constant
    obs = np.zeros((2, 3), np.float32)
    assert np.array_equal(uninterrupted.act(obs), restored.act(obs))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("n_seeds", 0),
        ("batch_size", 0),
        ("buffer_size", -1),
        ("train_freq", 0),
        ("gradient_steps", 1.5),
        ("learning_starts", -1),
        ("learning_rate", 0.0),
        ("gamma", 1.5),
        ("tau", 0.0),
        ("ent_coef", "auto_-1"),
        ("ent_coef", "fixed"),
        ("net_arch", [64, 0]),
        ("activation_fn", "torch.nn.Nope"),
        ("seeds", [1, 1]),
    ],
)
def test_bad_settings_name_the_field(field, value):
    kwargs = {**SMALL, field: value}
    n_seeds = kwargs.pop("n_seeds", 2)
    seeds = kwargs.pop("seeds", list(range(max(n_seeds, 0))))
    with pytest.raises(ConfigError) as info:
        SeedBatchedSAC(OBS, ACT, n_seeds, seeds, **kwargs)
    assert info.value.field == field
    assert "\n" not in str(info.value)


def test_seeds_must_match_n_seeds():
    with pytest.raises(ConfigError, match="seeds"):
        SeedBatchedSAC(OBS, ACT, 3, [0, 1], **SMALL)


def run_pendulum(seeds, steps, **settings):
    """``steps`` lockstep steps of Pendulum-v1 per seed; the mean return of each seed's last
    five training episodes."""
    envs = [gym.make("Pendulum-v1") for _ in seeds]
    env = envs[0]
    learner = SeedBatchedSAC(env.observation_space, env.action_space, len(seeds), seeds, **settings)
    obs = np.stack([e.reset(seed=s)[0] for e, s in zip(envs, seeds, strict=True)])
    lockstep = LockstepEnvs(envs, obs)
    returns, episode = [[] for _ in seeds], np.zeros(len(seeds))
    for _ in range(steps):
        step = collect_step(learner, lockstep)
        episode += step.rewards
        for i in np.flatnonzero(step.terminated | step.truncated):
            returns[i].append(episode[i])
            episode[i] = 0.0
        if learner.train_due():
            learner.train()
    return np.array([np.mean(r[-5:]) for r in returns]), np.array([np.mean(r[:5]) for r in returns])


@pytest.mark.slow
def test_learns_pendulum():
    """3 seeds, 6000 steps each: every seed's last episodes far better than random (≈ -1200)."""
    settings = {
        "learning_starts": 500,
        "batch_size": 128,
        "buffer_size": 10_000,
        "learning_rate": 1e-3,
        "net_arch": [64, 64],
    }
    late, early = run_pendulum((0, 1, 2), 6000, **settings)
    print(f"pendulum returns: first five episodes {early}, last five {late}")
    assert np.all(late > -600), late
    assert np.all(late > early + 400), (early, late)


def test_seed_views_drive_the_evaluator():
    """Each seed's view is what :class:`rmsprl.loop.evaluation.Evaluator` evaluates."""
    import rmsprl  # noqa: F401  (registers the env ids)
    from rmsprl.distributions import GaussianContextDistribution
    from rmsprl.loop.evaluation import Evaluator

    env = gym.make("rmsprl/TwoDoor-v0", product=True)
    learner = SeedBatchedSAC(env.observation_space, env.action_space, 2, [0, 1], **SMALL)
    target = GaussianContextDistribution.from_covariance([2.0, 2.0], 0.1 * np.eye(2))
    space = env.unwrapped.context_space
    make_env = lambda: gym.make("rmsprl/TwoDoor-v0", product=True)  # noqa: E731
    evaluator = Evaluator(make_env, target, space, 0.98, episodes=3, seed=5, deterministic=True)
    first = [evaluator.evaluate(learner.seed_view(i)) for i in range(2)]
    assert [evaluator.evaluate(learner.seed_view(i)) for i in range(2)] == first
    assert all(np.isfinite(r["eval_return"]) for r in first)


def test_updates_match_sb3_sac(monkeypatch):
    """Two gradient steps from the same weights, minibatches and Gaussian noise give SB3's SAC's
    actor, critics, targets and entropy coefficient (to float32 rounding)."""
    import jax
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.type_aliases import ReplayBufferSamples

    settings = {**SMALL, "learning_starts": 0}
    env = gym.make("Pendulum-v1")
    learner = SeedBatchedSAC(env.observation_space, env.action_space, 1, [4], **settings)
    model = SAC(
        "MlpPolicy",
        env,
        learning_rate=settings["learning_rate"],
        batch_size=settings["batch_size"],
        gamma=settings["gamma"],
        policy_kwargs={"net_arch": settings["net_arch"], "activation_fn": torch.nn.Tanh},
        device="cpu",
        seed=0,
    )
    rng = np.random.default_rng(0)
    for _ in range(50):
        obs, next_obs = rng.normal(size=(2, 1, 3)).astype(np.float32)
        learner.store(obs, rng.uniform(-2, 2, (1, 1)), rng.normal(size=1), next_obs,
                      rng.random(1) < 0.1, [False])  # fmt: skip

    start = learner.params(0)
    copy_weights_into(model, start)

    # The learner's random numbers, as train() draws them: minibatch indices, then per step
    # the policy's noise on the observations and on the next observations.
    key, sample_key = jax.random.split(learner._keys["train"][0])
    idx = np.array(jax.random.randint(sample_key, (2, 16), 0, learner.buffer_fill))
    noise = []
    for _ in range(2):
        key, pi_key, next_key = jax.random.split(key, 3)
        noise += [np.asarray(jax.random.normal(k, (16, 1))) for k in (pi_key, next_key)]
    b = {name: torch.tensor(array[0]) for name, array in learner.buffers.items()}
    batches = iter(
        ReplayBufferSamples(
            b["observations"][i],
            b["actions"][i],
            b["next_observations"][i],
            b["dones"][i][:, None],
            b["rewards"][i][:, None],
        )  # fmt: skip
        for i in idx
    )
    noises = iter(noise)
    monkeypatch.setattr(model.replay_buffer, "sample", lambda *args, **kwargs: next(batches))
    monkeypatch.setattr(
        torch.distributions.Normal,
        "rsample",
        lambda self, sample_shape=(): self.loc + self.scale * torch.tensor(next(noises)),
    )
    from stable_baselines3.common.logger import configure

    model.set_logger(configure(None, []))
    model.train(gradient_steps=2, batch_size=16)
    learner.train(2)

    assert next(noises, None) is None and next(batches, None) is None  # all drawn, in order
    after = learner.params(0)
    assert not same(after["actor"], start["actor"])
    assert_same_weights(model, after, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(model.log_ent_coef.item(), after["log_ent_coef"], rtol=1e-5)
    assert not np.allclose(after["log_ent_coef"], 0.0)


def assert_same_rows(run_a, run_b):
    """Two run directories' ``metrics.csv`` rows: the same columns, values to float32 rounding."""
    from conftest import metrics_rows

    rows_a, rows_b = metrics_rows(run_a), metrics_rows(run_b)
    assert [r.keys() for r in rows_a] == [r.keys() for r in rows_b]
    for a, b in zip(rows_a, rows_b, strict=True):
        for column in a:
            x, y = float(a[column] or "nan"), float(b[column] or "nan")
            np.testing.assert_allclose(x, y, rtol=1e-4, atol=1e-5, err_msg=column)


def run_sb3_on_the_groups_random_numbers(tmp_path, monkeypatch, overrides):
    """A two-door run of SB3's SAC (the single runner, its ``learn``, DummyVecEnv, replay
    buffer and callbacks) fed one seed-group seed's random numbers (initial weights, warm-up
    actions, policy noise, minibatch indices, evaluation noise), and the group of that seed,
    both with ``overrides``: (SB3's model, the group's learner, the number of actions SB3 drew)
    after both ran."""
    import jax
    import jax.numpy as jnp
    import torch
    from conftest import compose_overrides

    from rmsprl.app.build import build_group, build_runner
    from rmsprl.loop import evaluation

    group = build_group(
        [compose_overrides(*overrides, "learner=batched_sac")], [tmp_path / "group"]
    )
    runner = build_runner(compose_overrides(*overrides, "learner=sac"), tmp_path / "sb3")
    learner, model = group.learner, runner.learner
    copy_weights_into(model, learner.params(0))
    low, high = model.action_space.low, model.action_space.high
    act_dim = low.size

    # The group's draws, in its order (batched_sac/update.py: act_one, sample_indices,
    # gradient_step).
    keys = {name: key[0] for name, key in learner._keys.items()}
    drawn = {"mode": None, "uniform": None, "noise": [], "steps": 0}

    def acting(sample_action):
        def wrapped(self, *args, **kwargs):
            keys["act"], noise_key, uniform_key = jax.random.split(keys["act"], 3)
            uniform = jax.random.uniform(uniform_key, (act_dim,), jnp.float32, -1.0, 1.0)
            drawn["uniform"] = low + 0.5 * (np.asarray(uniform) + 1.0) * (high - low)
            drawn["noise"] = [np.asarray(jax.random.normal(noise_key, (1, act_dim)))]
            drawn["mode"], drawn["steps"] = "act", drawn["steps"] + 1
            try:
                return sample_action(self, *args, **kwargs)
            finally:
                drawn["mode"] = None

        return wrapped

    def sample(buffer, batch_size, env=None):
        keys["train"], sample_key = jax.random.split(keys["train"])
        upper = buffer.buffer_size if buffer.full else buffer.pos
        idx = np.asarray(jax.random.randint(sample_key, (1, batch_size), 0, upper))[0]
        keys["train"], pi_key, next_key = jax.random.split(keys["train"], 3)
        drawn["noise"] = [np.asarray(jax.random.normal(k, (batch_size, act_dim))) for k in
                          (pi_key, next_key)]  # fmt: skip
        drawn["mode"] = "train"
        return buffer._get_samples(idx, env=env)

    def evaluating(evaluate_together):
        def wrapped(evaluators, act):
            def noisy(obs, active):  # the group draws noise for every episode, running or not
                keys["eval"], noise_key = jax.random.split(keys["eval"])
                noise = np.asarray(jax.random.normal(noise_key, (active.shape[1], act_dim)))
                drawn["noise"], drawn["mode"] = [noise[active[0]]], "eval"
                try:
                    return act(obs, active)
                finally:
                    drawn["mode"] = None

            return evaluate_together(evaluators, noisy)

        return wrapped

    def rsample(self, sample_shape=()):
        assert drawn["mode"] in ("act", "train", "eval"), "a draw the group does not make"
        return self.loc + self.scale * torch.tensor(drawn["noise"].pop(0))

    # On the classes: the runner's checkpoints pickle the instances.
    monkeypatch.setattr(type(model), "_sample_action", acting(type(model)._sample_action))
    monkeypatch.setattr(type(model.action_space), "sample", lambda *a, **k: drawn["uniform"])
    monkeypatch.setattr(type(model.replay_buffer), "sample", sample)
    monkeypatch.setattr(torch.distributions.Normal, "rsample", rsample)
    monkeypatch.setattr(evaluation, "evaluate_together", evaluating(evaluation.evaluate_together))
    runner.run()
    monkeypatch.undo()
    group.run_all()
    return model, learner, drawn["steps"]


def test_a_run_is_sb3_sacs_given_the_same_random_numbers(tmp_path, monkeypatch):
    """The whole loop, not only the update: SB3's SAC fed one group seed's random numbers
    stores the group's transitions, writes the group's rows and ends with its weights (to
    float32 rounding). The two learners differ in their random streams and nothing else."""
    from conftest import resumable

    # 5 iterations of 203 steps: the boundaries fall inside SB3's 5-step rollouts, the end
    # (1015 steps) on one; SB3's learn ends on a whole rollout.
    # Time-outs as well as terminations; a replay buffer that wraps round.
    overrides = [*resumable(5), "seed=3", "env.max_episode_steps=60", "learner.buffer_size=400"]
    model, learner, drawn_steps = run_sb3_on_the_groups_random_numbers(
        tmp_path, monkeypatch, overrides
    )
    steps = 5 * 203
    assert drawn_steps == model.num_timesteps == steps
    assert learner.n_updates == model._n_updates == (steps - 100) // 5
    sb3 = model.replay_buffer
    assert sb3.full and learner.full and sb3.pos == learner.pos == steps % 400
    ours = {name: array[0] for name, array in learner.buffers.items()}
    dones = sb3.dones[:, 0] * (1 - sb3.timeouts[:, 0])  # what SB3 trains on
    assert dones.any() and sb3.timeouts.any()  # both kinds of episode end
    np.testing.assert_array_equal(ours["dones"], dones)
    for name in ("observations", "next_observations", "actions", "rewards"):
        np.testing.assert_allclose(ours[name], getattr(sb3, name)[:, 0].reshape(
            ours[name].shape), rtol=1e-4, atol=1e-5, err_msg=name)  # fmt: skip
    assert_same_rows(tmp_path / "sb3", tmp_path / "group")
    assert_same_weights(model, learner.params(0), rtol=1e-3, atol=1e-5)
    np.testing.assert_allclose(model.log_ent_coef.item(), learner.params(0)["log_ent_coef"],
                               rtol=1e-4)  # fmt: skip


@pytest.mark.slow
def test_paper_iterations_are_sb3_sacs_given_the_same_random_numbers(tmp_path, monkeypatch):
    """The same at the paper's settings for five 16384-step iterations (81 920 env steps, about
    16 000 gradient steps; 7 min here): SB3's entropy coefficient ('auto', from 1.0),
    learning_starts 500, the 150 000-step buffer and the env's own episode length. The rows
    are the same; the weights drift apart by float32 rounding only (measured: at most 4e-4,
    weights up to 1.4; log α to 1e-5)."""
    from conftest import resumable

    overrides = [*resumable(5), "runner.n_step=16384", "seed=3", "learner.ent_coef=auto",
                 "learner.learning_starts=500"]  # fmt: skip
    model, learner, drawn_steps = run_sb3_on_the_groups_random_numbers(
        tmp_path, monkeypatch, overrides
    )
    assert drawn_steps == model.num_timesteps == 5 * 16384
    assert learner.n_updates == model._n_updates == (5 * 16384 - 500) // 5
    assert_same_rows(tmp_path / "sb3", tmp_path / "group")
    assert_same_weights(model, learner.params(0), rtol=0.0, atol=2e-3)
    np.testing.assert_allclose(model.log_ent_coef.item(), learner.params(0)["log_ent_coef"],
                               rtol=1e-4)  # fmt: skip


def test_random_draws_are_lowered_unrolled_with_the_same_numbers():
    """learners.xla.unrolled_threefry (called by the learner's module): jax.random's programs on
    the CPU have no loop left, and draw what JAX's own lowering draws (a fresh process)."""
    import json
    import subprocess
    import sys

    import jax

    def draw(key):
        return jax.random.normal(jax.random.split(key)[1], (6,))

    assert "while" not in jax.jit(draw).lower(jax.random.PRNGKey(7)).compile().as_text()
    code = (
        "import json, jax; key = jax.random.PRNGKey(7); "
        "print(json.dumps(jax.random.normal(jax.random.split(key)[1], (6,)).tolist()))"
    )
    theirs = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert theirs.returncode == 0, theirs.stderr
    assert np.asarray(draw(jax.random.PRNGKey(7))).tolist() == json.loads(theirs.stdout)
