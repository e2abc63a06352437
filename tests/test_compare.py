"""The controller comparison of issue 4 on the Table 1 case: one row per controller, the LQR
suppresses stick-slip and bit bounce where the open loop has both, and a controller the
installed core does not support is reported instead of breaking the comparison."""

from __future__ import annotations

import math

import drillstring as ds
import numpy as np
import pytest
from drillstring import compare
from drillstring.errors import ConfigError


@pytest.fixture(scope="module")
def table1() -> compare.Comparison:
    return compare.compare_controllers()  # 30 s each, about 10 ms a run


LABELS = ["open loop", "PI speed loop", "torque feedback", "LQR", "LQR + observer"]


def test_one_row_per_controller_in_order(table1):
    df = table1.table
    assert list(df.index) == LABELS
    assert df.index.name == "controller"
    assert list(df["kind"]) == list(compare.CONTROLLERS)
    for column in (*compare.METRIC_UNITS, "stick_slip", "bit_bounce", "kind", "status"):
        assert column in df.columns
    assert df.attrs["units"]["peak_bit_speed"] == "rad/s"
    for label in LABELS[:4]:
        assert df.loc[label, "status"] == "ok"


def test_lqr_has_no_stick_slip_the_open_loop_has(table1):
    df = table1.table
    lqr, ol = df.loc["LQR"], df.loc["open loop"]
    # open loop: stick-slip and bit bounce (Figs. 2-5)
    assert ol["stick_fraction"] > 0.01 and ol["min_bit_speed"] < 0.1 and ol["stick_slip"]
    assert ol["n_lift_offs"] > 10 and ol["off_bottom_fraction"] > 0.05 and ol["bit_bounce"]
    assert ol["peak_bit_speed"] > 2 * 11.6
    # LQR: neither (Figs. 7-10); the bit speed settles near omega_d
    assert lqr["stick_fraction"] == 0.0 and lqr["min_bit_speed"] > 0.1 and not lqr["stick_slip"]
    assert lqr["n_lift_offs"] == 0 and lqr["off_bottom_fraction"] == 0.0 and not lqr["bit_bounce"]
    assert lqr["bit_speed_std_last_half"] < 0.2 * ol["bit_speed_std_last_half"]
    assert abs(lqr["mean_bit_speed_last_half"] - 11.6) < 0.5
    assert abs(lqr["mean_wob_last_half"] - 1e5) < 1e3


def test_a_table_speed_loop_alone_does_not_cure_stick_slip(table1):
    # Section 4: "controlling the rotary table speed alone will not help"
    pi = table1.table.loc["PI speed loop"]
    assert pi["stick_slip"] and pi["bit_bounce"]
    assert pi["max_table_speed_deviation"] < 0.1


def test_metrics_are_the_run_summaries(table1):
    for label, res in table1.results.items():
        row = table1.table.loc[label]
        for metric, value in res.summary.items():
            if metric in compare.METRIC_UNITS:
                assert row[metric] == pytest.approx(value), (label, metric)
        p = res.config.params
        v_c = res["v_c"] - p.k_m * p.n * p.omega_d
        assert row["peak_v_c_deviation"] == pytest.approx(np.abs(v_c).max())
    assert table1.table.loc["open loop", "peak_v_c_deviation"] == 0.0


def test_the_observer_row_is_run_or_said_to_be_unavailable(table1):
    row = table1.table.loc["LQR + observer"]
    if "LQR + observer" in table1.results:
        # wired in the core: it must suppress stick-slip from surface measurements
        assert row["status"] == "ok"
        assert not row["stick_slip"] and row["n_lift_offs"] == 0
        assert "bit_speed_estimate" in table1.results["LQR + observer"].signals
    else:
        assert row["status"].startswith("not available: ")
        assert "LQR + observer" in table1.unavailable
        assert math.isnan(row["peak_bit_speed"]) and row["stick_slip"] is None


