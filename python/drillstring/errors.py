"""Exceptions raised by the drillstring package.

Each error kind has its own class, and each subclasses the built-in exception a caller would
expect, so ``except ValueError`` keeps working for code that does not know this package.
"""

from __future__ import annotations

__all__ = ["ConfigError", "ConfigTypeError", "IntegrationError"]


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
