"""Bit-speed observer from surface measurements on the reduced model."""

from __future__ import annotations

import math

import drillstring as ds
import numpy as np
import pytest
from drillstring.config import Config
from drillstring.lqr import design_table1, drift, reduced_model
from drillstring.observer import (
    MEASUREMENTS,
    design_observer,
    measurement_matrix,
    observability_matrix,
    observability_rank,
    observer_drift,
)
from drillstring.params import Params
from scipy.integrate import solve_ivp
from scipy.linalg import null_space, solve_continuous_are

SURFACE_THREE = ("table_speed", "current", "top_torque")


def test_rank_with_default_measurements_is_full():
    p = Params.table1()
    a, b = reduced_model(p)
    assert observability_rank(a, measurement_matrix(p, MEASUREMENTS, load_torque=False)) == 5
    a6, _, c6, _ = design_observer(p)
    assert observability_rank(a6, c6) == 6


def test_without_table_angle_only_the_integral_state_is_unobservable():
    p = Params.table1()
    a, _ = reduced_model(p)
    c = measurement_matrix(p, SURFACE_THREE, load_torque=False)
    assert observability_rank(a, c) == 4
    # the unobservable subspace is exactly the table-angle error phi_rt - omega_d t, so the bit
    # speed (z4) is observable from table speed, current and top torque alone (Section 3)
    scale = np.diag([1.0, 1.0, 1.0, 1.0, 1e-2])  # make the columns comparable in size
    ns = null_space(observability_matrix(a, c) @ scale)
    assert ns.shape == (5, 1)
    np.testing.assert_allclose(np.abs(ns[:, 0]), [0, 1, 0, 0, 0], atol=1e-9)
    with pytest.raises(ValueError, match="table_angle"):
        design_observer(p, measurements=SURFACE_THREE, load_torque=False)


def test_top_torque_row_is_k_t_times_the_wind_up():
    p = Params.table1()
    c = measurement_matrix(p, ("top_torque",), load_torque=False)
    z = np.array([-0.1, 0, 0, 0, 0])  # phi - phi_rt = -0.1: table ahead of the bit
    assert (c @ z)[0] == pytest.approx(0.1 * p.derived().k_t, rel=1e-15)


@pytest.mark.parametrize("load_torque", [False, True])
def test_observer_poles_in_left_half_plane(load_torque):
    a, b, c, gain = design_observer(Params.table1(), load_torque=load_torque)
    n = 6 if load_torque else 5
    assert a.shape == (n, n) and b.shape == (n, 1) and c.shape == (4, n) and gain.shape == (n, 4)
    poles = np.linalg.eigvals(a - gain @ c)
    assert np.all(poles.real < -0.5), poles
    # faster than the slowest closed-loop pole of the Table 1 LQR (about -0.21)
    k = design_table1()
    cl = np.linalg.eigvals(a[:5, :5] - b[:5] @ k.reshape(1, 5))
    assert np.max(poles.real) < 2 * np.max(cl.real)


def test_gain_solves_the_dual_riccati_equation():
    noise_v = [1.0, 2.0, 3.0, 4.0]
    a, _, c, gain = design_observer(
        Params.table1(), process_noise=np.ones(6), measurement_noise=noise_v
    )
    w, v = np.eye(6), np.diag(noise_v)
    p_ref = solve_continuous_are(a.T, c.T, w, v)
    residual = a @ p_ref + p_ref @ a.T - p_ref @ c.T @ np.linalg.inv(v) @ c @ p_ref + w
    assert np.max(np.abs(residual)) < 1e-8 * max(1.0, np.max(np.abs(p_ref)))
    np.testing.assert_allclose(gain, p_ref @ c.T @ np.linalg.inv(v), rtol=1e-10)


