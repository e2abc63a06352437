"""A steppable simulation: advance the run, change its inputs, read its measurements, and close
the loop with a controller written in Python (docs/controllers.md).

>>> import drillstring as ds
>>> sim = ds.Simulator(ds.Config.paper("open_loop"))               # doctest: +SKIP
>>> sim.run(lambda m: 501.1 - 20.0 * (m.table_speed - m.omega_d), period=0.01)  # doctest: +SKIP
>>> sim.finish().summary["mean_bit_speed"]                         # doctest: +SKIP

The core integrates between the samples with the GIL released and keeps its step size and its
derivative across calls; an input change costs one fresh derivative. SI units throughout.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from . import _drillcore
from .config import Config
from .result import Result

if TYPE_CHECKING:
    from ._drillcore import Measurement

__all__ = ["Controller", "Measurement", "Simulator"]

#: A Python controller: called every sample period with the measurements, returns V_c in volts.
Controller = Callable[["Measurement"], float]

Measurement = _drillcore.Measurement


class Simulator:
    """A drillstring run in progress, built from ``config``. With ``controller.period > 0`` the
    built-in law runs sampled on the ``[sensors]`` measurements; ``lqr_observer`` runs only so
    (the continuous observer is a 17-state system that runs in :func:`drillstring.simulate`).
    One caller at a time: a call made while it advances (from its own controller, or from
    another thread) raises ``RuntimeError`` ("the simulator is busy") instead of waiting.

    Parameters
    ----------
    config : Config
        The run configuration; ``run.t_end`` is the end of the run, ``run.dt`` its output grid.
    recording : {"full", "events", "summary"}
        What is kept besides the summary: the outputs and the event log (``finish()`` returns a
        full :class:`~drillstring.result.Result`), the event log only, or nothing (O(1) memory).
    layers : mapping, optional
        A layered formation: ``thickness`` (m, one per layer, the last infinite) and per layer
        the properties that vary (``k_c``, ``s_0``, ``mu``, ``zeta``, ...) as sequences — the
        core's ``formation.<field>`` keys, as :meth:`drillstring.formation.RandomLayers.draw`
        returns them. Default: homogeneous (the parameters of ``config``).
    """

    def __init__(
        self,
        config: Config,
        recording: Literal["full", "events", "summary"] = "full",
        layers: Mapping[str, Any] | None = None,
    ) -> None:
        if not isinstance(config, Config):
            raise TypeError(f"config must be a drillstring.Config, got {type(config).__name__}")
        self.config = config
        core = config.to_core_dict()
        for name, values in (layers or {}).items():
            core[f"formation.{name}"] = np.asarray(values, dtype=float)
        observer = config.observer_arrays()
        self._core = _drillcore.Simulator(core, recording, observer or None)

    @property
    def t(self) -> float:
        """Current simulated time, s."""
        return self._core.t

    @property
    def t_end(self) -> float:
        """End of the run (``run.t_end``), s."""
        return self._core.t_end

    @property
    def state(self) -> np.ndarray:
        """The state in public order (``drillstring.result.STATE_NAMES``), SI units."""
        return self._core.state()

    def set_state(self, state: Any) -> None:
        """Replaces the state (finite, the collar inside the borehole: r < clearance); the wall
        mode becomes free flight. ``ValueError`` names what is wrong."""
        arr = np.ascontiguousarray(state, dtype=float)
        self._core.set_state(arr)

    def set_voltage(self, v: float) -> None:
        """Holds the motor voltage ``v`` (V) from now on; a law that was in the loop stops."""
        self._core.set_voltage(_number("v", v))

    def set_omega_d(self, omega_d: float) -> None:
        """Sets the desired rotary speed (rad/s) from now on (replaces a schedule; the reference
        angle of Eq. 21 stays continuous)."""
        self._core.set_omega_d(_number("omega_d", omega_d))

    def set_f_0(self, f_0: float) -> None:
        """Sets the applied WOB F_0 (N) from now on (replaces a schedule)."""
        self._core.set_f_0(_number("f_0", f_0))

    def measurement(self) -> Measurement:
        """The exact measurements now (``bit_speed`` and ``wob`` are downhole signals)."""
        return self._core.measurement()

    def sensed(self) -> Measurement | None:
        """What a sampled controller saw at its last sample (sensor noise, delay, hold)."""
        return self._core.sensed()

    def take_events(self) -> dict[str, Any]:
        """The events since the last call, as columns (``kind``, ``t``, ...)."""
        return dict(self._core.take_events())

    def summary(self) -> dict[str, Any]:
        """The summary of the output samples so far (as ``Result.summary``)."""
        return dict(self._core.summary())

    def stats(self) -> dict[str, int]:
        """Integrator counters since the start (``n_rhs``, ``n_accepted``, ...)."""
        return dict(self._core.stats())

    def advance_to(self, t: float) -> None:
        """Integrates to ``t`` (after the current time, at most ``t_end``). An integration
        failure raises ``RuntimeError`` with its time; the run cannot go on after it."""
        self._core.advance_to(_number("t", t))

    def run(self, controller: Controller, period: float, until: float | None = None) -> None:
        """Closes the loop with ``controller(m) -> V_c``: called now and every ``period`` s
        with the ``[sensors]`` measurements (a zero-order hold between samples), until
        ``until`` (default ``t_end``). An exception in the controller propagates with the
        simulated time in its notes; a return that is not a finite number is a
        ``TypeError``/``ValueError``."""
        until_t = None if until is None else _number("until", until)
        self._core.run(controller, _number("period", period), until_t)

    def finish(self) -> Result:
        """Ends the run and returns its :class:`~drillstring.result.Result` (outputs only with
        ``recording="full"``); the simulator cannot be used afterwards."""
        return Result.from_core(self.config, self._core.finish())


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    return float(value)
