"""GoalGAN (Florensa et al., ICML 2018): a GAN that proposes goals of intermediate difficulty.

A discriminator ``D`` learns which contexts are *goals of intermediate difficulty* (GOID: the
policy's success rate over ``goal_rollouts`` rollouts lies in ``intermediate_band``, [0.25,
0.75] in the supplement, B.1) and a generator ``G`` learns to propose them. Both are trained
as the least-squares GAN of Florensa et al. (their eq. 5, after Mao et al. 2017), with the goal
label ``y_g`` deciding the discriminator's target for a real goal:

    min_D  E_g[ y_g (D(g) − b)² + (1 − y_g)(D(g) − a)² ] + E_z[ (D(G(z)) − a)² ]
    min_G  E_z[ (D(G(z)) − c)² ]          with a = −1, b = 1, c = ``generator_target``

Every proposed context gets Gaussian noise of std ``noise · (high − low)`` (δ_NOISE); a share
``p_success`` of the contexts replays, with the same noise, a goal from a buffer of earlier
goals the policy already mastered (success rate above the band), against forgetting. The GAN
is pretrained on ``initial`` (the case's initial distribution, SPEC B.1: "GoalGAN takes an
initial context distribution") mixed with a share of uniform samples over the context space,
and refit every ``n_rollout`` training episodes on the goals labelled since the last refit.
There is no target distribution: GoalGAN aims at the whole context space.
"""

from __future__ import annotations

import base64
import logging
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.errors import require
from rmsprl.teachers.base import Teacher
from rmsprl.teachers.episodes import Episode

log = logging.getLogger(__name__)

# The least-squares GAN's targets for fake and real samples (Florensa et al. 2018, eq. 5).
_FAKE, _REAL = -1.0, 1.0


