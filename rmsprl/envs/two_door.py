"""Case 1 of the supplement: the two-door grid world, its reward machine and its mapping F."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from gymnasium import spaces

from rmsprl.envs.contexts import context_from_options
from rmsprl.errors import ConfigError
from rmsprl.reward_machines import ContextMapping, RewardMachine, RewardMachineWrapper
from rmsprl.reward_machines.probe import ProbeSet

if TYPE_CHECKING:
    from rmsprl.reward_machines.derive import ProbeSettings

GRID_SIZE = 40
START = (20, 35)
GOAL = (20, 5)
FIRST_DOOR_ROW = 30
SECOND_DOOR_ROW = 10
DOOR_HALF_WIDTH = 2
CONTEXT_LOW = -4.0
CONTEXT_HIGH = 4.0

# Each move as (dx, dy); y counts rows from the top, so "up" heads for the doors and the goal.
MOVE_DELTAS = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}

# The door rows, the box rows and the goal row are disjoint, so a step has at most one label.
NO_LABELS: frozenset[str] = frozenset()
WALL = frozenset({"wall"})
DOOR1 = frozenset({"door1"})
DOOR2 = frozenset({"door2"})
BOX = frozenset({"box"})
GOAL_REACHED = frozenset({"goal"})

TWO_DOOR_MACHINE = RewardMachine(
    n_states=6,
    initial_state=0,
    goal_states=frozenset({4}),
    sink_states=frozenset({5}),
    transitions=(
        (0, "wall", 5),
        (0, "door1", 1),
        (1, "wall", 5),
        (1, "door2", 5),  # onto the second door's row without the key: dies
        (1, "box", 2),
        (2, "wall", 5),
        (2, "door2", 3),
        (3, "wall", 5),
        (3, "goal", 4),
    ),
    rewards={(0, 1): 1.0, (1, 2): 2.0, (2, 3): 3.0, (3, 4): 4.0},
    state_names=("start room", "through door 1", "key", "through door 2", "goal", "sink"),
)

TWO_DOOR_MAPPING = ContextMapping(
    {
        (0, 0): (),
        (0, 1): (0,),
        (0, 5): (0,),
        (1, 1): (0,),
        (1, 2): (),
        (1, 5): (0,),
        (2, 2): (0,),
        (2, 3): (1,),
        (2, 5): (0, 1),
        (3, 3): (0, 1),
        (3, 4): (),
        (3, 5): (0, 1),
    },
    machine=TWO_DOOR_MACHINE,
    context_dim=2,
)

CELL_PIXELS = 8
COLOURS: dict[str, tuple[int, int, int]] = {
    "floor": (245, 245, 245),
    "grid": (222, 222, 222),
    "wall": (60, 60, 60),
    "door": (140, 200, 255),
    "box": (255, 160, 20),
    "goal": (40, 170, 70),
    "start": (200, 200, 200),
    "agent": (220, 30, 60),
}

# Scaled coordinate of each grid index: 0..39 → -4..4.
_SCALED_COORDINATE = (np.arange(GRID_SIZE) / (GRID_SIZE - 1) * 8.0 - 4.0).astype(np.float32)


def door_column(position: float) -> int:
    """The centre column of a door at horizontal context position ``position`` ∈ [-4, 4].

    ``round((c + 4) / 8 · 40)`` of SPEC §3, rounding halves up so that the map is monotone;
    the result lies in 0..40 (a door at 40 is partly off the grid).
    """
    span = CONTEXT_HIGH - CONTEXT_LOW
    return math.floor((position - CONTEXT_LOW) / span * GRID_SIZE + 0.5)


def door_columns(positions: np.ndarray) -> np.ndarray:
    """:func:`door_column` of each of ``positions`` (float64), in the same arithmetic."""
    span = CONTEXT_HIGH - CONTEXT_LOW
    return np.floor((positions - CONTEXT_LOW) / span * GRID_SIZE + 0.5).astype(np.intp)


def in_opening(x: int, centre: int) -> bool:
    """Whether column ``x`` of a door row lies in the door centred at ``centre``."""
    return abs(x - centre) <= DOOR_HALF_WIDTH


NAN_ACTION = "action: got NaN; expected a value in [-1, 1]"


def _action_value(action: Any) -> float:
    value = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
    if math.isnan(value):
        raise ValueError(NAN_ACTION)
    return min(max(value, -1.0), 1.0)


def action_values(actions: np.ndarray) -> np.ndarray:
    """:func:`_action_value` of each row of ``actions`` (``[n, ...]``, its first entry)."""
    values = np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)[:, 0]
    if np.isnan(values).any():
        raise ValueError(NAN_ACTION)
    return np.minimum(np.maximum(values, -1.0), 1.0)


class ActionMap:
    """How SAC's 1-D action in [-1, 1] picks one of the four moves (values outside clip)."""

    MOVES: tuple[str, ...] = ()

    def move(self, action: Any) -> str:
        """The move (a key of ``MOVE_DELTAS``) that ``action`` makes."""
        raise NotImplementedError

    def move_indices(self, values: np.ndarray) -> np.ndarray:
        """The moves (indices into ``MOVES``) of clipped action values (:func:`action_values`),
        as :meth:`move` makes them, for many at once."""
        raise NotImplementedError

    def action_for(self, move: str) -> np.ndarray:
        """An action that makes ``move``, well inside its interval (for scripted episodes)."""
        raise NotImplementedError


