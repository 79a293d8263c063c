"""Hydra's and OmegaConf's errors as one-line :class:`ConfigError` s naming the field as the
user wrote it: what the entry point reports when a config cannot be built."""

from __future__ import annotations

import contextlib
import difflib
import re
from collections.abc import Iterable, Iterator

from hydra.errors import HydraException, InstantiationException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException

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
        raise ConfigError(full_key(err) or name, unknown_key(err) or first_line(err)) from None


def unknown_key(err: Exception, groups: Iterable[str] = (), within: str = "") -> str | None:
    """What is wrong with a key the config lacks (``teacher.epsilonn``, ``techer``), in the
    user's terms: the closest key or config group (``groups``, at the top level) as a
    did-you-mean, else the keys allowed there; None for other errors. ``within``: the group
    of a node checked on its own (the schema's), which OmegaConf's key does not name.

    OmegaConf names the schema class (``not in 'SelfPacedTeacherConfig'``) or says "not in
    struct", and Hydra suggests ``+key=<value>``, which adds the typo instead of fixing it.
    """
    if not isinstance(err, ConfigAttributeError | ConfigKeyError) or "not in" not in str(err):
        return None
    parent, key = err.parent_node, err.key
    if parent is None or not isinstance(key, str) or not isinstance(parent, DictConfig):
        return None
    path = str(err.full_key or key)
    if within and not path.startswith(f"{within}."):
        path = f"{within}.{path}"
    prefix = path[: -len(key)].rstrip(".") if path.endswith(key) else ""
    known = sorted(k for k in parent if isinstance(k, str) and not k.startswith("_"))
    choices = sorted({*known, *groups}) if not prefix else known
    close = difflib.get_close_matches(key, choices, n=1, cutoff=0.6)
    missing = f"{prefix} has no key {key!r}" if prefix else f"no config group or key {key!r}"
    if close:
        return f"{missing}; did you mean {f'{prefix}.{close[0]}' if prefix else close[0]}?"
    allowed = f"allowed: {', '.join(choices)}" if choices else "it takes no keys"
    if OmegaConf.get_type(parent) is dict and prefix:  # an untyped node: a key can be added
        allowed += f"; or add a key: +{path}=<value>"
    return f"{missing}; {allowed}"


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
