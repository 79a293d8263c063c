"""What every env of the paper's cases promises, tested for each (as SB3's
tests/test_save_load.py runs one test over MODEL_LIST): Gymnasium's and SB3's env checkers
pass, rgb_array rendering and nothing else, a pure labelling function whose labels each step
reports, the observation's layout (plain and product MDP), bad contexts refused in one line,
seeding, and the registration. The two-door grid runs in both of its layouts. The geometry and
maths of each env are in its own file (test_two_door.py, test_swimmer.py,
test_half_cheetah.py).
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import pytest
from conftest import teleport
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import rmsprl  # noqa: F401  (registers the ids)
from rmsprl.envs import HALF_CHEETAH_ID, SWIMMER_ID, TWO_DOOR_ID
from rmsprl.envs.half_cheetah import (
    HALF_CHEETAH_MACHINE,
    HALF_CHEETAH_MAPPING,
    ContextualHalfCheetahEnv,
)
from rmsprl.envs.swimmer import SWIMMER_MACHINE, SWIMMER_MAPPING, ContextualSwimmerEnv
from rmsprl.envs.two_door import (
    SUPPLEMENT_BOX,
    TWO_DOOR_MACHINE,
    TWO_DOOR_MAPPING,
    TwoDoorEnv,
    door_column,
)
from rmsprl.reward_machines import RewardMachineWrapper

SWIMMER_PUSH = np.array([0.5, -0.25], dtype=np.float32)  # a non-zero control cost, a tiny motion
CHEETAH_PUSH = np.array([0.3, -0.3, 0.2, 0.0, 0.1, -0.1], dtype=np.float32)


@dataclass(frozen=True)
class LabelCase:
    """A call of an env's labelling function L_c(s, a, s'), and what changes its answer."""

    arguments: tuple  # (s, a, s', c) …
    labels: frozenset  # … and its labels
    other_state_action: tuple  # another (s, a): the same labels (only s' and c matter)
    other_context: tuple  # another c: …
    other_labels: frozenset  # … other labels
    reset_context: tuple  # an env reset to this context and stepped with …
    step: Callable[[gymnasium.Env], Any]  # … this action has the same labelling function
    keeps_no_state: Callable[[gymnasium.Env], None]  # why nothing can change it


@dataclass(frozen=True)
class EnvCase:
    """An env, and what its contract tests need to know of it."""

    name: str
    registration: tuple[str, int, str]  # its id, max_episode_steps, entry point
    cls: type  # the labelled contextual MDP, without the reward machine
    context_low: tuple
    context_high: tuple
    contexts: tuple  # contexts inside the bounds
    base_dim: int  # observation coordinates before the context
    base_bound: float  # their bound in the observation space
    dtype: type
    reset_info: frozenset  # the keys of the made env's reset info
    step_info: frozenset  # the keys of the bare env's step info
    noisy_reset: bool  # whether the seed also moves the start
    state: Callable[[gymnasium.Env], Any]  # what the labelling function reads: s, s'
    label_action: Callable[[gymnasium.Env, np.ndarray], Any]  # its a, from the env's action
    observation_start: Callable[[gymnasium.Env], np.ndarray]  # the observation before c
    rtol: float  # the observation's precision against ``observation_start``
    to_rm_state_1: Callable  # (made env, c) → (observation, its expected start)
    label_steps: tuple  # (context, ((torso x or None, action, labels), …)) from a reset
    action_for: Callable[[gymnasium.Env, Any], np.ndarray]  # the env's action for theirs
    control_cost_weight: float
    skip_render_check: bool  # Gymnasium's checker would render every mode (slow for MuJoCo)
    min_colours: int  # more distinct colours than this in a frame
    render_move: Callable[[gymnasium.Env], None]  # changes the frame
    label: LabelCase
    kwargs: dict = field(default_factory=dict)  # for the env class and gymnasium.make
    # MuJoCo only: a push (a non-zero control cost, a tiny motion), the pose a teleport keeps,
    # and episodes scripted by teleporting the torso past the flags.
    push: np.ndarray | None = None
    initial_pose: bool = False
    idle_context: tuple = ()  # a context for episodes without control
    flag_contexts: tuple = ()
    flag_script: Callable[[tuple], list] | None = None  # (torso x, RM state, reward or None)
    moves_at_most: float = 0.0  # how far one step from rest moves the torso

    def __str__(self) -> str:
        return self.name

    @property
    def env_id(self) -> str:
        return self.registration[0]

    @property
    def max_episode_steps(self) -> int:
        return self.registration[1]

    def base(self, **kwargs: Any) -> gymnasium.Env:
        return self.cls(**self.kwargs, **kwargs)


# --- The two-door grid -------------------------------------------------------------------------


def scaled(cell: tuple[int, int]) -> np.ndarray:
    """A grid cell as the observation holds it: 0..39 scaled to the context range -4..4."""
    return np.asarray(cell, dtype=np.float64) / 39 * 8 - 4


def walk_to_door_1(env: gymnasium.Env, context: tuple) -> tuple[np.ndarray, np.ndarray]:
    """From the start (row 35), across to door 1's centre and up into it (row 30)."""
    column = door_column(context[0])
    x, _ = env.unwrapped.position
    moves = ["right" if column > x else "left"] * abs(column - x) + ["up"] * 5
    for move in moves:
        observation, *_ = env.step(env.unwrapped.action_for(move))
    return observation, scaled((column, 30))