class GoalGANTeacher(Teacher):
    """Proposes contexts of intermediate difficulty with a goal GAN (Florensa et al. 2018)."""

    extra_metrics = (
        "goal_gan_fits",
        "goal_gan_skipped_fits",
        "goal_gan_good_share",
        "goal_gan_success_buffer",
    )

    def __init__(
        self,
        initial: GaussianContextDistribution,
        noise: float,
        n_rollout: int,
        p_success: float,
        goal_rollouts: int,
        intermediate_band: Sequence[float],
        generator_layers: Sequence[int],
        discriminator_layers: Sequence[int],
        latent_size: int | None,
        learning_rate: float,
        batch_size: int,
        pretrain_samples: int,
        pretrain_uniform_share: float,
        pretrain_iterations: int,
        train_iterations: int,
        generator_target: float,
        buffer_min_distance: float,
        **runtime: Any,
    ) -> None:
        super().__init__(**runtime)
        self._check_in_bounds("initial", initial)
        band = [float(b) for b in intermediate_band]
        require(
            len(band) == 2 and 0.0 <= band[0] <= band[1] <= 1.0,
            "intermediate_band",
            f"must be [low, high] with 0 <= low <= high <= 1, got {band}",
        )
        require(noise >= 0.0, "noise", f"must be >= 0, got {noise}")
        require(0.0 <= p_success <= 1.0, "p_success", f"must be in [0, 1], got {p_success}")
        require(
            0.0 <= pretrain_uniform_share <= 1.0,
            "pretrain_uniform_share",
            f"must be in [0, 1], got {pretrain_uniform_share}",
        )
        require(learning_rate > 0.0, "learning_rate", f"must be > 0, got {learning_rate}")
        require(
            buffer_min_distance >= 0.0,
            "buffer_min_distance",
            f"must be >= 0, got {buffer_min_distance}",
        )
        for name, value, least in (
            ("n_rollout", n_rollout, 1),
            ("goal_rollouts", goal_rollouts, 1),
            ("batch_size", batch_size, 1),
            ("pretrain_samples", pretrain_samples, 1),
            ("pretrain_iterations", pretrain_iterations, 0),
            ("train_iterations", train_iterations, 1),
        ):
            require(
                _is_int(value) and value >= least,
                name,
                f"must be an integer >= {least}, got {value!r}",
            )
        layers = {
            "generator_layers": generator_layers,
            "discriminator_layers": discriminator_layers,
        }
        for name, sizes in layers.items():
            require(
                all(_is_int(s) and s >= 1 for s in sizes),
                name,
                f"must be a list of layer widths >= 1, got {list(sizes)}",
            )
        latent_size = self.context_dim if latent_size is None else latent_size
        require(
            _is_int(latent_size) and latent_size >= 1,
            "latent_size",
            f"must be an integer >= 1 or null, got {latent_size!r}",
        )
        self.initial = initial
        self.noise = float(noise)
        self.n_rollout = int(n_rollout)
        self.p_success = float(p_success)
        self.goal_rollouts = int(goal_rollouts)
        self.intermediate_band = (band[0], band[1])
        self.latent_size = int(latent_size)
        self.batch_size = int(batch_size)
        self.train_iterations = int(train_iterations)
        self.generator_target = float(generator_target)
        # Contexts are normalised to [-1, 1]^D for the GAN, whose generator ends in a tanh.
        self._center = 0.5 * (self.high + self.low)
        self._half_range = 0.5 * (self.high - self.low)
        self._noise_std = self.noise * (self.high - self.low)
        self._buffer_min_distance = float(buffer_min_distance) * float(
            np.linalg.norm(self.high - self.low)
        )

        self._torch_rng = torch.Generator().manual_seed(int(runtime["seed"]))
        self.generator = _mlp(
            [self.latent_size, *map(int, generator_layers), self.context_dim],
            nn.ReLU,
            nn.Tanh,
            self._torch_rng,
        )
        self.discriminator = _mlp(
            [self.context_dim, *map(int, discriminator_layers), 1],
            lambda: nn.LeakyReLU(0.1),
            None,
            self._torch_rng,
        )
        self.generator_optimizer = torch.optim.RMSprop(
            self.generator.parameters(), lr=learning_rate
        )
        self.discriminator_optimizer = torch.optim.RMSprop(
            self.discriminator.parameters(), lr=learning_rate
        )

        self._queue: deque[np.ndarray] = deque()  # GAN goals still to hand out again
        self._pending: dict[bytes, list[bool]] = {}  # GAN goal → successes so far
        self._goals: list[np.ndarray] = []  # labelled since the last refit
        self._labels: list[bool] = []
        self._success_buffer: list[np.ndarray] = []
        self._recent: deque[np.ndarray] = deque(maxlen=self.n_rollout)
        self.n_episodes = 0
        self.n_fits = 0
        self.n_skipped_fits = 0
        self._good_share = float("nan")

        pretrain = self._pretrain_goals(int(pretrain_samples), float(pretrain_uniform_share))
        if pretrain_iterations > 0:
            self.train(pretrain, np.ones(len(pretrain), dtype=bool), int(pretrain_iterations))

    # -- sampling ---------------------------------------------------------------------------

    def sample(self) -> np.ndarray:
        if self._queue:
            context = self._queue.popleft()
        elif self._success_buffer and self.rng.random() < self.p_success:
            goal = self._success_buffer[int(self.rng.integers(len(self._success_buffer)))]
            context = self._add_noise(goal)
        else:
            context = self._add_noise(self.generate(1)[0])
            key = context.tobytes()
            self._pending.setdefault(key, [])
            self._queue.extend(context.copy() for _ in range(self.goal_rollouts - 1))
        self._recent.append(context)
        return context.copy()

    def generate(self, n: int) -> np.ndarray:
        """``n`` goals from the generator, in context units, before δ_NOISE is added."""
        with torch.no_grad():
            out = self.generator(self._latent(n)).double().numpy()
        return self._center + self._half_range * out

    def _add_noise(self, context: np.ndarray) -> np.ndarray:
        """``context`` plus δ_NOISE, kept in bounds (rejection first, clipping as a last resort)."""
        context = np.clip(context, self.low, self.high)
        if self.noise == 0.0:
            return context
        noisy = GaussianContextDistribution(context, np.diag(self._noise_std))
        return noisy.sample(self.rng, 1, self.low, self.high)[0]

    def _pretrain_goals(self, n: int, uniform_share: float) -> np.ndarray:
        n_uniform = int(round(uniform_share * n))
        from_initial = self.initial.sample(self.rng, n - n_uniform, self.low, self.high)
        uniform = self.rng.uniform(self.low, self.high, size=(n_uniform, self.context_dim))
        return np.concatenate([from_initial, uniform])

    # -- learning ---------------------------------------------------------------------------

    def on_episode_end(self, episode: Episode) -> None:
        self.n_episodes += 1
        key = np.asarray(episode.context, dtype=np.float64).tobytes()
        successes = self._pending.get(key)
        if successes is not None:
            successes.append(bool(episode.success))
            if len(successes) >= self.goal_rollouts:
                del self._pending[key]
                self._label(
                    np.asarray(episode.context, dtype=np.float64), float(np.mean(successes))
                )
        if self.n_episodes % self.n_rollout == 0:
            self._refit()

    def _label(self, goal: np.ndarray, success_rate: float) -> None:
        low, high = self.intermediate_band
        self._goals.append(goal)
        self._labels.append(low <= success_rate <= high)
        if success_rate > high and self._far_from_buffer(goal):
            self._success_buffer.append(goal)

    def _far_from_buffer(self, goal: np.ndarray) -> bool:
        if not self._success_buffer:
            return True
        distances = np.linalg.norm(np.asarray(self._success_buffer) - goal, axis=1)
        return bool(distances.min() > self._buffer_min_distance)

    def _refit(self) -> None:
        """Train the GAN on the goals labelled since the last refit (if any is intermediate)."""
        if self._labels:
            self._good_share = float(np.mean(self._labels))
        if any(self._labels):
            self.train(np.asarray(self._goals), np.asarray(self._labels), self.train_iterations)
            self.n_fits += 1
        else:
            # Without a single intermediate goal the discriminator would only learn "no",
            # and the generator would be pushed anywhere; keep it as it is (published code).
            self.n_skipped_fits += 1
            log.debug("GoalGAN: no intermediate goal among %d, refit skipped", len(self._labels))
        self._goals, self._labels = [], []

    def train(self, goals: np.ndarray, labels: np.ndarray, iterations: int) -> tuple[float, float]:
        """``iterations`` alternating discriminator and generator steps of the LSGAN; losses."""
        x = self._normalise(goals)
        y = torch.as_tensor(np.asarray(labels, dtype=np.float32)).unsqueeze(1)
        real_target = _FAKE + (_REAL - _FAKE) * y  # b where y = 1, a where y = 0
        batches = _cyclic_batches(len(x), self.batch_size, self.rng)
        d_loss = g_loss = torch.tensor(float("nan"))
        for _ in range(iterations):
            index = next(batches)
            with torch.no_grad():
                fake = self.generator(self._latent(self.batch_size))
            d_loss = torch.cat(
                [
                    (self.discriminator(x[index]) - real_target[index]) ** 2,
                    (self.discriminator(fake) - _FAKE) ** 2,
                ]
            ).mean()
            self.discriminator_optimizer.zero_grad()
            d_loss.backward()
            self.discriminator_optimizer.step()

            scores = self.discriminator(self.generator(self._latent(self.batch_size)))
            g_loss = ((scores - self.generator_target) ** 2).mean()
            self.generator_optimizer.zero_grad()
            g_loss.backward()
            self.generator_optimizer.step()
        return float(d_loss.detach()), float(g_loss.detach())

    def _latent(self, n: int) -> torch.Tensor:
        return torch.randn(n, self.latent_size, generator=self._torch_rng)

    def _normalise(self, contexts: np.ndarray) -> torch.Tensor:
        normalised = (np.atleast_2d(contexts) - self._center) / self._half_range
        return torch.as_tensor(normalised, dtype=torch.float32)

    # -- reporting --------------------------------------------------------------------------

    def update(self, episodes: Sequence[Episode]) -> dict[str, float]:
        # The GAN adapts in on_episode_end, every n_rollout episodes; here it only reports.
        return {
            "goal_gan_fits": self.n_fits,
            "goal_gan_skipped_fits": self.n_skipped_fits,
            "goal_gan_good_share": self._good_share,
            "goal_gan_success_buffer": len(self._success_buffer),
        }

    def metrics(self) -> dict[str, float]:
        """Mean and std of the last ``n_rollout`` contexts handed out (no target: no KL)."""
        return recent_context_metrics(self._recent, self.context_dim)

    # -- state ------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            **super().state_dict(),
            "torch_rng": encode_torch(self._torch_rng.get_state()),
            "generator": encode_torch(self.generator.state_dict()),
            "discriminator": encode_torch(self.discriminator.state_dict()),
            "generator_optimizer": encode_torch(self.generator_optimizer.state_dict()),
            "discriminator_optimizer": encode_torch(self.discriminator_optimizer.state_dict()),
            "queue": [c.tolist() for c in self._queue],
            "pending": [[np.frombuffer(k).tolist(), v] for k, v in self._pending.items()],
            "goals": [g.tolist() for g in self._goals],
            "labels": list(self._labels),
            "success_buffer": [g.tolist() for g in self._success_buffer],
            "recent": [c.tolist() for c in self._recent],
            "n_episodes": self.n_episodes,
            "n_fits": self.n_fits,
            "n_skipped_fits": self.n_skipped_fits,
            "good_share": self._good_share,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self._torch_rng.set_state(decode_torch(state["torch_rng"]))
        self.generator.load_state_dict(decode_torch(state["generator"]))
        self.discriminator.load_state_dict(decode_torch(state["discriminator"]))
        self.generator_optimizer.load_state_dict(decode_torch(state["generator_optimizer"]))
        self.discriminator_optimizer.load_state_dict(decode_torch(state["discriminator_optimizer"]))
        self._queue = deque(_array(c) for c in state["queue"])
        self._pending = {_array(c).tobytes(): [bool(s) for s in v] for c, v in state["pending"]}
        self._goals = [_array(g) for g in state["goals"]]
        self._labels = [bool(y) for y in state["labels"]]
        self._success_buffer = [_array(g) for g in state["success_buffer"]]
        self._recent = deque((_array(c) for c in state["recent"]), maxlen=self.n_rollout)
        self.n_episodes = int(state["n_episodes"])
        self.n_fits = int(state["n_fits"])
        self.n_skipped_fits = int(state["n_skipped_fits"])
        self._good_share = float(state["good_share"])


