"""Physical parameters of the drillstring model (Table 1 of the paper) and the lumped values of
Appendix A derived from them.

All quantities are in SI units (m, kg, s, N, Pa, rad, V, A, ohm, H). The field names are the
ones of the Rust parameter struct in ``crates/drillcore``, so a :class:`Params` can be handed to
the core field by field.

Every field carries its documentation in its dataclass metadata (``symbol``, ``unit``, ``doc``
and the allowed range); :func:`describe` prints it, and the validation in
``Params.__post_init__`` uses the same range text in its error messages.

>>> p = Params.table1()
>>> d = p.derived()
>>> round(d.omega_axial, 2), round(d.omega_whirl, 2), round(d.omega_axial_contact, 1)
(3.97, 6.65, 26.3)
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, ConfigTypeError

__all__ = ["Params", "Derived", "describe"]


# --- field declarations -----------------------------------------------------------------------


@dataclass(frozen=True)
class _Range:
    """An interval of allowed values; ``None`` bounds are open to infinity."""

    lo: float | None = None
    hi: float | None = None
    lo_inclusive: bool = True
    hi_inclusive: bool = True

    def contains(self, v: float) -> bool:
        if self.lo is not None and (v < self.lo or (v == self.lo and not self.lo_inclusive)):
            return False
        if self.hi is not None and (v > self.hi or (v == self.hi and not self.hi_inclusive)):
            return False
        return True

    def text(self, unit: str) -> str:
        u = f" {unit}" if unit else ""
        if self.lo is not None and self.hi is not None:
            left = "[" if self.lo_inclusive else "("
            right = "]" if self.hi_inclusive else ")"
            return f"{left}{self.lo:g}, {self.hi:g}{right}{u}"
        if self.lo is not None:
            return f"{'>=' if self.lo_inclusive else '>'} {self.lo:g}{u}"
        if self.hi is not None:
            return f"{'<=' if self.hi_inclusive else '<'} {self.hi:g}{u}"
        return "any finite value" + (f" (in {unit})" if unit else "")


_POSITIVE = _Range(lo=0.0, lo_inclusive=False)
_NONNEGATIVE = _Range(lo=0.0)
_FINITE = _Range()


def _p(
    default: float,
    symbol: str,
    unit: str,
    doc: str,
    allowed: _Range,
    hint: Callable[[float], str | None] | None = None,
) -> float:
    """Declare one parameter: default value plus its documentation and allowed range."""
    return field(
        default=default,
        metadata={"symbol": symbol, "unit": unit, "doc": doc, "allowed": allowed, "hint": hint},
    )


# Unit-slip hints. Where a magnitude is clearly in the wrong unit, the allowed range stops short of
# it (orders of magnitude away from any real rig) and the hint says which unit was likely meant.
_LENGTH = _Range(0.0, 5.0, False, True)  # a diameter or offset above 5 m is a unit slip
_LENGTH0 = _Range(0.0, 5.0)


def _hint_newtons(v: float) -> str | None:
    if 0.0 < v < 1e3:
        return f"f_0 is in newtons; did you mean {v:g}e3 ({v:g} kN)?"
    return None


def _hint_stiffness(v: float) -> str | None:
    if 0.0 < v < 1e4:
        return f"k_c is in N/m; did you mean {v:g}e3 N/m ({v:g} kN/m)?"
    return None


def _hint_rad_per_s(v: float) -> str | None:
    if v > 100.0:
        return f"omega_d is in rad/s, not rpm; {v:g} rpm is {v * math.pi / 30.0:.4g} rad/s"
    return None


def _hint_pascal(v: float) -> str | None:
    if 0.0 < v < 1e6:
        return f"young_modulus is in Pa; did you mean {v:g}e9 Pa ({v:g} GPa)?"
    return None


def _hint_density(v: float) -> str | None:
    if 0.0 < v < 100.0:
        return f"rho is in kg/m^3; did you mean {v * 1e3:g} kg/m^3 ({v:g} g/cm^3)?"
    return None


def _hint_metres(name: str) -> Callable[[float], str | None]:
    def hint(v: float) -> str | None:
        if not v > 5.0:
            return None
        guess = f"{v / 1e3:g} m ({v:g} mm)"
        if v * 0.0254 <= 5.0:
            guess += f" or {v * 0.0254:g} m ({v:g} in)"
        return f"{name} is in metres; did you mean {guess}?"

    return hint


@dataclass(frozen=True)
class Params:
    """Physical parameters of the lumped drillstring model, SI units, defaults = Table 1.

    Use :meth:`table1` for the paper's values, ``dataclasses.replace(p, f_0=...)`` to vary one.
    Each field's symbol, unit, meaning and allowed range are in its metadata
    (``dataclasses.fields(Params)``); :func:`describe` lists them. Construction validates every
    field and the relations between them and raises :class:`~drillstring.errors.ConfigError`
    (or :class:`~drillstring.errors.ConfigTypeError` for a non-number) naming the field, the
    value and the allowed range.

    The fields are grouped as in Table 1: drillstring (collars ``d_o, d_i, e_0, l_1``, drill
    collars' torsional length ``l_2``, drill pipe ``l_3, dbar_o, dbar_i``), drilling mud,
    borehole, rotary drive (Eqs. 4-5), weight and torque on bit (Eqs. 9-14), the desired speed,
    and the wall-impact parameters that the paper leaves open (MODEL-NOTES).
    """

    # Drillstring
    young_modulus: float = _p(
        210e9, "E", "Pa", "Young's modulus of the steel", _Range(lo=1e6), _hint_pascal
    )
    poisson_ratio: float = _p(
        0.3, "nu", "", "Poisson's ratio; G = E / (2 (1 + nu))", _Range(-1.0, 0.5, False, False)
    )
    rho: float = _p(
        7850.0,
        "rho",
        "kg/m^3",
        "density of the drillstring material",
        _Range(lo=100.0),
        _hint_density,
    )
    d_o: float = _p(
        0.2286, "d_o", "m", "outside diameter of the drill collars", _LENGTH, _hint_metres("d_o")
    )
    d_i: float = _p(
        0.0762,
        "d_i",
        "m",
        "inside diameter of the drill collars (< d_o)",
        _LENGTH0,
        _hint_metres("d_i"),
    )
    e_0: float = _p(
        0.0127,
        "e_0",
        "m",
        "eccentricity of the collars' mass centre (< d_o / 2)",
        _LENGTH0,
        _hint_metres("e_0"),
    )
    l_1: float = _p(
        19.81, "l_1", "m", "length of the stabilised collar section (lateral beam)", _POSITIVE
    )
    l_2: float = _p(
        200.0, "l_2", "m", "length of the drill collars (torsional inertia, c_v)", _POSITIVE
    )
    l_3: float = _p(2000.0, "l_3", "m", "length of the drill pipe", _POSITIVE)
    dbar_o: float = _p(
        0.127,
        "dbar_o",
        "m",
        "outside diameter of the drill pipe",
        _LENGTH,
        _hint_metres("dbar_o"),
    )
    dbar_i: float = _p(
        0.095,
        "dbar_i",
        "m",
        "inside diameter of the drill pipe (< dbar_o)",
        _LENGTH0,
        _hint_metres("dbar_i"),
    )
    c_a: float = _p(4000.0, "c_a", "N s/m", "effective damping of the axial motion", _NONNEGATIVE)
    # Drilling mud
    rho_f: float = _p(1500.0, "rho_f", "kg/m^3", "density of the drilling mud", _NONNEGATIVE)
    drag_coefficient: float = _p(
        1.0, "C_D", "", "drag coefficient of the collars in the mud", _NONNEGATIVE
    )
    added_mass_coefficient: float = _p(1.7, "C_A", "", "added-mass coefficient", _NONNEGATIVE)
    mu_f: float = _p(0.2, "mu_f", "N s/m^2", "viscosity of the drilling mud", _NONNEGATIVE)
    # Borehole
    d_h: float = _p(
        0.4286,
        "d_h",
        "m",
        "borehole diameter (> d_o); bit radius r_h = d_h / 2",
        _LENGTH,
        _hint_metres("d_h"),
    )
    # Rotary drive system
    j_rt: float = _p(930.0, "J_rt", "kg m^2", "inertia of the rotary table", _POSITIVE)
    j_m: float = _p(23.0, "J_m", "kg m^2", "inertia of the drive motor", _NONNEGATIVE)
    c_rt: float = _p(0.0, "c_rt", "N m s", "viscous damping of the rotary table", _NONNEGATIVE)
    n: float = _p(7.2, "n", "", "gear ratio motor : table", _POSITIVE)
    r_m: float = _p(0.01, "R_m", "ohm", "armature resistance", _POSITIVE)
    l_m: float = _p(0.005, "L", "H", "armature inductance", _POSITIVE)
    k_m: float = _p(6.0, "K_m", "V s", "motor constant", _POSITIVE)
    # Weight and torque on bit
    f_0: float = _p(1e5, "F_0", "N", "applied weight on bit (WOB)", _Range(lo=1e3), _hint_newtons)
    k_c: float = _p(
        2.5e7, "k_c", "N/m", "bit/formation contact stiffness", _Range(lo=1e4), _hint_stiffness
    )
    s_0: float = _p(
        0.001,
        "s_0",
        "m",
        "amplitude of the formation surface profile (Eq. 10)",
        _LENGTH0,
        _hint_metres("s_0"),
    )
    mu: float = _p(0.3, "mu", "", "bit friction factor (Eq. 11)", _NONNEGATIVE)
    zeta: float = _p(0.1, "zeta", "", "bit cutting factor (Eq. 11)", _NONNEGATIVE)
    alpha_1: float = _p(2.0, "alpha_1", "s/rad", "speed-factor coefficient (Eq. 14)", _NONNEGATIVE)
    alpha_2: float = _p(
        1.0, "alpha_2", "s^2/rad^2", "speed-factor coefficient (Eq. 14)", _NONNEGATIVE
    )
    c_1: float = _p(1.35e-8, "c_1", "m/(N s^0.5)", "penetration-rate constant (Eq. 13)", _FINITE)
    c_2: float = _p(-1.9e-4, "c_2", "m/s", "penetration-rate constant (Eq. 13)", _FINITE)
    n_b: float = _p(
        1.0, "n_b", "", "bit factor: lobes of the formation profile (Eq. 10)", _POSITIVE
    )
    # Operating point
    omega_d: float = _p(
        11.6,
        "omega_d",
        "rad/s",
        "desired rotary table speed",
        _Range(0.0, 100.0, False, True),
        _hint_rad_per_s,
    )
    # Wall impact (Eqs. 15-17; not given in the paper, see MODEL-NOTES)
    restitution: float = _p(
        0.5, "e", "", "coefficient of restitution of collar/wall impacts", _Range(0.0, 1.0)
    )
    mu_w: float = _p(0.3, "mu_w", "", "collar/wall friction coefficient", _NONNEGATIVE)

    def __post_init__(self) -> None:
        for f in _PARAMS_FIELDS:
            value = getattr(self, f.name)
            object.__setattr__(self, f.name, _check_field(f, value))
        self._check_relations()

    def _check_relations(self) -> None:
        if not self.d_i < self.d_o:
            raise _range_error("d_i", self.d_i, f"< d_o = {self.d_o:g} m")
        if not self.d_o < self.d_h:
            raise _range_error("d_h", self.d_h, f"> d_o = {self.d_o:g} m")
        if not self.dbar_i < self.dbar_o:
            raise _range_error("dbar_i", self.dbar_i, f"< dbar_o = {self.dbar_o:g} m")
        if not self.e_0 < 0.5 * self.d_o:
            raise _range_error(
                "e_0", self.e_0, f"< d_o / 2 = {0.5 * self.d_o:g} m (mass centre inside the collar)"
            )
        rop = _rop(self)
        if not (rop > 0.0 and math.isfinite(rop)):
            raise ConfigError(
                f"ROP = c_1 F_0 sqrt(omega_d) + c_2 = {rop:.4g} m/s (Eq. 13) with"
                f" c_1 = {self.c_1:g}, f_0 = {self.f_0:g} N, omega_d = {self.omega_d:g} rad/s,"
                f" c_2 = {self.c_2:g}: allowed 0 < ROP < inf m/s",
                field="c_2",
                value=rop,
                allowed="ROP > 0 m/s",
            )
        try:
            derived = Derived.from_params(self)
        except ArithmeticError as exc:  # e.g. a subnormal length cubed underflows to 0
            raise ConfigError(
                f"the derived quantities (Appendix A) cannot be computed: {exc}; some parameters"
                " are far outside any real drillstring",
                field="derived",
                allowed="finite derived quantities",
            ) from None
        for f in dataclasses.fields(Derived):
            value = getattr(derived, f.name)
            if not math.isfinite(value):
                raise ConfigError(
                    f"the derived quantity {f.name} = {value!r} (Appendix A) is not finite:"
                    " some parameters are far outside any real drillstring",
                    field=f.name,
                    value=value,
                    allowed="finite derived quantities",
                )

    @classmethod
    def table1(cls) -> Params:
        """The parameters of Table 1 of the paper (with the MODEL-NOTES readings)."""
        return cls()

    def derived(self) -> Derived:
        """The lumped parameters of Appendix A and the critical frequencies."""
        return Derived.from_params(self)

    def to_dict(self) -> dict[str, float]:
        """The fields as a plain ``{name: float}`` dict, in declaration order."""
        return {f.name: getattr(self, f.name) for f in _PARAMS_FIELDS}


_PARAMS_FIELDS = dataclasses.fields(Params)


def _range_error(name: str, value: object, allowed: str, hint: str | None = None) -> ConfigError:
    message = f"{name} = {value!r} is out of range: allowed {allowed}"
    if hint:
        message += f"; {hint}"
    return ConfigError(message, field=name, value=value, allowed=allowed)


def _check_field(f: dataclasses.Field, value: object) -> float:
    """Check one Params field against its metadata; return it as float."""
    meta = f.metadata
    return check_real(f.name, value, meta["allowed"], meta["unit"], meta["hint"])


def check_real(
    name: str,
    value: object,
    allowed: _Range,
    unit: str = "",
    hint: Callable[[float], str | None] | None = None,
) -> float:
    """Check type, finiteness and range of a real-valued setting; return it as float.

    Raises :class:`ConfigTypeError` for a non-number (booleans included) and
    :class:`ConfigError` naming ``name``, the value and the allowed range otherwise, with the
    unit-slip ``hint`` appended where it has one.
    """
    # numpy integer and floating scalars are numbers.Real; booleans are not accepted as numbers.
    # (Plain floats, the common case, skip the slow abstract-class checks.)
    if type(value) is not float and (
        isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real)
    ):
        raise ConfigTypeError(
            f"{name} must be a real number in {unit or 'dimensionless units'},"
            f" got {type(value).__name__} {value!r}",
            field=name,
            value=value,
            allowed="a real number",
        )
    v = float(value)
    if not math.isfinite(v):
        raise _range_error(name, v, f"a finite number, {allowed.text(unit)}")
    if not allowed.contains(v):
        raise _range_error(name, v, allowed.text(unit), hint(v) if hint else None)
    return v


def _pow4(x: float) -> float:
    x2 = x * x
    return x2 * x2


def _rop(p: Params) -> float:
    """Average rate of penetration, Eq. 13, m/s (F_0 in N)."""
    return p.c_1 * p.f_0 * math.sqrt(p.omega_d) + p.c_2


def describe() -> str:
    """A table of every parameter: name, symbol, unit, default, allowed range and meaning."""
    lines = []
    for f in dataclasses.fields(Params):
        m = f.metadata
        lines.append(
            f"{f.name:<24} {m['symbol']:<8} {m['unit'] or '-':<12} {f.default:<10g}"
            f" {m['allowed'].text(''):<14} {m['doc']}"
        )
    return "\n".join(lines)


# --- Appendix A ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Derived:
    """Lumped parameters of Appendix A, the operating point and the critical frequencies.

    Attributes (SI units): ``i_a`` collar area moment I_A = pi (d_o^4 - d_i^4) / 64; ``i_p``
    drill-pipe polar moment I_p = pi (dbar_o^4 - dbar_i^4) / 32; ``shear_modulus`` G =
    E / (2 (1 + nu)); ``j`` (A.1); ``m`` (A.2); ``m_f`` (A.3); ``m_lat`` = m + m_f; ``k_0`` =
    k(0, 0) (A.4); ``k_t`` (A.5); ``c_h`` (A.6, with 2/(3 pi)); ``c_v`` (A.7); ``m_a`` (A.8);
    ``k_a`` (A.9); ``j_drive`` = J_rt + n^2 J_m; ``clearance`` = (d_h - d_o) / 2; ``r_collar`` =
    R = d_o / 2; ``r_h`` = d_h / 2; ``rop`` (Eq. 13); ``delta_c`` (Eq. 12); and the frequencies
    in rad/s ``omega_axial`` = sqrt(k_a / m_a), ``omega_torsional`` = sqrt(k_T (1/J + 1/j_drive)),
    ``omega_whirl`` = sqrt(k_0 / m_lat), ``omega_axial_contact`` = sqrt((k_a + k_c) / m_a).
    """

    i_a: float
    i_p: float
    shear_modulus: float
    j: float
    m: float
    m_f: float
    m_lat: float
    k_0: float
    k_t: float
    c_h: float
    c_v: float
    m_a: float
    k_a: float
    j_drive: float
    clearance: float
    r_collar: float
    r_h: float
    rop: float
    delta_c: float
    omega_axial: float
    omega_torsional: float
    omega_whirl: float
    omega_axial_contact: float
    l_1: float

    @classmethod
    def from_params(cls, p: Params) -> Derived:
        # Products, not **: float ** raises OverflowError where * gives inf, and Params rejects
        # non-finite derived values with a ConfigError.
        pi = math.pi
        i_a = pi * (_pow4(p.d_o) - _pow4(p.d_i)) / 64.0
        i_p = pi * (_pow4(p.dbar_o) - _pow4(p.dbar_i)) / 32.0
        shear_modulus = p.young_modulus / (2.0 * (1.0 + p.poisson_ratio))
        j = 2.0 * p.rho * i_a * p.l_2 + p.rho * i_p * p.l_3 / 3.0
        m = p.rho * pi * (p.d_o * p.d_o - p.d_i * p.d_i) * p.l_1 / 8.0
        m_f = pi * p.rho_f * (p.d_i * p.d_i + p.added_mass_coefficient * p.d_o * p.d_o)
        m_f *= p.l_1 / 8.0
        k_0 = p.young_modulus * i_a * pi**4 / (2.0 * p.l_1 * p.l_1 * p.l_1)
        k_t = shear_modulus * i_p / p.l_3
        c_h = 2.0 / (3.0 * pi) * p.rho_f * p.drag_coefficient * p.d_o * p.l_1
        c_v = pi * p.mu_f * p.d_o * p.d_o * p.d_o * p.l_2 / (2.0 * (p.d_h - p.d_o))
        pipe_area = pi * (p.dbar_o * p.dbar_o - p.dbar_i * p.dbar_i)
        m_a = 2.0 * (m + m_f) + p.rho * pipe_area * p.l_3 / 12.0
        k_a = p.young_modulus * pipe_area / (4.0 * p.l_3)
        j_drive = p.j_rt + p.n * p.n * p.j_m
        rop = _rop(p)
        return cls(
            i_a=i_a,
            i_p=i_p,
            shear_modulus=shear_modulus,
            j=j,
            m=m,
            m_f=m_f,
            m_lat=m + m_f,
            k_0=k_0,
            k_t=k_t,
            c_h=c_h,
            c_v=c_v,
            m_a=m_a,
            k_a=k_a,
            j_drive=j_drive,
            clearance=(p.d_h - p.d_o) / 2.0,
            r_collar=p.d_o / 2.0,
            r_h=p.d_h / 2.0,
            rop=rop,
            delta_c=2.0 * pi * rop / p.omega_d,
            omega_axial=math.sqrt(k_a / m_a),
            omega_torsional=math.sqrt(k_t * (1.0 / j + 1.0 / j_drive)),
            omega_whirl=math.sqrt(k_0 / (m + m_f)),
            omega_axial_contact=math.sqrt((k_a + p.k_c) / m_a),
            l_1=p.l_1,
        )

    def k(self, wob: float, tob: float) -> float:
        """Bending stiffness k(F, T) of (A.4), N/m, at weight on bit ``wob`` (N), torque ``tob``
        (N m): k_0 - T pi^3 / (2 l_1^2) - F pi^2 / (2 l_1)."""
        return (
            self.k_0 - tob * math.pi**3 / (2.0 * self.l_1**2) - wob * math.pi**2 / (2.0 * self.l_1)
        )