def layout_is_frozen(env: TwoDoorEnv) -> None:
    with pytest.raises(AttributeError):
        env.layout.box_x = range(0, 1)


def two_door(name: str, kwargs: dict) -> EnvCase:
    return EnvCase(
        name=name,
        registration=(TWO_DOOR_ID, 4800, "rmsprl.envs.two_door:make_two_door"),
        cls=TwoDoorEnv,
        kwargs=kwargs,
        context_low=(-4.0, -4.0),
        context_high=(4.0, 4.0),
        contexts=((-2.0, 3.0), (1.0, -1.5), (0.5, 0.5), (-4.0, 4.0)),
        base_dim=2,
        base_bound=4.0,
        dtype=np.float32,
        reset_info=frozenset({"rm_state", "success"}),
        step_info=frozenset({"labels"}),
        noisy_reset=False,
        state=lambda env: env.position,
        label_action=lambda env, action: env.move_index(action),
        action_for=lambda env, move: env.action_for(move),
        observation_start=lambda env: scaled(env.position),
        rtol=1e-6,
        to_rm_state_1=walk_to_door_1,
        # Up from the start (20, 35): four empty rows, then door 1 at (20, 30).
        label_steps=(
            (0.0, 0.0),
            ((None, "up", frozenset()),) * 4 + ((None, "up", frozenset({"door1"})),),
        ),
        control_cost_weight=0.0,
        skip_render_check=False,
        min_colours=7,  # floor, grid, walls, doors, box, start, goal, agent
        render_move=lambda env: env.step(env.unwrapped.action_for("right")),
        label=LabelCase(
            arguments=((20, 31), 0, (20, 30), (0.0, 0.0)),
            labels=frozenset({"door1"}),
            other_state_action=((0, 0), 3),
            other_context=(-4.0, 0.0),
            other_labels=frozenset({"wall"}),
            reset_context=(-4.0, -4.0),
            step=lambda env: env.action_for("left"),
            keeps_no_state=layout_is_frozen,
        ),
    )


# --- The MuJoCo envs -------------------------------------------------------------------------


def label_is_a_static_method(env: gymnasium.Env) -> None:
    assert isinstance(type(env).__dict__["label"], staticmethod)


def inner_positions_and_velocities(env: gymnasium.Env) -> np.ndarray:
    return np.concatenate((env.inner.data.qpos, env.inner.data.qvel))


def past_a_flag(flag: int, margin: float, initial_pose: bool, push: np.ndarray) -> Callable:
    """Teleport the torso ``margin`` past flag ``flag`` (0-based) and push once."""

    def step(env: gymnasium.Env, context: tuple) -> tuple[np.ndarray, np.ndarray]:
        teleport(env, context[flag] + margin, initial_pose)
        observation, *_ = env.step(push)
        return observation, np.array([env.unwrapped.x_position])

    return step


SWIMMER_MARGIN = 0.05
CHEETAH_MARGIN = 0.1