def recent_context_metrics(recent: Sequence[np.ndarray], dim: int) -> dict[str, float]:
    """Per-coordinate mean and std of the contexts a sampling teacher handed out last."""
    if len(recent) == 0:
        mean = std = np.full(dim, np.nan)
    else:
        contexts = np.asarray(recent)
        mean, std = contexts.mean(axis=0), contexts.std(axis=0)
    row = {f"teacher_mean_{i}": float(m) for i, m in enumerate(mean)}
    row.update({f"teacher_std_{i}": float(s) for i, s in enumerate(std)})
    return row


def _mlp(
    sizes: Sequence[int],
    hidden_activation: Any,
    output_activation: Any,
    generator: torch.Generator,
) -> nn.Sequential:
    """A fully connected network, Xavier-uniform weights and zero biases drawn from ``generator``.

    torch's default initialisation draws from its global generator, which the learner owns;
    building under ``fork_rng`` leaves that generator as it was.
    """
    layers: list[nn.Module] = []
    with torch.random.fork_rng(devices=[]):
        for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            layers.append(nn.Linear(n_in, n_out))
            if i < len(sizes) - 2:
                layers.append(hidden_activation())
    if output_activation is not None:
        layers.append(output_activation())
    for layer in layers:
        if isinstance(layer, nn.Linear):
            nn.init.xavier_uniform_(layer.weight, generator=generator)
            nn.init.zeros_(layer.bias)
    return nn.Sequential(*layers)


