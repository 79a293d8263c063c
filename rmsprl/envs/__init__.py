"""The environments of the paper's cases; importing this registers their Gymnasium ids, and the
two-door grid's vectorised batch (:mod:`rmsprl.envs.batch`, what evaluations step).

It also selects MuJoCo's headless EGL backend for Cases 2 and 3 unless ``MUJOCO_GL`` is set:
MuJoCo's default (GLFW) needs a display, and the backend is fixed when ``mujoco`` is first
imported, which happens only after this package (the env modules live inside it).
"""

import os

from gymnasium.envs.registration import register, registry

os.environ.setdefault("MUJOCO_GL", "egl")

TWO_DOOR_ID = "rmsprl/TwoDoor-v0"
SWIMMER_ID = "rmsprl/Swimmer-v0"
HALF_CHEETAH_ID = "rmsprl/HalfCheetah-v0"

if TWO_DOOR_ID not in registry:
    register(
        id=TWO_DOOR_ID,
        entry_point="rmsprl.envs.two_door:make_two_door",
        max_episode_steps=4800,
    )

if SWIMMER_ID not in registry:
    register(
        id=SWIMMER_ID,
        entry_point="rmsprl.envs.swimmer:make_swimmer",
        max_episode_steps=10000,
    )

if HALF_CHEETAH_ID not in registry:
    register(
        id=HALF_CHEETAH_ID,
        entry_point="rmsprl.envs.half_cheetah:make_half_cheetah",
        max_episode_steps=2000,
    )

from rmsprl.envs.batch import VECTORISED  # noqa: E402
from rmsprl.envs.two_door import TwoDoorEnv  # noqa: E402
from rmsprl.envs.two_door_batch import TwoDoorBatch  # noqa: E402

VECTORISED[TwoDoorEnv] = TwoDoorBatch.from_chains
