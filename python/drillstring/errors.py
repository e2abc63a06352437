"""Exceptions raised by the drillstring package.

Each error kind has its own class, and each subclasses the built-in exception a caller would
expect, so ``except ValueError`` keeps working for code that does not know this package.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "ConfigError",
    "ConfigTypeError",
    "FileFormatError",
    "IntegrationError",
    "StudyError",
    "shorten",
]

#: Longest value shown in an error message, characters (longer ones are cut in the middle).
MAX_SHOWN = 80


class ConfigError(ValueError):
    """A configuration value is invalid: out of range, inconsistent, unknown or malformed.

    Parameters
    ----------
    message : str
        The full sentence shown to the user. It names the field, the value and what is allowed.
    field : str, optional
        Dotted path of the offending field (``"params.f_0"``), if there is one.
    value : object, optional
        The offending value.
    allowed : str, optional
        The allowed range or set of values, as a phrase (``"> 0 N"``).
    """

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        value: object = None,
        allowed: str | None = None,
    ) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed

    def with_prefix(self, prefix: str) -> ConfigError:
        """Return a copy whose field path and message are qualified by ``prefix`` (a table name)."""
        field = f"{prefix}.{self.field}" if self.field else prefix
        message = str(self)
        if self.field and message.startswith(self.field):
            message = prefix + "." + message
        else:
            message = f"[{prefix}] {message}"
        return type(self)(message, field=field, value=self.value, allowed=self.allowed)


class ConfigTypeError(ConfigError, TypeError):
    """A configuration value has the wrong type (a string where a number is expected, ...).

    It is both a :class:`ConfigError` (so one ``except ConfigError`` catches every bad
    configuration) and a :class:`TypeError`.
    """


class IntegrationError(RuntimeError):
    """An integration did not reach its end time (step size underflow, too many steps, an
    event storm, a non-finite state).

    Parameters
    ----------
    message : str
        The core's description, which names the time and the cause.
    t : float, optional
        Time of the failure, s.
    kind : str, optional
        ``step_size_too_small``, ``too_many_steps``, ``event_accumulation`` or ``non_finite``.
    """

    def __init__(self, message: str, *, t: float | None = None, kind: str | None = None) -> None:
        super().__init__(message)
        self.t = t
        self.kind = kind


class StudyError(RuntimeError):
    """A study cannot run or be loaded: the output directory holds another study or is in use
    by another run, or cases are missing or duplicated."""


class FileFormatError(ValueError):
    """A file is not what it should be: not a drillstring result, or its contents do not
    decode (tampered or truncated metadata, missing keys, wrong types).

    Parameters
    ----------
    message : str
        The sentence shown to the user, naming the file and what is wrong.
    path : path, optional
        The file.
    """

    def __init__(self, message: str, *, path: str | Path | None = None) -> None:
        super().__init__(message)
        self.path = path


def shorten(text: str, limit: int = MAX_SHOWN) -> str:
    """``text`` on one line, at most about ``limit`` characters: a longer text keeps its start
    and end around ``...(N characters)...``, so a 1 MB value is never echoed whole."""
    text = text.replace("\r", "\\r").replace("\n", "\\n")
    if len(text) <= limit:
        return text
    head = max(limit * 2 // 3, 1)
    tail = max(limit - head - 5, 0)
    cut = len(text) - head - tail
    return f"{text[:head]}...({cut} characters)...{text[len(text) - tail:] if tail else ''}"
