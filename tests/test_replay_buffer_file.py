"""A checkpoint's replay buffer holds its filled rows only and comes back equal to the saved one."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
from conftest import resumable
from stable_baselines3.common.buffers import ReplayBuffer

from rmsprl.app.build import build_runner
from rmsprl.rundir.checkpoint import latest_checkpoint, read_checkpoint
from rmsprl.rundir.replay_buffer import filled_rows, load_replay_buffer, save_replay_buffer

CAPACITY = 50_000
OBS = gym.spaces.Box(-1.0, 1.0, (19,), np.float32)
ACT = gym.spaces.Box(-1.0, 1.0, (6,), np.float32)


def filled(n: int, optimize_memory_usage: bool = False) -> ReplayBuffer:
    """A buffer of CAPACITY slots after ``n`` random transitions (some ended, some timed out)."""
    buffer = ReplayBuffer(
        CAPACITY,
        OBS,
        ACT,
        device="cpu",
        optimize_memory_usage=optimize_memory_usage,
        handle_timeout_termination=not optimize_memory_usage,
    )
    rng = np.random.default_rng(0)
    for _ in range(n):
        done = rng.random(1) < 0.1
        buffer.add(
            rng.random((1, 19), np.float32),
            rng.random((1, 19), np.float32),
            rng.random((1, 6), np.float32),
            rng.random(1, np.float32),
            done,
            [{"TimeLimit.truncated": bool(done[0] and rng.random() < 0.5)}],
        )
    return buffer


def bytes_per_row(buffer: ReplayBuffer) -> int:
    """One slot's bytes over all of the buffer's arrays."""
    return sum(v[0].nbytes for v in vars(buffer).values() if isinstance(v, np.ndarray) and v.ndim)


def assert_same_buffer(a: ReplayBuffer, b: ReplayBuffer) -> None:
    assert (a.pos, a.full, a.buffer_size) == (b.pos, b.full, b.buffer_size)
    for name, value in vars(a).items():
        if isinstance(value, np.ndarray):
            other = getattr(b, name)
            assert other.shape == value.shape and other.dtype == value.dtype, name
            assert np.array_equal(other, value), name


@pytest.mark.parametrize(
    ("n", "optimize_memory_usage"),
    [(0, False), (137, False), (137, True), (CAPACITY + 321, False), (CAPACITY + 321, True)],
)
def test_the_buffer_comes_back_array_for_array(tmp_path, n, optimize_memory_usage):
    buffer = filled(n, optimize_memory_usage)
    save_replay_buffer(buffer, tmp_path / "replay_buffer.pkl")
    loaded = load_replay_buffer(tmp_path / "replay_buffer.pkl", "cpu")
    assert_same_buffer(loaded, buffer)
    if n:  # what SAC samples from it is the same too
        np.random.seed(3)  # noqa: NPY002  (SB3's replay sampling uses the global generator)
        want = buffer.sample(64)
        np.random.seed(3)  # noqa: NPY002
        got = loaded.sample(64)
        for w, g in zip(want, got, strict=True):
            assert (w is None and g is None) or np.array_equal(w.numpy(), g.numpy())


def test_the_file_holds_the_filled_rows_only(tmp_path):
    path = tmp_path / "replay_buffer.pkl"
    buffer = filled(500)
    row_bytes = bytes_per_row(buffer)
    save_replay_buffer(buffer, path)
    assert filled_rows(buffer) == 501
    assert path.stat().st_size < 501 * row_bytes + 4096
    # SB3's own pickle of it is the whole capacity.
    with open(tmp_path / "sb3.pkl", "wb") as f:
        pickle.dump(buffer, f)
    assert (tmp_path / "sb3.pkl").stat().st_size > CAPACITY * row_bytes


def test_a_buffer_sb3_pickled_is_read_as_it_is(tmp_path):
    """Checkpoints written before the filled-rows file hold SB3's pickle of the whole buffer."""
    buffer = filled(200)
    with open(tmp_path / "replay_buffer.pkl", "wb") as f:
        pickle.dump(buffer, f)
    assert_same_buffer(load_replay_buffer(tmp_path / "replay_buffer.pkl", "cpu"), buffer)


def test_a_file_without_a_buffer_is_refused(tmp_path):
    with open(tmp_path / "replay_buffer.pkl", "wb") as f:
        pickle.dump({"something": "else"}, f)
    with pytest.raises(TypeError, match="not a replay buffer"):
        load_replay_buffer(tmp_path / "replay_buffer.pkl", "cpu")


def test_a_runs_checkpoint_is_as_large_as_what_its_buffer_holds(compose_config, tmp_path):
    """A two-door run of 3 × 203 steps with a 150 000-transition buffer: the checkpoint's buffer
    file is the ≈ 600 transitions it holds, not the 150 000 slots SB3 allocates."""
    runner = build_runner(compose_config(*resumable(3)), tmp_path)
    runner.run()
    checkpoint = read_checkpoint(latest_checkpoint(tmp_path))
    buffer = runner.learner.replay_buffer
    assert buffer.buffer_size == 150_000
    row_bytes = bytes_per_row(buffer)
    size = checkpoint.replay_buffer_path.stat().st_size
    assert size < (3 * 203 + 1) * row_bytes + 4096
    assert_same_buffer(load_replay_buffer(checkpoint.replay_buffer_path, "cpu"), buffer)
