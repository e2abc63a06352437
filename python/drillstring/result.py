"""The result of one simulation: time series, event log, statistics and summary, with units,
saved to and loaded from Parquet.

The time series are the states in the public order of the core (``r, r_dot, theta, theta_dot,
phi, phi_dot, phi_rt, phi_rt_dot, current, x, x_dot``) and the derived signals, all on the
output grid of the run. Everything is SI.

Arrays, :attr:`~Result.summary`, :attr:`~Result.stats` and the reprs need only the core
install; the tables (:attr:`~Result.events`, :attr:`~Result.timeseries`) and Parquet
(:meth:`~Result.save`, :meth:`~Result.load`) need the ``study`` extra (pandas, pyarrow).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _schema
from ._extras import require
from .config import Config
from .errors import ConfigError, FileFormatError, shorten
from .tomlio import parse_toml, regular_file_fd

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "STATE_NAMES", "STICK_SPEED", "UNITS", "Result", "failure_time", "stick_slip", "verdicts",
]  # fmt: skip

STATE_NAMES = (
    "r", "r_dot", "theta", "theta_dot", "phi", "phi_dot",
    "phi_rt", "phi_rt_dot", "current", "x", "x_dot",
)  # fmt: skip

#: Unit of every state and signal.
UNITS = {
    "t": "s",
    "r": "m",
    "r_dot": "m/s",
    "theta": "rad",
    "theta_dot": "rad/s",
    "phi": "rad",
    "phi_dot": "rad/s",
    "phi_rt": "rad",
    "phi_rt_dot": "rad/s",
    "current": "A",
    "x": "m",
    "x_dot": "m/s",
    "wob": "N",
    "tob": "N m",
    "top_torque": "N m",
    "v_c": "V",
    "omega_d": "rad/s",
    "bit_speed": "rad/s",
    "table_speed": "rad/s",
    "lateral_r": "m",
    "wall_force": "N",
    "contact_mode": "0 free, 1 rolling, 2 sliding, 3 compliant",
    "bit_speed_estimate": "rad/s",
}

#: Bit speed below which a sample counts as stuck (the core's ``STICK_SPEED``), rad/s.
STICK_SPEED: float = _schema.STICK_SPEED

_EVENT_COLUMNS = ("kind", "t", "approach_velocity", "p_r", "p_theta", "rolling", "from", "to")
_EVENT_FLOATS = ("t", "approach_velocity", "p_r", "p_theta")
_META_KEY = b"drillstring"


class Result:
    """One simulation's outputs.

    A result straight from :func:`drillstring.simulate` converts its time series lazily: the
    states, signals and event table are built from the core's stored outputs on first access
    (and then kept), so a caller that reads only :attr:`summary` or :attr:`stats` does not pay
    for them.

    Attributes
    ----------
    config : Config
        The configuration that produced it.
    t : ndarray, shape (n,)
        Output times, s.
    states : ndarray, shape (n, 11)
        States in the public order :data:`STATE_NAMES`.
    signals : dict[str, ndarray]
        Derived signals on the same grid (units in :data:`UNITS`).
    events : pandas.DataFrame
        Event log: ``kind`` (impact, lift_off, touch_down, contact_mode), ``t`` and, for
        impacts, ``approach_velocity`` (m/s), ``p_r``, ``p_theta`` (N s), ``rolling``; for mode
        changes ``from``, ``to``.
    stats : dict
        Integrator counters: ``n_rhs``, ``n_accepted``, ``n_rejected``, ``n_events``, ``stiff``.
    summary : dict
        Run metrics (see ``docs/model.md``).
    failure : dict or None
        ``None`` if the run reached ``t_end``; else ``kind``, ``t`` (s) and ``message``. The
        outputs up to the failure are kept.
    law : str or None
        What drove the rotary table when it was not the controller of :attr:`config`: the
        laws a :class:`~drillstring.simulator.Simulator` ran, in words (``"Python controller
        my_law every 0.01 s"``, ``"voltage held by set_voltage from 2 s"``); ``None`` when
        the configuration's controller ran throughout. The reprs and figure titles show it.
    """

    def __init__(
        self,
        config: Config,
        t: np.ndarray,
        states: np.ndarray | Callable[[], np.ndarray],
        signals: dict[str, np.ndarray] | Callable[[], dict[str, np.ndarray]],
        events: pd.DataFrame | Callable[[], pd.DataFrame],
        stats: dict[str, Any],
        summary: dict[str, Any],
        failure: dict[str, Any] | None,
        law: str | None = None,
    ) -> None:
        self.config = config
        self.t = t
        self._lazy = {"states": states, "signals": signals, "events": events}
        self.stats = stats
        self.summary = summary
        self.failure = failure
        self.law = law

    @classmethod
    def from_core(cls, config: Config, raw: dict[str, Any], law: str | None = None) -> Result:
        """Wraps the dict returned by ``_drillcore.simulate``; ``law`` as :attr:`law`."""
        outputs = raw["outputs"]

        def signals() -> dict[str, np.ndarray]:
            return {k: v for k, v in outputs.signals().items() if k != "current"}

        def events() -> pd.DataFrame:
            data_frame = _pandas("Result.events").DataFrame
            return data_frame({k: raw["events"][k] for k in _EVENT_COLUMNS})

        return cls(
            config=config,
            t=np.asarray(raw["t"]),
            states=outputs.states,
            signals=signals,
            events=events,
            stats=dict(raw["stats"]),
            summary=dict(raw["summary"]),
            failure=None if raw["failure"] is None else dict(raw["failure"]),
            law=law,
        )

    def __getstate__(self) -> dict[str, Any]:
        # Pickling (e.g. to another process) derives everything: the core's handle stays here.
        return {
            "config": self.config,
            "t": self.t,
            "states": self.states,
            "signals": self.signals,
            "events": self.events,
            "stats": self.stats,
            "summary": self.summary,
            "failure": self.failure,
            "law": self.law,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state)

    def _get(self, name: str) -> Any:
        value = self._lazy[name]
        if callable(value):
            value = self._lazy[name] = value()
        return value

    @property
    def states(self) -> np.ndarray:
        """States ``(n, 11)`` in the public order :data:`STATE_NAMES`."""
        return self._get("states")

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """Derived signals on the output grid (units in :data:`UNITS`)."""
        return self._get("signals")

    @property
    def events(self) -> pd.DataFrame:
        """The event log as a table (see the class docstring); needs pandas (the ``study``
        extra)."""
        return self._get("events")

    @property
    def ok(self) -> bool:
        """Whether the run reached ``t_end``."""
        return self.failure is None

    @property
    def units(self) -> dict[str, str]:
        """Unit of every column of :attr:`timeseries`."""
        return {k: UNITS[k] for k in ("t", *STATE_NAMES, *self.signals)}

    @property
    def verdicts(self) -> dict[str, Any]:
        """What happened, as :func:`verdicts` of :attr:`summary` reads it."""
        return verdicts(self.summary)

    def __getitem__(self, name: str) -> np.ndarray:
        """A state or signal by name (``res["bit_speed"]``, ``res["x"]``, ``res["t"]``)."""
        if name == "t":
            return self.t
        if name in STATE_NAMES:
            return self.states[:, STATE_NAMES.index(name)]
        if name in self.signals:
            return self.signals[name]
        known = ", ".join(("t", *STATE_NAMES, *self.signals))
        raise KeyError(f"no state or signal {name!r}; known: {known}")

    @property
    def timeseries(self) -> pd.DataFrame:
        """All states and signals as columns, ``t`` first; units in ``df.attrs["units"]``.
        Needs pandas (the ``study`` extra)."""
        data_frame = _pandas("Result.timeseries").DataFrame
        cols: dict[str, np.ndarray] = {"t": self.t}
        cols.update({name: self.states[:, i] for i, name in enumerate(STATE_NAMES)})
        cols.update(self.signals)
        df = data_frame(cols)
        df.attrs["units"] = {k: UNITS[k] for k in cols}
        return df

    def raise_for_failure(self) -> None:
        """Raises :class:`~drillstring.errors.IntegrationError` if the run did not finish."""
        from .errors import IntegrationError

        if self.failure is not None:
            raise IntegrationError(
                self.failure["message"], t=self.failure["t"], kind=self.failure["kind"]
            )

    def save(self, path: str | Path) -> None:
        """Writes the result to one Parquet file: the time series as the table, the events,
        statistics, summary, failure, units and configuration (TOML) in its metadata. Needs
        pyarrow and pandas (the ``study`` extra)."""
        pa = require("pyarrow", "study", "Result.save")
        pq = require("pyarrow.parquet", "study", "Result.save")
        table = pa.Table.from_pandas(self.timeseries, preserve_index=False)
        meta = {
            "config": self.config.dumps(),
            "events": {k: _jsonable(self.events[k].tolist()) for k in _EVENT_COLUMNS},
            "stats": self.stats,
            "summary": self.summary,
            "failure": self.failure,
            "units": self.units,
            "law": self.law,
        }
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), _META_KEY: json.dumps(meta).encode()}
        )
        pq.write_table(table, str(path))

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Reads a file written by :meth:`save` (needs the ``study`` extra).

        Raises :class:`~drillstring.errors.FileFormatError` naming the file and what is wrong
        if it is not such a file: not Parquet, not a drillstring result, or metadata that do
        not decode or lack a key (a tampered or foreign file); ``OSError`` if it cannot be
        read at all.
        """
        data_frame = _pandas("Result.load").DataFrame
        pa = require("pyarrow", "study", "Result.load")
        pq = require("pyarrow.parquet", "study", "Result.load")
        name = shorten(str(path))

        def bad(what: str) -> FileFormatError:
            return FileFormatError(f"{name} is not a drillstring result: {what}", path=path)

        try:
            fd = regular_file_fd(path, "result")
        except ConfigError as exc:
            raise FileFormatError(str(exc), path=path) from None
        try:
            with open(fd, "rb") as fh:
                table = pq.read_table(fh)
        except (OSError, pa.ArrowException, ValueError) as exc:
            raise bad(f"not a readable Parquet file ({shorten(str(exc))})") from None
        raw = (table.schema.metadata or {}).get(_META_KEY)
        if raw is None:
            raise bad("no drillstring metadata")
        try:
            meta = json.loads(raw)
        except (ValueError, RecursionError) as exc:  # UnicodeDecodeError is a ValueError
            raise bad(f"its metadata do not decode ({type(exc).__name__})") from None
        _check_meta(meta, bad)
        columns = ("t", *STATE_NAMES)
        missing = [c for c in columns if c not in table.column_names]
        if missing:
            raise bad(f"missing columns {shorten(str(missing))}")
        for column in table.schema:
            if not pa.types.is_floating(column.type) and not pa.types.is_integer(column.type):
                raise bad(f"column {shorten(column.name)!r} is {column.type}, not numbers")
        try:
            config = Config.from_dict(parse_toml(meta["config"]))
        except ConfigError as exc:
            raise bad(f"its configuration is invalid ({shorten(str(exc), 200)})") from None
        try:
            events = data_frame({k: _from_json(k, meta["events"][k]) for k in _EVENT_COLUMNS})
        except (ValueError, TypeError) as exc:
            raise bad(f"its event log does not decode ({shorten(str(exc))})") from None
        df = table.to_pandas()
        signals = {k: df[k].to_numpy() for k in df.columns if k != "t" and k not in STATE_NAMES}
        return cls(
            config=config,
            t=df["t"].to_numpy(dtype=float),
            states=df[list(STATE_NAMES)].to_numpy(dtype=float),
            signals=signals,
            events=events,
            stats=meta["stats"],
            summary=meta["summary"],
            failure=meta["failure"],
            law=meta.get("law"),  # files written before it was stored: the configuration's
        )

    def __repr__(self) -> str:
        c = self.config
        end = f"t = {self.t[-1]:g} s" if len(self.t) else "no samples"
        f = self.failure
        status = "ok" if f is None else f"FAILED {failure_time(f)} ({f['kind']})"
        return (
            f"<Result {self.law or c.controller.kind}, {len(self.t)} samples to {end}: "
            f"{_verdict_line(self.verdicts)}; {status}>"
        )

    def _repr_html_(self) -> str:
        """A summary table and the verdicts, for Jupyter."""
        from .display import result_html

        return result_html(self)


def stick_slip(stick_fraction: Any, min_bit_speed: Any) -> Any:
    """The stick-slip verdict, the one definition every reader uses (:func:`verdicts`, safe
    maps, comparisons, the gym): the bit nearly stopped (|φ̇| < :data:`STICK_SPEED` in some
    sample, ``stick_fraction > 0``) or turned backwards faster than that between two samples
    (``min_bit_speed < STICK_SPEED``). Scalars or arrays (NaN, a case that did not run, is no
    stick-slip)."""
    return (np.asarray(stick_fraction) > 0.0) | (np.asarray(min_bit_speed) < STICK_SPEED)


def verdicts(summary: dict[str, Any]) -> dict[str, Any]:
    """Reads a run summary: ``stick_slip`` (:func:`stick_slip`), ``bit_bounce`` (at least one
    lift-off), ``n_lift_offs``, ``off_bottom_fraction``, ``n_impacts`` (collar/wall impacts),
    ``wall_contact_fraction`` and ``drive_out_of_range`` (some sample left the drive's
    plausible envelope: |I| above the stall current or |V_c| above twice the open-loop
    voltage, ``out_of_range_fraction`` > 0; docs/model.md, "Drive envelope"). A summary saved
    before that metric existed reads as inside the envelope."""
    return {
        "stick_slip": bool(stick_slip(summary["stick_fraction"], summary["min_bit_speed"])),
        "bit_bounce": bool(summary["n_lift_offs"] > 0),
        "n_lift_offs": int(summary["n_lift_offs"]),
        "off_bottom_fraction": float(summary["off_bottom_fraction"]),
        "n_impacts": int(summary["n_impacts"]),
        "wall_contact_fraction": float(summary["wall_contact_fraction"]),
        "drive_out_of_range": bool(summary.get("out_of_range_fraction", 0.0) > 0.0),
    }


def _verdict_line(v: dict[str, Any]) -> str:
    bounce = f"bit bounce ({v['n_lift_offs']} lift-offs)" if v["bit_bounce"] else "no bit bounce"
    parts = [
        "stick-slip" if v["stick_slip"] else "no stick-slip",
        bounce,
        f"{v['n_impacts']} wall impacts",
    ]
    if v.get("drive_out_of_range"):
        parts.append("DRIVE OUT OF RANGE (current or voltage beyond the drive's envelope)")
    return ", ".join(parts)


def _pandas(what: str) -> Any:
    return require("pandas", "study", what)


def failure_time(failure: Mapping[str, Any], digits: int = 6) -> str:
    """``at t = <t> s`` (``digits`` significant digits) for a failure, or ``at an unknown time``
    for one without a time (an initial state that is not finite, ...)."""
    t = failure.get("t")
    return f"at t = {t:.{digits}g} s" if isinstance(t, (int, float)) else "at an unknown time"


def _check_meta(meta: Any, bad: Callable[[str], Exception]) -> None:
    """Raise ``bad(reason)`` unless ``meta`` has the layout :meth:`Result.save` writes."""
    if not isinstance(meta, dict):
        raise bad(f"its metadata are a {type(meta).__name__}, not a table")
    for key in ("config", "events", "stats", "summary", "failure"):
        if key not in meta:
            raise bad(f"its metadata lack {key!r}")
    if not isinstance(meta["config"], str):
        raise bad("its configuration is not TOML text")
    events = meta["events"]
    if not isinstance(events, dict) or any(
        not isinstance(events.get(k), list) for k in _EVENT_COLUMNS
    ):
        raise bad(f"its event log lacks one of the columns {', '.join(_EVENT_COLUMNS)}")
    if len({len(events[k]) for k in _EVENT_COLUMNS}) > 1:
        raise bad("its event columns differ in length")
    for key in ("stats", "summary"):
        table = meta[key]
        if not isinstance(table, dict) or any(
            v is not None and not isinstance(v, (int, float, bool)) for v in table.values()
        ):
            raise bad(f"its {key} is not a table of numbers")
    failure = meta["failure"]
    if failure is not None and (
        not isinstance(failure, dict)
        or not isinstance(failure.get("message"), str)
        or not isinstance(failure.get("kind"), str)
        or not (failure.get("t") is None or isinstance(failure.get("t"), (int, float)))
    ):
        raise bad("its failure is not a table of kind, t and message")
    if not (meta.get("law") is None or isinstance(meta["law"], str)):
        raise bad("its law is not text")


def _jsonable(values: list[Any]) -> list[Any]:
    """NaN is not JSON: store it as null."""
    return [None if isinstance(v, float) and np.isnan(v) else v for v in values]


def _from_json(column: str, values: list[Any]) -> list[Any] | np.ndarray:
    if column in _EVENT_FLOATS:
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    return values