def _cyclic_batches(n: int, batch_size: int, rng: np.random.Generator):
    """Index batches that walk through one random permutation of ``n`` items, wrapping round.

    With no more items than a batch, every batch is all of them (as in the published code).
    """
    if n <= batch_size:
        while True:
            yield np.arange(n)
    order = rng.permutation(n)
    start = 0
    while True:
        index = np.take(order, np.arange(start, start + batch_size), mode="wrap")
        start = (start + batch_size) % n
        yield index


def encode_torch(obj: Any) -> Any:
    """A torch state (tensors, nested dicts with int keys) as JSON-native values, losslessly."""
    if isinstance(obj, torch.Tensor):
        array = obj.detach().cpu().contiguous().numpy()
        return {
            "__tensor__": base64.b64encode(array.tobytes()).decode("ascii"),
            "dtype": str(array.dtype),
            "shape": list(array.shape),
        }
    if isinstance(obj, dict):
        if all(isinstance(k, str) for k in obj):
            return {k: encode_torch(v) for k, v in obj.items()}
        return {"__items__": [[k, encode_torch(v)] for k, v in obj.items()]}
    if isinstance(obj, list | tuple):
        return [encode_torch(v) for v in obj]
    return obj


def decode_torch(obj: Any) -> Any:
    """The inverse of :func:`encode_torch`."""
    if isinstance(obj, dict):
        if "__tensor__" in obj:
            data = base64.b64decode(obj["__tensor__"])
            array = np.frombuffer(data, dtype=np.dtype(obj["dtype"])).reshape(obj["shape"])
            return torch.from_numpy(array.copy())
        if "__items__" in obj:
            return {k: decode_torch(v) for k, v in obj["__items__"]}
        return {k: decode_torch(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode_torch(v) for v in obj]
    return obj


def _array(values: Sequence[float]) -> np.ndarray:
    return np.asarray(values, dtype=np.float64)


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)
