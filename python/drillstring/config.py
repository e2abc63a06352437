"""The run configuration: physical parameters, controller, wall model, solver, run and model
options; loaded from and saved to TOML.

A configuration file has one table per section, every key optional (missing keys take the
Table 1 / default value)::

    [params]          # drillstring.params.Params, SI units
    f_0 = 100e3
    [controller]      # kind = "open_loop" | "lqr" | "lqr_observer" | "pi" | "torque_feedback"
    kind = "lqr"
    gains = [-20.0, 10.0, 1.6, 5.7, 0.013]
    period = 0.0      # s; > 0: sampled-data law with zero-order hold (0: continuous)
    [sensors]         # <signal>_period, _delay, _noise, _quantum for table_angle, table_speed,
                      # current, top_torque, bit_speed, wob (non-zero: controller.period > 0),
                      # seed
    [setpoint]        # omega_d, f_0 = [[t, value], ...] (empty: the constant of [params]),
    omega_d = [[0.0, 2.0], [10.0, 11.6]]    # a 10 s start-up ramp
    interpolation = "linear"                 # or "step"
    [wall]            # model = "impact" | "compliant" | "none"
    [solver]          # rtol, atol, max_step, event_samples, max_steps
    [run]             # t_end, dt, r0, theta0, phi0, max_samples
    [model]           # tob_model = "radius_scaled" | "literal" | "flat_bit" | "arm",
                      # friction_arm (m, with "arm"), drag_length = "diameter" | "radius",
                      # elastic_moment, bit_contact

Every key, its unit, default, range and doc is defined once, in the core's schema
(``drillcore::config``, generated into :mod:`drillstring._schema`; ``docs/configuration.md``
lists them), and every value is checked by the core: a TOML file, a dataclass built in Python and
a swept value of a study get the same message. Unknown keys, wrong types and out-of-range values
raise :class:`~drillstring.errors.ConfigError` (wrong types
:class:`~drillstring.errors.ConfigTypeError`, a subclass) whose message starts with the dotted
key, e.g. ``params.f_0 = 100.0 is out of range: ...``.

Controller laws (all are Eq. 21 with kind-specific gains; ``z`` as in :mod:`drillstring.lqr`)::

    open_loop        V_c = K_m n omega_d
    lqr              V_c = K_m n omega_d - K . z                        K = gains
    lqr_observer     V_c = K_m n omega_d - K . zhat   zhat from the observer of
                                                      drillstring.observer (surface measurements)
    pi               V_c = K_m n omega_d - kp (dphi_rt - omega_d) - ki (phi_rt - omega_d t)
    torque_feedback  V_c = (pi law) - kt k_T (phi_rt - phi)             ("soft torque")

:meth:`Config.to_core_dict` flattens everything into the core's dotted keys.
"""

from __future__ import annotations

import ast
import dataclasses
import difflib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._schema import (
    FIELDS,
    ControllerFields,
    ModelFields,
    RunFields,
    SensorsFields,
    SetpointFields,
    SolverFields,
    WallFields,
)
from .errors import ConfigError, ConfigTypeError
from .params import Params, check_section
from .tomlio import parse_toml, read_toml

__all__ = [
    "CONTROLLER_KINDS",
    "Config",
    "ControllerConfig",
    "ModelConfig",
    "RunConfig",
    "SensorsConfig",
    "SetpointConfig",
    "SolverConfig",
    "WallConfig",
    "TOB_MODELS",
    "DRAG_LENGTHS",
    "INTERPOLATIONS",
    "SIGNALS",
    "FIG6_READING",
    "WALL_MODELS",
    "load",
    "loads",
    "kind_keys",
    "preset",
]


def _schema_row(section: str, name: str) -> dict[str, Any]:
    return next(r for r in FIELDS if r["section"] == section and r["name"] == name)


CONTROLLER_KINDS: tuple[str, ...] = tuple(_schema_row("controller", "kind")["choices"])
WALL_MODELS: tuple[str, ...] = tuple(_schema_row("wall", "model")["choices"])
TOB_MODELS: tuple[str, ...] = tuple(_schema_row("model", "tob_model")["choices"])
DRAG_LENGTHS: tuple[str, ...] = tuple(_schema_row("model", "drag_length")["choices"])
INTERPOLATIONS: tuple[str, ...] = tuple(_schema_row("setpoint", "interpolation")["choices"])
#: The measured signals of a sampled-data controller (``drillcore::model::sensor::SIGNALS``), in
#: the order of the ``[sensors]`` keys.
SIGNALS: tuple[str, ...] = tuple(
    dict.fromkeys(
        r["name"].removesuffix("_period")
        for r in FIELDS
        if r["section"] == "sensors" and r["name"].endswith("_period")
    )
)