class EqualBins(ActionMap):
    """The supplement's map: four equal bins of [-1, 1], for up, down, left, right."""

    MOVES = ("up", "down", "left", "right")

    def move(self, action: Any) -> str:
        return self.MOVES[min(int((_action_value(action) + 1.0) * 2.0), 3)]

    def move_indices(self, values: np.ndarray) -> np.ndarray:
        return np.minimum(np.floor((values + 1.0) * 2.0), 3).astype(np.intp)

    def action_for(self, move: str) -> np.ndarray:
        return np.array([-0.75 + 0.5 * self.MOVES.index(move)], dtype=np.float32)


class RoundedActions(ActionMap):
    """The published env's map: ``round(3·u)`` of ``u = (a + 1) / 2`` ∈ [0, 1].

    The published action space is the box [0, 1], which SB3 reaches through the same affine
    map from SAC's [-1, 1]; Python's ``round`` rounds halves to even, so the moves' intervals of
    ``u`` are [0, 1/6], (1/6, 1/2), [1/2, 5/6], (5/6, 1] for away from the doors (down), right,
    toward them (up), left. SAC's initial mean action, 0, is u = 1/2: toward the first door.
    """

    MOVES = ("down", "right", "up", "left")
    _CENTRES = (-5.0 / 6.0, -1.0 / 3.0, 1.0 / 3.0, 5.0 / 6.0)

    def move(self, action: Any) -> str:
        return self.MOVES[round(3.0 * (_action_value(action) + 1.0) / 2.0)]

    def move_indices(self, values: np.ndarray) -> np.ndarray:
        return np.rint(3.0 * (values + 1.0) / 2.0).astype(np.intp)  # halves to even, as round

    def action_for(self, move: str) -> np.ndarray:
        return np.array([self._CENTRES[self.MOVES.index(move)]], dtype=np.float32)


# env.action_map: the published code's map (protocol=published) and the supplement's.
ACTION_MAPS: dict[str, ActionMap] = {"rounded": RoundedActions(), "equal_bins": EqualBins()}

# env.box: the cells of the box, both ends inclusive, as the published env (chest context −2:
# columns 10..15, rows 15..20) and the supplement (5 × 5, top-left corner (15, 20)) place it.
PUBLISHED_BOX = {"x": (10, 15), "y": (15, 20)}
SUPPLEMENT_BOX = {"x": (15, 19), "y": (20, 24)}


