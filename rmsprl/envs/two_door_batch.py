"""The two-door grid with its reward machine and time limit, ``n`` envs stepped as arrays.

What ``gymnasium.make("rmsprl/TwoDoor-v0", ...)`` steps one env at a time (``TwoDoorEnv``,
``RewardMachineWrapper``, ``TimeLimit``), for many envs in a few numpy operations: the same
moves (the env's action map), the same labels (its layout, the doors from each env's
context), the reward machine's transitions, rewards and terminal states as tables built from
the machine itself, the same observations (float32, the one-hot RM state in the product MDP)
and the same truncation. :class:`rmsprl.envs.batch.PythonEnvBatch` is the reference:
``tests/test_env_batch.py`` compares the two transition by transition.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rmsprl.envs.batch import BatchStep, EnvChain
from rmsprl.envs.contexts import context_from_options
from rmsprl.envs.two_door import (
    _SCALED_COORDINATE,
    BOX,
    DOOR1,
    DOOR2,
    DOOR_HALF_WIDTH,
    FIRST_DOOR_ROW,
    GOAL,
    GOAL_REACHED,
    GRID_SIZE,
    MOVE_DELTAS,
    NO_LABELS,
    SECOND_DOOR_ROW,
    START,
    WALL,
    ActionMap,
    TwoDoorEnv,
    TwoDoorLayout,
    action_values,
    door_column,
)
from rmsprl.reward_machines import RewardMachine

# A step's label set, as an index (at most one label holds on a step: TwoDoorLayout.label).
LABELS = (NO_LABELS, WALL, DOOR1, DOOR2, BOX, GOAL_REACHED)
_NONE, _WALL, _DOOR1, _DOOR2, _BOX, _GOAL = range(len(LABELS))


class TwoDoorBatch:
    """``n`` two-door envs of one config (action map, box, reward machine, product
    observations, episode cap), reset to given contexts and stepped together."""

    def __init__(
        self,
        n: int,
        action_map: ActionMap,
        layout: TwoDoorLayout,
        machine: RewardMachine,
        product: bool,
        max_episode_steps: int | None,
    ) -> None:
        self.n = n
        self.product = product
        self.max_episode_steps = max_episode_steps
        self._action_map = action_map
        # The action map's moves as the env's move indices, and their (dx, dy).
        moves = np.array([TwoDoorEnv.MOVES.index(m) for m in action_map.MOVES])
        deltas = np.array([MOVE_DELTAS[m] for m in TwoDoorEnv.MOVES])
        self._dx, self._dy = deltas[moves, 0], deltas[moves, 1]
        self._in_box = np.zeros((GRID_SIZE, GRID_SIZE), dtype=bool)
        self._in_box[np.ix_(layout.box_x, layout.box_y)] = True
        states = range(machine.n_states)
        self._next_state = np.array([[machine.next_state(q, s) for s in LABELS] for q in states])
        self._reward = np.array(
            [[float(machine.reward(q, q_next, default=0.0)) for q_next in states] for q in states]
        )
        self._terminal = np.array([machine.is_terminal(q) for q in states])
        self._goal = np.array([machine.is_goal(q) for q in states])
        self._one_hot = np.eye(machine.n_states, dtype=np.float32)
        self._initial_state = machine.initial_state
        self._low = np.full(2, -4.0)
        self._high = np.full(2, 4.0)
        self._x = np.full(n, START[0])
        self._y = np.full(n, START[1])
        self._q = np.full(n, machine.initial_state)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._doors = np.zeros((n, 2), dtype=np.int64)
        self._contexts = np.zeros((n, 2), dtype=np.float64)

    @classmethod
    def from_chains(cls, chains: Sequence[EnvChain]) -> TwoDoorBatch | None:
        """The batch of these envs, None unless they share one config."""
        first = chains[0]
        config = _config(first)
        if any(_config(c) != config for c in chains[1:]):
            return None
        return cls(len(chains), first.base.action_map, *config[1:])

    def reset(self, seeds: Sequence[int], contexts: np.ndarray) -> np.ndarray:
        """Every env at the start under its context; the seeds, which the env draws only a
        missing context from, are not needed."""
        del seeds
        self.reset_envs(np.arange(self.n), contexts)
        return self._observations()

    def reset_envs(self, indices: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        """The envs of ``indices`` at the start under their contexts (checked as
        ``TwoDoorEnv.reset`` checks ``options["context"]``); their observations."""
        checked = [
            context_from_options({"context": c}, self._low, self._high, None) for c in contexts
        ]
        self._contexts[indices] = checked
        self._doors[indices] = [[door_column(a), door_column(b)] for a, b in checked]
        self._x[indices], self._y[indices] = START
        self._q[indices] = self._initial_state
        self._elapsed[indices] = 0
        return self._observations()[indices]

    def read_chains(self, chains: Sequence[EnvChain]) -> None:
        """Take each env's state from its Python env chain (after a reset or a restore)."""
        for i, chain in enumerate(chains):
            base = chain.base
            self._contexts[i] = base.context
            self._doors[i] = [door_column(c) for c in base.context]
            self._x[i], self._y[i] = base.position
            self._q[i] = chain.machine_wrapper.rm_state
            self._elapsed[i] = 0 if chain.time_limit is None else chain.time_limit._elapsed_steps

    def write_chains(self, chains: Sequence[EnvChain]) -> None:
        """Put each env's state into its Python env chain, which then goes on (or is pickled
        into a checkpoint) as if it had taken every step itself."""
        for i, chain in enumerate(chains):
            base = chain.base
            base.context = self._contexts[i].copy()
            base.position = (int(self._x[i]), int(self._y[i]))
            base._observation_template = np.array([0.0, 0.0, *base.context], dtype=np.float32)
            base._background = None
            chain.machine_wrapper._rm_state = int(self._q[i])
            if chain.time_limit is not None:
                chain.time_limit._elapsed_steps = int(self._elapsed[i])

    def step(self, actions: np.ndarray, active: np.ndarray) -> BatchStep:
        active = np.asarray(active, dtype=bool)
        moves = self._action_map.move_indices(action_values(np.asarray(actions)[active]))
        x, y = self._x[active], self._y[active]
        # TwoDoorEnv.step: one cell, staying put at the grid's edge
        next_x, next_y = x + self._dx[moves], y + self._dy[moves]
        off = (next_x < 0) | (next_x >= GRID_SIZE) | (next_y < 0) | (next_y >= GRID_SIZE)
        next_x, next_y = np.where(off, x, next_x), np.where(off, y, next_y)
        # TwoDoorLayout.label, in its order of precedence
        doors = self._doors[active]
        label = np.full(len(x), _NONE)
        first, second = next_y == FIRST_DOOR_ROW, next_y == SECOND_DOOR_ROW
        through = np.abs(next_x - np.where(first, doors[:, 0], doors[:, 1])) <= DOOR_HALF_WIDTH
        label[first] = np.where(through[first], _DOOR1, _WALL)
        label[second] = np.where(through[second], _DOOR2, _WALL)
        rest = ~(first | second)
        box = rest & self._in_box[next_x, next_y]
        label[box] = _BOX
        label[rest & ~box & (next_x == GOAL[0]) & (next_y == GOAL[1])] = _GOAL
        # RewardMachineWrapper.step and TimeLimit.step
        q = self._q[active]
        q_next = self._next_state[q, label]
        elapsed = self._elapsed[active] + 1
        self._x[active], self._y[active], self._q[active] = next_x, next_y, q_next
        self._elapsed[active] = elapsed

        rewards = np.zeros(self.n)
        terminated, truncated, success = (np.zeros(self.n, dtype=bool) for _ in range(3))
        transitions = np.zeros((self.n, 2), dtype=np.int64)
        rewards[active] = self._reward[q, q_next]
        terminated[active] = self._terminal[q_next]
        success[active] = self._goal[q_next]
        transitions[active, 0], transitions[active, 1] = q, q_next
        if self.max_episode_steps is not None:
            truncated[active] = elapsed >= self.max_episode_steps
        obs = self._observations()
        return BatchStep(obs, rewards, terminated, truncated, success, transitions)

    def _observations(self) -> np.ndarray:
        """``[x, y]`` scaled, the one-hot RM state in the product MDP, the context (float32)."""
        position = np.stack([_SCALED_COORDINATE[self._x], _SCALED_COORDINATE[self._y]], axis=1)
        parts = [position, self._one_hot[self._q]] if self.product else [position]
        return np.concatenate([*parts, self._contexts.astype(np.float32)], axis=1)


def _config(chain: EnvChain) -> tuple:
    """What envs of one batch must share (the action map compared by its class)."""
    base, wrapper = chain.base, chain.machine_wrapper
    return (
        type(base.action_map),
        base.layout,
        wrapper.machine,
        wrapper.product,
        chain.max_episode_steps,
    )
