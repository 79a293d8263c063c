"""Errors for bad input (naming the field, what it got and what is allowed) and for runs.

Standard library only: every layer raises these (reward machines, envs, teachers); the entry
point turns Hydra's and OmegaConf's errors into them (:mod:`rmsprl.config_errors`).
"""

from __future__ import annotations

import re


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


def require(condition: bool, field: str, message: str) -> None:
    """Raise ``ConfigError(field, message)`` unless ``condition``: a constructor's range check."""
    if not condition:
        raise ConfigError(field, message)


def full_key(err: Exception) -> str | None:
    """The key an OmegaConf or Hydra error names (``full_key: teacher.epsilon``), if any."""
    match = _FULL_KEY.search(str(err))
    return match.group(1) if match else None


_FULL_KEY = re.compile(r"full_key: (\S+)")


class RunError(RuntimeError):
    """A run cannot go on (a full or read-only disk, …); the message says what survives."""


def cause_of(err: BaseException, kind: type[BaseException]) -> BaseException | None:
    """The first exception of type ``kind`` in ``err``'s chain of causes (``raise … from``)
    and contexts (an error raised while another was handled), ``err`` included."""
    seen: set[int] = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, kind):
            return err
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return None