def swimmer_flags(context: tuple) -> list[tuple]:
    flag_1, flag_2 = context
    m = SWIMMER_MARGIN
    return [
        (flag_2 - m, 0, None),
        (flag_1 - m, 0, None),  # back past flag 1 before flag 2: nothing happens
        (flag_2 + m, 1, 100.0),
        (flag_2 + m, 1, None),  # rewarded once only
        (flag_1 + m, 1, None),
        (flag_1 - m, 2, 1000.0),
    ]


def cheetah_flags(context: tuple) -> list[tuple]:
    flag_1, flag_2, flag_3 = context
    m = CHEETAH_MARGIN
    return [
        (flag_1 - m, 0, None),
        (flag_1 + m, 1, 10.0),
        (flag_1 + m, 1, None),  # rewarded once only
        (flag_2 - m, 1, None),
        (flag_2 + m, 2, 100.0),
        (flag_1 + m, 2, None),
        (flag_1 - m, 3, 500.0),
        (flag_3 - m, 3, None),
        (flag_3 + m, 4, 1000.0),
    ]


def moved_by_pushes(env: gymnasium.Env) -> None:
    for _ in range(10):
        env.step(np.ones(env.action_space.shape, dtype=np.float32))


MUJOCO_COMMON = dict(
    base_bound=np.inf,
    dtype=np.float64,
    noisy_reset=True,
    state=lambda env: env.x_position,
    label_action=lambda env, action: action,
    action_for=lambda env, action: action,
    observation_start=inner_positions_and_velocities,
    rtol=0.0,
    skip_render_check=True,
    min_colours=10,
)
SWIMMER = EnvCase(
    name="swimmer",
    registration=(SWIMMER_ID, 10000, "rmsprl.envs.swimmer:make_swimmer"),
    cls=ContextualSwimmerEnv,
    context_low=(-0.6, 1.0),
    context_high=(0.0, 1.6),
    contexts=((-0.3, 1.3), (-0.1, 1.2), (-0.6, 1.0)),
    base_dim=10,
    reset_info=frozenset({"rm_state", "success", "x_position", "y_position"})
    | {"distance_from_origin"},
    step_info=frozenset({"labels", "reward_ctrl", "reward_forward", "x_position", "x_velocity"})
    | {"y_position", "y_velocity", "distance_from_origin"},
    to_rm_state_1=past_a_flag(1, 0.1, False, SWIMMER_PUSH),
    label_steps=(
        (-0.3, 1.3),
        (
            (None, SWIMMER_PUSH, frozenset()),
            (1.5, np.zeros(2, dtype=np.float32), frozenset({"past_flag_2"})),
        ),
    ),
    control_cost_weight=1e-5,
    render_move=lambda env: (teleport(env, 1.0), env.step(np.zeros(2, dtype=np.float32))),
    label=LabelCase(
        arguments=(0.0, SWIMMER_PUSH.copy(), 1.4, (-0.3, 1.3)),
        labels=frozenset({"past_flag_2"}),
        other_state_action=(-5.0, -SWIMMER_PUSH),
        other_context=(-0.3, 1.5),
        other_labels=frozenset(),
        reset_context=(-0.6, 1.0),
        step=lambda env: SWIMMER_PUSH,
        keeps_no_state=label_is_a_static_method,
    ),
    push=SWIMMER_PUSH,
    idle_context=(0.0, 1.0),
    flag_contexts=((-0.3, 1.3), (-0.6, 1.6), (0.0, 1.0)),
    flag_script=swimmer_flags,
    moves_at_most=SWIMMER_MARGIN / 10,
    **MUJOCO_COMMON,
)
HALF_CHEETAH = EnvCase(
    name="halfcheetah",
    registration=(HALF_CHEETAH_ID, 2000, "rmsprl.envs.half_cheetah:make_half_cheetah"),
    cls=ContextualHalfCheetahEnv,
    context_low=(0.5, 2.0, 3.5),
    context_high=(4.0, 7.0, 10.0),
    contexts=((1.0, 4.0, 7.0), (2.0, 5.0, 8.0), (4.0, 7.0, 10.0)),
    base_dim=18,
    reset_info=frozenset({"rm_state", "success", "x_position"}),
    step_info=frozenset({"labels", "reward_ctrl", "reward_forward", "x_position", "x_velocity"}),
    to_rm_state_1=past_a_flag(0, 0.5, True, CHEETAH_PUSH),
    label_steps=(
        (1.0, 4.0, 7.0),
        (
            (None, CHEETAH_PUSH, frozenset({"back_past_flag_1"})),
            (2.0, np.zeros(6, dtype=np.float32), frozenset({"past_flag_1"})),
        ),
    ),
    control_cost_weight=0.1,  # Gymnasium's default for HalfCheetah v5
    render_move=moved_by_pushes,
    label=LabelCase(
        arguments=(0.0, CHEETAH_PUSH.copy(), 4.5, (1.0, 4.0, 7.0)),
        labels=frozenset({"past_flag_1", "past_flag_2"}),
        other_state_action=(9.0, -CHEETAH_PUSH),
        other_context=(1.0, 5.0, 7.0),
        other_labels=frozenset({"past_flag_1"}),
        reset_context=(4.0, 7.0, 10.0),
        step=lambda env: CHEETAH_PUSH,
        keeps_no_state=label_is_a_static_method,
    ),
    push=CHEETAH_PUSH,
    idle_context=(0.5, 2.0, 3.5),
    initial_pose=True,
    flag_contexts=((1.0, 4.0, 7.0), (0.5, 2.0, 3.5), (4.0, 7.0, 10.0)),
    flag_script=cheetah_flags,
    moves_at_most=CHEETAH_MARGIN / 2,
    **MUJOCO_COMMON,
)

