"""The pieces between SB3 and the teacher: episode records and evaluation."""

import gymnasium as gym
import numpy as np
import pytest

import rmsprl  # noqa: F401  (registers the env ids)
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.envs.two_door import SUPPLEMENT_BOX, TWO_DOOR_MACHINE, TwoDoorEnv
from rmsprl.errors import ConfigError
from rmsprl.loop.callbacks import IterationLog
from rmsprl.loop.evaluation import Evaluator
from rmsprl.teachers.episodes import CurriculumWrapper, EpisodeBatch

# The supplement's layout: equal action bins, the box at columns 15..19, rows 20..24.
SUPPLEMENT = {"action_map": "equal_bins", "box": SUPPLEMENT_BOX}
UP, LEFT, RIGHT = (TwoDoorEnv(**SUPPLEMENT).action_for(m) for m in ("up", "left", "right"))
# From the start (20, 35) with doors at column 20: door 1, the box, door 2, the goal.
SOLUTION = [UP] * 11 + [LEFT] + [UP] + [RIGHT] + [UP] * 19


def test_wrapper_draws_contexts_and_discounts_from_the_first_step():
    contexts = iter([np.zeros(2), np.array([1.0, -1.0])])
    env = CurriculumWrapper(
        gym.make("rmsprl/TwoDoor-v0", product=True, **SUPPLEMENT),
        lambda: next(contexts),
        TWO_DOOR_MACHINE,
        0.9,
    )
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs[-2:], [0.0, 0.0])
    rewards, steps = [], 0
    for action in SOLUTION:
        _, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        steps += 1
        if terminated:
            break
    assert info["success"] and sorted(r for r in rewards if r) == [1.0, 2.0, 3.0, 4.0]
    (episode,) = env.pop_finished()
    discounts = 0.9 ** np.arange(steps)
    assert episode.discounted_return == pytest.approx(float(discounts @ rewards))
    assert episode.length == steps and episode.success
    index = TWO_DOOR_MACHINE.transition_index
    first_reward_step = next(t for t, r in enumerate(rewards) if r == 1.0)
    assert episode.transition_returns[index[(0, 1)]] == pytest.approx(0.9**first_reward_step)
    assert episode.transition_returns.sum() == pytest.approx(episode.discounted_return)
    assert env.pop_finished() == []
    obs, _ = env.reset()  # an automatic reset (no options) asks the sampler again
    np.testing.assert_array_equal(obs[-2:], [1.0, -1.0])


def test_episode_batch_stacks_and_handles_empty():
    empty = EpisodeBatch.from_episodes([], 2, 12)
    assert len(empty) == 0 and empty.contexts.shape == (0, 2)


class ScriptedPolicy:
    """Plays the solution when the doors are at column 20, and walks into a wall otherwise."""

    def predict(self, obs, deterministic=False):
        self.t = getattr(self, "t", -1) + 1
        actions = []
        for o in obs:
            if np.allclose(o[-2:], 0.0, atol=1e-3):
                actions.append(SOLUTION[self.t] if self.t < len(SOLUTION) else UP)
            else:
                actions.append(LEFT if self.t < 18 else UP)
        return np.array(actions), None


def test_evaluator_uses_fixed_contexts_and_scores_success():
    target = GaussianContextDistribution.from_covariance([0.0, 0.0], 1e-12 * np.eye(2))
    space = gym.spaces.Box(-4.0, 4.0, (2,))
    make_env = lambda: gym.make("rmsprl/TwoDoor-v0", **SUPPLEMENT)  # noqa: E731
    evaluator = Evaluator(make_env, target, space, gamma=0.98, episodes=3, seed=5)
    np.testing.assert_allclose(evaluator.contexts, 0.0, atol=1e-5)
    result = evaluator.evaluate(ScriptedPolicy())
    assert result["eval_success"] == 1.0
    again = Evaluator(make_env, target, space, gamma=0.98, episodes=3, seed=5)
    np.testing.assert_array_equal(again.contexts, evaluator.contexts)
    elsewhere = GaussianContextDistribution.from_covariance([3.0, 3.0], 1e-12 * np.eye(2))
    failing = Evaluator(make_env, elsewhere, space, gamma=0.98, episodes=2, seed=5)
    assert failing.evaluate(ScriptedPolicy())["eval_success"] == 0.0
    with pytest.raises(ConfigError, match="^episodes: "):
        Evaluator(make_env, target, space, gamma=0.98, episodes=0, seed=5)


def test_a_disabled_progress_bar_is_moved_every_256_steps_not_every_step():
    from tqdm import tqdm

    from rmsprl.loop.callbacks import ProgressBarCallback

    bar = tqdm(total=10_000, disable=True)  # progress_bar=false: its own count stays 0
    updates = []
    bar.update = updates.append
    callback = ProgressBarCallback(bar)
    for step in range(1, 1025):
        callback.num_timesteps = step
        callback._on_step()
    assert updates == [256, 256, 256, 256]


def _row(**values):
    return {"iteration": 9, "env_steps": 900, "n_episodes": 3, "train_return": 0.5,
            "teacher_mean_0": 2.0, "teacher_std_0": 1.0, "update_ok": 1.0, **values}  # fmt: skip


def test_the_iteration_log_says_on_target_instead_of_an_unbounded_alpha():
    log = IterationLog(context_dim=1, iterations=10)
    on_target = log.line(_row(kl_to_target=1e-12, alpha=0.96 * 0.5 / 1e-8))
    assert "α n/a (on the target)" in on_target and "e+07" not in on_target
    assert "α 0.0123" in log.line(_row(kl_to_target=2.5, alpha=0.0123))
    assert "α 0.5 (update failed)" in log.line(_row(kl_to_target=2.5, alpha=0.5, update_ok=0.0))


def test_the_iteration_log_shows_a_kl_on_the_target_as_0():
    log = IterationLog(context_dim=1, iterations=10)
    assert "KL→target 0 |" in log.line(_row(kl_to_target=5.92e-12, alpha=1.0))
    assert "KL→target 2.5 |" in log.line(_row(kl_to_target=2.5, alpha=1.0))


def test_a_finished_run_ends_with_a_summary_of_what_moved_and_what_to_do_next():
    from rmsprl.loop.callbacks import run_summary

    first = _row(iteration=1, env_steps=100, teacher_mean_0=0.5, kl_to_target=4.64)
    last = _row(iteration=1, env_steps=1, teacher_mean_0=2.0, kl_to_target=3e-12,
                eval_success=0.75, eval_return=0.123)  # fmt: skip
    text = run_summary([first, last], "out/run", context_dim=1)
    assert text.startswith("Finished: 1 iteration, 1 env step; the context distribution's mean ")
    assert "from (0.50) to (2.00), its KL to the target from 4.64 to 0" in text
    assert "the final evaluation: success 75%, discounted return 0.123" in text
    assert "Files in out/run:" in text and "`rmsprl-play out/run --episodes 5" in text
    many = run_summary([first, _row(iteration=3, env_steps=300)], "r", context_dim=1)
    assert many.startswith("Finished: 3 iterations, 300 env steps;")
    assert "final evaluation" not in many and "KL" not in many  # no eval, no target
    assert "\n" not in text
