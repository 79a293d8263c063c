"""What Cases 2 and 3 share: a Gymnasium MuJoCo env made a labelled contextual MDP.

Rendering is headless: ``rmsprl.envs`` (imported before this module) sets ``MUJOCO_GL=egl``
unless it is already set.
"""

from __future__ import annotations

import functools
import logging
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from rmsprl.envs.contexts import context_from_options
from rmsprl.reward_machines import ContextMapping, RewardMachine
from rmsprl.reward_machines.probe import ProbeSet

if TYPE_CHECKING:
    from rmsprl.reward_machines.derive import ProbeSettings


log = logging.getLogger("rmsprl.envs")

# MuJoCo's warnings go to the log, not to stderr and a MUJOCO_LOG.TXT in the working directory.
mujoco.set_mju_user_warning(lambda message: log.warning("MuJoCo: %s", message.strip()))

_SET_TOTAL_MASS = re.compile(r'\s+settotalmass="([^"]*)"')


def load_model(xml_path: str | Path) -> mujoco.MjModel:
    """The model of ``xml_path`` as MuJoCo compiles it, without the compiler's deprecated
    ``settotalmass`` attribute (Gymnasium's HalfCheetah has it).

    The masses are scaled after compiling, as MuJoCo's deprecation notice says
    (``mj_setTotalmass``, ``mj_setConst``), and the two statistics the compiler computes from the
    scaled masses are set as it sets them (the mean body mass; the mean diagonal of the joint
    inertia at ``qpos0``, which the constraint solver's tolerance is scaled by): every number of
    the model equals the one compiled with the attribute (``tests/test_env_contract.py``).
    """
    text = Path(xml_path).read_text()
    found = _SET_TOTAL_MASS.search(text)
    if found is None:
        return mujoco.MjModel.from_xml_path(str(xml_path))
    model = mujoco.MjModel.from_xml_string(_SET_TOTAL_MASS.sub("", text))
    mujoco.mj_setTotalmass(model, float(found.group(1)))
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    model.stat.meaninertia = float(np.trace(inertia)) / model.nv
    model.stat.meanmass = float(model.body_mass[1:].sum()) / (model.nbody - 1)
    return model


@functools.cache
def load_model_env(env_class: type[MujocoEnv]) -> type[MujocoEnv]:
    """``env_class`` with its model compiled by :func:`load_model` (Gymnasium's
    ``_initialize_simulation`` otherwise, the offscreen buffer grown as it grows it)."""

    class Env(env_class):  # type: ignore[misc, valid-type]
        def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
            model = load_model(self.fullpath)
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
            return model, mujoco.MjData(model)

    Env.__name__ = Env.__qualname__ = env_class.__name__
    return Env


# The flags of a rendered frame: posts this tall and wide (m), flag 1, 2, 3 in these colours.
FLAG_HEIGHT = 0.6
FLAG_WIDTH = 0.03  # half-width
FLAG_COLOURS = ((0.85, 0.1, 0.1, 1.0), (0.1, 0.3, 0.9, 1.0), (0.1, 0.7, 0.2, 1.0))


def check_render_mode(render_mode: str | None, allowed: list[str]) -> None:
    """Raise a one-line ValueError unless ``render_mode`` is None or one of ``allowed``."""
    if render_mode is not None and render_mode not in allowed:
        raise ValueError(
            f"render_mode: got {render_mode!r}; allowed: None, " + ", ".join(map(repr, allowed))
        )


