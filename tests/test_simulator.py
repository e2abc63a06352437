"""The steppable simulator and Python controllers (issue 12): a Python-written sampled-data
Eq. 21 LQR at 100 Hz behaves as the built-in LQR on the Table 1 case; stepping keeps its state;
a controller that raises, returns NaN or a string, a state outside the borehole and bad times
are clear errors."""

from __future__ import annotations

import math
import subprocess
import sys

import drillstring as ds
import numpy as np
import pytest
from drillstring.result import STATE_NAMES

K1, K2, K3, K4, K5 = -20.0, 10.0, 1.6, 5.7, 0.013  # Table 1 gains of Eq. 21


def _paper(kind: str = "open_loop", t_end: float = 30.0, dt: float = 0.01) -> ds.Config:
    return ds.Config.paper(kind).replace({"run.t_end": t_end, "run.dt": dt})


def _eq21(cfg: ds.Config):
    """Eq. 21 written by a user on the measurements: the twist from the top torque."""
    d = ds.derived(cfg)
    k_t = d["k_t"]
    n_k_m = cfg.params.n * cfg.params.k_m

    def lqr(m: ds.Measurement) -> float:
        twist = -m.top_torque / k_t  # phi - phi_rt
        return (
            n_k_m * m.omega_d
            - K1 * twist
            - K2 * (m.table_angle - m.angle)
            - K3 * (m.table_speed - m.omega_d)
            - K4 * (m.bit_speed - m.omega_d)
            - K5 * m.current
        )

    return lqr


def _mean(res, name: str, t0: float, t1: float) -> float:
    t = res.t
    return float(res[name][(t >= t0) & (t <= t1)].mean())


def test_a_python_eq21_lqr_at_100_hz_gives_the_builtin_lqr_behaviour():
    cfg = _paper()
    sim = ds.Simulator(cfg)
    sim.run(_eq21(cfg), period=0.01)
    res = sim.finish()
    assert res.failure is None
    verdict = res.verdicts
    assert not verdict["stick_slip"]
    assert verdict["n_lift_offs"] == 0
    omega_d = cfg.params.omega_d
    mean = _mean(res, "phi_dot", 25.0, 30.0)
    assert abs(mean / omega_d - 1.0) < 0.01, mean
    builtin = ds.simulate(_paper("lqr"))
    assert not builtin.verdicts["stick_slip"]
    assert abs(mean - _mean(builtin, "phi_dot", 25.0, 30.0)) < 0.005 * omega_d
    # The open loop stick-slips on this case: the controller is what removes it.
    assert ds.simulate(_paper("open_loop")).verdicts["stick_slip"]


def test_the_controller_sees_the_measurements_at_its_sample_times():
    cfg = _paper(t_end=1.0)
    seen: list[ds.Measurement] = []

    def hold(m: ds.Measurement) -> float:
        seen.append(m)
        return 500.0

    sim = ds.Simulator(cfg, recording="summary")
    sim.run(hold, period=0.1, until=0.5)
    assert [round(m.t, 12) for m in seen] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert sim.t == 0.5
    now = sim.measurement()
    assert seen[-1].table_speed == pytest.approx(now.table_speed, rel=1e-12)
    assert ds.Measurement.DOWNHOLE == ("bit_speed", "wob")
    assert set(now.to_dict()) >= {"t", "table_speed", "bit_speed", "wob", "omega_d"}
    # A held voltage replaces the Python law; stepping on by hand.
    sim.set_voltage(480.0)
    sim.advance_to(1.0)
    assert len(seen) == 6
    assert sim.stats()["n_rhs"] > 0


def test_state_get_and_set():
    cfg = _paper(t_end=1.0)
    sim = ds.Simulator(cfg)
    y = sim.state
    assert y.shape == (len(STATE_NAMES),)
    y[STATE_NAMES.index("phi_dot")] = 2.0
    sim.set_state(y)
    assert sim.state[STATE_NAMES.index("phi_dot")] == 2.0
    clearance = ds.derived(cfg)["clearance"]
    y[0] = 2 * clearance
    with pytest.raises(ValueError, match=r"r = .* clearance"):
        sim.set_state(y)
    y[0] = math.nan
    with pytest.raises(ValueError, match=r"r = NaN is not finite"):
        sim.set_state(y)
    with pytest.raises(ValueError, match=r"^state must have shape \(11,\) .* got shape \(3,\)"):
        sim.set_state(np.zeros(3))


