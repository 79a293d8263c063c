"""Where a learner computes: ``learner.device`` honoured or refused, and named in the log and in
``provenance.json``.

SB3 falls back to the CPU without a word when told ``cuda`` on a machine without one; the JAX
learners compute on JAX's platform whatever ``device`` says. Both are refused here in one line,
once torch and JAX are imported (:mod:`rmsprl.app.build`), before anything is built.
"""

from __future__ import annotations

import importlib.metadata
from typing import Any

from rmsprl.errors import ConfigError
from rmsprl.extras import EXTRA_OF_MODULE


def _uses_jax(target: str) -> bool:
    """Whether the learner of ``target`` computes with JAX (its extra installs JAX), not torch."""
    return "jax" in EXTRA_OF_MODULE.get(target.rsplit(".", 1)[0], ("", ()))[1]


def check_device(target: str, device: Any) -> None:
    """Refuse ``learner.device`` where the learner of ``target`` cannot compute on it."""
    if device is None or str(device) in ("cpu", "auto"):
        return
    if _uses_jax(target):
        import jax

        platform = jax.default_backend()
        if not str(device).startswith(platform):
            raise ConfigError(
                "device",
                f"got {device!r}; {target} computes on JAX's platform, {platform} here; "
                "allowed: cpu, auto",
            )
        return
    import torch

    if str(device).startswith("cuda") and not torch.cuda.is_available():
        build = "a CPU build" if torch.version.cuda is None else f"CUDA {torch.version.cuda}"
        raise ConfigError(
            "device",
            f"got {device!r}; this machine has no CUDA device torch can use (torch "
            f"{torch.__version__}, {build}); allowed: cpu, auto",
        )


def describe(target: str, device: Any) -> str:
    """The device the learner of ``target`` computes on, in words (``cpu``, ``cuda:0 (NVIDIA
    H100)``, ``jax cpu``); call after :func:`check_device`."""
    if _uses_jax(target):
        import jax

        return f"jax {jax.default_backend()}"
    import torch

    resolved = "cuda" if str(device) == "auto" and torch.cuda.is_available() else str(device)
    if resolved == "auto":
        resolved = "cpu"
    if resolved.startswith("cuda"):
        return f"{resolved} ({torch.cuda.get_device_name(torch.device(resolved))})"
    return resolved


def package_version() -> str:
    """rmsprl's installed version (``pyproject.toml``'s), or ``unknown``."""
    try:
        return importlib.metadata.version("rmsprl")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"
