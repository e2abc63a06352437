"""The run configuration: physical parameters, controller, wall model, solver, run and model
options; loaded from and saved to TOML.

A configuration file has one table per section, every key optional (missing keys take the
Table 1 / default value)::

    [params]          # drillstring.params.Params, SI units
    f_0 = 100e3
    [controller]      # kind = "open_loop" | "lqr" | "lqr_observer" | "pi" | "torque_feedback"
    kind = "lqr"
    gains = [-20.0, 10.0, 1.6, 5.7, 0.013]
    [wall]            # model = "impact" | "compliant"
    [solver]          # rtol, atol, max_step, event_samples, max_steps
    [run]             # t_end, dt, r0
    [model]           # tob_model = "radius_scaled" | "literal" | "flat_bit" | "arm",
                      # friction_arm (m, with "arm"), drag_length = "diameter" | "radius",
                      # elastic_moment = true

Unknown keys, wrong types and out-of-range values raise :class:`~drillstring.errors.ConfigError`
(wrong types :class:`~drillstring.errors.ConfigTypeError`, a subclass) whose message starts with
the dotted key, e.g. ``params.f_0 = 100.0 is out of range: ...``.

Controller laws (all are Eq. 21 with kind-specific gains; ``z`` as in :mod:`drillstring.lqr`)::

    open_loop        V_c = K_m n omega_d
    lqr              V_c = K_m n omega_d - K . z                        K = gains
    lqr_observer     V_c = K_m n omega_d - K . zhat   zhat from the observer of
                                                      drillstring.observer (surface measurements)
    pi               V_c = K_m n omega_d - kp (dphi_rt - omega_d) - ki (phi_rt - omega_d t)
    torque_feedback  V_c = (pi law) - kt k_T (phi_rt - phi)             ("soft torque")

:meth:`Config.to_core_dict` flattens everything for the Rust binding; see its docstring for the
keys.
"""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, ConfigTypeError
from .lqr import TABLE1_GAINS
from .params import _FINITE, _NONNEGATIVE, _POSITIVE, Params, _Range, check_real

__all__ = [
    "CONTROLLER_KINDS",
    "Config",
    "ControllerConfig",
    "ModelConfig",
    "RunConfig",
    "SolverConfig",
    "WallConfig",
    "TOB_MODELS",
    "DRAG_LENGTHS",
    "FIG6_READING",
    "WALL_MODELS",
    "load",
    "loads",
    "preset",
]

CONTROLLER_KINDS = ("open_loop", "lqr", "lqr_observer", "pi", "torque_feedback")
WALL_MODELS = ("impact", "compliant")
TOB_MODELS = ("radius_scaled", "literal", "flat_bit", "arm")
DRAG_LENGTHS = ("diameter", "radius")

#: Default gains of the industry baselines (checked stable on the reduced model in the tests).
PI_DEFAULTS = {"kp": 50.0, "ki": 20.0}
TORQUE_FEEDBACK_DEFAULTS = {"kp": 50.0, "ki": 20.0, "kt": 0.05}

#: Which controller kinds use each gain field.
_GAIN_USERS = {
    "gains": ("lqr", "lqr_observer"),
    "kp": ("pi", "torque_feedback"),
    "ki": ("pi", "torque_feedback"),
    "kt": ("torque_feedback",),
}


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


