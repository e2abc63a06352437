"""Every recorded signal is what the plant saw (issue: the logged V_c of sampled runs read its
first value for the whole run): the logged motor voltage is the voltage the right-hand side
used, for Python controllers, the built-in laws run sampled, manual voltages and batch series;
V_c recomputed from Eq. 5 with the logged current and table speed agrees; a run that drives its
motor beyond the drive's envelope is reported by its summary."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import drillstring as ds
import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.compare import _extra_metrics


def _short(kind: str = "open_loop", t_end: float = 0.4, dt: float = 1e-3, **controller):
    cfg = ds.Config.paper(kind)
    changes = {"run.t_end": t_end, "run.dt": dt}
    changes.update({f"controller.{k}": v for k, v in controller.items()})
    return cfg.replace(changes)


def test_a_python_controller_step_is_logged_as_applied():
    sim = ds.Simulator(_short(t_end=2.0))
    sim.run(lambda m: 600.0 if m.t < 1.0 else 400.0, period=0.01)
    res = sim.finish()
    t, v = res.t, res["v_c"]
    assert np.all(v[t < 1.0 - 1e-9] == 600.0)
    assert np.all(v[t > 1.0 + 1e-9] == 400.0)
    assert v[np.searchsorted(t, 1.5)] == 400.0


def test_the_sampled_lqr_logs_every_held_voltage_and_compare_reads_its_effort():
    sampled = _short("lqr", t_end=3.0, period=0.01)
    res = ds.simulate(sampled)
    v = res["v_c"]
    # One held value per 10 ms sample (300 samples), not one value for the whole run.
    assert len(np.unique(v)) > 250
    p = sampled.params
    effort = _extra_metrics(res)["peak_v_c_deviation"]
    assert effort == pytest.approx(np.max(np.abs(v - p.k_m * p.n * p.omega_d)))
    # The continuous law's effort is of the same size (sampling at 100 Hz changes little).
    cont = _extra_metrics(ds.simulate(_short("lqr", t_end=3.0)))["peak_v_c_deviation"]
    assert 0.5 * cont < effort < 2.0 * cont
    assert res.summary["peak_v_c"] == pytest.approx(np.max(np.abs(v)))


def _held(applied: list[tuple[float, float]], t: float, period: float) -> set[float]:
    """The voltages that may be logged at t: the one held before t and, at a sample instant,
    the one applied there (both act at t)."""
    times = np.array([a[0] for a in applied])
    k = max(int(np.searchsorted(times, t - 1e-9)), 1)
    ok = {applied[k - 1][1]}
    if t > 0 and abs(round(t / period) * period - t) < 1e-9 and k < len(applied):
        ok.add(applied[k][1])
    return ok


def test_property_the_logged_voltage_is_the_applied_one_for_random_python_laws():
    rng = np.random.default_rng(21)
    periods = (1e-3, 2e-3, 5e-3, 0.01, 0.013, 0.02, 0.05)
    worst = 0.0
    for case in range(200):
        period = float(rng.choice(periods))
        dt = float(rng.choice((1e-3, 2e-3, 2.5e-3)))
        centre, spread = rng.uniform(300, 700), rng.uniform(0, 400)
        law_rng = np.random.default_rng(case)
        applied: list[tuple[float, float]] = []

        def law(m, law_rng=law_rng, applied=applied, centre=centre, spread=spread):
            v = float(centre + spread * (law_rng.random() - 0.5))
            applied.append((m.t, v))
            return v

        cfg = _short(t_end=0.3, dt=dt)
        sim = ds.Simulator(cfg)
        sim.run(law, period=period)
        res = sim.finish()
        assert res.failure is None
        v = res["v_c"]
        for i, t in enumerate(res.t):
            assert v[i] in _held(applied, float(t), period), (case, period, dt, t)
        # Eq. 5: L_m dI/dt = V_c - R_m I - K_m n dphi_rt, away from the sample instants.
        p = cfg.params
        cur, speed, t = res["current"], res["table_speed"], res.t
        k0 = np.floor(t[:-2] / period + 1e-9)
        k1 = np.floor(t[2:] / period - 1e-9)
        inside = k0 == k1
        di = (cur[2:] - cur[:-2]) / (t[2:] - t[:-2])
        eq5 = p.l_m * di + p.r_m * cur[1:-1] + p.k_m * p.n * speed[1:-1]
        rel = np.abs(eq5 - v[1:-1])[inside] / np.maximum(np.abs(v[1:-1][inside]), 1.0)
        if rel.size:
            worst = max(worst, float(rel.max()))
    assert worst < 2e-3


@pytest.mark.parametrize("engine", ["scalar", "lanes4", "lanes8"])
def test_batch_series_log_the_applied_voltage(engine):
    cfg = _short("lqr", t_end=2.0, period=0.01)
    single = ds.simulate(cfg)["v_c"]
    out = _drillcore.simulate_batch(
        cfg.to_core_dict(),
        {"params.k_c": np.full(5, cfg.params.k_c)},
        threads=1,
        series={"signals": ["v_c", "current"], "every": 1},
        engine=engine,
    )
    got = out["series.v_c"]
    assert got.shape == (5, single.size)
    if engine == "scalar":
        np.testing.assert_array_equal(got, np.broadcast_to(single, got.shape))
    else:
        np.testing.assert_allclose(got, np.broadcast_to(single, got.shape), rtol=1e-6)


def test_a_motor_driven_beyond_its_envelope_is_reported():
    cfg = _short(t_end=1.0)
    sim = ds.Simulator(cfg)
    # 5 kV on a drive whose open-loop voltage is about 501 V.
    sim.run(lambda m: 5000.0, period=0.01)
    res = sim.finish()
    assert res.summary["out_of_range_fraction"] > 0.5
    assert res.verdicts["drive_out_of_range"]
    assert "DRIVE OUT OF RANGE" in repr(res)
    # The paper's cases stay inside it.
    for kind in ("open_loop", "lqr"):
        clean = ds.simulate(_short(kind, t_end=5.0))
        assert clean.summary["out_of_range_fraction"] == 0.0
        assert not clean.verdicts["drive_out_of_range"]


def test_a_controller_calling_back_into_its_simulator_gets_busy_not_a_deadlock():
    code = textwrap.dedent(
        """
        import drillstring as ds
        cfg = ds.Config.paper("open_loop").replace({"run.t_end": 0.5})
        sim = ds.Simulator(cfg)
        try:
            sim.run(lambda m: (sim.set_voltage(1.0), 500.0)[1], period=0.01)
        except RuntimeError as e:
            print("raised:", e)
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 0, out.stderr
    assert "busy" in out.stdout
