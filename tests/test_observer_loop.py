"""The observer-based controller in the Rust loop, through the installed extension.

Table 1 case: open loop sticks and bounces; Eq. 21 acting on the estimate of the surface-
measurement observer (table angle and speed, current, top torque; ``drillstring.observer``)
suppresses both, and the estimate tracks the true bit speed after a transient.
"""

from __future__ import annotations

import dataclasses

import drillstring as ds
import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.config import Config

T_END = 60.0  # the LQR loop (full state or observer) settles to < 1 % in about 40 s
TRANSIENT = 5.0  # s: the initial stick and the first slip are over by then
W_D = 11.6


def _config(kind: str, t_end: float = T_END) -> Config:
    cfg = Config.paper(kind)
    return dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, t_end=t_end, dt=0.01))


@pytest.fixture(scope="module")
def runs() -> dict[str, ds.Result]:
    return {kind: ds.simulate(_config(kind)) for kind in ("open_loop", "lqr", "lqr_observer")}


def _lift_offs_after(res: ds.Result, t0: float) -> int:
    ev = res.events
    return int(((ev["kind"] == "lift_off") & (ev["t"] >= t0)).sum())


def _metrics(res: ds.Result) -> dict[str, float]:
    t, v = res.t, res["bit_speed"]
    after = t >= TRANSIENT
    last = t >= t[-1] - 10.0
    return {
        "min_after": float(v[after].min()),
        "lift_offs_after": _lift_offs_after(res, TRANSIENT),
        "mean_last": float(v[last].mean()),
        "max_dev_last": float(np.abs(v[last] - W_D).max()),
    }


def test_open_loop_has_stick_slip_and_bit_bounce(runs):
    m = _metrics(runs["open_loop"])
    assert m["min_after"] < 0.5  # the bit (nearly) stops again after the transient
    assert m["lift_offs_after"] > 10
    assert "bit_speed_estimate" not in runs["open_loop"].signals


def test_observer_loop_suppresses_stick_slip_and_bounce(runs):
    res = runs["lqr_observer"]
    assert res.ok, res.failure
    m, full = _metrics(res), _metrics(runs["lqr"])
    print(f"observer loop {m}\nfull-state LQR {full}")
    assert m["lift_offs_after"] == 0
    assert m["min_after"] > 0.3 * W_D  # measured 4.49 rad/s (full-state LQR: 4.56)
    assert res["wob"][res.t >= TRANSIENT].min() > 0.0
    # Settled: within 3 % of omega_d over the last 10 s (measured 0.8 %, as full state).
    assert m["max_dev_last"] < 0.03 * W_D
    assert abs(m["mean_last"] - W_D) < 0.005 * W_D
    # Surface measurements only cost little against the downhole measurement.
    assert m["max_dev_last"] < 1.5 * full["max_dev_last"] + 0.01


def test_estimate_tracks_the_bit_speed_after_a_transient(runs):
    res = runs["lqr_observer"]
    t, est, true = res.t, res["bit_speed_estimate"], res["bit_speed"]
    assert est.shape == true.shape
    err = est - true

    def rms(t0: float, t1: float) -> float:
        sel = (t >= t0) & (t <= t1)
        return float(np.sqrt(np.mean(err[sel] ** 2)))

    early, late = rms(0.0, TRANSIENT), rms(T_END - 10.0, T_END)
    print(f"estimate RMS error: 0-5 s {early:.3f} rad/s, last 10 s {late:.4f} rad/s")
    assert early > 5 * late  # there is a transient, and it is over
    assert late < 0.01 * W_D  # measured 0.081 rad/s = 0.7 % of omega_d
    assert np.abs(err[t >= 20.0]).max() < 0.05 * W_D


def test_the_observer_is_designed_in_the_core_or_given_and_checked():
    cfg = _config("lqr_observer", t_end=0.1)
    core, arrays = cfg.to_core_dict(), cfg.observer_arrays()
    # Without matrices the core designs the observer: the same run as with Python's arrays
    # (which are the core's design), never the open loop.
    designed = _drillcore.simulate(core)["outputs"].signals()
    given = _drillcore.simulate(core, arrays)["outputs"].signals()
    np.testing.assert_array_equal(designed["v_c"], given["v_c"])
    np.testing.assert_array_equal(designed["bit_speed_estimate"], given["bit_speed_estimate"])
    bad = dict(arrays, A=np.zeros((5, 5)))
    with pytest.raises(ValueError, match=r"observer\.A: expected \(6, 6\) but found \(5, 5\)"):
        _drillcore.simulate(core, bad)
    with pytest.raises(ValueError, match=r"observer\.B: expected \(6,\) or \(6, 1\)"):
        _drillcore.simulate(core, dict(arrays, B=np.zeros(5)))
    with pytest.raises(ValueError, match=r"observer\.L\[0, 1\] = NaN: must be finite"):
        bad_l = arrays["L"].copy()
        bad_l[0, 1] = np.nan
        _drillcore.simulate(core, dict(arrays, L=bad_l))
    missing = {k: v for k, v in arrays.items() if k != "w"}
    with pytest.raises(ds.ConfigError, match=r"observer\.w is missing"):
        _drillcore.simulate(core, missing)
    with pytest.raises(ds.ConfigError, match="unknown observer key"):
        _drillcore.simulate(core, dict(arrays, K=np.zeros(5)))
    # The matrices are for lqr_observer only (an empty dict counts as none).
    lqr = _config("lqr", t_end=0.1).to_core_dict()
    with pytest.raises(ds.ConfigError, match="does not use them"):
        _drillcore.simulate(lqr, arrays)
    assert "bit_speed_estimate" not in _drillcore.simulate(lqr, {})["outputs"].signals()
    # Other entry points cannot run the observer loop and say so.
    with pytest.raises(ds.ConfigError, match="controller.kind"):
        _drillcore.derivative(core, 0.0, _drillcore.initial_state(lqr)[0])


def test_given_start_and_nested_lists_are_accepted():
    cfg = _config("lqr_observer", t_end=1.0)
    arrays = {k: v.tolist() for k, v in cfg.observer_arrays().items()}
    default = _drillcore.simulate(cfg.to_core_dict(), arrays)
    # z0 equal to the default start (off-bottom steady state) gives the same run.
    d = cfg.params.derived()
    z0 = [-d.c_v * W_D / d.k_t, d.c_v * W_D / d.k_t, 0.0, 0.0, default["outputs"].states()[0, 8],
          d.c_v * W_D]  # fmt: skip
    given = _drillcore.simulate(cfg.to_core_dict(), dict(arrays, z0=z0))
    np.testing.assert_allclose(
        given["outputs"].signals()["bit_speed_estimate"],
        default["outputs"].signals()["bit_speed_estimate"],
        rtol=1e-9,
        atol=1e-9,
    )
    cold = _drillcore.simulate(cfg.to_core_dict(), dict(arrays, z0=np.zeros(6)))
    assert cold["outputs"].signals()["bit_speed_estimate"][0] == 0.0 + W_D
