"""Params (Table 1), its validation, and the Appendix A view against the paper's own numbers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from drillstring.errors import ConfigError, ConfigTypeError
from drillstring.params import Derived, Params, describe
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_model import lumped

# Table 1 as printed (kN and GPa converted by hand), plus the additions of docs/model.md.
TABLE1_PRINTED = {
    "young_modulus": 210e9,
    "rho": 7850.0,
    "d_o": 0.2286,
    "d_i": 0.0762,
    "e_0": 0.0127,
    "l_1": 19.81,
    "l_2": 200.0,
    "l_3": 2000.0,
    "dbar_o": 0.127,
    "dbar_i": 0.095,
    "c_a": 4000.0,
    "rho_f": 1500.0,
    "drag_coefficient": 1.0,
    "added_mass_coefficient": 1.7,
    "mu_f": 0.2,
    "d_h": 0.4286,
    "j_rt": 930.0,
    "j_m": 23.0,
    "c_rt": 0.0,
    "n": 7.2,
    "r_m": 0.01,
    "l_m": 0.005,
    "k_m": 6.0,
    "f_0": 100e3,  # 100 kN
    "k_c": 25000e3,  # 25000 kN/m
    "s_0": 0.001,
    "mu": 0.3,
    "zeta": 0.1,
    "alpha_1": 2.0,
    "alpha_2": 1.0,
    "c_1": 1.35e-8,
    "c_2": -1.9e-4,
    "n_b": 1.0,
    "omega_d": 11.6,  # 110 rpm
    "poisson_ratio": 0.3,
    "restitution": 0.5,
    "mu_w": 0.3,
}


def test_table1_values_are_the_papers():
    p = Params.table1()
    assert p.to_dict() == pytest.approx(TABLE1_PRINTED, rel=0, abs=0)
    assert set(p.to_dict()) == set(TABLE1_PRINTED)


def test_omega_d_is_110_rpm():
    # the paper rounds: 11.6 rad/s is 110.8 rpm
    assert Params.table1().omega_d == pytest.approx(110 * math.pi / 30, rel=1e-2)


def test_critical_frequencies_match_section_4():
    d = Params.table1().derived()
    assert d.omega_axial == pytest.approx(3.97, abs=0.005)
    assert round(d.omega_torsional, 1) == 1.3
    assert d.omega_whirl == pytest.approx(6.65, abs=0.005)
    assert d.omega_axial_contact == pytest.approx(26.3, abs=0.05)


def test_rop_and_depth_of_cut():
    d = Params.table1().derived()
    # docs/model.md: ~4.4 mm/s, 16 m/h
    assert d.rop == pytest.approx(4.408e-3, rel=1e-3)
    assert d.rop * 3600 == pytest.approx(15.9, abs=0.1)
    assert d.delta_c == pytest.approx(2 * math.pi * d.rop / 11.6, rel=1e-12)


def test_appendix_a_closed_forms():
    p = Params.table1()
    d = p.derived()
    assert d.shear_modulus == pytest.approx(210e9 / 2.6, rel=1e-15)
    # a thick-walled tube: I_A = (pi/4) (R^4 - r^4), I_p = (pi/2) (R^4 - r^4)
    assert d.i_a == pytest.approx(math.pi / 4 * (0.1143**4 - 0.0381**4), rel=1e-12)
    assert d.i_p == pytest.approx(math.pi / 2 * (0.0635**4 - 0.0475**4), rel=1e-12)
    # (A.2) is half the collar section's mass (one-mode projection)
    area = math.pi / 4 * (0.2286**2 - 0.0762**2)
    assert d.m == pytest.approx(0.5 * 7850 * area * 19.81, rel=1e-12)
    assert d.k_t == pytest.approx(d.shear_modulus * d.i_p / 2000, rel=1e-15)
    assert d.c_h == pytest.approx(2 / (3 * math.pi) * 1500 * 1 * 0.2286 * 19.81, rel=1e-15)
    assert d.clearance == pytest.approx(0.1, rel=1e-12)
    assert d.r_collar == 0.1143 and d.r_h == 0.2143
    assert d.j_drive == pytest.approx(930 + 7.2**2 * 23, rel=1e-15)


def test_derived_agrees_with_the_independent_reference_model():
    d = Params.table1().derived()
    ref = lumped(None)
    pairs = {
        "J": d.j,
        "M": d.m_lat,
        "EI_term": d.k_0,
        "k_T": d.k_t,
        "c_h": d.c_h,
        "c_v": d.c_v,
        "m_a": d.m_a,
        "k_a": d.k_a,
        "J_d": d.j_drive,
        "r_h": d.r_h,
        "ROP": d.rop,
    }
    for name, value in pairs.items():
        assert value == pytest.approx(ref[name], rel=1e-12), name


def test_bending_stiffness_decreases_with_wob_and_tob():
    d = Params.table1().derived()
    assert d.k(0.0, 0.0) == d.k_0
    # (A.4): the Euler buckling load of the simply supported section is 2 l_1 k_0 / pi^2
    f_euler = 2 * Params.table1().l_1 * d.k_0 / math.pi**2
    assert d.k(f_euler, 0.0) == pytest.approx(0.0, abs=1e-9 * d.k_0)
    assert d.k(1e5, 7.8e3) < d.k(1e5, 0.0) < d.k_0


def test_every_field_is_documented():
    text = describe()
    for f in dataclasses.fields(Params):
        assert {"symbol", "unit", "doc", "allowed"} <= set(f.metadata), f.name
        assert f.metadata["doc"]
        assert f.name in text


def test_params_is_frozen_and_hashable():
    p = Params.table1()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.f_0 = 1.0  # type: ignore[misc]
    assert hash(p) == hash(Params.table1())


def test_ints_and_numpy_scalars_become_floats():
    p = Params(rho=7850, f_0=np.float32(1e5), n_b=np.int64(2))
    assert type(p.rho) is float and type(p.f_0) is float and type(p.n_b) is float
    assert p.n_b == 2.0


@pytest.mark.parametrize(
    ("kwargs", "field", "fragments"),
    [
        ({"f_0": 100.0}, "f_0", ["f_0 = 100.0", ">= 1000 N", "did you mean 100e3 (100 kN)?"]),
        ({"k_c": 25000.0 / 10}, "k_c", ["k_c = 2500.0", "N/m", "did you mean 2500e3 N/m"]),
        ({"omega_d": 110.0}, "omega_d", ["omega_d = 110.0", "rad/s, not rpm", "11.52 rad/s"]),
        ({"young_modulus": 210.0}, "young_modulus", ["210e9 Pa (210 GPa)"]),
        ({"d_o": 228.6}, "d_o", ["d_o = 228.6", "(0, 5] m", "0.2286 m (228.6 mm)"]),
        ({"restitution": 1.5}, "restitution", ["restitution = 1.5", "[0, 1]"]),
        ({"mu": -0.1}, "mu", ["mu = -0.1", ">= 0"]),
        ({"mu_w": -1.0}, "mu_w", ["mu_w = -1.0", ">= 0"]),
        ({"zeta": -1e-9}, "zeta", ["zeta", ">= 0"]),
        ({"l_1": 0.0}, "l_1", ["l_1 = 0.0", "> 0 m"]),
        ({"j_rt": -930.0}, "j_rt", ["j_rt = -930.0", "> 0 kg m^2"]),
        ({"k_c": float("inf")}, "k_c", ["k_c = inf", "finite"]),
        ({"c_1": float("nan")}, "c_1", ["c_1 = nan", "finite"]),
        ({"d_i": 0.3}, "d_i", ["d_i = 0.3", "< d_o = 0.2286 m"]),
        ({"d_h": 0.2}, "d_h", ["d_h = 0.2", "> d_o = 0.2286 m"]),
        ({"dbar_i": 0.13}, "dbar_i", ["dbar_i = 0.13", "< dbar_o = 0.127 m"]),
        ({"e_0": 0.2}, "e_0", ["e_0 = 0.2", "< d_o / 2 = 0.1143 m"]),
        ({"c_2": -1e-2}, "c_2", ["ROP", "Eq. 13", "0 < ROP"]),
        ({"poisson_ratio": 0.5}, "poisson_ratio", ["(-1, 0.5)"]),
    ],
)
def test_invalid_values_name_field_value_and_range(kwargs, field, fragments):
    with pytest.raises(ConfigError) as info:
        Params(**kwargs)
    assert info.value.field == field
    for fragment in fragments:
        assert fragment in str(info.value)


#: Phrases of the unit-slip hints (``drillcore::config::Hint::text``).
HINT_PHRASES = ("did you mean", "not rpm")


@pytest.mark.parametrize(
    "kwargs",
    [{"f_0": 1e3, "c_2": 0.0}, {"k_c": 1e4}, {"omega_d": 100.0}, {"d_h": 5.0},
     {"young_modulus": 1e6}, {"rho": 100.0}],  # fmt: skip
)
def test_plausible_magnitudes_get_no_hint(kwargs):
    # At the edge of each hinted range (1 kN WOB, 10 kN/m, 100 rad/s, ...) a value is odd but
    # not a unit slip: it is accepted as given, and the same magnitude just past the edge in
    # the other direction is refused without a hint either.
    p = Params(**kwargs)
    assert all(getattr(p, k) == v for k, v in kwargs.items())
    name, value = next(iter(kwargs.items()))
    for wrong in (-value, 0.0 if name != "omega_d" else -1.0):
        with pytest.raises(ConfigError) as info:
            Params(**{**kwargs, name: wrong})
        assert info.value.field == name
        assert not any(h in str(info.value) for h in HINT_PHRASES), str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "hint"),
    [({"f_0": 999.0}, "did you mean 999e3"), ({"omega_d": 100.5}, "not rpm"),
     ({"k_c": 9999.0}, "did you mean 9999e3 N/m")],  # fmt: skip
)
def test_a_value_just_inside_a_slip_range_gets_its_hint(kwargs, hint):
    with pytest.raises(ConfigError, match=hint):
        Params(**kwargs)


@pytest.mark.parametrize("bad", ["1e5", None, True, [1.0], 1j])
def test_non_numbers_are_type_errors(bad):
    with pytest.raises(ConfigTypeError) as info:
        Params(f_0=bad)
    assert isinstance(info.value, TypeError) and isinstance(info.value, ConfigError)
    assert "f_0 must be a real number in N" in str(info.value)


def test_overflowing_parameters_are_config_errors():
    with pytest.raises(ConfigError, match="j_drive"):
        Params(n=1e200)


def test_derived_is_a_plain_function_of_params():
    p = dataclasses.replace(Params.table1(), l_3=3000.0)
    d = Derived.from_params(p)
    assert d == p.derived()
    # k_T and k_a scale as 1 / l_3
    assert d.k_t == pytest.approx(Params.table1().derived().k_t * 2 / 3, rel=1e-12)
    assert d.k_a == pytest.approx(Params.table1().derived().k_a * 2 / 3, rel=1e-12)


# --- property: any combination of values either constructs or raises ConfigError -------------

_FIELDS = [f.name for f in dataclasses.fields(Params)]
_DEFAULTS = Params.table1().to_dict()


def _nearby(name: str) -> st.SearchStrategy:
    d = _DEFAULTS[name]
    scale = abs(d) if d != 0 else 1.0
    return st.one_of(
        st.floats(min_value=-3 * scale, max_value=3 * scale),
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from([0.0, -0.0, d * 1e-3, d * 1e3, d]),
        st.integers(min_value=-10, max_value=10),
    )


@settings(max_examples=400, deadline=None)
@given(st.data())
def test_property_construct_or_config_error(data):
    names = data.draw(st.lists(st.sampled_from(_FIELDS), unique=True, max_size=6))
    kwargs = {name: data.draw(_nearby(name), label=name) for name in names}
    try:
        p = Params(**kwargs)
    except ConfigError as exc:
        assert exc.field is not None
        assert exc.field.split("[")[0] in str(exc)
        return
    # constructed: every value finite, relations hold, derived values finite and positive
    values = p.to_dict()
    assert all(math.isfinite(v) for v in values.values())
    assert p.d_i < p.d_o < p.d_h and p.dbar_i < p.dbar_o and p.e_0 < p.d_o / 2
    assert 0.0 <= p.restitution <= 1.0 and p.mu >= 0 and p.mu_w >= 0 and p.zeta >= 0
    d = p.derived()
    assert d.rop > 0 and d.m_a > 0 and d.j > 0 and d.k_t > 0 and d.clearance > 0
