"""The observer-based LQR on a start-up ramp (issue 21, item 2; docs/model.md "observer").

``Config.paper("lqr_observer")`` with ``setpoint.omega_d = [[0, 2], [10, 11.6]]`` (linear):
the observer starts from the state it is given (the steady state at omega_d(0) = 2 rad/s,
not at ``params.omega_d``), and its model follows the reference it subtracts (omega_d(t),
its rate and integral). Sampled at 100 Hz it then stays as close to the truth as the
continuous observer, and the plant stays in the continuous loop's envelope. Before the fix
the sampled estimate started at -7.6 rad/s, its error peaked at 1,134 rad/s, the table speed
swung +-146 rad/s and the current reached -94 kA.
"""

from __future__ import annotations

import drillstring as ds
import numpy as np
import pytest

RAMP = [[0.0, 2.0], [10.0, 11.6]]
#: How far outside the continuous observer's range (a fraction of that range) the sampled
#: loop's table speed and current may go: sampling at 100 Hz adds a little ripple.
ENVELOPE_MARGIN = 0.1


def _run(period: float, t_end: float = 30.0) -> ds.Result:
    cfg = ds.Config.paper("lqr_observer").replace(
        {
            "controller.period": period,
            "setpoint.omega_d": RAMP,
            "setpoint.interpolation": "linear",
            "run.t_end": t_end,
            "run.dt": 0.01,
        }
    )
    return ds.simulate(cfg)


@pytest.fixture(scope="module")
def runs() -> dict[float, ds.Result]:
    return {period: _run(period) for period in (0.0, 0.01)}


def _error(res: ds.Result) -> np.ndarray:
    return np.abs(res["bit_speed_estimate"] - res["bit_speed"])


@pytest.mark.parametrize("period", [0.0, 0.01])
def test_the_estimate_starts_at_the_true_state(runs, period):
    res = runs[period]
    assert res["bit_speed"][0] == pytest.approx(RAMP[0][1], abs=1e-12)
    assert res["bit_speed_estimate"][0] == pytest.approx(res["bit_speed"][0], abs=1e-9)


def test_the_sampled_error_is_at_most_1_5_times_the_continuous(runs):
    continuous, sampled = _error(runs[0.0]).max(), _error(runs[0.01]).max()
    assert continuous < 0.2 * RAMP[1][1]  # the continuous observer itself tracks the bit
    assert sampled <= 1.5 * continuous, (sampled, continuous)


@pytest.mark.parametrize("signal", ["table_speed", "current"])
def test_the_sampled_loop_stays_in_the_continuous_envelope(runs, signal):
    ref, got = runs[0.0][signal], runs[0.01][signal]
    margin = ENVELOPE_MARGIN * (ref.max() - ref.min())
    assert got.min() >= ref.min() - margin, (got.min(), ref.min())
    assert got.max() <= ref.max() + margin, (got.max(), ref.max())


def test_the_continuous_observer_follows_the_ramp_like_the_full_state_lqr(runs):
    # The law's open-loop part and the observer's reference are omega_d(t), so the observer
    # loop follows the ramp as Eq. 21 on the true state does (before: it drove the table to
    # params.omega_d at once, 16.5 rad/s away from the full-state loop, and 5.7 kA).
    lqr = ds.simulate(
        ds.Config.paper("lqr").replace(
            {"setpoint.omega_d": RAMP, "setpoint.interpolation": "linear", "run.dt": 0.01}
        )
    )
    res = runs[0.0]
    assert np.abs(res["table_speed"] - lqr["table_speed"]).max() < 0.5
    assert np.abs(res["bit_speed"] - lqr["bit_speed"]).max() < 0.5
    assert np.abs(res["current"]).max() < 1000.0


@pytest.mark.parametrize("delay", [0.01, 0.02])
def test_a_delayed_sampled_observer_starts_at_the_true_state(delay):
    cfg = ds.Config.paper("lqr_observer").replace(
        {
            "controller.period": 0.01,
            "setpoint.omega_d": RAMP,
            "setpoint.interpolation": "linear",
            "sensors.table_angle_delay": delay,
            "sensors.table_speed_delay": delay,
            "sensors.current_delay": delay,
            "sensors.top_torque_delay": delay,
            "run.t_end": 12.0,
            "run.dt": 0.01,
        }
    )
    res = ds.simulate(cfg)
    assert res["bit_speed_estimate"][0] == pytest.approx(RAMP[0][1], abs=1e-9)
    assert _error(res).max() < 5.0


@pytest.mark.parametrize("period", [0.0, 0.01])
def test_the_schedule_kink_is_a_located_stop(runs, period):
    # The continuous observer loop stops on the corner of the ramp as every other run does.
    events = runs[period].events
    assert list(events[events["kind"] == "setpoint"]["t"]) == [10.0]


@pytest.mark.parametrize("period", [0.0, 0.01])
def test_the_ramp_runs_stay_in_the_drive_envelope(runs, period):
    # The summary's own check of the drive state (before: -94 kA, out of range).
    assert runs[period].summary["out_of_range_fraction"] == 0.0
    assert not runs[period].verdicts["drive_out_of_range"]