# The supplement's layout (equal action bins, the 5 × 5 box at (15..19, 20..24)); the published
# env's is the default.
SUPPLEMENT = {"action_map": "equal_bins", "box": SUPPLEMENT_BOX}
TWO_DOOR = [two_door("two_door", {}), two_door("two_door-supplement", SUPPLEMENT)]
ENVS = [*TWO_DOOR, SWIMMER, HALF_CHEETAH]
MUJOCO = [SWIMMER, HALF_CHEETAH]


def make(case: EnvCase, **kwargs: Any) -> gymnasium.Env:
    return gymnasium.make(case.env_id, **case.kwargs, **kwargs)


# --- Checkers and rendering ------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("product", [False, True], ids=["plain", "product"])
@pytest.mark.parametrize("case", ENVS, ids=str)
def test_gymnasium_env_checker(case, product):
    env = make(case, product=product)
    gymnasium_check_env(env.unwrapped, skip_render_check=case.skip_render_check)
    gymnasium_check_env(env, skip_render_check=case.skip_render_check)


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("product", [False, True], ids=["plain", "product"])
@pytest.mark.parametrize("case", ENVS, ids=str)
def test_stable_baselines3_env_checker(case, product):
    sb3_check_env(make(case, product=product))


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_rgb_array_render(case):
    env = make(case, render_mode="rgb_array")
    env.reset(seed=0, options={"context": case.contexts[0]})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > case.min_colours, "a real picture"
    case.render_move(env)
    moved = env.render()
    assert moved.shape == frame.shape
    assert not np.array_equal(moved, frame)
    env.close()


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_render_without_mode_returns_none(case):
    env = case.base()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_unknown_render_mode_is_rejected(case):
    with pytest.raises(ValueError, match=r"^render_mode: got 'human'; allowed: None, 'rgb_array'$"):
        case.base(render_mode="human")


# --- Labels -------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_labelling_function_is_pure(case):
    spec = case.label
    state, action, next_state, context = spec.arguments
    context = np.array(context)
    arguments = (state, action, next_state, context)
    label = case.base().label
    first = label(*arguments)
    env = case.base()
    env.reset(seed=3, options={"context": spec.reset_context})
    env.step(spec.step(env))
    assert env.label(*arguments) == first == spec.labels
    assert label(*arguments) == first
    assert label(*spec.other_state_action, next_state, context) == first
    assert label(state, action, next_state, np.array(spec.other_context)) == spec.other_labels
    np.testing.assert_array_equal(context, spec.arguments[3])
    spec.keeps_no_state(env)


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_step_info_carries_the_labels_of_the_labelling_function(case):
    env = case.base()
    context, steps = case.label_steps
    env.reset(seed=0, options={"context": context})
    for torso_x, step, labels in steps:
        action = case.action_for(env, step)
        if torso_x is not None:
            teleport(env, torso_x, case.initial_pose)
        state = case.state(env)
        _, reward, terminated, truncated, info = env.step(action)
        assert info["labels"] == labels
        assert labels == env.label(state, case.label_action(env, action), case.state(env), context)
        assert set(info) == case.step_info
        control_cost = -case.control_cost_weight * float(np.sum(np.square(action)))
        assert reward == pytest.approx(control_cost, rel=1e-6, abs=0.0)
        assert (terminated, truncated) == (False, False)


