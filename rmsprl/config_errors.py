"""Hydra's and OmegaConf's errors as one-line :class:`ConfigError` s naming the field as the
user wrote it: what the entry point reports when a config cannot be built."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Iterator

from hydra.errors import HydraException, InstantiationException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl.errors import ConfigError, full_key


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
        where = full_key(err) or name
        if isinstance(cause, ConfigError):
            raise cause.within(where) from None
        raise ConfigError(where, str(err).splitlines()[0]) from None
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(full_key(err) or name, first_line(err)) from None


def first_line(err: Exception) -> str:
    """The first line of an OmegaConf error, without the interpolation it went through (the
    field is reported as the user wrote it, :func:`field_as_written`)."""
    return _DEREFERENCING.sub("", str(err).splitlines()[0])


_DEREFERENCING = re.compile(r"^While dereferencing interpolation '[^']*': ")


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
