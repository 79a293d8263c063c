"""The two-door grid of Case 1: geometry, moves, labels, reward machine, its picture.

What every env promises (checkers, rendering, observations, contexts, seeding, registration):
test_env_contract.py.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import rmsprl  # noqa: F401  (registers the ids)
from rmsprl.envs import TWO_DOOR_ID
from rmsprl.envs.two_door import (
    CELL_PIXELS,
    COLOURS,
    GOAL,
    PUBLISHED_BOX,
    START,
    SUPPLEMENT_BOX,
    TWO_DOOR_MACHINE,
    TWO_DOOR_MAPPING,
    TwoDoorEnv,
    door_column,
    door_columns,
    make_two_door,
)
from rmsprl.errors import ConfigError

CONTEXTS = [(0.0, 0.0), (-2.0, 3.0), (-4.0, 4.0)]
# The supplement's layout (equal action bins, the 5 × 5 box at (15..19, 20..24)), which most
# geometry tests below use; the published env's is the default (and is tested too).
SUPPLEMENT = {"action_map": "equal_bins", "box": SUPPLEMENT_BOX}
PUBLISHED = {"action_map": "rounded", "box": PUBLISHED_BOX}
LAYOUTS = {"supplement": SUPPLEMENT, "published": PUBLISHED}


def horizontal(from_x: int, to_x: int) -> list[str]:
    return ["right" if to_x > from_x else "left"] * abs(to_x - from_x)


def moves_to_goal(context: tuple[float, float], box=SUPPLEMENT_BOX) -> list[str]:
    """A safe route: through door 1, into the box, through door 2, to the goal."""
    first, second = (min(door_column(c), 39) for c in context)
    (box_x, _), (box_top, box_bottom) = box["x"], box["y"]
    moves = horizontal(START[0], first) + ["up"] * 5  # row 35 → door 1 at row 30
    moves += ["up"] * (29 - box_bottom)  # to the row below the box
    moves += horizontal(first, box_x) + ["up"]  # into the box's bottom row
    moves += ["up"] * (box_bottom - box_top + 1)  # to the row above the box
    moves += horizontal(box_x, second) + ["up"] * (box_top - 1 - 10)  # → door 2 at row 10
    moves += ["up"] + horizontal(second, GOAL[0]) + ["up"] * 4  # row 9 → goal (20, 5)
    return moves


def run(env: gymnasium.Env, moves: list[str]) -> list[tuple]:
    """Step through ``moves``; stop early when the episode ends. Returns each step's result."""
    results = []
    for move in moves:
        result = env.step(env.unwrapped.action_for(move))
        results.append(result)
        if result[2] or result[3]:
            break
    return results


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
@pytest.mark.parametrize("context", CONTEXTS)
def test_scripted_route_reaches_the_goal_with_rewards_1_2_3_4(
    context: tuple[float, float], layout: str
) -> None:
    env = make_two_door(product=False, **LAYOUTS[layout])
    env.reset(seed=0, options={"context": context})
    moves = moves_to_goal(context, LAYOUTS[layout]["box"])
    results = run(env, moves)

    assert len(results) == len(moves)
    rewards = [r for _, r, *_ in results]
    assert [r for r in rewards if r != 0.0] == [1.0, 2.0, 3.0, 4.0]
    assert sum(rewards) == 10.0
    states = [info["rm_state"] for *_, info in results]
    visited = [0] + [q for prev, q in zip([0, *states], states, strict=False) if q != prev]
    assert visited == [0, 1, 2, 3, 4]
    assert all(not terminated for _, _, terminated, _, _ in results[:-1])
    _, _, terminated, truncated, info = results[-1]
    assert terminated is True and truncated is False
    assert info["success"] is True
    assert info["rm_transition"] == (3, 4)
    assert env.unwrapped.position == GOAL


