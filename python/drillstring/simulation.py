"""Running the model: one configuration in, one :class:`~drillstring.result.Result` out.

The integration runs in Rust (``drillstring._drillcore``) with the GIL released; Python only
converts the configuration and wraps the arrays.
"""

from __future__ import annotations

from typing import Any

from . import _drillcore
from .config import Config
from .result import STATE_NAMES, Result

__all__ = ["derivative", "derived", "initial_state", "simulate"]


def simulate(config: Config) -> Result:
    """Simulates ``config`` (open or closed loop, any wall and TOB model) to ``run.t_end``.

    Parameters
    ----------
    config : Config
        The run configuration, e.g. ``Config.paper("lqr")`` or ``drillstring.load(path)``.

    Returns
    -------
    Result
        States and signals on the output grid, event log, statistics and summary. An
        integration failure (step size underflow, event storm, non-finite state) does not
        raise: ``result.failure`` names its time and cause and the outputs up to it are kept
        (``result.raise_for_failure()`` turns it into an exception).

    Raises
    ------
    ConfigError
        If the configuration is rejected by the core (the message names the key).
    """
    _check_config(config)
    observer = config.observer_arrays()
    core = config.to_core_dict()
    raw = _drillcore.simulate(core, observer) if observer else _drillcore.simulate(core)
    return Result.from_core(config, raw)


def derived(config: Config) -> dict[str, float]:
    """Appendix A lumped parameters and the Section 4 critical frequencies (rad/s), as the core
    computes them."""
    _check_config(config)
    return dict(_drillcore.derived(config.to_core_dict()))


def derivative(config: Config, t: Any, state: Any) -> Any:
    """The model's right-hand side in the public state order, free flight (no wall force).

    ``t`` scalar and ``state`` of shape ``(11,)``, or ``t`` of shape ``(n,)`` and ``state`` of
    shape ``(n, 11)``. For checking the model against an independent implementation and for
    linearisation.
    """
    import numpy as np

    _check_config(config)
    core = config.to_core_dict()
    t_arr = real_array("t", t)
    y = real_array("state", state)
    n = len(STATE_NAMES)
    if t_arr.ndim == 0:
        expected: tuple[int, ...] = (n,)
    elif t_arr.ndim == 1:
        expected = (t_arr.size, n)
    else:
        raise ValueError(f"t must be a number or of shape (n,), got shape {t_arr.shape}")
    if y.shape != expected:
        raise ValueError(
            f"state must have shape {expected} for t of shape {t_arr.shape} (the state in the"
            f" order of STATE_NAMES), got shape {y.shape}"
        )
    if not np.all(np.isfinite(t_arr)):
        raise ValueError("t must be finite (s)")
    if t_arr.ndim == 0:
        return _drillcore.derivative(core, float(t_arr), np.ascontiguousarray(y))
    return _drillcore.derivatives(core, np.ascontiguousarray(t_arr), np.ascontiguousarray(y))


def real_array(name: str, value: Any) -> Any:
    """``value`` as a float array, if it holds real numbers: text, complex numbers, booleans,
    objects and masked arrays are a ``TypeError`` naming ``name`` (numpy would convert them
    silently: a complex number to its real part, a masked value to its data)."""
    import numpy as np

    if isinstance(value, (str, bytes, np.ma.MaskedArray)):
        what = "a masked array" if isinstance(value, np.ma.MaskedArray) else type(value).__name__
        raise TypeError(f"{name} must be real numbers, got {what}")
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be real numbers, got an array of {arr.dtype}")
    return arr.astype(float)


def initial_state(config: Config) -> tuple[Any, float]:
    """The initial state (public order) and F̄ of Eq. 8 (N)."""
    _check_config(config)
    return _drillcore.initial_state(config.to_core_dict())


def _check_config(config: object) -> None:
    if not isinstance(config, Config):
        from .errors import ConfigTypeError

        raise ConfigTypeError(
            f"expected a drillstring.Config, found {type(config).__name__}; "
            "build one with Config.paper(...) or drillstring.load(path)"
        )
