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
from .display import law_label
from .result import STATE_NAMES, Result
from .simulation import real_array

if TYPE_CHECKING:
    from ._drillcore import Measurement

__all__ = ["Controller", "Measurement", "Simulator"]

#: A Python controller: called every sample period with the measurements, returns V_c in volts.
Controller = Callable[["Measurement"], float]

Measurement = _drillcore.Measurement

#: Times within this fraction of ``max(|t_end|, 1)`` of ``t_end`` are ``t_end`` (the core's
#: ``SAME_INSTANT``, ``drillcore::model::Simulator::advance_to``).
_SAME_INSTANT = 1e-12
#: Most drive changes a :attr:`Result.law <drillstring.result.Result.law>` lists one by one.
_MAX_LAWS = 6


class Simulator:
    """A drillstring run in progress, built from ``config``. With ``controller.period > 0`` the
    built-in law runs sampled on the ``[sensors]`` measurements; ``lqr_observer`` runs only so
    (the continuous observer is a 17-state system that runs in :func:`drillstring.simulate`).
    One caller at a time: a call made while it advances (from its own controller, or from
    another thread) raises ``RuntimeError`` ("the simulator is busy") instead of waiting.
    The :class:`~drillstring.result.Result` of :meth:`finish` says what drove the table
    (``Result.law``) when it was not the configuration's controller: the Python controllers
    of :meth:`run` and the voltages of :meth:`set_voltage`, with the times they took over.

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
            core[f"formation.{name}"] = real_array(f"layers[{name!r}]", values)
        observer = config.observer_arrays()
        self._core = _drillcore.Simulator(core, recording, observer or None)
        self._recording = recording
        #: What drove the table from when: (t, the law in words), the configuration's first.
        self._laws: list[tuple[float, str]] = [(0.0, law_label(config))]
        self._finished = False

    def __repr__(self) -> str:
        if self._finished:
            return f"<Simulator finished; drive {self._laws[-1][1]}, recording {self._recording}>"
        try:
            now = f"t = {self.t:g} s of t_end = {self.t_end:g} s"
        except RuntimeError:  # advancing (a repr from its own controller or another thread)
            now = "advancing"
        return f"<Simulator {now}; drive {self._laws[-1][1]}, recording {self._recording}>"

    def _took_over(self, law: str) -> None:
        """Notes that ``law`` drives the table from now on (for ``Result.law``); a law that
        took over at this same instant never ran and is forgotten."""
        if self._laws[-1][1] == law:
            return
        t = self.t
        if self._laws[-1][0] == t:
            self._laws.pop()
            if self._laws and self._laws[-1][1] == law:
                return
        self._laws.append((t, law))

    def _law(self) -> str | None:
        """What drove the table, in words; ``None`` if only the configuration's controller."""
        if self._laws == [(0.0, law_label(self.config))]:
            return None
        parts = [self._laws[0][1]] + [f"{law} from {t:.6g} s" for t, law in self._laws[1:]]
        if len(parts) > _MAX_LAWS:
            skipped = len(parts) - _MAX_LAWS + 1
            parts = [*parts[: _MAX_LAWS // 2], f"{skipped} more changes",
                     *parts[-(_MAX_LAWS - 1 - _MAX_LAWS // 2):]]  # fmt: skip
        return ", then ".join(parts)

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
        """Replaces the state: 11 real numbers in the order of
        :data:`~drillstring.result.STATE_NAMES` (finite, the collar inside the borehole:
        r < clearance); the wall mode becomes free flight. ``ValueError`` names what is
        wrong, ``TypeError`` a state that is not real numbers."""
        n = len(STATE_NAMES)
        arr = real_array("state", state)
        if arr.shape != (n,):
            raise ValueError(
                f"state must have shape ({n},) (the state in the order of STATE_NAMES),"
                f" got shape {arr.shape}"
            )
        self._core.set_state(np.ascontiguousarray(arr, dtype=float))

    def set_voltage(self, v: float) -> None:
        """Holds the motor voltage ``v`` (V) from now on; a law that was in the loop stops."""
        self._core.set_voltage(_number("v", v))
        self._took_over("voltage held by set_voltage")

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
        ``until`` (default ``t_end``), which must be after the current time and at most
        ``t_end`` (else ``ValueError`` naming ``until``, as :meth:`advance_to`). An exception
        in the controller propagates with the simulated time in its notes; a return that is
        not a finite number is a ``TypeError``/``ValueError``."""
        if not callable(controller):
            raise TypeError(
                "controller must be callable: controller(m: Measurement) -> float, got"
                f" {type(controller).__name__}"
            )
        period_s = _number("period", period)
        t, t_end = self.t, self.t_end
        until_t = t_end if until is None else _number("until", until)
        if not (t < until_t <= t_end + _SAME_INSTANT * max(abs(t_end), 1.0)):  # NaN fails
            end = "; the run is at its end" if t >= t_end else ""
            raise ValueError(
                f"until = {until_t!r} s is out of range: allowed after the current time"
                f" t = {t:g} s and at most t_end = {t_end:g} s{end}"
            )
        self._took_over(f"Python controller {_name(controller)} every {period_s:g} s")
        self._core.run(controller, period_s, until_t)

    def finish(self) -> Result:
        """Ends the run and returns its :class:`~drillstring.result.Result` (outputs only with
        ``recording="full"``; ``Result.law`` says what drove the table if not only the
        configuration's controller); the simulator cannot be used afterwards."""
        result = Result.from_core(self.config, self._core.finish(), law=self._law())
        self._finished = True
        return result


def _name(controller: Callable[..., Any]) -> str:
    """A controller's name for ``Result.law``: its qualified name (a function, a method,
    ``<lambda>``) or its class's (a callable object)."""
    name = getattr(controller, "__qualname__", None)
    return name if isinstance(name, str) else type(controller).__qualname__


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    return float(value)
