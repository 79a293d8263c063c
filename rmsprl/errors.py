"""Errors for bad input (naming the field, what it got and what is allowed) and for runs."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator

from hydra.errors import HydraException, InstantiationException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException


class ConfigError(ValueError):
    """A config value, or a definition built from one, is invalid.

    ``field`` is the dotted path of the offending value (for example ``teacher.epsilon``);
    the message says what was given and what is allowed, on one line.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")

    def within(self, prefix: str) -> ConfigError:
        """The same error with its field under ``prefix`` (``epsilon`` → ``teacher.epsilon``)."""
        return type(self)(f"{prefix}.{self.field}" if prefix else self.field, self.message)


@contextlib.contextmanager
def config_section(name: str) -> Iterator[None]:
    """Report any bad value found while building ``name`` as ``name.<field>: <message>``."""
    try:
        yield
    except ConfigError as err:
        raise err.within(name) from None
    except InstantiationException as err:
        cause = err.__cause__
        while cause is not None and not isinstance(cause, ConfigError):
            cause = cause.__cause__
        # Hydra names the node it failed to build ("full_key: teacher.initial").
        key = re.search(r"full_key: (\S+)", str(err))
        where = key.group(1) if key else name
        if isinstance(cause, ConfigError):
            raise cause.within(where) from None
        raise ConfigError(where, str(err).splitlines()[0]) from None
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(name, str(err).splitlines()[0]) from None


# A value that is another key's value: ``${case.gamma}`` (not a resolver, not relative).
_INTERPOLATION = re.compile(r"\$\{([A-Za-z_][\w.]*)\}")


def field_as_written(cfg: DictConfig, field: str) -> str:
    """``field`` named where its value was written: ``teacher.gamma`` holds ``${case.gamma}``
    in the composed config, so a bad γ is ``case.gamma``, the key the user set.

    Each part of ``field`` that is an interpolation of another key is replaced by that key,
    until none is; parts that are not keys of ``cfg`` (``covariance[0]``, a path) stay.
    """
    raw = OmegaConf.to_container(cfg, resolve=False)
    parts = field.split(".")
    for _ in range(32):  # interpolation chains are short; a cycle ends here
        node: object = raw
        for i, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                return ".".join(parts)
            node = node[part]
            match = _INTERPOLATION.fullmatch(node) if isinstance(node, str) else None
            if match:
                parts = [*match.group(1).split("."), *parts[i + 1 :]]
                break
        else:
            return ".".join(parts)
    return ".".join(parts)


class RunError(RuntimeError):
    """A run cannot go on (a full or read-only disk, …); the message says what survives."""