# --- Observations --------------------------------------------------------------------------


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_observation_is_the_base_observation_then_the_context(case):
    env = case.base()
    for context in case.contexts:
        observation, _ = env.reset(seed=0, options={"context": context})
        assert observation.dtype == case.dtype
        assert observation.shape == (case.base_dim + len(context),)
        np.testing.assert_allclose(
            observation[: case.base_dim], case.observation_start(env), rtol=case.rtol
        )
        np.testing.assert_array_equal(observation[-len(context) :], context)
        assert observation in env.observation_space
        np.testing.assert_array_equal(env.context, context)
        assert env.context.dtype == np.float64


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_plain_made_env_keeps_the_base_observation(case):
    env = make(case)
    for context in case.contexts:
        observation, _ = env.reset(seed=0, options={"context": context})
        assert observation.shape == (case.base_dim + len(context),)
        np.testing.assert_array_equal(observation[-len(context) :], context)


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_product_observation_inserts_one_hot_rm_state(case):
    env = make(case, product=True)
    n, d = case.base_dim, len(case.context_low)
    q = case.cls.reward_machine.n_states
    assert env.observation_space.shape == (n + q + d,)
    low = [-case.base_bound] * n + [0] * q + list(np.float32(case.context_low))
    high = [case.base_bound] * n + [1] * q + list(np.float32(case.context_high))
    np.testing.assert_array_equal(env.observation_space.low, low)
    np.testing.assert_array_equal(env.observation_space.high, high)
    for context in case.contexts:
        observation, info = env.reset(seed=0, options={"context": context})
        assert set(info) == case.reset_info
        assert (info["rm_state"], info["success"]) == (0, False)
        np.testing.assert_array_equal(observation[n : n + q], np.eye(q)[0])
        np.testing.assert_array_equal(observation[-d:], context)
        observation, start = case.to_rm_state_1(env, context)
        np.testing.assert_array_equal(observation[n : n + q], np.eye(q)[1])
        np.testing.assert_allclose(observation[: len(start)], start, rtol=case.rtol)
        np.testing.assert_array_equal(observation[-d:], context)
        assert observation in env.observation_space


# --- Contexts and seeding -------------------------------------------------------------------


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_context_is_drawn_from_the_seed_within_the_bounds(case):
    env = case.base()
    contexts = []
    for seed in range(20):
        observation, _ = env.reset(seed=seed)
        assert np.all(env.context >= case.context_low) and np.all(env.context <= case.context_high)
        np.testing.assert_array_equal(
            observation[-len(env.context) :], env.context.astype(observation.dtype)
        )
        contexts.append(env.context.copy())
    env.reset(seed=0)
    np.testing.assert_array_equal(env.context, contexts[0])
    assert not np.array_equal(contexts[0], contexts[1])
    env.reset(seed=0, options={})
    np.testing.assert_array_equal(env.context, contexts[0])


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_same_seed_gives_the_same_first_observation(case):
    env = make(case, product=True)
    n = case.base_dim
    first = [env.reset(seed=seed)[0] for seed in (0, 0, 1)]
    np.testing.assert_array_equal(first[0], first[1])
    assert np.array_equal(first[0][:n], first[2][:n]) is not case.noisy_reset, "the start"
    d = len(case.context_low)
    assert not np.array_equal(first[0][-d:], first[2][-d:]), "the context is drawn from the seed"
    other = make(case, product=True)
    np.testing.assert_array_equal(other.reset(seed=0)[0], first[0])
    given = [env.reset(seed=7, options={"context": case.contexts[0]})[0] for _ in range(2)]
    np.testing.assert_array_equal(given[0], given[1])


def allowed(case: EnvCase) -> str:
    pairs = zip(case.context_low, case.context_high, strict=True)
    bounds = " × ".join(f"[{low:g}, {high:g}]" for low, high in pairs)
    return f"allowed: shape ({len(case.context_low)},), finite, in {bounds}"