def test_a_raising_controller_propagates_with_the_simulated_time():
    def controller(m: ds.Measurement) -> float:
        if m.t >= 0.25:
            raise ZeroDivisionError("a bug in the controller")
        return 500.0

    sim = ds.Simulator(_paper(t_end=1.0))
    with pytest.raises(ZeroDivisionError, match="a bug") as info:
        sim.run(controller, period=0.05)
    assert any("simulated t = 0.25" in n for n in info.value.__notes__)
    # The run ended at the failure and keeps what it computed.
    res = sim.finish()
    assert res.failure is not None and res.failure["t"] == pytest.approx(0.25)
    assert res.t[-1] == pytest.approx(0.25)


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (math.nan, ValueError, r"V_c = NaN.*finite"),
        (math.inf, ValueError, r"V_c = inf.*finite"),
        ("12 V", TypeError, r"as a number.*str '12 V' at t = 0"),
        (None, TypeError, r"as a number.*NoneType None"),
        (True, TypeError, r"as a number.*bool"),
    ],
)
def test_a_controller_returning_a_non_number_is_a_clear_error(value, error, match):
    sim = ds.Simulator(_paper(t_end=1.0))
    with pytest.raises(error, match=match):
        sim.run(lambda m: value, period=0.01)


def test_bad_arguments():
    sim = ds.Simulator(_paper(t_end=1.0))
    with pytest.raises(TypeError, match="callable"):
        sim.run(42, period=0.01)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="period"):
        sim.run(lambda m: 0.0, period=0.0)
    with pytest.raises(ValueError, match="t_end"):
        sim.advance_to(5.0)
    with pytest.raises(TypeError, match="number"):
        sim.advance_to("1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"voltage"):
        sim.set_voltage(math.inf)
    with pytest.raises(ValueError, match="omega_d"):
        sim.set_omega_d(-1.0)
    with pytest.raises(TypeError, match="Config"):
        ds.Simulator({"params.f_0": 1e5})  # type: ignore[arg-type]
    sim.finish()
    with pytest.raises(RuntimeError, match="finished"):
        sim.advance_to(0.5)


@pytest.mark.parametrize("period", [0.01, 0.001])
def test_a_sample_costs_one_step_and_no_restart(period):
    """Issue 12's bounds on the RHS evaluations of the Python Eq. 21 LQR (counts, not times):
    at 100 Hz at most 1.5 x the continuous run's, at 1 kHz at most 6.5 x the samples + the
    continuous run's (benches/bench_stepping.py reports them with the callback overhead)."""
    cfg = _paper("lqr")
    n_continuous = ds.simulate(cfg).stats["n_rhs"]
    sim = ds.Simulator(_paper(), recording="summary")
    sim.run(_eq21(cfg), period=period)
    n = sim.stats()["n_rhs"]
    samples = round(cfg.run.t_end / period) + 1
    bound = 1.5 * n_continuous if period == 0.01 else 6.5 * samples + n_continuous
    assert n <= bound, (n, bound)
    # Every sample stops the integration: at least one step per sample.
    assert sim.stats()["n_accepted"] >= samples - 1


def test_the_sampled_observer_runs_in_the_simulator_as_in_simulate():
    cfg = ds.Config.paper("lqr_observer").replace(
        {"controller.period": 0.002, "sensors.current_noise": 2.0, "sensors.seed": 4,
         "run.t_end": 5.0}
    )  # fmt: skip
    sim = ds.Simulator(cfg)
    for t in (1.0, 2.5, 5.0):
        sim.advance_to(t)
    stepped, whole = sim.finish(), ds.simulate(cfg)
    np.testing.assert_array_equal(stepped["bit_speed"], whole["bit_speed"])
    np.testing.assert_array_equal(stepped["bit_speed_estimate"], whole["bit_speed_estimate"])
    # The continuous observer is not a Simulator: the error names the key.
    with pytest.raises(ValueError, match="controller.period"):
        ds.Simulator(ds.Config.paper("lqr_observer"))


_REENTRANT = """
import threading, time
import drillstring as ds

cfg = ds.Config.paper("open_loop").replace({"run.t_end": 1.0})
sim = ds.Simulator(cfg, recording="summary")

def calls_back(m):
    return 500.0 + sim.t  # the simulator is advancing: an error, not a deadlock

try:
    sim.run(calls_back, period=0.1)
except RuntimeError as e:
    print("reentrant:", e, e.__notes__)
sim.run(lambda m: 500.0, period=0.1, until=0.5)  # still usable
print("t after:", sim.t)

other = ds.Simulator(cfg, recording="summary")
started = threading.Event()

def slow(m):
    started.set()
    time.sleep(0.01)
    return 500.0

runner = threading.Thread(target=lambda: other.run(slow, period=0.1))
runner.start()
started.wait()
try:
    other.t
except RuntimeError as e:
    print("thread:", e)
runner.join()
print("t other:", other.t)
"""


def test_calling_a_running_simulator_is_an_error_not_a_hang():
    """A controller (or another thread) that calls into the simulator while it advances gets
    a RuntimeError at once; waiting for the simulator would deadlock on the GIL. Run in a
    subprocess so that a regression ends in a timeout, not a hung test session."""
    out = subprocess.run(
        [sys.executable, "-c", _REENTRANT], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("reentrant: the simulator is busy"), lines
    assert "raised by the controller at simulated t = 0 s" in lines[0]
    assert lines[1] == "t after: 0.5"
    assert lines[2].startswith("thread: the simulator is busy"), lines
    assert lines[3] == "t other: 1.0"


# --- issue 21: what a Simulator reports is what ran -------------------------------------------


def _600_then_400(m: ds.Measurement) -> float:
    return 600.0 if m.t < 1.0 else 400.0


def test_a_python_controller_run_is_labelled_for_what_ran(tmp_path):
    sim = ds.Simulator(_paper(t_end=2.0))
    sim.run(_600_then_400, period=0.01)
    res = sim.finish()
    law = "Python controller _600_then_400 every 0.01 s"
    assert res.law == law  # main: no label; the repr said "open_loop"
    assert repr(res).startswith(f"<Result {law}, 201 samples")
    assert "open_loop" not in repr(res) and "open loop" not in res._repr_html_()
    res.save(tmp_path / "r.parquet")
    assert ds.Result.load(tmp_path / "r.parquet").law == law
    # A run the configuration's controller made alone has no such label.
    alone = ds.Simulator(_paper("lqr", t_end=0.5))
    alone.advance_to(0.5)
    assert alone.finish().law is None


def test_a_handover_is_labelled_with_its_times():
    sim = ds.Simulator(_paper("lqr", t_end=2.0))
    sim.advance_to(0.5)
    sim.run(_600_then_400, period=0.01, until=1.5)
    sim.set_voltage(450.0)
    sim.advance_to(2.0)
    assert sim.finish().law == (
        "LQR K = [-20, 10, 1.6, 5.7, 0.013], then Python controller _600_then_400 every"
        " 0.01 s from 0.5 s, then voltage held by set_voltage from 1.5 s"
    )


def test_a_simulator_has_a_repr():
    sim = ds.Simulator(_paper("lqr", t_end=1.0), recording="summary")
    text = repr(sim)  # main: <drillstring.simulator.Simulator object at 0x...>
    assert text == (
        "<Simulator t = 0 s of t_end = 1 s; drive LQR K = [-20, 10, 1.6, 5.7, 0.013],"
        " recording summary>"
    )
    sim.run(_600_then_400, period=0.01, until=0.25)
    assert repr(sim).startswith("<Simulator t = 0.25 s of t_end = 1 s; drive Python controller")
    seen = []
    sim.run(lambda m: (seen.append(repr(sim)), 500.0)[1], period=0.25, until=0.5)
    assert seen and all("advancing" in r for r in seen)  # from its own controller: no error
    sim.finish()
    assert repr(sim).startswith("<Simulator finished;")


@pytest.mark.parametrize("until", [math.nan, 0.5, 0.2, -1.0, 3.0, math.inf])
def test_run_until_outside_the_remaining_run_is_a_value_error(until):
    sim = ds.Simulator(_paper(t_end=2.0))
    sim.advance_to(0.5)
    calls = []
    with pytest.raises(ValueError, match=r"^until = .* s is out of range: allowed after the "
                       r"current time t = 0\.5 s and at most t_end = 2 s"):  # fmt: skip
        sim.run(lambda m: (calls.append(m.t), 500.0)[1], period=0.01, until=until)
    assert calls == [] and sim.t == 0.5  # main: returned, silently doing nothing (or nan)


def test_run_at_the_end_of_the_run_is_a_value_error():
    sim = ds.Simulator(_paper(t_end=0.5))
    sim.run(_600_then_400, period=0.1)
    with pytest.raises(ValueError, match=r"until = 0\.5 s .* the run is at its end"):
        sim.run(_600_then_400, period=0.1)


@pytest.mark.parametrize(
    ("state", "error", "match"),
    [
        (np.zeros((2, 11)), ValueError, r"^state must have shape \(11,\) .* \(2, 11\)$"),
        (np.zeros((11, 1)), ValueError, r"got shape \(11, 1\)$"),
        (np.float64(0.0), ValueError, r"got shape \(\)$"),
        (["0"] * 11, TypeError, r"^state must be real numbers, got an array of <U1$"),
        (np.zeros(11, dtype=complex), TypeError, r"array of complex128$"),
        (np.ma.masked_array(np.zeros(11)), TypeError, r"got a masked array$"),
    ],
)
def test_a_state_of_the_wrong_shape_or_type_is_one_line_naming_state(state, error, match):
    sim = ds.Simulator(_paper(t_end=1.0))
    with pytest.raises(error, match=match) as info:
        sim.set_state(state)
    assert "\n" not in str(info.value)  # main: a multi-line "dimensionality mismatch"


@pytest.mark.parametrize("k_c", [["2e7", "3e7"], [2e7 + 1j, 3e7]], ids=["text", "complex"])
def test_layers_of_text_or_complex_numbers_are_refused(k_c):
    # main: numpy converted them ("2e7" -> 2e7, 2e7+1j -> 2e7 with a ComplexWarning)
    with pytest.raises(TypeError, match=r"^layers\['k_c'\] must be real numbers"):
        ds.Simulator(_paper(t_end=0.1), layers={"thickness": [1.0, 1.0], "k_c": k_c})
