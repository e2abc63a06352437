"""Short text and HTML representations of runs and configurations, for the REPL and Jupyter.

:func:`result_html` is :meth:`Result._repr_html_ <drillstring.result.Result._repr_html_>`;
:func:`config_repr` and :func:`config_html` are meant for ``Config.__repr__`` and
``Config._repr_html_``. They need only the core install (no pandas, no matplotlib).
"""

from __future__ import annotations

import dataclasses
from html import escape
from typing import TYPE_CHECKING, Any

from . import _schema
from .params import Params

if TYPE_CHECKING:
    from .config import Config
    from .result import Result

__all__ = [
    "SUMMARY_UNITS",
    "case_title",
    "config_changes",
    "config_html",
    "config_repr",
    "law_label",
    "result_html",
]

#: Unit of every entry of ``Result.summary`` ("" for counts and fractions).
SUMMARY_UNITS = _schema.SUMMARY_UNITS

_STYLE = "border-collapse:collapse;text-align:right;font-variant-numeric:tabular-nums"
_HEAD = "text-align:left;padding-right:1.5em"


def _num(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.5g}"
    return str(value)


def _rows(rows: list[tuple[str, str, str]]) -> str:
    return "".join(
        f"<tr><th style='{_HEAD}'>{escape(k)}</th><td>{escape(v)}</td>"
        f"<td style='text-align:left'>{escape(u)}</td></tr>"
        for k, v, u in rows
    )


def case_title(config: Config, law: str | None = None) -> str:
    """One line saying the case: controller (with gains), ω_d, F_0, and whether it is Table 1;
    ``law`` replaces the controller of ``config`` when another one ran (a Python controller
    of a :class:`~drillstring.simulator.Simulator`, ``Result.law``).

    >>> from drillstring import Config
    >>> case_title(Config.paper("lqr"))
    'Table 1, LQR K = [-20, 10, 1.6, 5.7, 0.013], ω_d = 11.6 rad/s, F_0 = 100 kN'
    """
    law = law or law_label(config)
    return f"{_where(config)}{law}, {setpoint_label(config)}" + reading_label(config)


def law_label(config: Config) -> str:
    """The controller of ``config`` in words, with its gains and sample period.

    >>> from drillstring import Config
    >>> law_label(Config.paper("pi"))
    'PI k_p = 50, k_i = 20'
    """
    c = config.controller
    if c.kind == "open_loop":
        law = "open loop (V_c = K_m n ω_d)"
    elif c.kind in ("lqr", "lqr_observer"):
        gains = ", ".join(f"{g:g}" for g in c.gains)
        law = ("LQR" if c.kind == "lqr" else "LQR on observer estimate") + f" K = [{gains}]"
    elif c.kind == "pi":
        law = f"PI k_p = {c.kp:g}, k_i = {c.ki:g}"
    else:
        law = f"torque feedback k_p = {c.kp:g}, k_i = {c.ki:g}, k_t = {c.kt:g}"
    if c.period > 0:
        law += f", sampled every {c.period:g} s"
    return law


def _where(config: Config) -> str:
    return "Table 1, " if config.params == Params.table1() else ""


def setpoint_label(config: Config) -> str:
    """``"ω_d = 11.6 rad/s, F_0 = 100 kN"``, or the schedules where ``[setpoint]`` has them
    (``"ω_d(t) = 2 → 11.6 rad/s over 0–10 s (linear), F_0 = 100 kN"``)."""
    p, sp = config.params, config.setpoint
    omega = sp.describe("omega_d", "rad/s")
    wob = sp.describe("f_0", "kN", 1e-3)
    return (
        (f"ω_d(t) = {omega}" if omega else f"ω_d = {p.omega_d:g} rad/s")
        + ", "
        + (f"F_0(t) = {wob}" if wob else f"F_0 = {p.f_0 / 1e3:g} kN")
    )