def test_allowed_names_the_bounds_as_written():
    assert allowed(ENVS[0]) == "allowed: shape (2,), finite, in [-4, 4] × [-4, 4]"
    assert allowed(SWIMMER) == "allowed: shape (2,), finite, in [-0.6, 0] × [1, 1.6]"
    assert allowed(HALF_CHEETAH) == "allowed: shape (3,), finite, in [0.5, 4] × [2, 7] × [3.5, 10]"


BAD_CONTEXTS = {
    "two_door": [
        (0.0, 0.0, 0.0), (1.0,), [[0.0, 0.0]], (np.nan, 0.0), (0.0, np.inf), (4.5, 0.0),
        (0, -4.01),
    ],
    "swimmer": [
        (0.0, 1.0, 0.0), (0.0,), [[-0.3, 1.3]], (np.nan, 1.3), (-0.3, np.inf), (0.01, 1.3),
        (-0.61, 1.3), (-0.3, 0.99), (-0.3, 1.61),
    ],
    "halfcheetah": [
        (1.0, 4.0), (1.0, 4.0, 7.0, 0.0), [[1.0, 4.0, 7.0]], (np.nan, 4.0, 7.0),
        (1.0, 4.0, np.inf), (0.49, 4.0, 7.0), (4.01, 4.0, 7.0), (1.0, 1.99, 7.0),
        (1.0, 7.01, 7.0), (1.0, 4.0, 3.49), (1.0, 4.0, 10.01),
    ],
}  # fmt: skip
BAD_CONTEXTS["two_door-supplement"] = BAD_CONTEXTS["two_door"]


@pytest.mark.parametrize(
    ("case", "context"),
    [(case, context) for case in ENVS for context in BAD_CONTEXTS[case.name]],
    ids=str,
)
def test_bad_context_raises(case, context):
    pattern = r"^options\['context'\]: got .*; " + re.escape(allowed(case)) + "$"
    with pytest.raises(ValueError, match=pattern):
        case.base().reset(seed=0, options={"context": context})


@pytest.mark.parametrize("context", ["left", "far", ("x", 4.0, 7.0)], ids=repr)
@pytest.mark.parametrize("case", ENVS, ids=str)
def test_non_numeric_context_raises(case, context):
    pattern = r"^options\['context'\]: got " + re.escape(f"{context!r}; {allowed(case)}") + "$"
    with pytest.raises(ValueError, match=pattern):
        case.base().reset(options={"context": context})


# --- Reward machine and registration ----------------------------------------------------------


@pytest.mark.parametrize(
    ("case", "machine", "mapping"),
    [
        *((case, TWO_DOOR_MACHINE, TWO_DOOR_MAPPING) for case in TWO_DOOR),
        (SWIMMER, SWIMMER_MACHINE, SWIMMER_MAPPING),
        (HALF_CHEETAH, HALF_CHEETAH_MACHINE, HALF_CHEETAH_MAPPING),
    ],
    ids=str,
)
def test_made_env_is_the_env_inside_one_reward_machine_wrapper(case, machine, mapping):
    assert case.cls.reward_machine is machine
    assert case.cls.context_mapping is mapping
    wrapped = make(case, product=True)
    assert wrapped.unwrapped.reward_machine is machine
    layers = []
    while isinstance(wrapped, gymnasium.Wrapper):
        layers.append(wrapped)
        wrapped = wrapped.env
    rm_layers = [layer for layer in layers if isinstance(layer, RewardMachineWrapper)]
    assert len(rm_layers) == 1
    assert rm_layers[0].product is True and rm_layers[0].machine is machine


@pytest.mark.parametrize("case", ENVS, ids=str)
def test_registration_survives_reimport(case):
    import rmsprl.envs

    importlib.reload(rmsprl.envs)
    env_id, max_episode_steps, entry_point = case.registration
    spec = gymnasium.spec(env_id)
    assert spec.max_episode_steps == max_episode_steps
    assert spec.entry_point == entry_point


# --- MuJoCo: the inner env's x, its control cost, the flags --------------------------------------