def kind_keys(kind: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The ``[controller]`` keys that controller ``kind`` uses and those it does not, by the
    schema's ``used_by`` (a key without one, such as ``period``, is used by every kind):
    what :meth:`Config.replace` keeps and drops when the kind changes to ``kind``.

    >>> kind_keys("pi")
    (('kind', 'kp', 'ki', 'period'), ('gains', 'kt'))
    """
    _check_choice("controller.kind", kind, CONTROLLER_KINDS)
    used, unused = [], []
    for row in FIELDS:
        if row["section"] == "controller":
            users = row["used_by"]
            (used if users is None or kind in ast.literal_eval(users) else unused).append(
                row["name"]
            )
    return tuple(used), tuple(unused)


#: Default gains of the industry baselines (checked stable on the reduced model in the tests).
PI_DEFAULTS = {"kp": _schema_row("controller", "kp")["default"],
               "ki": _schema_row("controller", "ki")["default"]}
TORQUE_FEEDBACK_DEFAULTS = {**PI_DEFAULTS, "kt": _schema_row("controller", "kt")["default"]}


def _check_choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str):
        raise ConfigTypeError(
            f"{name} must be a string, one of {choices}, got {type(value).__name__} {value!r}",
            field=name,
            value=value,
            allowed=f"one of {choices}",
        )
    if value not in choices:
        lowered = {c.lower(): c for c in choices}
        close = [lowered[c] for c in difflib.get_close_matches(value.lower(), list(lowered), n=1)]
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"{name} = {value!r} is not allowed: allowed one of {choices}{hint}",
            field=name,
            value=value,
            allowed=f"one of {choices}",
        )
    return value


def _check_int(name: str, value: object, lo: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ConfigTypeError(
            f"{name} must be an integer >= {lo}, got {type(value).__name__} {value!r}",
            field=name,
            value=value,
            allowed=f"an integer >= {lo}",
        )
    if value < lo:
        raise ConfigError(
            f"{name} = {value!r} is out of range: allowed an integer >= {lo}",
            field=name,
            value=value,
            allowed=f"an integer >= {lo}",
        )
    return int(value)


@dataclass(frozen=True)
class ControllerConfig(ControllerFields):
    """Which controller drives the rotary table, and its gains (see the module docstring).

    ``kind`` is one of :data:`CONTROLLER_KINDS` (default ``"open_loop"``); ``gains`` (K1..K5 of
    Eq. 21, ``lqr`` / ``lqr_observer``, default Table 1), ``kp``, ``ki`` (``pi``,
    ``torque_feedback``) and ``kt`` (``torque_feedback``). A gain that the kind does not use
    must be left ``None``; one the kind uses but that is ``None`` takes its default. Hence a
    saved and reloaded configuration is identical.
    """

    def __post_init__(self) -> None:
        check_section(self, "controller")

    def equivalent_gains(self, params: Params) -> tuple[float, float, float, float, float]:
        """The gains K1..K5 for which Eq. 21 is this controller's law (the core's
        ``RunConfig::equivalent_gains``): ``open_loop`` -> 0; ``pi`` -> (0, ki, kp, 0, 0);
        ``torque_feedback`` -> (-kt k_T, ki, kp, 0, 0), since k_T (phi_rt - phi) = -k_T z1."""
        from . import _drillcore

        flat = _flat({"params": params.to_dict(), "controller": _section_dict(self)})
        return tuple(_drillcore.equivalent_gains(flat))  # type: ignore[return-value]


@dataclass(frozen=True)
class SensorsConfig(SensorsFields):
    """What a sampled-data controller (``controller.period > 0``) measures: per signal of
    :data:`SIGNALS` a sample period ``<signal>_period`` (s, a multiple of ``controller.period``;
    0 = every controller sample), a delay ``<signal>_delay`` (s, a multiple of
    ``controller.period``), the standard deviation ``<signal>_noise`` of additive Gaussian noise
    and a quantization step ``<signal>_quantum`` (in the signal's unit; 0 = none), and the
    ``seed`` of the noise (one stream per signal). All zero (the default) are ideal sensors; with
    ``controller.period = 0`` they must be (checked by :class:`Config`)."""

    def __post_init__(self) -> None:
        check_section(self, "sensors")


def _pairs(value: Any) -> Any:
    """A schedule given as any sequence of pairs (a list of lists, a numpy array) as a list of
    lists for the core; anything else is passed on for the core to reject."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [list(p) if isinstance(p, (list, tuple)) else p for p in value]
    return value


@dataclass(frozen=True)
class SetpointConfig(SetpointFields):
    """Setpoint schedules: ``omega_d`` (rad/s) and ``f_0`` (N), each a sequence of ``(t, value)``
    pairs with strictly increasing t >= 0 s (at most 16), held at the first value before the
    first point and at the last after the last; empty (the default) is the constant
    ``params.omega_d`` / ``params.f_0``. ``interpolation`` (``"linear"`` ramps or ``"step"``s)
    applies to both. Stored as tuples of ``(t, value)`` float pairs.

    >>> SetpointConfig(omega_d=[[0, 2.0], [10, 11.6]]).omega_d
    ((0.0, 2.0), (10.0, 11.6))
    """

    def __post_init__(self) -> None:
        schedules = [f.name for f in dataclasses.fields(self)
                     if _schema_row("setpoint", f.name)["kind"] == "points"]  # fmt: skip
        for name in schedules:
            object.__setattr__(self, name, _pairs(getattr(self, name)))
        check_section(self, "setpoint")
        for name in schedules:
            points = tuple(tuple(float(x) for x in p) for p in getattr(self, name))
            object.__setattr__(self, name, points)

    def at(self, name: str, t: Any, constant: float) -> np.ndarray:
        """The schedule ``name`` (``"omega_d"`` or ``"f_0"``) at the times ``t``: held at the
        first value before the first point and at the last after the last, linear or a step in
        between (``drillcore::model::setpoint::Schedule::value``, against which
        ``tests/test_config_schedule.py`` checks it); ``constant`` where the schedule is empty.
        """
        times = np.asarray(t, dtype=float)
        points = getattr(self, name)
        if not points:
            return np.full(times.shape, float(constant))
        ts, vs = np.asarray(points, dtype=float).T
        if self.interpolation == "linear":
            return np.interp(times, ts, vs)
        return vs[np.maximum(np.searchsorted(ts, times, side="right") - 1, 0)]

    def describe(self, name: str, unit: str, scale: float = 1.0) -> str | None:
        """``"2 → 11.6 rad/s over 0–10 s (linear)"`` for a schedule, ``None`` if empty."""
        points = getattr(self, name)
        if not points:
            return None
        (t0, v0), (t1, v1) = points[0], points[-1]
        if len(points) == 1:
            return f"{v0 * scale:g} {unit}"
        return (
            f"{v0 * scale:g} → {v1 * scale:g} {unit} over {t0:g}–{t1:g} s ({self.interpolation})"
        )


@dataclass(frozen=True)
class WallConfig(WallFields):
    """Collar/borehole-wall contact. Restitution and friction are in :class:`Params`.

    ``model``: ``"impact"`` (momentum balance, Eqs. 15-17, default), ``"compliant"`` (penalty
    spring-damper ``k_w``, ``c_w`` while in contact, friction regularised by ``v_eps``) or
    ``"none"`` (no wall, for verification). ``rest_threshold``: the impact wall's approach speed
    below which the collar stays in sustained contact.
    """

    def __post_init__(self) -> None:
        check_section(self, "wall")


@dataclass(frozen=True)
class SolverConfig(SolverFields):
    """Integrator settings (adaptive Dormand-Prince with event location): ``rtol``, ``atol``,
    ``max_step`` (s), ``event_samples`` (interior points per step at which event functions are
    sampled), ``max_steps`` (step budget of the whole run)."""

    def __post_init__(self) -> None:
        check_section(self, "solver")


@dataclass(frozen=True)
class RunConfig(RunFields):
    """Length of the run ``t_end`` (s), output interval ``dt`` (s, <= t_end), initial lateral
    offset ``r0`` (m, below the clearance) and the budget of output samples ``max_samples``
    (t_end / dt + 1; a stored sample costs about 420 bytes)."""

    def __post_init__(self) -> None:
        check_section(self, "run")


@dataclass(frozen=True)
class ModelConfig(ModelFields):
    """Readings of the paper that are options (docs/model.md): ``tob_model``
    (``"radius_scaled"``: T = F [mu f(dphi) r_h + zeta sqrt(r_h delta_c)], default;
    ``"literal"``: Eq. 11 as printed), ``elastic_moment`` (the moment of the elastic bending
    force about the mass centre in Eq. 3; default true, the paper omits it) and ``bit_contact``
    (default true; false keeps the bit off bottom, for verification)."""

    def __post_init__(self) -> None:
        check_section(self, "model")


_SECTIONS: dict[str, type] = {
    "params": Params,
    "controller": ControllerConfig,
    "sensors": SensorsConfig,
    "setpoint": SetpointConfig,
    "wall": WallConfig,
    "solver": SolverConfig,
    "run": RunConfig,
    "model": ModelConfig,
}


def _plain(value: Any) -> Any:
    """Tuples (gains, schedules and their pairs) as lists, the TOML arrays."""
    return [_plain(v) for v in value] if isinstance(value, (tuple, list)) else value


def _section_dict(section: Any) -> dict[str, Any]:
    """A section as its TOML table; ``None`` (unused controller gains) is left out."""
    out = {}
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if value is not None:
            out[f.name] = _plain(value)
    return out


def _flat(nested: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    return {f"{s}.{k}": v for s, table in nested.items() for k, v in table.items()}


@dataclass(frozen=True)
class Config:
    """A complete run configuration. Defaults are the paper's open-loop case (Table 1)."""

    params: Params = field(default_factory=Params)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    wall: WallConfig = field(default_factory=WallConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    run: RunConfig = field(default_factory=RunConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    setpoint: SetpointConfig = field(default_factory=SetpointConfig)

    def __post_init__(self) -> None:
        from . import _drillcore

        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ConfigTypeError(
                    f"{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}",
                    field=name,
                    value=getattr(self, name),
                    allowed=cls.__name__,
                )
        # The relations between sections (r0 inside the clearance, the output and step
        # budgets, sensors against controller.period), checked by the core.
        _drillcore.check_config(self.to_core_dict())

    def __repr__(self) -> str:
        from .display import config_repr

        return config_repr(self)

    def _repr_html_(self) -> str:
        from .display import config_html

        return config_html(self)

    def replace(self, changes: Mapping[str, Any]) -> Config:
        """A copy with the dotted keys of ``changes`` set (``{"params.f_0": 150e3,
        "controller.kind": "lqr"}``; a bare parameter name such as ``"f_0"`` means
        ``params.f_0``), checked by the core like any configuration. The same keys name the
        sweeps and distributions of a study (:mod:`drillstring.study`).

        Changing ``controller.kind`` keeps every ``[controller]`` key that the new kind also
        uses (``period`` always; ``gains``, ``kp``, ``ki``, ``kt`` where the schema's
        ``used_by`` lists the new kind) and drops only the gains it does not use
        (:func:`kind_keys` says which; ``docs/configuration.md`` has the table), so a sampled
        controller stays sampled on the same ``[sensors]``. A key given in ``changes`` is
        always set: a gain the new kind does not use is then an error naming it.

        >>> Config.paper("lqr").replace({"controller.period": 0.01}).replace(
        ...     {"controller.kind": "pi"}).controller.period
        0.01
        """
        if not isinstance(changes, Mapping):
            raise ConfigTypeError(
                f"replace() takes a mapping of dotted keys, got {type(changes).__name__}",
                allowed="a mapping such as {'params.f_0': 150e3}",
            )
        nested = self.to_dict()
        for key, value in changes.items():
            dotted = str(key) if "." in str(key) else f"params.{key}"
            section, _, name = dotted.partition(".")
            nested.setdefault(section, {})[name] = value
        kind = nested.get("controller", {}).get("kind")
        if kind != self.controller.kind and kind in CONTROLLER_KINDS:
            given = {k.partition(".")[2] for k in map(str, changes) if k.startswith("controller.")}
            kept, _ = kind_keys(kind)
            nested["controller"] = {k: v for k, v in nested["controller"].items()
                                    if k in kept or k in given}  # fmt: skip
        return Config.from_dict(nested)

    # --- presets -----------------------------------------------------------------------------

    @classmethod
    def paper(cls, controller: str = "open_loop") -> Config:
        """Table 1 with the given controller kind at its default gains (``"lqr"``: Table 1)."""
        return cls(controller=ControllerConfig(kind=controller))

    # --- dict / TOML -------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Config:
        """Build from a nested mapping as read from TOML; missing keys take their defaults.
        The core checks the whole table (unknown keys with "did you mean", types, ranges,
        relations) before any section is built."""
        from . import _drillcore

        if not isinstance(data, Mapping):
            raise ConfigTypeError(
                f"a configuration must be a table, got {type(data).__name__}", value=data
            )
        table = _drillcore.check_table(dict(data))
        return cls(**{name: sec(**table[name]) for name, sec in _SECTIONS.items()})

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict (the TOML layout); ``None`` (unused controller gains) is left out."""
        return {name: _section_dict(getattr(self, name)) for name in _SECTIONS}

    def dumps(self) -> str:
        """The configuration as TOML text (every value written, so the file is complete)."""
        try:
            import tomli_w  # the standard library reads TOML but does not write it
        except ImportError as exc:
            raise ImportError(
                "saving a configuration needs the tomli-w package: pip install tomli-w"
            ) from exc
        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | Path) -> None:
        """Write the configuration to ``path`` as TOML."""
        Path(path).write_text(self.dumps(), encoding="utf-8")

    # --- for the Rust core -------------------------------------------------------------------

    def to_core_dict(self) -> dict[str, Any]:
        """Flatten to the core's dotted keys ``{"<section>.<name>": value}`` (the schema's keys,
        ``docs/configuration.md``); unused controller gains are left out, ``controller.gains``
        is a list of 5 floats."""
        return _flat(self.to_dict())

    def observer_arrays(self) -> dict[str, np.ndarray]:
        """Observer matrices for ``lqr_observer`` (empty dict for other kinds), as the core
        designs them (``RunConfig::observer``, the gains a Rust run of this configuration
        uses bit for bit).

        Keys ``A`` (n, n), ``B`` (n, 1), ``C`` (p, n), ``L`` (n, p), ``w`` (n,): the observer
        ``dzhat/dt = A zhat + B u + w + L (y - C zhat)`` of :mod:`drillstring.observer` with
        its default measurements (table angle, table speed, current, top torque, as deviations)
        and the load-torque state; the controller uses ``zhat[:5]``. With
        ``controller.period`` T > 0, ``L`` is the gain of the discrete estimator designed for T
        and the key ``period`` holds T. :func:`~drillstring.observer.design_observer` (scipy)
        computes the same gains independently (``tests/test_observer_design.py``: equal to
        1e-9 relative).
        """
        if self.controller.kind != "lqr_observer":
            return {}
        from . import _drillcore

        out = dict(_drillcore.observer_design(self.to_core_dict()))
        if "period" in out:
            out["period"] = np.array(out["period"])
        return out


def loads(text: str) -> Config:
    """Parse a configuration from TOML text (:func:`drillstring.tomlio.parse_toml`: deep
    nesting, huge integers and invalid TOML are :class:`ConfigError`)."""
    return Config.from_dict(parse_toml(text))


def load(path: str | Path) -> Config:
    """Read a configuration from a TOML file."""
    path = Path(path)
    data = read_toml(path, "configuration")
    try:
        return Config.from_dict(data)
    except ConfigError as exc:
        raise type(exc)(
            f"{path}: {exc}", field=exc.field, value=exc.value, allowed=exc.allowed
        ) from None


#: The reading of Eq. 11 and (A.6) with which the open loop shows the wall impacts of Fig. 6: the
#: flat-bit friction arm 2 r_h / 3 and the drag with the collar radius (docs/model.md, "Fig. 6").
FIG6_READING: dict[str, Any] = {"tob_model": "flat_bit", "drag_length": "radius"}


def preset(name: str) -> Config:
    """A named configuration: ``"paper"`` / ``"paper_open_loop"`` (Table 1, no control),
    ``"paper_closed_loop"`` (Table 1 with the Table 1 LQR gains), and ``"paper_fig6"`` /
    ``"paper_fig6_closed_loop"``: the same with :data:`FIG6_READING` (flat-bit friction arm,
    drag with the collar radius), a qualitative reproduction of the open-loop wall impacts of
    the paper's Fig. 6, not an agreement with its numbers."""
    presets = {
        "paper": "open_loop",
        "paper_open_loop": "open_loop",
        "paper_closed_loop": "lqr",
        "paper_fig6": "open_loop",
        "paper_fig6_closed_loop": "lqr",
    }
    kind = _check_choice("preset", name, tuple(presets))
    cfg = Config.paper(presets[kind])
    if kind.startswith("paper_fig6"):
        cfg = dataclasses.replace(cfg, model=ModelConfig(**FIG6_READING))
    return cfg