def _simulate(load_torque: bool, bit_torque: float, t_end: float = 30.0):
    """Linear plant (Eqs. 18-20 in z, with the drift and a bit torque step at t = 2 s) under
    the Table 1 LQR acting on the estimate; the observer starts 2 rad/s off in bit speed."""
    p = Params.table1()
    a5, b5 = reduced_model(p)
    w5 = drift(p)
    j = p.derived().j
    a, b, c, gain = design_observer(p, load_torque=load_torque)
    wo = observer_drift(p, load_torque=load_torque)
    k = design_table1()
    n = a.shape[0]

    def f(t, s):
        z, zh = s[:5], s[5:]
        u = -k @ zh[:5]
        dz = a5 @ z + b5[:, 0] * u + w5
        dz[3] -= (bit_torque if t > 2.0 else 0.0) / j
        y = c[:, :5] @ z  # the plant has no load-torque state; the measurement does not see it
        dzh = a @ zh + b[:, 0] * u + wo + gain @ (y - c @ zh)
        return np.concatenate([dz, dzh])

    zh0 = np.zeros(n)
    zh0[3] = 2.0  # 2 rad/s wrong initial bit-speed estimate
    sol = solve_ivp(
        f,
        (0.0, t_end),
        np.concatenate([np.zeros(5), zh0]),
        rtol=1e-9,
        atol=1e-9,
        dense_output=True,
        max_step=0.05,
    )
    assert sol.success
    return sol


def test_bit_speed_estimate_converges_from_a_wrong_start():
    sol = _simulate(load_torque=False, bit_torque=0.0)
    err = lambda t: abs(sol.sol(t)[5 + 3] - sol.sol(t)[3])  # noqa: E731
    assert err(0.0) == pytest.approx(2.0)
    assert err(5.0) < 0.05 * err(0.0)
    assert max(err(t) for t in np.linspace(15, 30, 61)) < 1e-5


def test_load_torque_state_removes_the_bias_of_an_unmodelled_bit_torque():
    tob = 7.8e3  # about the Table 1 torque on bit
    plain = _simulate(load_torque=False, bit_torque=tob)
    augmented = _simulate(load_torque=True, bit_torque=tob)
    bias = lambda s, t: s.sol(t)[5 + 3] - s.sol(t)[3]  # noqa: E731
    late = np.linspace(20, 30, 41)
    # without the load-torque state the estimate stays off
    assert min(abs(bias(plain, t)) for t in late) > 1e-2
    # with it, the estimate tracks the true bit speed, and the load torque is identified
    assert max(abs(bias(augmented, t)) for t in late) < 1e-6
    viscous = Params.table1().derived().c_v * Params.table1().omega_d
    assert augmented.sol(30.0)[5 + 5] == pytest.approx(tob + viscous, rel=1e-5)


def test_unknown_measurement_is_rejected():
    with pytest.raises(ValueError, match="subset of"):
        measurement_matrix(Params.table1(), ("bit_speed",))
    with pytest.raises(ValueError, match=r"measurement_noise: expected \(4, 4\) but found"):
        design_observer(Params.table1(), measurement_noise=[1.0, 1.0])


def test_a_gain_designed_for_the_sample_period_tracks_at_100_hz():
    """design_observer(period=T): the discrete error dynamics Phi - L C are stable, and the
    observer-based LQR sampled at 100 Hz estimates the bit speed, where the continuous gain
    run at the same rate drifts away (docs/manoeuvres.md)."""
    import scipy.linalg
    from drillstring import _drillcore
    from drillstring.observer import design_observer
    from drillstring.result import Result

    params = Config.paper("lqr_observer").params
    a, _, c, gain = design_observer(params, period=0.01)
    phi = scipy.linalg.expm(a * 0.01)
    assert np.abs(np.linalg.eigvals(phi - gain @ c)).max() < 1.0
    cfg = Config.paper("lqr_observer").replace({"controller.period": 0.01, "run.dt": 0.01})
    arrays = cfg.observer_arrays()
    assert float(arrays["period"]) == 0.01
    # The core's design (Config.observer_arrays) is scipy's to 1e-9 (test_observer_design.py).
    assert np.abs(arrays["L"] - gain).max() < 1e-9 * np.abs(gain).max()

    def rms(res: Result) -> float:
        return float(np.sqrt(np.mean((res["bit_speed_estimate"] - res["bit_speed"]) ** 2)))

    sampled = ds.simulate(cfg)
    assert sampled.failure is None and not sampled.verdicts["stick_slip"]
    assert rms(sampled) < 1.0
    continuous_gain = {k: v for k, v in arrays.items() if k != "period"}
    continuous_gain["L"] = design_observer(params)[3]
    drifting = Result.from_core(cfg, _drillcore.simulate(cfg.to_core_dict(), continuous_gain))
    assert rms(drifting) > 10.0