@pytest.mark.parametrize("case", MUJOCO, ids=str)
def test_x_is_the_inner_envs_x_position(case):
    observation, info = case.base().reset(seed=0, options={"context": case.contexts[0]})
    assert observation[0] == info["x_position"]
    env = make(case)
    observation, info = env.reset(seed=1, options={"context": case.contexts[0]})
    assert observation[0] == info["x_position"] == env.unwrapped.x_position
    for _ in range(5):
        observation, *_, info = env.step(env.action_space.sample())
        assert observation[0] == info["x_position"] == env.unwrapped.inner.data.qpos[0]


@pytest.mark.parametrize("case", MUJOCO, ids=str)
def test_zero_action_is_truncated_at_exactly_max_episode_steps(case):
    env = make(case)
    env.reset(seed=0, options={"context": case.idle_context})
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    truncated_at = []
    for step in range(1, case.max_episode_steps + 1):
        _, reward, terminated, truncated, info = env.step(zero)
        assert not terminated
        if truncated:
            truncated_at.append(step)
    assert truncated_at == [case.max_episode_steps]
    assert reward == 0.0
    assert info["rm_state"] == 0


@pytest.mark.parametrize("case", MUJOCO, ids=str)
def test_reward_is_the_control_cost_alone(case):
    env = case.base()
    env.reset(seed=0, options={"context": case.contexts[0]})
    _, reward, *_, info = env.step(case.push)
    assert reward == float(info["reward_ctrl"]) < 0.0
    assert reward != info["reward_forward"] + info["reward_ctrl"]


@pytest.mark.parametrize("product", [False, True], ids=["plain", "product"])
@pytest.mark.parametrize(
    ("case", "context"),
    [(case, context) for case in MUJOCO for context in case.flag_contexts],
    ids=str,
)
def test_scripted_episode_fires_each_transition_at_its_flag(case, context, product):
    env = make(case, product=product)
    _, info = env.reset(seed=0, options={"context": context})
    assert (info["rm_state"], info["success"]) == (0, False)
    (goal,) = case.cls.reward_machine.goal_states
    control_cost = -case.control_cost_weight * float(np.sum(np.square(case.push)))
    q = env.unwrapped.reward_machine.initial_state
    for i, (x, rm_state, rm_reward) in enumerate(case.flag_script(context)):
        teleport(env, x, case.initial_pose)
        _, reward, terminated, truncated, info = env.step(case.push)
        assert abs(info["x_position"] - x) < case.moves_at_most, "one step from rest barely moves"
        assert info["rm_state"] == rm_state and info["rm_transition"] == (q, rm_state), i
        if rm_reward is None:
            assert reward == float(info["reward_ctrl"]) == pytest.approx(control_cost, 1e-6)
            assert reward < 0.0
        else:
            assert reward == rm_reward
        assert truncated is False
        assert terminated is (rm_state == goal)
        assert info["success"] is (rm_state == goal)
        q = rm_state


def _numbers(model) -> dict[str, Any]:
    """Every numeric array of a MuJoCo model, and its statistics."""
    arrays = {}
    for name in dir(model):
        value = getattr(model, name, None) if not name.startswith("_") else None
        if isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
            arrays[name] = value.copy()
    for name in ("meaninertia", "meanmass", "meansize", "extent", "center"):
        arrays[f"stat.{name}"] = np.array(getattr(model.stat, name))
    return arrays


def test_half_cheetahs_model_without_settotalmass_is_the_compilers_number_for_number():
    """Gymnasium's half_cheetah.xml sets the total mass in its compiler tag, which MuJoCo 4
    deprecates with a warning on every env made; rmsprl compiles it without the attribute and
    scales after: the same model, and the same steps, bit for bit."""
    import mujoco
    from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv

    from rmsprl.envs.mujoco_base import load_model, load_model_env

    path = HalfCheetahEnv().fullpath
    assert 'settotalmass="14"' in Path(path).read_text()
    compiled, loaded = _numbers(mujoco.MjModel.from_xml_path(path)), _numbers(load_model(path))
    assert compiled.keys() == loaded.keys()
    assert [k for k in compiled if not np.array_equal(compiled[k], loaded[k])] == []
    envs = [HalfCheetahEnv(), load_model_env(HalfCheetahEnv)()]
    actions = np.random.default_rng(0).uniform(-1, 1, size=(300, 6))
    states = []
    for env in envs:
        env.reset(seed=3)
        states.append(np.array([env.step(a)[0] for a in actions]))
    assert np.array_equal(states[0], states[1])
