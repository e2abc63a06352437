"""Physical parameters of the drillstring model (Table 1 of the paper) and the lumped values of
Appendix A derived from them.

All quantities are in SI units (m, kg, s, N, Pa, rad, V, A, ohm, H). The fields, their symbols,
units, defaults (Table 1), allowed ranges and docs are the core's configuration schema
(``drillcore::config``), generated into :mod:`drillstring._schema`; the values are checked by the
compiled core, so a parameter is validated by the same code in Rust, in Python and in every
study case. :func:`describe` lists them.

>>> p = Params.table1()
>>> d = p.derived()
>>> round(d.omega_axial, 2), round(d.omega_whirl, 2), round(d.omega_axial_contact, 1)
(3.97, 6.65, 26.3)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ._schema import DERIVED_NAMES, FIELDS, DerivedFields, ParamsFields

__all__ = ["Params", "Derived", "check_section", "describe"]


#: The fields that only some configurations use (controller gains, the friction arm).
_OPTIONAL = {(r["section"], r["name"]) for r in FIELDS if r["used_by"] is not None}


def check_section(obj: Any, section: str) -> None:
    """Checks the fields of the section dataclass ``obj`` in the core and stores them as the
    core returns them (floats for numbers, defaults for unused gains left ``None``).

    Raises :class:`~drillstring.errors.ConfigError` (or :class:`~drillstring.errors.ConfigTypeError`
    for a wrong type) naming the field relative to the section, its value and the allowed range.
    """
    from . import _drillcore

    names = [f.name for f in dataclasses.fields(obj)]
    # Only a field some configurations do not use may be None (its default / unused).
    entries = {
        n: getattr(obj, n)
        for n in names
        if getattr(obj, n) is not None or (section, n) not in _OPTIONAL
    }
    checked = _drillcore.check_section(section, entries)
    for name in names:
        value = checked.get(name)
        object.__setattr__(obj, name, tuple(value) if isinstance(value, list) else value)


@dataclass(frozen=True)
class Params(ParamsFields):
    """Physical parameters of the lumped drillstring model, SI units, defaults = Table 1.

    Use :meth:`table1` for the paper's values, ``dataclasses.replace(p, f_0=...)`` to vary one.
    Each field's symbol, unit, meaning and allowed range are in its metadata
    (``dataclasses.fields(Params)``); :func:`describe` lists them. Construction validates every
    field and the relations between them (d_i < d_o < d_h, dbar_i < dbar_o, e_0 < d_o / 2,
    ROP > 0, finite Appendix A values) and raises :class:`~drillstring.errors.ConfigError` (or
    :class:`~drillstring.errors.ConfigTypeError` for a non-number) naming the field, the value
    and the allowed range, with a hint where the value looks like a unit slip.
    """

    def __post_init__(self) -> None:
        check_section(self, "params")

    @classmethod
    def table1(cls) -> Params:
        """The parameters of Table 1 of the paper (with the readings of docs/model.md)."""
        return cls()

    def derived(self) -> Derived:
        """The lumped parameters of Appendix A and the critical frequencies."""
        return Derived.from_params(self)

    def to_dict(self) -> dict[str, float]:
        """The fields as a plain ``{name: float}`` dict, in declaration order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class Derived(DerivedFields):
    """Lumped parameters of Appendix A, the operating point and the critical frequencies, as
    the core computes them (names as in ``drillcore::model::Derived``): ``i_a``, ``i_p``,
    ``shear_modulus``, ``j`` (A.1), ``m`` (A.2), ``m_f`` (A.3), ``m_lat`` = m + m_f, ``k_0`` =
    k(0, 0), ``k_tob``, ``k_wob`` (A.4), ``k_t`` (A.5), ``c_h`` (A.6), ``c_v`` (A.7), ``m_a``
    (A.8), ``k_a`` (A.9), ``clearance``, ``r_collar`` = R, ``r_h``, ``rop`` (Eq. 13),
    ``delta_c`` (Eq. 12), ``tob_cutting``, ``j_drive`` = J_rt + n^2 J_m, ``n_k_m`` and the
    frequencies in rad/s ``omega_axial``, ``omega_torsional``, ``omega_whirl``,
    ``omega_axial_contact``.
    """

    @classmethod
    def from_params(cls, p: Params) -> Derived:
        from . import _drillcore

        values = _drillcore.derived({f"params.{k}": v for k, v in p.to_dict().items()})
        return cls(**{name: values[name] for name in DERIVED_NAMES})

    def k(self, wob: float, tob: float) -> float:
        """Bending stiffness k(F, T) of (A.4), N/m, at weight on bit ``wob`` (N), torque ``tob``
        (N m): k_0 - T pi^3 / (2 l_1^2) - F pi^2 / (2 l_1)."""
        return self.k_0 - tob * self.k_tob - wob * self.k_wob


def describe() -> str:
    """A table of every parameter: name, symbol, unit, default, allowed range and meaning."""
    lines = []
    for row in FIELDS:
        if row["section"] != "params":
            continue
        lines.append(
            f"{row['name']:<24} {row['symbol']:<8} {row['unit'] or '-':<12}"
            f" {row['default']:<10g} {row['allowed']:<16} {row['doc']}"
        )
    return "\n".join(lines)
