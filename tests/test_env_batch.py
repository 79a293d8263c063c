"""Envs stepped together (rmsprl/envs/batch.py): the two-door grid's vectorised batch gives the
transitions its envs give one at a time, and an evaluation the numbers it gave with them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rmsprl  # noqa: F401  (registers the env ids)
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.envs import TWO_DOOR_ID
from rmsprl.envs import batch as batch_module
from rmsprl.envs.batch import PythonEnvBatch, env_batch
from rmsprl.envs.two_door import (
    ACTION_MAPS,
    FIRST_DOOR_ROW,
    GOAL,
    PUBLISHED_BOX,
    SECOND_DOOR_ROW,
    START,
    SUPPLEMENT_BOX,
    door_column,
)
from rmsprl.envs.two_door_batch import TwoDoorBatch
from rmsprl.loop.evaluation import Evaluator, evaluate_together

BOXES = {"published": PUBLISHED_BOX, "supplement": SUPPLEMENT_BOX}


def make_envs(n, **kwargs):
    return [gym.make(TWO_DOOR_ID, **kwargs) for _ in range(n)]


def waypoints(context, box):
    """Cells a scripted episode visits: through door 1, into the box, through door 2, the goal."""
    d1, d2 = (min(door_column(c), 39) for c in context)
    box_cell = (box["x"][0], box["y"][1])
    return [(d1, FIRST_DOOR_ROW + 1), (d1, FIRST_DOOR_ROW - 1), box_cell,
            (d2, SECOND_DOOR_ROW + 1), (d2, SECOND_DOOR_ROW - 1), GOAL]  # fmt: skip


class ScriptedPolicies:
    """Per env, one of: the scripted path to the goal, uniform random actions, or pacing left
    and right on the start row (an episode that only the time limit ends)."""

    def __init__(self, contexts, box, env, rng):
        self.kinds = ["goal", "random", "pace"] * len(contexts)
        self.paths = [waypoints(c, box) for c in contexts]
        self.positions = [START] * len(contexts)
        self.env, self.rng, self.t = env, rng, 0

    def actions(self):
        out = []
        for i, (x, y) in enumerate(self.positions):
            kind = self.kinds[i]
            if kind == "random":
                out.append(self.rng.uniform(-1.0, 1.0, 1).astype(np.float32))
                continue
            if kind == "pace":
                move = "left" if self.t % 2 else "right"
            else:
                path = self.paths[i]
                while path and path[0] == (x, y):
                    path.pop(0)
                tx, ty = path[0] if path else (x, y)
                move = ("right" if tx > x else "left") if tx != x else ("up" if ty < y else "down")
            out.append(self.env.action_for(move))
        self.t += 1
        return np.stack(out)

    def observe(self, obs):
        # the scaled coordinates back to cells: 0..39 ↔ -4..4
        cells = np.rint((obs[:, :2] + 4.0) / 8.0 * 39).astype(int)
        self.positions = [tuple(c) for c in cells]


@pytest.mark.parametrize("action_map", sorted(ACTION_MAPS))
@pytest.mark.parametrize("box", sorted(BOXES))
@pytest.mark.parametrize("product", [True, False])
def test_the_vectorised_batch_steps_as_its_envs(action_map, box, product):
    """Scripted successes, random deaths at walls and time-outs: every step's observations,
    rewards, ends and successes are the envs' own, finished envs left out as an evaluation
    leaves them out."""
    n, cap = 30, 120
    kwargs = {"action_map": action_map, "box": BOXES[box], "product": product}
    envs = make_envs(n, max_episode_steps=cap, **kwargs)
    batch = env_batch(make_envs(n, max_episode_steps=cap, **kwargs))
    assert isinstance(batch, TwoDoorBatch)
    reference = PythonEnvBatch(envs)
    rng = np.random.default_rng(0)
    contexts = rng.uniform(-4.0, 4.0, (n, 2))
    contexts[:4] = [[-4.0, 4.0], [4.0, -4.0], [0.0, 0.0], [3.9, -3.9]]  # doors at the edges
    seeds = list(range(100, 100 + n))
    obs = batch.reset(seeds, contexts)
    np.testing.assert_array_equal(obs, reference.reset(seeds, contexts))
    policies = ScriptedPolicies(contexts, BOXES[box], envs[0].unwrapped, rng)
    policies.observe(obs)
    active, seen = np.ones(n, bool), set()
    while active.any():
        actions = policies.actions()
        ours, theirs = batch.step(actions, active), reference.step(actions, active)
        for name in ("obs", "rewards", "terminated", "truncated", "success"):
            a, b = getattr(ours, name)[active], getattr(theirs, name)[active]
            np.testing.assert_array_equal(a, b, err_msg=name)
        seen |= {"success"} if ours.success[active].any() else set()
        seen |= {"truncated"} if ours.truncated[active].any() else set()
        seen |= {"died"} if (ours.terminated & ~ours.success)[active].any() else set()
        policies.observe(np.where(active[:, None], ours.obs, 0.0))
        active &= ~(ours.terminated | ours.truncated)
    assert seen == {"success", "truncated", "died"}


def test_action_maps_move_alike_one_at_a_time_and_many_at_once():
    values = np.concatenate(
        [np.linspace(-1.0, 1.0, 20001), [-1.0, -1 / 2, 0.0, 1 / 2, 1.0, -2 / 3, 0.0, 2 / 3]]
    ).astype(np.float32)
    for action_map in ACTION_MAPS.values():
        expected = [action_map.MOVES.index(action_map.move(v)) for v in values]
        clipped = np.clip(values.astype(np.float64), -1.0, 1.0)
        assert action_map.move_indices(clipped).tolist() == expected


def test_a_nan_action_is_refused_as_the_env_refuses_it():
    batch = env_batch(make_envs(2))
    batch.reset([0, 1], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="action: got NaN"):
        batch.step(np.array([[0.0], [np.nan]], np.float32), np.ones(2, bool))
    with pytest.raises(ValueError, match=r"options\['context'\]"):
        batch.reset([0, 1], np.full((2, 2), 9.0))


def test_other_chains_are_stepped_one_at_a_time():
    """An env with a wrapper the batch does not know, or envs of different configs, are
    stepped as they are."""
    wrapped = [gym.wrappers.ClipAction(env) for env in make_envs(2)]
    assert isinstance(env_batch(wrapped), PythonEnvBatch)
    mixed = make_envs(1, action_map="rounded") + make_envs(1, action_map="equal_bins")
    assert isinstance(env_batch(mixed), PythonEnvBatch)
    assert isinstance(env_batch(make_envs(2, max_episode_steps=50)), TwoDoorBatch)


def test_an_evaluation_gives_the_numbers_of_its_envs_stepped_one_by_one(monkeypatch):
    """Three policies' evaluations at once, vectorised and one env at a time: at every step
    the same observations of every episode and the same episodes still running, and in the
    end the same success rates and returns (same contexts, same reset seeds)."""
    target = GaussianContextDistribution.from_covariance([2.0, 2.0], np.eye(2))
    space = gym.spaces.Box(-4.0, 4.0, (2,))

    def make_env():
        return gym.make(TWO_DOOR_ID, product=True, max_episode_steps=300)

    def evaluate(vectorised):
        evaluators = [Evaluator(make_env, target, space, 0.98, 40, seed=7) for _ in range(3)]
        if not vectorised:
            monkeypatch.setattr(batch_module, "VECTORISED", {})
        batch = batch_module.env_batch([env for e in evaluators for env in e.envs])
        assert isinstance(batch, TwoDoorBatch) == vectorised
        rng, seen = np.random.default_rng(3), []

        def act(obs, active):  # up-biased random moves: some episodes reach the goal
            seen.append((obs.copy(), active.copy()))
            return rng.normal(0.45, 0.5, (*obs.shape[:2], 1)).astype(np.float32)

        return evaluate_together(evaluators, act), seen

    (ours, our_steps), (theirs, their_steps) = evaluate(True), evaluate(False)
    assert ours == theirs
    assert len(our_steps) == len(their_steps) > 10
    for (obs_a, active_a), (obs_b, active_b) in zip(our_steps, their_steps, strict=True):
        np.testing.assert_array_equal(active_a, active_b)
        np.testing.assert_array_equal(obs_a[active_a], obs_b[active_b])
    assert len({r["eval_return"] for r in ours}) == 3
    assert all(r["eval_return"] > 0 for r in ours)  # episodes through the first door
