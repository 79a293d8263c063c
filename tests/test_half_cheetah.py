"""The customised HalfCheetah of Case 3: its flags, labels, reward machine, inner env, episode cap.

What every env promises (checkers, rendering, observations, contexts, seeding, registration):
test_env_contract.py.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from conftest import teleport
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv

import rmsprl  # noqa: F401  (registers the ids)
from rmsprl.envs import HALF_CHEETAH_ID
from rmsprl.envs.half_cheetah import (
    HALF_CHEETAH_MACHINE,
    HALF_CHEETAH_MAPPING,
    ContextualHalfCheetahEnv,
)

CONTEXT = (1.0, 4.0, 7.0)
ZERO = np.zeros(6, dtype=np.float32)
CTRL_COST_WEIGHT = 0.1  # Gymnasium's default for HalfCheetah v5


def step_at(env: gymnasium.Env, x: float) -> tuple:
    """Teleport the torso to ``x``, at rest in the initial pose, and step without control."""
    teleport(env, x, initial_pose=True)
    return env.step(ZERO)


def ctrl_cost(action: np.ndarray) -> float:
    return -CTRL_COST_WEIGHT * float(np.sum(np.square(action)))


def test_one_rm_transition_per_step() -> None:
    """Past every flag at once from q0: q0→q1, then q1→q2, then no way back without running."""
    env = gymnasium.make(HALF_CHEETAH_ID)
    env.reset(seed=0, options={"context": CONTEXT})
    rewards, states = [], []
    for _ in range(4):
        _, reward, terminated, _, info = step_at(env, 8.0)
        assert info["labels"] == {"past_flag_1", "past_flag_2", "past_flag_3"}
        rewards.append(reward)
        states.append(info["rm_state"])
        assert not terminated
    assert states == [1, 2, 2, 2]
    assert rewards[:2] == [10.0, 100.0]
    assert rewards[2:] == [float(info["reward_ctrl"])] * 2 == [ctrl_cost(ZERO)] * 2


def test_transitions_fire_against_the_reported_x() -> None:
    """Each step's RM transition agrees with the inner env's x_position and the flags."""
    env = gymnasium.make(HALF_CHEETAH_ID)
    env.reset(seed=0, options={"context": CONTEXT})
    expected = 0
    for x in np.linspace(0.98, 1.02, 9):
        *_, info = step_at(env, float(x))
        expected = 1 if info["x_position"] > 1.0 else expected
        assert info["rm_state"] == expected, info["x_position"]
    assert expected == 1


def test_labels_at_the_three_flags() -> None:
    label = ContextualHalfCheetahEnv.label
    context = np.array(CONTEXT)
    assert label(0.0, ZERO, 0.0, context) == {"back_past_flag_1"}
    assert label(0.0, ZERO, 1.0, context) == frozenset()
    assert label(0.0, ZERO, 1.01, context) == {"past_flag_1"}
    assert label(0.0, ZERO, 4.0, context) == {"past_flag_1"}
    assert label(0.0, ZERO, 4.01, context) == {"past_flag_1", "past_flag_2"}
    assert label(0.0, ZERO, 7.0, context) == {"past_flag_1", "past_flag_2"}
    assert label(0.0, ZERO, 7.01, context) == {"past_flag_1", "past_flag_2", "past_flag_3"}
    assert label(0.0, ZERO, 0.99, context) == {"back_past_flag_1"}
    assert isinstance(label(0.0, ZERO, 5.0, context), frozenset)


def test_env_wraps_gymnasiums_half_cheetah_v5_as_specified() -> None:
    env = ContextualHalfCheetahEnv()
    inner = env.inner
    # Gymnasium's HalfCheetah v5, only its model compiled without the deprecated settotalmass
    assert type(inner).__bases__ == (HalfCheetahEnv,)
    assert [k for k, v in vars(type(inner)).items() if callable(v)] == ["_initialize_simulation"]
    assert inner._ctrl_cost_weight == CTRL_COST_WEIGHT
    assert inner._forward_reward_weight == 1.0
    assert inner._exclude_current_positions_from_observation is False
    assert env.action_space == inner.action_space
    assert env.context_space == gymnasium.spaces.Box(
        np.array([0.5, 2.0, 3.5], np.float32), np.array([4.0, 7.0, 10.0], np.float32)
    )
    assert env.observation_space.dtype == inner.observation_space.dtype == np.float64
    assert env.metadata["render_fps"] == inner.metadata["render_fps"] == 20


def test_half_cheetah_machine() -> None:
    machine = HALF_CHEETAH_MACHINE
    assert machine.rm_transitions == (
        (0, 0), (0, 1), (1, 1), (1, 2), (2, 2), (2, 3), (3, 3), (3, 4),
    )  # fmt: skip
    assert machine.initial_state == 0
    assert machine.goal_states == {4} and machine.sink_states == frozenset()
    assert machine.rewards == {(0, 1): 10.0, (1, 2): 100.0, (2, 3): 500.0, (3, 4): 1000.0}
    assert machine.next_state(0, frozenset({"past_flag_2", "past_flag_3"})) == 0
    assert machine.next_state(2, frozenset({"past_flag_1", "past_flag_3"})) == 2
    assert len(machine.state_names) == 5


def test_half_cheetah_mapping_is_the_supplements_f() -> None:
    assert HALF_CHEETAH_MAPPING.as_dict() == {
        (0, 0): (0,), (0, 1): (0,), (1, 1): (1,), (1, 2): (1,),
        (2, 2): (0,), (2, 3): (0,), (3, 3): (2,), (3, 4): (2,),
    }  # fmt: skip
    assert HALF_CHEETAH_MAPPING.context_dim == 3