def test_unavailable_controller_is_reported_not_raised(monkeypatch):
    real = ds.simulate

    def no_observer(cfg):
        if cfg.controller.kind == "lqr_observer":
            raise ConfigError("controller.kind = 'lqr_observer' is not supported by this core")
        return real(cfg)

    monkeypatch.setattr(ds, "simulate", no_observer)
    messages = []
    cmp = compare.compare_controllers(kinds=("lqr", "lqr_observer"), t_end=2.0,
                                      progress=messages.append)  # fmt: skip
    assert list(cmp.table.index) == ["LQR", "LQR + observer"]
    assert cmp.table.loc["LQR + observer", "status"] == (
        "not available: ConfigError: controller.kind = 'lqr_observer' is not supported by this core"
    )
    assert messages[0].startswith("[1/2] LQR: ok")
    assert messages[1].startswith("[2/2] LQR + observer: not available")
    fig = cmp.figure()
    assert "LQR + observer: not available" in fig.get_suptitle()
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["LQR"]


def test_a_config_error_of_a_required_controller_propagates(monkeypatch):
    def broken(cfg):
        raise ConfigError("params.f_0 rejected")

    monkeypatch.setattr(ds, "simulate", broken)
    with pytest.raises(ConfigError, match="f_0"):
        compare.compare_controllers(kinds=("lqr",))


def test_unknown_kind_and_t_end_override():
    with pytest.raises(ConfigError, match="'mpc' is not known"):
        compare.controller_configs(kinds=("mpc",))
    cfgs = compare.controller_configs(kinds=("open_loop", "lqr"), t_end=0.0005)
    assert list(cfgs) == ["open loop", "LQR"]
    assert all(c.run.t_end == 0.0005 and c.run.dt == 0.0005 for c in cfgs.values())
    assert cfgs["LQR"].controller.gains == (-20.0, 10.0, 1.6, 5.7, 0.013)
    with pytest.raises(ConfigError, match="run.t_end"):
        compare.controller_configs(t_end=-1.0)


def test_figure_has_one_line_per_run(table1):
    fig = table1.figure()
    assert len(fig.axes) == 4
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == list(table1.results)
    assert fig.get_suptitle().startswith("Controller comparison, ω_d = 11.6 rad/s, F_0 = 100 kN")


# --- issue 21: what a comparison reports is what ran ------------------------------------------


def test_the_voltage_deviation_is_from_the_scheduled_open_loop_voltage():
    # An open loop on a start-up ramp applies V_c = K_m n omega_d(t) exactly: no deviation
    # from the open-loop voltage of its own setpoint (main: against the constant params.omega_d,
    # K_m n (11.6 - 2) = 415 V).
    ramp = ds.Config.paper("open_loop").replace(
        {"setpoint.omega_d": [[0.0, 2.0], [10.0, 11.6]], "run.t_end": 12.0}
    )
    df = compare.run_configs({"ramp": ramp}).table
    p = ramp.params
    assert df.loc["ramp", "peak_v_c_deviation"] <= 1e-9 * p.k_m * p.n * p.omega_d
    res = ds.simulate(ramp)
    np.testing.assert_allclose(
        res["v_c"], p.k_m * p.n * ramp.setpoint.at("omega_d", res.t, p.omega_d), rtol=1e-12
    )


def test_every_controller_of_a_sampled_base_is_sampled_on_its_sensors():
    base = ds.Config.paper("lqr").replace(
        {"controller.period": 0.01, "sensors.table_speed_noise": 0.05, "sensors.seed": 2}
    )
    configs = compare.controller_configs(base, t_end=1.0)
    assert [c.controller.kind for c in configs.values()] == list(compare.CONTROLLERS)
    for cfg in configs.values():  # main: a ConfigError blaming sensors.table_speed_noise
        assert cfg.controller.period == 0.01 and cfg.sensors == base.sensors
