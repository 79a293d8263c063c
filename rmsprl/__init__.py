"""rmsprl: reward-machine-guided, self-paced reinforcement learning."""

from pathlib import Path

from rmsprl import envs  # noqa: F401  (registers the Gymnasium ids)

# The configs (Hydra's config groups): the one place that says where they are.
CONF_DIR = Path(__file__).resolve().parent / "conf"

__version__ = "0.1.0"