def test_rewarded_steps_are_the_rm_transitions() -> None:
    env = make_two_door(**SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    results = run(env, moves_to_goal((0.0, 0.0)))
    rewarded = {info["rm_transition"]: r for _, r, _, _, info in results if r != 0.0}
    assert rewarded == {(0, 1): 1.0, (1, 2): 2.0, (2, 3): 3.0, (3, 4): 4.0}
    labels = [info["labels"] for *_, info in results if info["labels"]]
    assert labels[0] == frozenset({"door1"})
    assert labels[-1] == frozenset({"goal"})


def test_walking_into_the_first_door_row_wall_sinks() -> None:
    env = make_two_door(**SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    results = run(env, ["left"] * 10 + ["up"] * 5)
    assert len(results) == 15
    _, reward, terminated, _, info = results[-1]
    assert info["labels"] == frozenset({"wall"})
    assert (info["rm_state"], terminated, info["success"], reward) == (5, True, False, 0.0)
    assert env.unwrapped.position == (10, 30)


def test_door_edges_are_open_and_the_next_cell_is_wall() -> None:
    for offset, expected_state in ((2, 1), (-2, 1), (3, 5), (-3, 5)):
        env = make_two_door(**SUPPLEMENT)
        env.reset(seed=0, options={"context": (-2.0, 0.0)})  # door 1 centred at column 10
        results = run(env, horizontal(20, 10 + offset) + ["up"] * 5)
        assert results[-1][4]["rm_state"] == expected_state, offset


def test_second_door_opening_without_the_key_sinks() -> None:
    env = make_two_door(**SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    results = run(env, ["up"] * 25)  # straight up column 20 misses the box (columns 15..19)
    assert len(results) == 25
    _, reward, terminated, _, info = results[-1]
    assert env.unwrapped.position == (20, 10)
    assert info["labels"] == frozenset({"door2"})
    assert info["rm_transition"] == (1, 5)
    assert (terminated, info["success"], reward) == (True, False, 0.0)


def test_second_door_wall_without_the_key_sinks() -> None:
    env = make_two_door(**SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    results = run(env, ["up"] * 10 + ["right"] * 10 + ["up"] * 15)
    assert len(results) == 35
    assert results[-1][4]["rm_transition"] == (1, 5)
    assert results[-1][4]["labels"] == frozenset({"wall"})


def test_first_door_wall_after_the_key_sinks() -> None:
    env = make_two_door(**SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    results = run(env, ["up"] * 10 + ["left"] * 3 + ["up"] + ["down"] * 6)
    assert [info["rm_state"] for *_, info in results][-8:] == [1, 2, 2, 2, 2, 2, 2, 5]
    assert results[-1][2] is True


def test_going_back_through_door_1_is_not_rewarded_again() -> None:
    env = make_two_door(**SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    results = run(env, ["up"] * 5 + ["down", "down", "up", "up"])
    assert [r for _, r, *_ in results] == [0, 0, 0, 0, 1, 0, 0, 0, 0]
    assert [info["rm_state"] for *_, info in results][-4:] == [1, 1, 1, 1]
    assert not any(terminated for _, _, terminated, _, _ in results)


def test_safe_policy_is_truncated_at_exactly_4800_steps() -> None:
    env = gymnasium.make(TWO_DOOR_ID, **SUPPLEMENT)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    down = env.unwrapped.action_for("down")
    truncated_at = []
    for step in range(1, 4801):
        _, reward, terminated, truncated, info = env.step(down)
        assert not terminated
        assert reward == 0.0
        if truncated:
            truncated_at.append(step)
    assert truncated_at == [4800]
    assert info["rm_state"] == 0
    assert env.unwrapped.position == (20, 39)


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_off_grid_moves_stay_put(layout: str) -> None:
    env = TwoDoorEnv(**LAYOUTS[layout])
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    for _ in range(6):
        env.step(env.action_for("down"))
    assert env.position == (20, 39)
    for _ in range(25):
        env.step(env.action_for("left"))
    assert env.position == (0, 39)
    for _ in range(45):
        env.step(env.action_for("up"))  # the bare labelled MDP lets walls be crossed
    assert env.position == (0, 0)
    for _ in range(45):
        env.step(env.action_for("right"))
    assert env.position == (39, 0)


def test_equal_action_bins() -> None:
    env = TwoDoorEnv(**SUPPLEMENT)
    bins = {-1.0: "up", -0.75: "up", -0.5: "down", -0.01: "down", 0.0: "left", 0.49: "left"}
    bins.update({0.5: "right", 1.0: "right", 3.0: "right", -3.0: "up"})
    for value, move in bins.items():
        assert env.MOVES[env.move_index(np.array([value], dtype=np.float32))] == move, value


def test_published_action_map_rounds_three_a_half_to_even() -> None:
    """By hand from the published env: u = (a + 1) / 2 is the published Box(0, 1) action,
    act = round(3u) (Python's round), 0: y+1, 1: x+1, 2: y-1, 3: x-1."""
    env = TwoDoorEnv(**PUBLISHED)
    by_u = {
        0.0: "down", 1 / 6: "down",  # 3u = 0.5 rounds to 0
        0.17: "right", 0.3: "right", 0.49: "right",
        0.5: "up",  # 3u = 1.5 rounds to 2 (half to even)
        0.7: "up", 5 / 6: "up",  # 3u = 2.5 rounds to 2
        0.84: "left", 1.0: "left",
    }  # fmt: skip
    for u, move in by_u.items():
        a = np.array([2.0 * u - 1.0])
        assert env.MOVES[env.move_index(a)] == move, u
    # SAC's initial mean action, 0, heads for the doors; actions outside [-1, 1] clip.
    assert env.MOVES[env.move_index(np.array([0.0], dtype=np.float32))] == "up"
    assert env.MOVES[env.move_index(np.array([-5.0]))] == "down"
    assert env.MOVES[env.move_index(np.array([5.0]))] == "left"


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_scripted_actions_make_their_moves(layout: str) -> None:
    env = TwoDoorEnv(**LAYOUTS[layout])
    for index, move in enumerate(env.MOVES):
        action = env.action_for(move)
        assert action.shape == (1,) and action.dtype == np.float32
        assert action in env.action_space
        assert env.move_index(action) == index
    assert env.MOVES == ("up", "down", "left", "right")
    with pytest.raises(ValueError, match="action"):
        env.move_index(np.array([np.nan]))


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_moves_go_in_their_directions(layout: str) -> None:
    env = TwoDoorEnv(**LAYOUTS[layout])
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    expected = {"up": (20, 34), "down": (20, 35), "left": (19, 35), "right": (20, 35)}
    for move, position in expected.items():
        env.step(env.action_for(move))
        assert env.position == position, move


def test_published_moves_land_where_the_published_env_puts_them() -> None:
    """Scripted published actions from the start (20, 35): each act's cell, by hand."""
    env = TwoDoorEnv(**PUBLISHED)
    env.reset(seed=0, options={"context": (0.0, 0.0)})
    landing = []
    for u in (0.0, 0.3, 0.5, 1.0, 0.5, 0.5):  # acts 0, 1, 2, 3, 2, 2
        env.step(np.array([2.0 * u - 1.0], dtype=np.float32))
        landing.append(env.position)
    assert landing == [(20, 36), (21, 36), (21, 35), (20, 35), (20, 34), (20, 33)]


def test_unknown_action_map_and_bad_boxes_are_refused() -> None:
    with pytest.raises(ConfigError, match=r"^action_map: got 'diagonal'; allowed: equal_bins"):
        TwoDoorEnv(action_map="diagonal")
    for box in ({"x": [10, 15]}, {"x": [10, 15], "y": [5, 8]}, {"x": [15, 10], "y": [15, 20]},
                {"x": [10, 40], "y": [15, 20]}, {"x": [10.5, 15], "y": [15, 20]}):  # fmt: skip
        with pytest.raises(ConfigError, match=r"^box: got .*; allowed: \{x: \[first, last\]"):
            TwoDoorEnv(box=box)


def test_door_columns() -> None:
    assert door_column(-4.0) == 0
    assert door_column(0.0) == 20
    assert door_column(4.0) == 40
    assert door_column(-2.0) == 10
    assert door_column(3.0) == 35
    assert door_column(-3.5) == 3  # exactly 2.5: halves round up, not to even
    assert door_column(-2.5) == 8


def test_door_columns_of_many_positions_are_each_positions_column() -> None:
    # every half-way point between columns (where rounding decides) and its float neighbours,
    # and random positions
    halves = -4.0 + (np.arange(41) + 0.5) * 0.2
    around = np.concatenate([np.nextafter(halves, -np.inf), halves, np.nextafter(halves, np.inf)])
    positions = np.concatenate([around, np.random.default_rng(0).uniform(-4, 4, 1000), [-4, 4]])
    assert door_columns(positions).tolist() == [door_column(p) for p in positions]


def test_labels_follow_the_geometry() -> None:
    label = TwoDoorEnv(**SUPPLEMENT).label
    at = (20, 20)
    context = np.array([-4.0, 4.0])  # door 1 over columns 0..2, door 2 over columns 38..39
    assert label(at, 0, (0, 30), context) == frozenset({"door1"})
    assert label(at, 0, (2, 30), context) == frozenset({"door1"})
    assert label(at, 0, (3, 30), context) == frozenset({"wall"})
    assert label(at, 0, (39, 10), context) == frozenset({"door2"})
    assert label(at, 0, (38, 10), context) == frozenset({"door2"})
    assert label(at, 0, (37, 10), context) == frozenset({"wall"})
    assert label(at, 0, (15, 20), context) == frozenset({"box"})
    assert label(at, 0, (19, 24), context) == frozenset({"box"})
    assert label(at, 0, (20, 24), context) == frozenset()
    assert label(at, 0, (14, 22), context) == frozenset()
    assert label(at, 0, (17, 25), context) == frozenset()
    assert label(at, 0, GOAL, context) == frozenset({"goal"})
    assert label(at, 0, (20, 6), context) == frozenset()
    assert label(at, 0, START, context) == frozenset()


def test_published_box_is_six_by_six_at_columns_10_to_15_rows_15_to_20() -> None:
    """By hand from the published env: chest context −2 → column round(2/8·40) = 10, chest
    corners (10, 20) and (10 + 5, 20 − 5), a cell inside when 10 <= x <= 15, 15 <= y <= 20."""
    label = TwoDoorEnv(**PUBLISHED).label
    context = np.zeros(2)
    inside = {(x, y) for x in range(40) for y in range(11, 30) if label((0, 0), 0, (x, y), context)}
    assert inside == {(x, y) for x in range(10, 16) for y in range(15, 21)}
    assert TwoDoorEnv().layout == TwoDoorEnv(**PUBLISHED).layout  # the env's default


def test_observation_is_scaled_position_then_context() -> None:
    env = TwoDoorEnv(**SUPPLEMENT)
    observation, info = env.reset(seed=0, options={"context": (-2.0, 3.0)})
    assert info == {}
    assert observation.dtype == np.float32 and observation.shape == (4,)
    np.testing.assert_allclose(observation, [20 / 39 * 8 - 4, 35 / 39 * 8 - 4, -2.0, 3.0], 1e-6)
    for _ in range(25):
        observation, *_ = env.step(env.action_for("left"))
    np.testing.assert_allclose(observation[:2], [-4.0, 35 / 39 * 8 - 4], 1e-6)
    assert observation in env.observation_space
    np.testing.assert_array_equal(env.context, [-2.0, 3.0])
    assert env.context.dtype == np.float64


def test_context_action_and_observation_spaces() -> None:
    env = TwoDoorEnv(**SUPPLEMENT)
    assert env.context_space == gymnasium.spaces.Box(-4, 4, (2,), np.float32)
    assert env.action_space == gymnasium.spaces.Box(-1, 1, (1,), np.float32)
    assert env.observation_space == gymnasium.spaces.Box(-4, 4, (4,), np.float32)


def test_two_door_machine() -> None:
    machine = TWO_DOOR_MACHINE
    assert machine.rm_transitions == (
        (0, 0), (0, 1), (0, 5), (1, 1), (1, 2), (1, 5),
        (2, 2), (2, 3), (2, 5), (3, 3), (3, 4), (3, 5),
    )  # fmt: skip
    assert machine.goal_states == {4} and machine.sink_states == {5}
    assert machine.next_state(1, frozenset({"door2"})) == 5
    assert machine.next_state(2, frozenset({"door2"})) == 3
    assert machine.next_state(0, frozenset({"box"})) == 0
    assert len(machine.state_names) == 6


def test_two_door_mapping_is_the_supplements_f() -> None:
    assert TWO_DOOR_MAPPING.as_dict() == {
        (0, 0): (), (0, 1): (0,), (0, 5): (0,), (1, 1): (0,), (1, 2): (), (1, 5): (0,),
        (2, 2): (0,), (2, 3): (1,), (2, 5): (0, 1), (3, 3): (0, 1), (3, 4): (), (3, 5): (0, 1),
    }  # fmt: skip
    assert TWO_DOOR_MAPPING.context_dim == 2


def cell_pixel(frame: np.ndarray, x: int, y: int) -> tuple[int, ...]:
    centre = CELL_PIXELS // 2
    return tuple(frame[y * CELL_PIXELS + centre, x * CELL_PIXELS + centre])


def test_the_frame_draws_each_cell_in_its_colour() -> None:
    env = gymnasium.make(TWO_DOOR_ID, render_mode="rgb_array", **SUPPLEMENT)
    env.reset(seed=0, options={"context": (-2.0, 3.0)})
    run(env, ["up", "up", "left"])
    frame = env.render()
    assert frame.dtype == np.uint8
    assert frame.shape == (40 * CELL_PIXELS, 40 * CELL_PIXELS, 3)
    assert cell_pixel(frame, 19, 33) == COLOURS["agent"]
    assert cell_pixel(frame, 10, 30) == COLOURS["door"]
    assert cell_pixel(frame, 35, 10) == COLOURS["door"]
    assert cell_pixel(frame, 20, 30) == COLOURS["wall"]
    assert cell_pixel(frame, 17, 22) == COLOURS["box"]
    assert cell_pixel(frame, *GOAL) == COLOURS["goal"]
    assert cell_pixel(frame, 30, 15) == COLOURS["floor"]
    used = ("agent", "door", "wall", "box", "goal", "floor")
    assert len({COLOURS[name] for name in used}) == len(used)

    run(env, ["right"])
    assert cell_pixel(env.render(), 20, 33) == COLOURS["agent"]
    assert cell_pixel(env.render(), 19, 33) == COLOURS["floor"]
