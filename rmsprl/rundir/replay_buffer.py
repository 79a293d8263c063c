"""A checkpoint's ``replay_buffer.pkl``: an SB3 replay buffer without its empty rows.

SB3's ``save_replay_buffer`` pickles the buffer whole, and a buffer's arrays are allocated at
its capacity when it is made: HalfCheetah's 500 000-transition buffer is a 186 MB file from the
first checkpoint on, although every row past ``pos`` is still the zeros it was made with and no
sample reads it. Here only the rows written so far are pickled, and loading puts the zeros back,
so the restored buffer equals the saved one array for array (a resumed run stays exact) and a
checkpoint is as large as what the buffer holds. A file SB3 itself wrote (a checkpoint from
before this module) is read as it is.
"""

from __future__ import annotations

import copy
import pickle
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer

_FORMAT = "rmsprl.filled_rows"


def filled_rows(buffer: ReplayBuffer) -> int:
    """How many leading rows of ``buffer``'s arrays hold data: all of them once it is full, else
    up to and including ``pos`` (with ``optimize_memory_usage`` the next observation of the last
    transition is already written there)."""
    return buffer.buffer_size if buffer.full else min(buffer.pos + 1, buffer.buffer_size)


def _row_arrays(buffer: ReplayBuffer) -> dict[str, np.ndarray | dict[str, np.ndarray]]:
    """The buffer's attributes that are arrays (or dicts of arrays) with one row per slot."""
    size = buffer.buffer_size

    def per_slot(value: Any) -> bool:
        return isinstance(value, np.ndarray) and value.ndim > 0 and value.shape[0] == size

    return {
        name: value
        for name, value in vars(buffer).items()
        if per_slot(value)
        or (isinstance(value, dict) and value and all(map(per_slot, value.values())))
    }


def _cut(value: np.ndarray | dict[str, np.ndarray], rows: int) -> Any:
    if isinstance(value, dict):
        return {key: _cut(array, rows) for key, array in value.items()}
    return value[:rows]


def _padded(value: np.ndarray | dict[str, np.ndarray], size: int) -> Any:
    if isinstance(value, dict):
        return {key: _padded(array, size) for key, array in value.items()}
    full = np.zeros((size, *value.shape[1:]), dtype=value.dtype)
    full[: value.shape[0]] = value
    return full


def save_replay_buffer(buffer: ReplayBuffer, path: Path) -> None:
    """Pickle ``buffer`` to ``path`` with its row arrays cut to :func:`filled_rows`."""
    rows = filled_rows(buffer)
    cut = copy.copy(buffer)
    names = sorted(_row_arrays(buffer))
    for name in names:
        setattr(cut, name, _cut(getattr(buffer, name), rows))
    saved = {"format": _FORMAT, "cut": names, "buffer": cut}
    with open(path, "wb") as f:
        pickle.dump(saved, f, pickle.HIGHEST_PROTOCOL)


def load_replay_buffer(path: Path, device: Any) -> ReplayBuffer:
    """The buffer :func:`save_replay_buffer` wrote to ``path`` (or SB3's own pickle of one), on
    ``device``, its arrays back at the buffer's capacity."""
    with open(path, "rb") as f:
        saved = pickle.load(f)
    if isinstance(saved, dict) and saved.get("format") == _FORMAT:
        buffer = saved["buffer"]
        for name in saved["cut"]:
            setattr(buffer, name, _padded(getattr(buffer, name), buffer.buffer_size))
    else:
        buffer = saved
    if not isinstance(buffer, ReplayBuffer):
        raise TypeError(f"{path} holds a {type(buffer).__name__}, not a replay buffer")
    buffer.device = device
    return buffer