@dataclass(frozen=True)
class TwoDoorLayout:
    """Where the box lies: the one part of the grid's geometry an env config chooses.

    Its :meth:`label` is the labelling function L_c(s, a, s'), a pure function of its
    arguments given the layout, which is fixed when the env is built.
    """

    box_x: range
    box_y: range

    @classmethod
    def from_box(cls, box: Mapping[str, Sequence[int]]) -> TwoDoorLayout:
        """From ``{"x": [first, last], "y": [first, last]}`` (cells, both ends inclusive).

        The box must lie on the grid strictly between the two door rows (so off the start and
        the goal), so that a step has at most one label.
        """
        allowed = (
            "allowed: {x: [first, last], y: [first, last]}, integer cells with first <= last, "
            f"on the {GRID_SIZE}x{GRID_SIZE} grid, rows strictly between the door rows "
            f"{SECOND_DOOR_ROW} and {FIRST_DOOR_ROW}"
        )
        try:
            (x0, x1), (y0, y1) = box["x"], box["y"]
            cells = [operator.index(v) for v in (x0, x1, y0, y1)]
        except (KeyError, TypeError, ValueError):
            raise ConfigError("box", f"got {box!r}; {allowed}") from None
        x0, x1, y0, y1 = cells
        if not (0 <= x0 <= x1 < GRID_SIZE and SECOND_DOOR_ROW < y0 <= y1 < FIRST_DOOR_ROW):
            raise ConfigError("box", f"got {{'x': [{x0}, {x1}], 'y': [{y0}, {y1}]}}; {allowed}")
        return cls(range(x0, x1 + 1), range(y0, y1 + 1))

    def label(
        self, state: tuple[int, int], action: int, next_state: tuple[int, int], context: np.ndarray
    ) -> frozenset[str]:
        """The propositions that hold on this step; only ``next_state`` and the context matter."""
        x, y = next_state
        if y == FIRST_DOOR_ROW:
            return DOOR1 if in_opening(x, door_column(context[0])) else WALL
        if y == SECOND_DOOR_ROW:
            return DOOR2 if in_opening(x, door_column(context[1])) else WALL
        if x in self.box_x and y in self.box_y:
            return BOX
        if next_state == GOAL:
            return GOAL_REACHED
        return NO_LABELS