def reading_label(config: Config) -> str:
    """``""`` for the default readings of Eq. 11 and (A.6), else what differs, e.g.
    ``"; Fig. 6 reading (arm 2 r_h/3, c_h with d_o/2): qualitative"``."""
    from .config import FIG6_READING

    m = config.model
    if all(getattr(m, k) == v for k, v in FIG6_READING.items()):
        return "; Fig. 6 reading (arm 2 r_h/3, c_h with d_o/2): qualitative"
    arms = {"literal": "literal TOB", "flat_bit": "arm 2 r_h/3"}
    if m.tob_model == "arm":
        arms["arm"] = f"arm {m.friction_arm:g} m"
    parts = [arms[m.tob_model]] if m.tob_model in arms else []
    if m.drag_length == "radius":
        parts.append("c_h with d_o/2")
    return f"; {', '.join(parts)}" if parts else ""


# --- Result -------------------------------------------------------------------------------------


def _case(config: Config, law: str | None = None) -> str:
    return f"{case_title(config, law)}, t_end = {config.run.t_end:g} s"


def result_html(res: Result) -> str:
    """The verdicts (stick-slip, bit bounce, wall impacts, failure) and the summary table of
    one run, as an HTML fragment."""
    v = res.verdicts
    f = res.failure
    failure = "none" if f is None else f"at t = {f['t']:.6g} s: {f['kind']}: {f['message']}"
    verdicts = [
        ("stick-slip", "yes" if v["stick_slip"] else "no", ""),
        (
            "bit bounce",
            f"yes, {v['n_lift_offs']} lift-offs, {100 * v['off_bottom_fraction']:.1f} % off bottom"
            if v["bit_bounce"]
            else "no",
            "",
        ),
        ("wall impacts", str(v["n_impacts"]), ""),
        ("integration failure", failure, ""),
    ]
    metrics = [
        (k, _num(value), SUMMARY_UNITS[k])
        for k, value in res.summary.items()
        if k in SUMMARY_UNITS
    ]
    head = (
        f"<b>drillstring Result</b>: {escape(_case(res.config, res.law))}; {len(res.t)} samples,"
        f" {res.stats.get('n_accepted', 0)} steps"
    )
    return (
        f"<div>{head}<table style='{_STYLE}'>{_rows(verdicts)}</table>"
        f"<details><summary>summary</summary><table style='{_STYLE}'>{_rows(metrics)}"
        "</table></details></div>"
    )


# --- Config -------------------------------------------------------------------------------------


def config_changes(config: Config) -> dict[str, Any]:
    """The settings of ``config`` that differ from ``Config()`` (Table 1, open loop), as
    dotted keys (``"params.f_0"``) in section order; the controller kind and gains are always
    included."""
    default = type(config)()
    out: dict[str, Any] = {"controller.kind": config.controller.kind}
    for section in dataclasses.fields(config):
        mine, theirs = getattr(config, section.name), getattr(default, section.name)
        for f in dataclasses.fields(mine):
            value = getattr(mine, f.name)
            if value != getattr(theirs, f.name):
                out[f"{section.name}.{f.name}"] = value
    return out


def config_repr(config: Config) -> str:
    """One line: the case (:func:`case_title`), the run length and what else differs from the
    defaults, e.g. ``<Config Table 1, LQR K = [-20, ...], ω_d = 11.6 rad/s, F_0 = 100 kN,
    t_end = 30 s; otherwise the defaults>``."""
    changed = {
        k: v
        for k, v in config_changes(config).items()
        if k not in ("controller.kind", "controller.gains", "params.omega_d", "params.f_0")
        and k != "run.t_end"
    }
    rest = ", ".join(f"{k} = {_num(v)}" for k, v in changed.items())
    others = f"also changed: {rest}" if rest else "otherwise the defaults"
    return f"<Config {_case(config)}; {others}>"


def config_html(config: Config) -> str:
    """The case line, the settings that differ from the defaults, and every section in a
    collapsed table, as an HTML fragment."""
    changed = [(k, _num(v), "") for k, v in config_changes(config).items()]
    sections = "".join(
        f"<details><summary>{escape(s.name)}</summary><table style='{_STYLE}'>"
        + _rows(
            [
                (f.name, _num(getattr(getattr(config, s.name), f.name)), "")
                for f in dataclasses.fields(getattr(config, s.name))
            ]
        )
        + "</table></details>"
        for s in dataclasses.fields(config)
    )
    return (
        f"<div><b>drillstring Config</b>: {escape(_case(config))}"
        f"<table style='{_STYLE}'>{_rows(changed)}</table>{sections}</div>"
    )
