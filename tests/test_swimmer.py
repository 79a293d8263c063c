"""The customised Swimmer of Case 2: its flags, labels, reward machine, inner env and episode cap.

What every env promises (checkers, rendering, observations, contexts, seeding, registration):
test_env_contract.py.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from conftest import teleport
from gymnasium.envs.mujoco.swimmer_v5 import SwimmerEnv

import rmsprl  # noqa: F401  (registers the ids)
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.envs import SWIMMER_ID
from rmsprl.envs.swimmer import (
    SWIMMER_MACHINE,
    SWIMMER_MAPPING,
    ContextualSwimmerEnv,
)

CONTEXT = (-0.3, 1.3)
ZERO = np.zeros(2, dtype=np.float32)


def step_at(env: gymnasium.Env, x: float) -> tuple:
    """Teleport the torso to ``x``, at rest in its shape as it is, and step without control."""
    teleport(env, x)
    return env.step(ZERO)


def test_transitions_fire_exactly_past_the_flags() -> None:
    """Against the x the inner env reports: q0→q1 iff x' > c[1]; q1→q2 iff x' < c[0]."""
    env = gymnasium.make(SWIMMER_ID)
    env.reset(seed=0, options={"context": CONTEXT})
    for x in (1.29, 1.299, 1.3):
        *_, info = step_at(env, x)
        assert info["x_position"] == x  # at rest without control the swimmer stays put
        assert info["rm_state"] == 0
    *_, info = step_at(env, 1.3 + 1e-9)
    assert info["rm_state"] == 1
    for x in (-0.29, -0.3):
        *_, info = step_at(env, x)
        assert info["rm_state"] == 1
    _, reward, terminated, _, info = step_at(env, -0.3 - 1e-9)
    assert (info["rm_state"], reward, terminated, info["success"]) == (2, 1000.0, True, True)


def test_labels_at_the_two_flags() -> None:
    label = ContextualSwimmerEnv.label
    context = np.array(CONTEXT)
    assert label(0.0, ZERO, 0.0, context) == frozenset()
    assert label(0.0, ZERO, 1.3, context) == frozenset()
    assert label(0.0, ZERO, 1.31, context) == frozenset({"past_flag_2"})
    assert label(0.0, ZERO, -0.3, context) == frozenset()
    assert label(0.0, ZERO, -0.31, context) == frozenset({"back_past_flag_1"})
    # Outside the bounds (c[0] > c[1]) both may hold; within them they cannot.
    both = {"past_flag_2", "back_past_flag_1"}
    assert label(0.0, ZERO, 0.5, np.array([1.0, 0.0])) == both


def test_contexts_clipped_to_the_float32_bounds_are_accepted() -> None:
    """Teachers clip to ``context_space``'s float32 bounds: -0.6 there is -0.6000000238."""
    env = ContextualSwimmerEnv()
    low = env.context_space.low.astype(np.float64)
    high = env.context_space.high.astype(np.float64)
    assert low[0] < -0.6 and high[1] > 1.6
    for context in (low, high, (-0.6, 1.6)):
        observation, _ = env.reset(seed=0, options={"context": context})
        assert observation in env.observation_space
    target = GaussianContextDistribution.from_covariance([-0.6, 1.6], np.diag([1.6e-7, 1.6e-7]))
    rng = np.random.default_rng(0)
    for context in target.sample(rng, 50, low, high):
        env.reset(options={"context": context})


def test_env_wraps_gymnasiums_swimmer_v5_as_specified() -> None:
    env = ContextualSwimmerEnv()
    inner = env.inner
    assert type(inner) is SwimmerEnv
    assert inner._ctrl_cost_weight == 1e-5
    assert inner._forward_reward_weight == 1.0
    assert inner._exclude_current_positions_from_observation is False
    assert env.action_space == inner.action_space
    assert env.context_space == gymnasium.spaces.Box(
        np.array([-0.6, 1.0], np.float32), np.array([0.0, 1.6], np.float32)
    )
    assert env.context_space.dtype == np.float32
    assert env.observation_space.dtype == inner.observation_space.dtype == np.float64
    assert env.metadata["render_fps"] == inner.metadata["render_fps"] == 25


def test_swimmer_machine() -> None:
    machine = SWIMMER_MACHINE
    assert machine.rm_transitions == ((0, 0), (0, 1), (1, 1), (1, 2))
    assert machine.initial_state == 0
    assert machine.goal_states == {2} and machine.sink_states == frozenset()
    assert machine.rewards == {(0, 1): 100.0, (1, 2): 1000.0}
    assert machine.next_state(0, frozenset({"back_past_flag_1"})) == 0
    assert machine.next_state(1, frozenset({"past_flag_2"})) == 1
    assert len(machine.state_names) == 3


def test_swimmer_mapping_is_the_supplements_f() -> None:
    assert SWIMMER_MAPPING.as_dict() == {
        (0, 0): (1,), (0, 1): (1,), (1, 1): (0,), (1, 2): (0,), (2, 2): (),
    }  # fmt: skip
    assert SWIMMER_MAPPING.context_dim == 2
