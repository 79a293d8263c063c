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
    TwoDoorLayout,
    action_values,
    door_columns,
)
from rmsprl.reward_machines import RewardMachine

# A step's label set, as an index (at most one label holds on a step: TwoDoorLayout.label).
LABELS = (NO_LABELS, WALL, DOOR1, DOOR2, BOX, GOAL_REACHED)
_NONE, _WALL, _DOOR1, _DOOR2, _BOX, _GOAL = range(len(LABELS))


class TwoDoorBatch:
    """``n`` two-door envs of one config (action map, box, reward machine, product
    observations, episode cap), reset to given contexts and stepped together.

    An env's position is its cell, ``x * GRID_SIZE + y``; a move is a lookup in a table of
    every cell's neighbours, a step's label one in the env's own table of every cell's label
    (made at reset, its doors from its context).
    """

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
        # TwoDoorEnv.step: each cell's neighbour per move of the map (staying put at the edge)
        x, y = np.divmod(np.arange(GRID_SIZE * GRID_SIZE), GRID_SIZE)
        moved = []
        for move in action_map.MOVES:
            dx, dy = MOVE_DELTAS[move]
            nx, ny = x + dx, y + dy
            off = (nx < 0) | (nx >= GRID_SIZE) | (ny < 0) | (ny >= GRID_SIZE)
            moved.append(np.where(off, x, nx) * GRID_SIZE + np.where(off, y, ny))
        self._moved = np.stack(moved, axis=1)
        # TwoDoorLayout.label of every cell off the door rows (theirs depend on the context)
        self._fixed_labels = np.full(GRID_SIZE * GRID_SIZE, _NONE, dtype=np.int8)
        in_box = np.isin(x, layout.box_x) & np.isin(y, layout.box_y)
        self._fixed_labels[in_box] = _BOX
        self._fixed_labels[GOAL[0] * GRID_SIZE + GOAL[1]] = _GOAL
        self._cell_position = np.stack(
            [_SCALED_COORDINATE[x], _SCALED_COORDINATE[y]], axis=1
        )  # each cell's [x, y] observation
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
        self._start = START[0] * GRID_SIZE + START[1]
        self._rows = np.arange(n)
        self._cell = np.full(n, self._start)
        self._q = np.full(n, machine.initial_state)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._contexts = np.zeros((n, 2), dtype=np.float64)
        self._labels = np.tile(self._fixed_labels, (n, 1))
        q_columns = machine.n_states if product else 0
        self._obs = np.zeros((n, 2 + q_columns + 2), dtype=np.float32)
        self._obs_q = slice(2, 2 + q_columns)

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
        self.reset_envs(self._rows, contexts)
        return self._obs.copy()

    def reset_envs(self, indices: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        """The envs of ``indices`` at the start under their contexts (checked as
        ``TwoDoorEnv.reset`` checks ``options["context"]``); their observations."""
        checked = [
            context_from_options({"context": c}, self._low, self._high, None) for c in contexts
        ]
        self._place(indices, np.array(checked), np.full(len(indices), self._start),
                    np.full(len(indices), self._initial_state), 0)  # fmt: skip
        return self._obs[indices]

    def _place(self, indices, contexts, cells, states, elapsed) -> None:
        """Set the envs of ``indices``: their contexts (and so their doors), cells, RM states."""
        self._contexts[indices] = contexts
        self._cell[indices], self._q[indices], self._elapsed[indices] = cells, states, elapsed
        labels = np.tile(self._fixed_labels, (len(indices), 1))
        columns = np.arange(GRID_SIZE)
        for k, (row, through, wall) in enumerate(
            ((FIRST_DOOR_ROW, _DOOR1, _WALL), (SECOND_DOOR_ROW, _DOOR2, _WALL))
        ):
            doors = door_columns(contexts[:, k])
            opening = np.abs(columns[None, :] - doors[:, None]) <= DOOR_HALF_WIDTH
            labels[:, columns * GRID_SIZE + row] = np.where(opening, through, wall)
        self._labels[indices] = labels
        self._obs[indices, :2] = self._cell_position[cells]
        self._obs[indices, self._obs_q] = self._one_hot[states] if self.product else 0.0
        self._obs[indices, -2:] = contexts.astype(np.float32)

    def read_chains(self, chains: Sequence[EnvChain]) -> None:
        """Take each env's state from its Python env chain (after a reset or a restore)."""
        contexts = np.array([c.base.context for c in chains], dtype=np.float64)
        cells = np.array([c.base.position[0] * GRID_SIZE + c.base.position[1] for c in chains])
        states = np.array([c.machine_wrapper.rm_state for c in chains])
        elapsed = [0 if c.time_limit is None else c.time_limit._elapsed_steps for c in chains]
        self._place(np.arange(len(chains)), contexts, cells, states, np.array(elapsed))

    def write_chains(self, chains: Sequence[EnvChain]) -> None:
        """Put each env's state into its Python env chain, which then goes on (or is pickled
        into a checkpoint) as if it had taken every step itself."""
        for i, chain in enumerate(chains):
            base = chain.base
            base.context = self._contexts[i].copy()
            base.position = tuple(int(v) for v in divmod(int(self._cell[i]), GRID_SIZE))
            base._observation_template = np.array([0.0, 0.0, *base.context], dtype=np.float32)
            base._background = None
            chain.machine_wrapper._rm_state = int(self._q[i])
            if chain.time_limit is not None:
                chain.time_limit._elapsed_steps = int(self._elapsed[i])

    def step(self, actions: np.ndarray, active: np.ndarray) -> BatchStep:
        active = np.asarray(active, dtype=bool)
        stepped = slice(None) if active.all() else np.flatnonzero(active)
        moves = self._action_map.move_indices(action_values(np.asarray(actions)[stepped]))
        # TwoDoorEnv.step and its label, RewardMachineWrapper.step, TimeLimit.step
        cells = self._moved[self._cell[stepped], moves]
        label = self._labels[self._rows[stepped], cells]
        q = self._q[stepped].copy()  # a slice would be a view of what is overwritten below
        q_next = self._next_state[q, label]
        elapsed = self._elapsed[stepped] + 1
        self._cell[stepped], self._q[stepped], self._elapsed[stepped] = cells, q_next, elapsed
        self._obs[stepped, :2] = self._cell_position[cells]
        if self.product:
            self._obs[stepped, self._obs_q] = self._one_hot[q_next]

        rewards = np.zeros(self.n)
        terminated, truncated, success = (np.zeros(self.n, dtype=bool) for _ in range(3))
        transitions = np.zeros((self.n, 2), dtype=np.int64)
        rewards[stepped] = self._reward[q, q_next]
        terminated[stepped] = self._terminal[q_next]
        success[stepped] = self._goal[q_next]
        transitions[stepped, 0], transitions[stepped, 1] = q, q_next
        if self.max_episode_steps is not None:
            truncated[stepped] = elapsed >= self.max_episode_steps
        return BatchStep(self._obs.copy(), rewards, terminated, truncated, success, transitions)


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
