"""Controller comparison on one case: open loop, PI speed loop, torque feedback, LQR and LQR with
the bit-speed observer, each at its default gains, with a table of the summary metrics and a
figure.

>>> from drillstring import compare
>>> cmp = compare.compare_controllers()             # doctest: +SKIP
>>> cmp.table[["stick_fraction", "n_lift_offs", "status"]]   # doctest: +SKIP
>>> cmp.figure().savefig("compare.png")             # doctest: +SKIP

The table has one row per controller (index: its label), in the order run. Its columns are the
run summary of the core (``docs/model.md``, "Outputs"), two metrics computed here
(``bit_speed_std_last_half``, ``peak_v_c_deviation``), the verdicts ``stick_slip``
(:func:`drillstring.result.stick_slip`, the one definition safe maps use too) and ``bit_bounce``
(``n_lift_offs > 0``), the controller ``kind`` and a ``status``: ``"ok"``, ``"failed at t = ...
s: ..."`` or, for a controller the installed core does not support yet, ``"not available:
..."`` (its metrics are then NaN).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ._extras import missing_extra

try:
    import pandas as pd
except ImportError as exc:
    raise missing_extra(exc, "study", "drillstring.compare") from exc

from . import _schema
from .config import CONTROLLER_KINDS, Config, RunConfig
from .display import setpoint_label
from .errors import ConfigError
from .plot import InlineFigure, compare_figure, controller_label
from .result import stick_slip

__all__ = [
    "CONTROLLERS",
    "METRIC_UNITS",
    "Comparison",
    "compare_controllers",
    "controller_configs",
    "run_configs",
    "summary_table",
]

#: The controllers compared by default, in this order (the open loop first, as the reference).
CONTROLLERS = ("open_loop", "pi", "torque_feedback", "lqr", "lqr_observer")

#: Kinds that an older installed core may not support; these are reported as "not available"
#: in the table instead of stopping the comparison.
OPTIONAL_KINDS = ("lqr_observer",)

#: Metrics the comparison adds to the run summary, each after the summary metric it follows.
_EXTRA_METRICS = {
    "mean_bit_speed_last_half": (("bit_speed_std_last_half", "rad/s"),),
    "max_table_speed_deviation": (("peak_v_c_deviation", "V"),),
}

#: Unit of every metric column of :func:`summary_table` ("" for counts and fractions).
METRIC_UNITS = dict(
    item
    for name, unit in _schema.SUMMARY_UNITS.items()
    for item in ((name, unit), *_EXTRA_METRICS.get(name, ()))
)

Progress = Callable[[str], None]


@dataclass
class Comparison:
    """The outcome of a comparison.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per configuration (see the module docstring).
    results : dict[str, Result]
        The runs that were made, by label (a controller the core does not support has none).
    unavailable : dict[str, str]
        Label -> why it was not run.
    """

    table: pd.DataFrame
    results: dict = field(default_factory=dict)
    unavailable: dict[str, str] = field(default_factory=dict)

    def figure(
        self,
        signals: Iterable[str] = ("bit_speed", "wob", "top_torque", "r"),
        title: str | None = None,
    ) -> InlineFigure:
        """The runs overlaid (:func:`drillstring.plot.compare_figure`)."""
        if not self.results:
            raise ValueError("no run to draw: " + "; ".join(self.unavailable.values()))
        if title is None:
            first = next(iter(self.results.values()))
            missing = ""
            if self.unavailable:
                missing = f" ({', '.join(self.unavailable)}: not available in the installed core)"
            title = (
                f"Controller comparison, {setpoint_label(first.config)}{missing}"
            )
        return compare_figure(self.results, signals, title)

    @property
    def ok(self) -> bool:
        """Whether every run that was made reached its end time."""
        return all(r.ok for r in self.results.values())


def controller_configs(
    base: Config | None = None,
    kinds: Iterable[str] = CONTROLLERS,
    t_end: float | None = None,
) -> dict[str, Config]:
    """``base`` (default: Table 1) with each controller kind, by label.

    The kind changes as in :meth:`Config.replace <drillstring.config.Config.replace>`: the
    base's gains where the kind uses them (``base``'s ``gains`` for ``lqr`` / ``lqr_observer``
    if it is itself an LQR case, ...), else the kind's defaults (Table 1 for the LQR, those of
    :mod:`drillstring.config` for ``pi`` and ``torque_feedback``); the base's
    ``controller.period`` and ``[sensors]`` stay, so a sampled base compares sampled laws.
    """
    base = base if base is not None else Config.paper()
    out = {}
    for kind in kinds:
        if kind not in CONTROLLER_KINDS:
            raise ConfigError(
                f"controller kind {kind!r} is not known: allowed one of {CONTROLLER_KINDS}",
                field="controller.kind",
                value=kind,
                allowed=f"one of {CONTROLLER_KINDS}",
            )
        cfg = base.replace({"controller.kind": kind})
        if t_end is not None:
            cfg = dataclasses.replace(cfg, run=_with_t_end(cfg.run, t_end))
        out[controller_label(cfg)] = cfg
    return out


def _with_t_end(run: RunConfig, t_end: float) -> RunConfig:
    try:
        return dataclasses.replace(run, t_end=t_end, dt=min(run.dt, t_end))
    except ConfigError as exc:
        raise exc.with_prefix("run") from None


def run_configs(
    configs: Mapping[str, Config],
    progress: Progress | None = None,
    optional: Iterable[str] = OPTIONAL_KINDS,
) -> Comparison:
    """Simulate each configuration and tabulate the summaries.

    Parameters
    ----------
    configs : mapping label -> Config
    progress : callable(str), optional
        Called after each run with a line such as ``"[2/5] PI speed loop: ok (0.01 s)"``.
    optional : iterable of str
        Controller kinds for which a :class:`ConfigError` (or the ``TypeError`` of a core built
        before the kind was wired) from the core means "not supported by the installed core":
        the comparison goes on and the table says so. For any other kind the error propagates.
    """
    from . import simulate  # served lazily by the package (needs the compiled core)

    optional = tuple(optional)
    results = {}
    unavailable = {}
    kinds = {}
    n = len(configs)
    for i, (label, cfg) in enumerate(configs.items(), start=1):
        kinds[label] = cfg.controller.kind
        start = time.perf_counter()
        try:
            res = simulate(cfg)
        except (ConfigError, TypeError) as exc:
            if cfg.controller.kind not in optional:
                raise
            unavailable[label] = f"{type(exc).__name__}: {exc}"
            if progress is not None:
                progress(f"[{i}/{n}] {label}: not available in the installed core ({exc})")
            continue
        results[label] = res
        if progress is not None:
            elapsed = time.perf_counter() - start
            progress(f"[{i}/{n}] {label}: {_status(res)} ({elapsed:.2f} s)")
    table = summary_table(results, unavailable, kinds)
    return Comparison(table=table, results=results, unavailable=unavailable)


def compare_controllers(
    base: Config | None = None,
    kinds: Iterable[str] = CONTROLLERS,
    t_end: float | None = None,
    progress: Progress | None = None,
) -> Comparison:
    """Run the controllers ``kinds`` on ``base`` (default: the Table 1 case, 30 s).

    ``lqr_observer`` is included when the installed core supports it; otherwise its row says
    ``"not available: ..."``. See :func:`controller_configs` for the gains.
    """
    return run_configs(controller_configs(base, kinds, t_end), progress)


def _status(res) -> str:
    if res.failure is None:
        return "ok"
    from .result import failure_time

    f = res.failure
    return f"failed {failure_time(f)}: {f['kind']}: {f['message']}"


def _extra_metrics(res) -> dict[str, float]:
    t = res.t
    if len(t) == 0:
        return {"bit_speed_std_last_half": np.nan, "peak_v_c_deviation": np.nan}
    last = t >= 0.5 * res.config.run.t_end
    speed = res["bit_speed"][last]
    p = res.config.params
    # The open-loop voltage K_m n omega_d(t) at the setpoint in force at each sample.
    v_open = p.k_m * p.n * res["omega_d"]
    return {
        "bit_speed_std_last_half": float(np.std(speed)) if speed.size else np.nan,
        "peak_v_c_deviation": float(np.max(np.abs(res["v_c"] - v_open))),
    }


def summary_table(
    results: Mapping[str, object],
    unavailable: Mapping[str, str] | None = None,
    kinds: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """A DataFrame with one row per run (index: label) of the metrics in :data:`METRIC_UNITS`,
    ``stick_slip``, ``bit_bounce``, ``kind`` and ``status``; ``df.attrs["units"]`` has the
    units. Labels in ``unavailable`` get a row of NaN metrics and ``"not available: <why>"``.
    Rows follow ``kinds`` (label -> controller kind) if given, else ``results`` then
    ``unavailable``."""
    unavailable = dict(unavailable or {})
    order = list(kinds) if kinds else [*results, *unavailable]
    rows = []
    for label in order:
        if label in results:
            res = results[label]
            row = {m: res.summary.get(m, np.nan) for m in METRIC_UNITS}
            row.update(_extra_metrics(res))
            row["stick_slip"] = bool(stick_slip(row["stick_fraction"], row["min_bit_speed"]))
            row["bit_bounce"] = bool(row["n_lift_offs"] > 0)
            row["kind"] = res.config.controller.kind
            row["status"] = _status(res)
        else:
            row = {m: np.nan for m in METRIC_UNITS}
            row["stick_slip"] = None
            row["bit_bounce"] = None
            row["kind"] = (kinds or {}).get(label, label)
            row["status"] = f"not available: {unavailable.get(label, 'not run')}"
        rows.append(row)
    df = pd.DataFrame(rows, index=pd.Index(order, name="controller"))
    for col in ("n_impacts", "n_lift_offs"):
        if df[col].notna().all():
            df[col] = df[col].astype(int)
    df.attrs["units"] = dict(METRIC_UNITS)
    return df