def _check_bool(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigTypeError(
            f"{name} must be true or false, got {type(value).__name__} {value!r}",
            field=name,
            value=value,
            allowed="true or false",
        )
    return bool(value)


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


def _set(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class ControllerConfig:
    """Which controller drives the rotary table, and its gains (see the module docstring).

    Attributes
    ----------
    kind : str
        One of :data:`CONTROLLER_KINDS`; default ``"open_loop"``.
    gains : tuple of 5 floats or None
        ``lqr`` / ``lqr_observer`` only: K1..K5 of Eq. 21 (V/rad, V/rad, V s/rad, V s/rad, V/A);
        default Table 1, ``(-20, 10, 1.6, 5.7, 0.013)``.
    kp : float or None
        ``pi`` / ``torque_feedback``: proportional gain on the table speed error, V s/rad, >= 0.
    ki : float or None
        ``pi`` / ``torque_feedback``: integral gain on the table angle error, V/rad, >= 0.
    kt : float or None
        ``torque_feedback`` only: gain on the measured top torque, V/(N m), >= 0.

    A gain that the kind does not use must be left ``None``; one the kind uses but that is
    ``None`` takes its default. Hence a saved and reloaded configuration is identical.
    """

    kind: str = "open_loop"
    gains: tuple[float, ...] | None = None
    kp: float | None = None
    ki: float | None = None
    kt: float | None = None

    def __post_init__(self) -> None:
        kind = _check_choice("kind", self.kind, CONTROLLER_KINDS)
        uses = [name for name, kinds in _GAIN_USERS.items() if kind in kinds]
        for name, kinds in _GAIN_USERS.items():
            if name not in uses and getattr(self, name) is not None:
                raise ConfigError(
                    f"{name} is not used by controller kind {kind!r} (only by {kinds});"
                    f" remove it or change kind",
                    field=name,
                    value=getattr(self, name),
                    allowed="absent",
                )
        if "gains" in uses:
            gains = TABLE1_GAINS if self.gains is None else self.gains
            if isinstance(gains, (str, bytes, Mapping)) or not hasattr(gains, "__len__"):
                raise ConfigTypeError(
                    f"gains must be a list of 5 numbers [K1, K2, K3, K4, K5], got"
                    f" {type(gains).__name__} {gains!r}",
                    field="gains",
                    value=gains,
                    allowed="a list of 5 numbers",
                )
            if len(gains) != 5:
                raise ConfigError(
                    f"gains must have 5 entries [K1, K2, K3, K4, K5], got {len(gains)}",
                    field="gains",
                    value=gains,
                    allowed="5 entries",
                )
            units = ("V/rad", "V/rad", "V s/rad", "V s/rad", "V/A")
            _set(
                self,
                "gains",
                tuple(
                    check_real(f"gains[{i}]", g, _FINITE, u)
                    for i, (g, u) in enumerate(zip(gains, units, strict=True))
                ),
            )
        defaults = TORQUE_FEEDBACK_DEFAULTS if kind == "torque_feedback" else PI_DEFAULTS
        units = {"kp": "V s/rad", "ki": "V/rad", "kt": "V/(N m)"}
        for name in ("kp", "ki", "kt"):
            if name in uses:
                value = defaults[name] if getattr(self, name) is None else getattr(self, name)
                _set(self, name, check_real(name, value, _NONNEGATIVE, units[name]))

    def equivalent_gains(self, params: Params) -> tuple[float, float, float, float, float]:
        """The gains K1..K5 for which Eq. 21 is this controller's law.

        ``open_loop`` -> 0; ``pi`` -> (0, ki, kp, 0, 0); ``torque_feedback`` ->
        (-kt k_T, ki, kp, 0, 0), since k_T (phi_rt - phi) = -k_T z1.
        """
        if self.gains is not None:
            return self.gains  # type: ignore[return-value]
        if self.kind == "open_loop":
            return (0.0, 0.0, 0.0, 0.0, 0.0)
        k1 = -self.kt * params.derived().k_t if self.kind == "torque_feedback" else 0.0
        return (k1, self.ki, self.kp, 0.0, 0.0)


@dataclass(frozen=True)
class WallConfig:
    """Collar/borehole-wall contact. Restitution and friction are in :class:`Params`.

    Attributes
    ----------
    model : str
        ``"impact"`` (momentum balance, Eqs. 15-17, default) or ``"compliant"`` (penalty
        spring-damper while in contact).
    k_w : float
        Compliant wall stiffness, N/m, > 0; default 1e8.
    c_w : float
        Compliant wall damping, N s/m, >= 0; default 2.7e5 (a restitution of about 0.5 for
        k_w = 1e8 N/m and the Table 1 lateral mass m + m_f).
    v_eps : float
        Compliant wall: slip speed, m/s, > 0, of the regularised Coulomb friction
        -mu_w F_r tanh(v_s / v_eps); default 1e-3.
    rest_threshold : float
        Impact wall: normal approach speed, m/s, >= 0, below which an impact ends the bouncing
        and the collar stays in sustained contact (rolling or sliding); default 1e-3 (the
        Rust ``ContactOptions::sticking_velocity``).
    """

    model: str = "impact"
    k_w: float = 1e8
    c_w: float = 2.7e5
    v_eps: float = 1e-3
    rest_threshold: float = 1e-3

    def __post_init__(self) -> None:
        _check_choice("model", self.model, WALL_MODELS)
        _set(self, "k_w", check_real("k_w", self.k_w, _POSITIVE, "N/m"))
        _set(self, "c_w", check_real("c_w", self.c_w, _NONNEGATIVE, "N s/m"))
        _set(self, "v_eps", check_real("v_eps", self.v_eps, _POSITIVE, "m/s"))
        _set(
            self,
            "rest_threshold",
            check_real("rest_threshold", self.rest_threshold, _NONNEGATIVE, "m/s"),
        )


@dataclass(frozen=True)
class SolverConfig:
    """Integrator settings (adaptive Dormand-Prince with event location).

    Attributes
    ----------
    rtol : float
        Relative tolerance, in (0, 1); default 1e-6.
    atol : float
        Absolute tolerance, > 0; default 1e-9.
    max_step : float
        Largest step, s, > 0; default 0.05.
    event_samples : int
        Interior points per step at which event functions are sampled so that two crossings
        within one step are not missed, >= 1; default 4.
    max_steps : int
        Step budget of the whole run, >= 1; default 10 000 000.
    """

    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float = 0.05
    event_samples: int = 4
    max_steps: int = 10_000_000

    def __post_init__(self) -> None:
        _set(self, "rtol", check_real("rtol", self.rtol, _Range(0.0, 1.0, False, False)))
        _set(self, "atol", check_real("atol", self.atol, _POSITIVE))
        _set(self, "max_step", check_real("max_step", self.max_step, _POSITIVE, "s"))
        _set(self, "event_samples", _check_int("event_samples", self.event_samples, 1))
        _set(self, "max_steps", _check_int("max_steps", self.max_steps, 1))


@dataclass(frozen=True)
class RunConfig:
    """Length of the run, output grid and initial condition.

    Attributes
    ----------
    t_end : float
        Simulated time, s, > 0; default 30.
    dt : float
        Output sampling interval, s, in (0, t_end]; default 1e-3.
    r0 : float
        Initial lateral offset of the collar centre from the borehole axis, m, in
        [0, clearance); default 1e-3. The rest of the initial state follows MODEL-NOTES.
    theta0 : float
        Initial direction theta(0) of that offset, rad, finite; default 0.
    phi0 : float
        Initial bit angle phi(0), rad, finite; default 0 (the phase of the formation surface
        s_0 sin(n_b phi) and of the unbalance at t = 0).
    """

    t_end: float = 30.0
    dt: float = 1e-3
    r0: float = 1e-3
    theta0: float = 0.0
    phi0: float = 0.0

    def __post_init__(self) -> None:
        _set(self, "t_end", check_real("t_end", self.t_end, _POSITIVE, "s"))
        _set(self, "dt", check_real("dt", self.dt, _Range(0.0, self.t_end, False, True), "s"))
        _set(self, "r0", check_real("r0", self.r0, _NONNEGATIVE, "m"))
        _set(self, "theta0", check_real("theta0", self.theta0, _FINITE, "rad"))
        _set(self, "phi0", check_real("phi0", self.phi0, _FINITE, "rad"))


@dataclass(frozen=True)
class ModelConfig:
    """Readings of the paper that are options (MODEL-NOTES).

    Attributes
    ----------
    tob_model : str
        The friction arm of Eq. 11, which the paper does not print:
        ``"radius_scaled"`` (default): T = F [mu f(dphi) r_h + zeta sqrt(r_h delta_c)];
        ``"literal"``: T = F [mu f(dphi) + zeta sqrt(r_h delta_c)] as printed in Eq. 11;
        ``"flat_bit"``: arm 2 r_h / 3, the friction torque mu F d_h / 3 of a flat bit;
        ``"arm"``: the arm ``friction_arm``.
    elastic_moment : bool
        Include the moment of the elastic bending force about the mass centre,
        k r e_0 sin(phi - theta), in Eq. 3 (default true; the paper omits it).
    friction_arm : float or None
        With ``tob_model = "arm"`` only (and then required): the friction arm, m, > 0.
    drag_length : str
        The collar length of the drag (A.6), c_h = 2/(3 pi) rho_f C_D L l_1:
        ``"diameter"`` (default, L = d_o) or ``"radius"`` (L = d_o / 2, c_h halved).
    """

    tob_model: str = "radius_scaled"
    elastic_moment: bool = True
    friction_arm: float | None = None
    drag_length: str = "diameter"

    def __post_init__(self) -> None:
        _check_choice("tob_model", self.tob_model, TOB_MODELS)
        _set(self, "elastic_moment", _check_bool("elastic_moment", self.elastic_moment))
        if self.tob_model == "arm":
            if self.friction_arm is None:
                raise ConfigError(
                    'friction_arm is required with tob_model = "arm" (the arm, m, > 0)',
                    field="friction_arm",
                    allowed="> 0 m",
                )
            arm = check_real("friction_arm", self.friction_arm, _POSITIVE, "m")
            _set(self, "friction_arm", arm)
        elif self.friction_arm is not None:
            raise ConfigError(
                f'friction_arm is used only with tob_model = "arm", not {self.tob_model!r};'
                f" remove it or change tob_model",
                field="friction_arm",
                value=self.friction_arm,
                allowed="absent",
            )
        _check_choice("drag_length", self.drag_length, DRAG_LENGTHS)


_SECTIONS: dict[str, type] = {
    "params": Params,
    "controller": ControllerConfig,
    "wall": WallConfig,
    "solver": SolverConfig,
    "run": RunConfig,
    "model": ModelConfig,
}


@dataclass(frozen=True)
class Config:
    """A complete run configuration. Defaults are the paper's open-loop case (Table 1)."""

    params: Params = field(default_factory=Params)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    wall: WallConfig = field(default_factory=WallConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    run: RunConfig = field(default_factory=RunConfig)
    model: ModelConfig = field(default_factory=ModelConfig)

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ConfigTypeError(
                    f"{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}",
                    field=name,
                    value=getattr(self, name),
                    allowed=cls.__name__,
                )
        clearance = (self.params.d_h - self.params.d_o) / 2.0
        if not self.run.r0 < clearance:
            raise ConfigError(
                f"run.r0 = {self.run.r0!r} is out of range: allowed [0, {clearance:g}) m, below"
                f" the radial clearance (d_h - d_o) / 2",
                field="run.r0",
                value=self.run.r0,
                allowed=f"[0, {clearance:g}) m",
            )

    # --- presets -----------------------------------------------------------------------------

    @classmethod
    def paper(cls, controller: str = "open_loop") -> Config:
        """Table 1 with the given controller kind at its default gains (``"lqr"``: Table 1)."""
        return cls(controller=ControllerConfig(kind=controller))

    # --- dict / TOML -------------------------------------------------------------------------

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Config:
        """Build from a nested mapping as read from TOML; missing keys take their defaults."""
        if not isinstance(data, Mapping):
            raise ConfigTypeError(
                f"a configuration must be a table, got {type(data).__name__}", value=data
            )
        _reject_unknown("", data, _SECTIONS)
        sections = {}
        for name, cls_ in _SECTIONS.items():
            table = data.get(name, {})
            if not isinstance(table, Mapping):
                raise ConfigTypeError(
                    f"[{name}] must be a table, got {type(table).__name__} {table!r}",
                    field=name,
                    value=table,
                    allowed="a table",
                )
            allowed = {f.name: None for f in dataclasses.fields(cls_)}
            _reject_unknown(name, table, allowed)
            kwargs = dict(table)
            if name == "controller" and isinstance(kwargs.get("gains"), list):
                kwargs["gains"] = tuple(kwargs["gains"])
            try:
                sections[name] = cls_(**kwargs)
            except ConfigError as exc:
                raise exc.with_prefix(name) from None
        return cls(**sections)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict (the TOML layout); ``None`` (unused controller gains) is left out."""
        out: dict[str, dict[str, Any]] = {}
        for name in _SECTIONS:
            section = getattr(self, name)
            table = {}
            for f in dataclasses.fields(section):
                value = getattr(section, f.name)
                if value is None:
                    continue
                table[f.name] = list(value) if isinstance(value, tuple) else value
            out[name] = table
        return out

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

    def to_core_dict(self) -> dict[str, float | str]:
        """Flatten to ``{key: float | str}`` for the Rust binding.

        Keys are ``"<section>.<field>"``:

        - ``params.<name>`` for every :class:`Params` field (float, SI; names as in Rust);
        - ``controller.kind`` (str, one of :data:`CONTROLLER_KINDS`);
        - ``controller.k1`` .. ``controller.k5`` (float), for every kind: the gains for which
          Eq. 21, ``V_c = K_m n omega_d - sum K_i z_i``, is the controller's law (see
          :meth:`ControllerConfig.equivalent_gains`; zeros for ``open_loop``). For ``lqr`` and
          ``lqr_observer`` they are the configured gains (``StateFeedback { k }`` in Rust); for
          ``lqr_observer`` they act on the observer's estimate, whose matrices come from
          :meth:`observer_arrays`;
        - ``controller.kp``, ``controller.ki`` (``pi``, ``torque_feedback``) and
          ``controller.kt`` (``torque_feedback``): the native gains of Rust's
          ``Controller::Pi`` / ``Controller::TorqueFeedback``, present only for those kinds;
        - ``wall.model`` (str), ``wall.k_w``, ``wall.c_w``, ``wall.v_eps``,
          ``wall.rest_threshold`` (Rust ``contact.sticking_velocity``);
        - ``solver.rtol``, ``solver.atol``, ``solver.max_step``, ``solver.event_samples``,
          ``solver.max_steps`` (integers stored as floats);
        - ``run.t_end``, ``run.dt`` (Rust ``output_dt``), ``run.r0`` (Rust ``initial.r``),
          ``run.theta0``, ``run.phi0`` (Rust ``initial.theta``, ``initial.phi``);
        - ``model.tob_model`` (str), ``model.elastic_moment`` (1.0 or 0.0),
          ``model.friction_arm`` (m, only with ``tob_model = "arm"``), ``model.drag_length``
          (str).
        """
        out: dict[str, float | str] = {}
        for f in dataclasses.fields(self.params):
            out[f"params.{f.name}"] = float(getattr(self.params, f.name))
        out["controller.kind"] = self.controller.kind
        for i, k in enumerate(self.controller.equivalent_gains(self.params), start=1):
            out[f"controller.k{i}"] = float(k)
        for name in ("kp", "ki", "kt"):
            value = getattr(self.controller, name)
            if value is not None:
                out[f"controller.{name}"] = float(value)
        for name in ("wall", "solver", "run", "model"):
            section = getattr(self, name)
            for f in dataclasses.fields(section):
                value = getattr(section, f.name)
                if value is not None:
                    out[f"{name}.{f.name}"] = value if isinstance(value, str) else float(value)
        return out

    def observer_arrays(self) -> dict[str, np.ndarray]:
        """Observer matrices for ``lqr_observer`` (empty dict for other kinds).

        Keys ``A`` (n, n), ``B`` (n, 1), ``C`` (p, n), ``L`` (n, p), ``w`` (n,): the observer
        ``dzhat/dt = A zhat + B u + w + L (y - C zhat)`` of :mod:`drillstring.observer` with
        its default measurements (table angle, table speed, current, top torque, as deviations)
        and the load-torque state; the controller uses ``zhat[:5]``.
        """
        if self.controller.kind != "lqr_observer":
            return {}
        from .observer import design_observer, observer_drift

        a, b, c, gain = design_observer(self.params)
        return {"A": a, "B": b, "C": c, "L": gain, "w": observer_drift(self.params)}


def _reject_unknown(section: str, table: Mapping[str, Any], allowed: Mapping[str, Any]) -> None:
    for key in table:
        if key not in allowed:
            where = f"{section}.{key}" if section else str(key)
            close = difflib.get_close_matches(str(key), list(allowed), n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise ConfigError(
                f"unknown key {where!r}.{hint} Allowed keys"
                f"{' in [' + section + ']' if section else ''}: {', '.join(allowed)}",
                field=where,
                value=table[key],
                allowed=", ".join(allowed),
            )


def loads(text: str) -> Config:
    """Parse a configuration from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}") from None
    return Config.from_dict(data)


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The table of the TOML file ``path``; an unreadable file or invalid TOML is a
    :class:`ConfigError` naming the file (``what`` says what it should hold)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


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
FIG6_READING = ModelConfig(tob_model="flat_bit", drag_length="radius")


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
        cfg = dataclasses.replace(cfg, model=FIG6_READING)
    return cfg