class TwoDoorEnv(gymnasium.Env):
    """The labelled contextual MDP of Case 1, without the reward machine.

    Reward is 0 every step and the env never terminates by itself: the reward machine gives the
    rewards and ends episodes (walls and the door rows are only labelled here), and the step cap
    is the TimeLimit of the registration. The action is a 1-D box in [-1, 1] because SAC needs
    a continuous action; ``action_map`` (a key of :data:`ACTION_MAPS`) turns it into one of
    ``MOVES``, and ``box`` places the box (:meth:`TwoDoorLayout.from_box`). The defaults are
    the published env's (``protocol=published``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    MOVES = ("up", "down", "left", "right")
    reward_machine = TWO_DOOR_MACHINE
    context_mapping = TWO_DOOR_MAPPING

    def __init__(
        self,
        render_mode: str | None = None,
        action_map: str = "rounded",
        box: Mapping[str, Sequence[int]] = PUBLISHED_BOX,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode: got {render_mode!r}; allowed: None, "
                + ", ".join(map(repr, self.metadata["render_modes"]))
            )
        if action_map not in ACTION_MAPS:
            raise ConfigError(
                "action_map", f"got {action_map!r}; allowed: {', '.join(sorted(ACTION_MAPS))}"
            )
        self.render_mode = render_mode
        self.action_map = ACTION_MAPS[action_map]
        self.layout = TwoDoorLayout.from_box(box)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(CONTEXT_LOW, CONTEXT_HIGH, shape=(4,), dtype=np.float32)
        self.context_space = spaces.Box(CONTEXT_LOW, CONTEXT_HIGH, shape=(2,), dtype=np.float32)
        self.context = np.zeros(2, dtype=np.float64)
        self.position: tuple[int, int] = START
        self._observation_template = np.zeros(4, dtype=np.float32)
        self._background: np.ndarray | None = None

    def action_for(self, move: str) -> np.ndarray:
        """An action that makes ``move`` (one of ``MOVES``) under this env's action map."""
        return self.action_map.action_for(move)

    def move_index(self, action: Any) -> int:
        """The move (index into ``MOVES``) that ``action`` makes; values outside [-1, 1] clip."""
        return self.MOVES.index(self.action_map.move(action))

    @property
    def label(self) -> Callable[..., frozenset[str]]:
        """The labelling function L_c(s, a, s') of this env's layout (a pure function)."""
        return self.layout.label

    def _context_from(self, options: dict[str, Any] | None) -> np.ndarray:
        return context_from_options(
            options, self.context_space.low, self.context_space.high, self.np_random
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at (20, 35) under ``options["context"]``, or a uniformly drawn context."""
        super().reset(seed=seed)
        self.context = self._context_from(options)
        self.position = START
        self._observation_template = np.array([0.0, 0.0, *self.context], dtype=np.float32)
        self._background = None
        return self._observation(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move one cell (staying put at the grid's edge) and emit the step's labels."""
        move = self.move_index(action)
        x, y = self.position
        dx, dy = MOVE_DELTAS[self.MOVES[move]]
        next_x, next_y = x + dx, y + dy
        if not (0 <= next_x < GRID_SIZE and 0 <= next_y < GRID_SIZE):
            next_x, next_y = x, y
        next_state = (next_x, next_y)
        labels = self.label(self.position, move, next_state, self.context)
        self.position = next_state
        return self._observation(), 0.0, False, False, {"labels": labels}

    def _observation(self) -> np.ndarray:
        observation = self._observation_template.copy()
        observation[0] = _SCALED_COORDINATE[self.position[0]]
        observation[1] = _SCALED_COORDINATE[self.position[1]]
        return observation

    def render(self) -> np.ndarray | None:
        """An RGB image of the grid (``CELL_PIXELS`` per cell) in ``rgb_array`` mode."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; make the env with render_mode='rgb_array'"
            )
            return None
        if self._background is None:
            self._background = self._draw_background()
        frame = self._background.copy()
        self._paint(frame, *self.position, COLOURS["agent"], margin=1)
        return frame

    def probe_set(self, settings: ProbeSettings) -> ProbeSet:
        """Every cell and move of the grid, moved by the env itself; the doors at every column
        (:mod:`rmsprl.reward_machines.derive` derives and checks F on these)."""
        self.reset(seed=settings.seed)
        start = self.position
        steps = []
        for y in range(GRID_SIZE):
            for x in range(GRID_SIZE):
                for move, name in enumerate(self.MOVES):
                    self.position = (x, y)
                    self.step(self.action_for(name))
                    steps.append(((x, y), move, self.position))
        positions = door_positions()
        low = self.context_space.low.astype(np.float64)
        high = self.context_space.high.astype(np.float64)

        def describe(step: tuple[Any, Any, Any]) -> str:
            s, move, s_next = step
            return f"s={s} a={self.MOVES[move]} s'={s_next}"

        return ProbeSet(
            steps=tuple(steps),
            low=low,
            high=high,
            sweep_values=tuple(positions for _ in range(low.size)),
            start=start,
            describe=describe,
        )

    def _draw_background(self) -> np.ndarray:
        cells = np.empty((GRID_SIZE, GRID_SIZE, 3), dtype=np.uint8)
        cells[:] = COLOURS["floor"]
        columns = np.arange(GRID_SIZE)
        for row, coordinate in ((FIRST_DOOR_ROW, 0), (SECOND_DOOR_ROW, 1)):
            opening = np.abs(columns - door_column(self.context[coordinate])) <= DOOR_HALF_WIDTH
            cells[row, opening] = COLOURS["door"]
            cells[row, ~opening] = COLOURS["wall"]
        box_x, box_y = self.layout.box_x, self.layout.box_y
        cells[box_y.start : box_y.stop, box_x.start : box_x.stop] = COLOURS["box"]
        cells[START[1], START[0]] = COLOURS["start"]
        cells[GOAL[1], GOAL[0]] = COLOURS["goal"]
        frame = np.repeat(np.repeat(cells, CELL_PIXELS, axis=0), CELL_PIXELS, axis=1)
        floor = np.all(frame == COLOURS["floor"], axis=-1)
        grid_line = np.zeros(frame.shape[:2], dtype=bool)
        grid_line[::CELL_PIXELS, :] = True
        grid_line[:, ::CELL_PIXELS] = True
        frame[floor & grid_line] = COLOURS["grid"]
        return frame

    @staticmethod
    def _paint(
        frame: np.ndarray, x: int, y: int, colour: tuple[int, int, int], margin: int = 0
    ) -> None:
        top, left = y * CELL_PIXELS + margin, x * CELL_PIXELS + margin
        size = CELL_PIXELS - 2 * margin
        frame[top : top + size, left : left + size] = colour


def door_positions() -> np.ndarray:
    """One context value per door column: the middle of the values ``door_column`` maps there.

    Sweeping a door coordinate over these puts the door, and so each of its edges, at every
    column the context bounds allow.
    """
    fine = np.linspace(CONTEXT_LOW, CONTEXT_HIGH, 1601)
    columns = np.array([door_column(c) for c in fine])
    return np.array([np.median(fine[columns == k]) for k in np.unique(columns)])


def make_two_door(
    product: bool = False,
    render_mode: str | None = None,
    action_map: str = "rounded",
    box: Mapping[str, Sequence[int]] = PUBLISHED_BOX,
) -> gymnasium.Env:
    """The two-door env with its reward machine; ``product=True`` gives the product MDP."""
    env = TwoDoorEnv(render_mode=render_mode, action_map=action_map, box=box)
    return RewardMachineWrapper(env, TWO_DOOR_MACHINE, product=product)