def test_a_discrete_gain_runs_only_at_its_sample_period():
    from drillstring import _drillcore
    from drillstring.observer import design_observer

    cfg = Config.paper("lqr_observer").replace({"controller.period": 0.01, "run.t_end": 0.1})
    arrays = cfg.observer_arrays()
    other = cfg.replace({"controller.period": 0.005}).to_core_dict()
    with pytest.raises(ValueError, match="controller.period"):
        _drillcore.simulate(other, arrays)
    continuous = cfg.replace({"controller.period": 0.0}).to_core_dict()
    with pytest.raises(ValueError, match="controller.period"):
        _drillcore.simulate(continuous, arrays)
    with pytest.raises(ValueError, match="observer.period"):
        _drillcore.simulate(cfg.to_core_dict(), arrays | {"period": np.array(-1.0)})
    for bad, error in ((0.0, ValueError), (float("nan"), ValueError), ("1", TypeError)):
        with pytest.raises(error, match="period"):
            design_observer(cfg.params, period=bad)


def _delayed(period: float, delay: float, noise: float = 100.0) -> Config:
    signals = ("table_angle", "table_speed", "current", "top_torque")
    return Config.paper("lqr_observer").replace(
        {"controller.period": period, "sensors.top_torque_noise": noise, "sensors.seed": 2,
         "run.dt": 0.01} | {f"sensors.{s}_delay": delay for s in signals}
    )  # fmt: skip


def test_the_observer_compensates_a_measurement_delay():
    """A delay of d samples: the measurement updates the estimate of the sample it was taken
    at, which is predicted forward. The prediction estimator already waits one sample, so a
    delay of one sample gives the same run bit for bit; five samples at 1 kHz still track."""
    none, one = ds.simulate(_delayed(0.01, 0.0)), ds.simulate(_delayed(0.01, 0.01))
    np.testing.assert_array_equal(none["v_c"], one["v_c"])
    np.testing.assert_array_equal(none["bit_speed_estimate"], one["bit_speed_estimate"])
    for period, delay in ((0.01, 0.02), (0.001, 0.005)):
        res = ds.simulate(_delayed(period, delay))
        assert res.failure is None, (period, delay)
        assert not res.verdicts["stick_slip"] and res.verdicts["n_lift_offs"] == 0
        err = res["bit_speed_estimate"] - res["bit_speed"]
        assert np.sqrt(np.mean(err**2)) < 1.0, (period, delay)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"process_noise": -np.ones(6)}, r"^process_noise must be positive semi-definite"),
        ({"measurement_noise": [1.0, 1.0, 1.0, -1.0]}, r"^measurement_noise must be positive def"),
        ({"measurement_noise": [1.0, 1.0, 1.0, 0.0]}, r"^measurement_noise must be positive def"),
        ({"process_noise": np.full(6, math.nan)}, r"^process_noise must be finite"),
    ],
)
def test_a_noise_intensity_that_is_not_a_covariance_is_refused(kwargs, match):
    # main: messages of the Riccati solver ("Reordering of (A, B) failed", "Matrix r is
    # numerically singular", ...), naming neither the argument nor what is wrong with it
    with pytest.raises(ValueError, match=match):
        design_observer(Params.table1(), **kwargs)