class ContextualMujocoEnv(gymnasium.Env):
    """A Gymnasium MuJoCo env with a context appended to its observation and labelled steps.

    Subclasses give the inner env (``_make_inner``), the context bounds, the reward machine, its
    mapping F and the labelling function ``label(x, action, x_next, context)`` on the inner
    env's x position (``qpos[0]``, reported by the inner env as ``info["x_position"]``).

    Observation: the inner observation (positions kept), then the context, in the inner env's
    float64. Reward: the inner env's control-cost term ``info["reward_ctrl"]`` (= −w·‖a‖²) only;
    the reward machine replaces it on its transitions. The inner envs never terminate, so
    neither does this one: the reward machine ends episodes, the registration's TimeLimit caps
    them. The inner env's info is passed through, with the step's labels under ``"labels"``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": None}
    reward_machine: RewardMachine
    context_mapping: ContextMapping

    def __init__(
        self,
        context_low: tuple[float, ...],
        context_high: tuple[float, ...],
        render_mode: str | None,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self._inner = self._make_inner(render_mode)
        self.metadata = {**self.metadata, "render_fps": self._inner.metadata["render_fps"]}
        self.context_space = spaces.Box(
            np.array(context_low, dtype=np.float32),
            np.array(context_high, dtype=np.float32),
            dtype=np.float32,
        )
        # The float32 bounds widened to float64 are the bounds a context must lie in: teachers
        # draw and clip contexts in exactly these (for example -0.6 becomes -0.6000000238).
        self._context_low = self.context_space.low.astype(np.float64)
        self._context_high = self.context_space.high.astype(np.float64)
        self.context = self._context_low.copy()
        inner_space = self._inner.observation_space
        self.action_space = self._inner.action_space
        self.observation_space = spaces.Box(
            np.concatenate((inner_space.low, self._context_low)),
            np.concatenate((inner_space.high, self._context_high)),
            dtype=inner_space.dtype,
        )

    def _make_inner(self, render_mode: str | None) -> MujocoEnv:
        raise NotImplementedError

    # Gymnasium's MuJoCo envs pickle as their constructor arguments (EzPickle), so a plain
    # pickle would restart the simulation. Checkpoints need the episode as it stands: keep
    # MuJoCo's full integration state and the inner env's generator.
    _PHYSICS = mujoco.mjtState.mjSTATE_INTEGRATION

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        inner = state.pop("_inner")
        physics = np.empty(mujoco.mj_stateSize(inner.model, self._PHYSICS))
        mujoco.mj_getState(inner.model, inner.data, physics, self._PHYSICS)
        rng = inner._np_random.bit_generator.state if inner._np_random is not None else None
        state["_inner_snapshot"] = {"physics": physics, "np_random": rng}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        snapshot = state.pop("_inner_snapshot")
        self.__dict__.update(state)
        self._inner = self._make_inner(self.render_mode)
        mujoco.mj_setState(self._inner.model, self._inner.data, snapshot["physics"], self._PHYSICS)
        mujoco.mj_forward(self._inner.model, self._inner.data)
        if snapshot["np_random"] is not None:
            bit_generator = getattr(np.random, snapshot["np_random"]["bit_generator"])()
            bit_generator.state = snapshot["np_random"]
            self._inner.np_random = np.random.Generator(bit_generator)

    @staticmethod
    def label(
        state: float, action: np.ndarray, next_state: float, context: np.ndarray
    ) -> frozenset[str]:
        """The labelling function L_c(s, a, s') on the x position before and after a step."""
        raise NotImplementedError

    @property
    def inner(self) -> MujocoEnv:
        """The Gymnasium MuJoCo env this one runs (for ``set_state`` in scripted episodes)."""
        return self._inner

    @property
    def x_position(self) -> float:
        """The current x position, ``qpos[0]``: what the labelling function sees."""
        return float(self._inner.data.qpos[0])

    def _context_from(self, options: dict[str, Any] | None) -> np.ndarray:
        return context_from_options(options, self._context_low, self._context_high, self.np_random)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the inner env under ``options["context"]``, or a uniformly drawn context.

        A seed here also seeds the inner env (its reset noise), from this env's generator.
        """
        super().reset(seed=seed)
        inner_seed = None if seed is None else int(self.np_random.integers(2**31))
        self.context = self._context_from(options)
        observation, info = self._inner.reset(seed=inner_seed)
        return self._observation(observation), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step the inner env; reward its control cost and emit the step's labels."""
        x = self.x_position
        observation, _, terminated, truncated, info = self._inner.step(action)
        info["labels"] = self.label(x, action, float(info["x_position"]), self.context)
        reward = float(info["reward_ctrl"])
        return self._observation(observation), reward, terminated, truncated, info

    def _observation(self, observation: np.ndarray) -> np.ndarray:
        return np.concatenate((observation, self.context))

    def render(self) -> np.ndarray | None:
        """An RGB frame (H, W, 3) of the inner env in ``rgb_array`` mode, with the context's
        flags drawn: one post per context coordinate at its x, in :data:`FLAG_COLOURS`."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; make the env with render_mode='rgb_array'"
            )
            return None
        # Gymnasium's renderer draws markers added before each frame (and clears them after).
        viewer = self._inner.mujoco_renderer._get_viewer(self.render_mode)
        for i, x in enumerate(self.context):
            viewer.add_marker(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=np.array([x, 0.0, FLAG_HEIGHT / 2]),
                size=np.array([FLAG_WIDTH, FLAG_WIDTH, FLAG_HEIGHT / 2]),
                rgba=np.array(FLAG_COLOURS[i % len(FLAG_COLOURS)]),
            )
        return self._inner.render()

    def close(self) -> None:
        """Close the inner env's renderer."""
        self._inner.close()
        super().close()

    def rollout_transitions(self, settings: ProbeSettings) -> list[tuple]:
        """``(x, a, x')`` of short rollouts: even ones take random actions, odd ones a constant
        one. The context does not change the dynamics (only the labels): the bounds' centre."""
        rng = np.random.default_rng([settings.seed, 0])
        low, high = self._context_bounds()
        centre = np.clip((low + high) / 2.0, low, high)
        space = self.action_space
        steps = []
        for r in range(settings.rollouts):
            self.reset(seed=settings.seed + r, options={"context": centre})
            constant = rng.uniform(space.low, space.high)
            for _ in range(settings.rollout_steps):
                action = rng.uniform(space.low, space.high) if r % 2 == 0 else constant
                x = self.x_position
                self.step(action)
                steps.append((x, action, self.x_position))
        return steps

    def probe_set(self, settings: ProbeSettings) -> ProbeSet:
        """Rollout steps, plus steps ending just either side of every swept flag position and
        at positions drawn around the context bounds (each with a rollout step's move and
        action), for :mod:`rmsprl.reward_machines.derive`."""
        rng = np.random.default_rng([settings.seed, 1])
        low, high = self._context_bounds()
        rollouts = self.rollout_transitions(settings)
        sweeps = tuple(np.linspace(low[i], high[i], settings.grid_points) for i in range(low.size))
        ends = []
        for values in sweeps:
            gap = 1e-3 * float(np.min(np.diff(values)))
            ends.extend(np.concatenate((values - gap, values + gap)))
        margin = 0.1 * float(high.max() - low.min())
        ends.extend(rng.uniform(low.min() - margin, high.max() + margin, size=settings.samples))
        borrowed = rng.integers(len(rollouts), size=len(ends))
        steps = list(rollouts)
        for x_next, k in zip(ends, borrowed, strict=True):
            x, action, x_after = rollouts[k]
            steps.append((float(x_next) - (x_after - x), action, float(x_next)))

        def describe(step: tuple[Any, Any, Any]) -> str:
            x, action, x_next = step
            return f"x={x:.4f} a={np.array2string(np.asarray(action), precision=2)} x'={x_next:.4f}"

        return ProbeSet(
            steps=tuple(steps), low=low, high=high, sweep_values=sweeps, describe=describe
        )

    def _context_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.context_space.low.astype(np.float64), self.context_space.high.astype(np.float64)
