"""End to end through the installed wheel: the extension loads, the Rust right-hand side agrees
with the independent numpy implementation of the paper, the derived parameters agree with the
paper, results round-trip, and bad input is a clear Python error — never a crash."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math
import pickle

import drillstring as ds
import hypothesis.strategies as st
import numpy as np
import pytest
import reference_model
from drillstring import _drillcore
from hypothesis import HealthCheck, given, settings


def test_the_wheel_imports_and_reports_its_version():
    assert ds.__version__ == importlib.metadata.version("drillstring")
    assert callable(ds.simulate)


def random_states(rng: np.random.Generator, n: int, params: ds.Params) -> np.ndarray:
    d = params.derived()
    x0 = params.f_0 / params.k_c
    y = np.empty((n, 11))
    y[:, 0] = rng.uniform(1e-3, 0.95 * d.clearance, n)  # r > 0: theta'' is singular on the axis
    y[:, 1] = rng.uniform(-1.0, 1.0, n)
    y[:, 2] = rng.uniform(-np.pi, np.pi, n)
    y[:, 3] = rng.uniform(-20.0, 20.0, n)
    y[:, 4] = rng.uniform(-50.0, 50.0, n)
    y[:, 5] = rng.uniform(-5.0, 35.0, n)
    y[:, 6] = y[:, 4] + rng.uniform(-20.0, 20.0, n)
    y[:, 7] = rng.uniform(5.0, 15.0, n)
    y[:, 8] = rng.uniform(-500.0, 3000.0, n)
    # bit on and off bottom: x around the surface s = s_0 sin(phi) within the contact depth
    y[:, 9] = rng.uniform(-2.0, 2.0, n) * x0
    y[:, 10] = rng.uniform(-0.5, 0.5, n)
    return y


@pytest.mark.parametrize("tob", ["radius_scaled", "literal"])
@pytest.mark.parametrize("elastic_moment", [True, False])
def test_rust_rhs_matches_the_independent_numpy_model(tob, elastic_moment):
    cfg = ds.Config.paper("open_loop")
    cfg = dataclasses.replace(
        cfg, model=dataclasses.replace(cfg.model, tob_model=tob, elastic_moment=elastic_moment)
    )
    p = cfg.params
    rng = np.random.default_rng(20261213)
    y = random_states(rng, 4000, p)
    t = rng.uniform(0.0, 30.0, len(y))
    rust = ds.derivative(cfg, t, y)
    v_c = p.k_m * p.n * p.omega_d  # open loop, Eq. 21 first term
    x0 = p.f_0 / p.k_c  # s(phi(0) = 0) = 0
    ref = reference_model.rhs(0.0, y.T, p, v_c, x0, elastic_moment=elastic_moment, tob=tob).T
    assert rust.shape == ref.shape == (4000, 11)
    on_bottom = y[:, 9] >= p.s_0 * np.sin(p.n_b * y[:, 4])
    assert 0.2 < on_bottom.mean() < 0.8  # both bit states are exercised
    scale = np.abs(ref).max(axis=0)
    rel = np.abs(rust - ref) / (np.abs(ref) + 1e-12 * scale)
    worst = rel.max(axis=0)
    assert worst.max() < 1e-10, (
        f"worst relative difference {worst.max():.3g}, component {worst.argmax()}"
    )


def test_one_state_derivative_equals_the_vectorised_one():
    cfg = ds.Config.paper("lqr")
    y = random_states(np.random.default_rng(1), 3, cfg.params)
    many = ds.derivative(cfg, np.array([0.0, 1.0, 2.0]), y)
    for i in range(3):
        np.testing.assert_array_equal(ds.derivative(cfg, float(i), y[i]), many[i])


def test_derived_parameters_and_critical_frequencies_match_the_paper():
    d = ds.derived(ds.Config.paper())
    paper = {
        "omega_axial": 3.97,
        "omega_torsional": 1.3,
        "omega_whirl": 6.65,
        "omega_axial_contact": 26.3,
    }
    for name, value in paper.items():
        assert d[name] == pytest.approx(value, rel=0.015), name
    # Python's Derived is the core's, under the same names.
    py = ds.Params.table1().derived()
    assert d["j"] == py.j
    assert d["k_a"] == pytest.approx(py.k_a, rel=1e-12)
    assert d["c_h"] == pytest.approx(2 / (3 * math.pi) * 1500 * 1.0 * 0.2286 * 19.81, rel=1e-12)


def test_initial_state_is_on_bottom_at_the_applied_wob():
    cfg = ds.Config.paper()
    y0, f_bar = ds.initial_state(cfg)
    p = cfg.params
    assert y0[5] == y0[7] == p.omega_d
    assert p.k_c * (y0[9] - p.s_0 * math.sin(p.n_b * y0[4])) == pytest.approx(p.f_0)
    assert f_bar == pytest.approx(p.derived().k_a * y0[9] + p.f_0)


@pytest.fixture(scope="module")
def paper_runs():
    return {kind: ds.simulate(ds.Config.paper(kind)) for kind in ("open_loop", "lqr")}


def test_open_loop_sticks_slips_and_bounces_closed_loop_does_not(paper_runs):
    ol, cl = paper_runs["open_loop"], paper_runs["lqr"]
    assert ol.ok and cl.ok
    w = ol.config.params.omega_d
    assert ol.summary["max_table_speed_deviation"] < 0.05 * w
    assert ol["bit_speed"].min() < 0.05 * w and ol["bit_speed"].max() > 2 * w
    assert ol.summary["n_lift_offs"] > 0 and ol.summary["off_bottom_fraction"] > 0.01
    assert cl.summary["n_lift_offs"] == 0
    assert (
        abs(cl.summary["mean_wob_last_half"] - cl.config.params.f_0) < 0.01 * cl.config.params.f_0
    )
    late = cl.t > 20.0
    assert np.abs(cl["bit_speed"][late] - w).max() < 0.15 * w


def test_a_result_round_trips_through_parquet(tmp_path, paper_runs):
    for res in paper_runs.values():
        path = tmp_path / f"{res.config.controller.kind}.parquet"
        res.save(path)
        back = ds.Result.load(path)
        assert back.config == res.config
        np.testing.assert_array_equal(back.t, res.t)
        np.testing.assert_array_equal(back.states, res.states)
        assert back.signals.keys() == res.signals.keys()
        for k in res.signals:
            np.testing.assert_array_equal(back.signals[k], res.signals[k])
        assert back.events.equals(res.events)
        assert (
            back.stats == res.stats and back.summary == res.summary and back.failure == res.failure
        )
        assert back.timeseries.attrs["units"]["wob"] == "N"


def test_states_and_signals_are_derived_once_on_first_access():
    cfg = ds.Config.paper("open_loop")
    cfg = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, t_end=5.0))
    raw = _drillcore.simulate(cfg.to_core_dict())
    outputs = raw["outputs"]
    assert len(outputs) == len(raw["t"])
    # The handle derives the same arrays every time it is asked.
    np.testing.assert_array_equal(outputs.states(), outputs.states())
    assert outputs.states().shape == (len(raw["t"]), 11)
    res = ds.Result.from_core(cfg, raw)
    assert res.states is res.states and res.signals is res.signals and res.events is res.events
    # The summary the run streamed is the one of the derived signals.
    off_bottom = np.mean(res["wob"] == 0.0)
    assert res.summary["off_bottom_fraction"] == off_bottom > 0.0
    assert res.summary["peak_bit_speed"] == res["bit_speed"].max()
    assert res.summary["peak_lateral"] == res["r"].max() == res["lateral_r"].max()
    half = len(res.t) // 2
    assert res.summary["mean_wob_last_half"] == pytest.approx(res["wob"][half:].mean(), rel=1e-12)
    # A result pickles (to another process) with everything derived.
    fresh = ds.Result.from_core(cfg, _drillcore.simulate(cfg.to_core_dict()))
    back = pickle.loads(pickle.dumps(fresh))
    np.testing.assert_array_equal(back.states, res.states)
    np.testing.assert_array_equal(back.signals["tob"], res.signals["tob"])
    assert back.events.equals(res.events) and back.summary == res.summary


def test_lift_offs_and_touch_downs_alternate_in_the_event_log(paper_runs):
    ev = paper_runs["open_loop"].events
    bit = ev[ev.kind.isin(["lift_off", "touch_down"])]
    assert len(bit) >= 2
    assert list(bit.kind[::2]) == ["lift_off"] * len(bit.kind[::2])
    assert list(bit.kind[1::2]) == ["touch_down"] * len(bit.kind[1::2])
    assert np.all(np.diff(ev.t.to_numpy()) >= 0)


def test_the_core_rejects_bad_values_naming_the_key():
    base = ds.Config.paper().to_core_dict()
    with pytest.raises(ds.ConfigError, match=r"params\.d_h .*> d_o = 0\.5 m") as err:
        _drillcore.simulate({**base, "params.d_o": 0.5})
    assert isinstance(err.value, ValueError) and err.value.field == "params.d_h"
    with pytest.raises(ds.ConfigError, match="params.rho") as err:
        _drillcore.simulate({**base, "params.rho": float("nan")})
    with pytest.raises(ds.ConfigError, match="unknown key 'params.typo'"):
        _drillcore.simulate({**base, "params.typo": 1.0})
    with pytest.raises(ds.ConfigTypeError, match="params.f_0 must be a real number") as err:
        _drillcore.simulate({**base, "params.f_0": "heavy"})
    assert isinstance(err.value, TypeError)
    with pytest.raises(ds.ConfigError, match="run.t_end"):
        _drillcore.simulate({**base, "run.t_end": -1.0})
    with pytest.raises(ds.ConfigTypeError):
        ds.simulate({"params.f_0": 1e5})


def test_a_failed_integration_keeps_its_outputs_and_names_time_and_cause():
    cfg = ds.Config.paper()
    core = {**cfg.to_core_dict(), "solver.max_steps": 200.0}
    res = ds.Result.from_core(cfg, _drillcore.simulate(core))
    assert not res.ok
    assert res.failure["kind"] == "too_many_steps"
    t_fail = res.failure["t"]
    assert 0.0 < t_fail < cfg.run.t_end
    assert f"t = {t_fail}" in res.failure["message"]
    assert len(res.t) > 0 and res.t[-1] <= t_fail
    with pytest.raises(ds.IntegrationError) as err:
        res.raise_for_failure()
    assert err.value.t == t_fail and isinstance(err.value, RuntimeError)


scales = st.floats(min_value=0.5, max_value=2.0, allow_nan=False)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    k_c=scales, f_0=scales, omega_d=scales, mu=scales, e_0=scales, s_0=scales,
    kind=st.sampled_from(["open_loop", "lqr", "pi", "torque_feedback"]),
    wall=st.sampled_from(["impact", "compliant"]),
)  # fmt: skip
def test_valid_configurations_never_crash_the_extension(
    k_c, f_0, omega_d, mu, e_0, s_0, kind, wall
):
    cfg = ds.Config.paper(kind)
    p = cfg.params
    params = dataclasses.replace(
        p, k_c=p.k_c * k_c, f_0=p.f_0 * f_0, omega_d=p.omega_d * omega_d, mu=p.mu * mu,
        e_0=p.e_0 * e_0, s_0=p.s_0 * s_0,
    )  # fmt: skip
    cfg = dataclasses.replace(
        cfg,
        params=params,
        run=dataclasses.replace(cfg.run, t_end=2.0, dt=0.01),
        wall=dataclasses.replace(cfg.wall, model=wall),
    )
    res = ds.simulate(cfg)
    assert res.ok or res.failure["t"] is not None
    assert np.all(np.isfinite(res.states))
    # No tunnelling: a rigid wall is never passed; a compliant one only as far as its force says.
    penetration = res["lateral_r"].max() - p.derived().clearance
    allowed = 1.5 * res["wall_force"].max() / cfg.wall.k_w if wall == "compliant" else 0.0
    assert penetration <= allowed + 1e-6


# --- issue 21: the right-hand side of what was asked, or an error naming the argument ----------


@pytest.mark.parametrize(
    ("t", "state", "error", "match"),
    [
        (0.0, np.zeros((2, 11)), ValueError, r"^state must have shape \(11,\) for t of shape \(\)"),
        (np.zeros(2), np.zeros(11), ValueError, r"^state must have shape \(2, 11\)"),
        (np.zeros((2, 2)), np.zeros((4, 11)), ValueError, r"^t must be a number or of shape"),
        (0.0, np.full(11, 1e-3, dtype=complex), TypeError, r"^state must be real numbers"),
        (0.0, np.ma.masked_array(np.full(11, 1e-3)), TypeError, r"got a masked array$"),
        (0.0, [True] * 11, TypeError, r"^state must be real numbers, got an array of bool"),
        (math.nan, np.full(11, 1e-3), ValueError, r"^t must be finite"),
        (np.array([0.0, math.inf]), np.full((2, 11), 1e-3), ValueError, r"^t must be finite"),
        (1j, np.full(11, 1e-3), TypeError, r"^t must be real numbers"),
    ],
)
def test_derivative_refuses_what_it_would_silently_convert(t, state, error, match):
    # main: a multi-line "dimensionality mismatch", the real part of a complex state with a
    # ComplexWarning, the data under a mask, and a right-hand side at t = nan
    with pytest.raises(error, match=match) as info:
        ds.derivative(ds.Config.paper(), t, state)
    assert "\n" not in str(info.value)
