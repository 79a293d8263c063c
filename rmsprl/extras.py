"""The optional extras of ``pyproject.toml``: what a target needs, and how to install it.

A learner or a video writer that needs an extra is refused before any heavy import, in one line
with the command that fits how rmsprl was installed: a checkout (an editable install, with the
Makefile) or a wheel.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from rmsprl.errors import ConfigError

# The module of a _target_ → (its extra, the top-level packages that extra installs).
EXTRA_OF_MODULE: dict[str, tuple[str, tuple[str, ...]]] = {
    "rmsprl.learners.sbx_sac": ("sbx", ("sbx", "jax", "flax", "optax")),
    "rmsprl.learners.batched_sac": ("sbx", ("jax", "flax", "optax")),
}


PACKAGE_DIR = Path(__file__).resolve().parent


def install_hint(extra: str, package_dir: Path = PACKAGE_DIR) -> str:
    """The command that installs ``extra`` where the rmsprl of ``package_dir`` lives: in its
    checkout, or from the package index for an installed wheel."""
    root = package_dir.parent
    if (root / "pyproject.toml").is_file() and (root / "Makefile").is_file():
        return f"make install EXTRAS=dev,{extra} (or pip install -e '.[{extra}]') in {root}"
    return f"pip install 'rmsprl[{extra}]'"


def missing(packages: tuple[str, ...]) -> list[str]:
    """The packages of ``packages`` that cannot be imported (found without importing them)."""
    return [name for name in packages if importlib.util.find_spec(name) is None]


def check_target(field: str, target: str) -> None:
    """Refuse ``target`` in one :class:`ConfigError` when its module's extra is not installed."""
    module = target.rsplit(".", 1)[0]
    if module not in EXTRA_OF_MODULE:
        return
    extra, packages = EXTRA_OF_MODULE[module]
    if absent := missing(packages):
        raise ConfigError(
            field,
            f"{target} needs the {extra} extra ({', '.join(absent)} not installed); "
            f"install it: {install_hint(extra)}",
        )
