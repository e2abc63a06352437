"""Setpoint schedules, sampled controllers and sensors in the configuration: the new sections
round-trip through TOML and are checked by the core's schema, so the errors name the key."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.config import (
    INTERPOLATIONS,
    SIGNALS,
    Config,
    ControllerConfig,
    SensorsConfig,
    SetpointConfig,
    load,
    loads,
)
from drillstring.errors import ConfigError, ConfigTypeError

RAMP = ((0.0, 2.0), (10.0, 11.6), (20.0, 11.6))


def test_a_ramp_round_trips_through_toml(tmp_path):
    cfg = Config(
        controller=ControllerConfig(kind="pi", period=0.01),
        sensors=SensorsConfig(wob_delay=0.03, wob_noise=500.0, top_torque_quantum=10.0, seed=3),
        setpoint=SetpointConfig(
            omega_d=[list(p) for p in RAMP], f_0=[(5, 120e3)], interpolation="step"
        ),
    )
    assert cfg.setpoint.omega_d == RAMP
    assert cfg.setpoint.f_0 == ((5.0, 120e3),)
    assert all(type(x) is float for p in cfg.setpoint.f_0 for x in p)
    path = tmp_path / "ramp.toml"
    cfg.save(path)
    text = path.read_text()
    assert "[setpoint]" in text and "[sensors]" in text
    assert load(path) == cfg
    assert loads(cfg.dumps()) == cfg
    # The flat dict for the core holds the pairs as lists.
    flat = cfg.to_core_dict()
    assert flat["setpoint.omega_d"] == [list(p) for p in RAMP]
    assert flat["controller.period"] == 0.01


def test_a_schedule_in_toml_text_and_its_defaults():
    cfg = loads("[setpoint]\nomega_d = [[0, 2.0], [10, 11.6]]\n")
    assert cfg.setpoint.omega_d == ((0.0, 2.0), (10.0, 11.6))
    assert cfg.setpoint.f_0 == () and cfg.setpoint.interpolation == "linear"
    assert Config().setpoint == SetpointConfig()
    assert INTERPOLATIONS == ("linear", "step")
    assert SIGNALS == ("table_angle", "table_speed", "current", "top_torque", "bit_speed", "wob")
    # A numpy array of pairs is a schedule too.
    arr = SetpointConfig(omega_d=np.array([[0.0, 2.0], [10.0, 11.6]]))
    assert arr.omega_d == ((0.0, 2.0), (10.0, 11.6))
    rows = {r["name"]: r for r in _drillcore.config_schema() if r["section"] == "setpoint"}
    assert rows["omega_d"]["kind"] == "points" and rows["omega_d"]["max_points"] == 16


def test_non_increasing_times_name_the_key():
    with pytest.raises(ConfigError) as info:
        loads("[setpoint]\nomega_d = [[0, 2.0], [5, 6.0], [5, 7.0]]\n")
    assert isinstance(info.value, ValueError)
    assert info.value.field == "setpoint.omega_d"
    assert str(info.value).startswith("setpoint.omega_d")
    assert "increase strictly" in str(info.value)
    with pytest.raises(ConfigError) as info:
        Config.from_dict({"setpoint": {"omega_d": [[3.0, 2.0], [1.0, 6.0]]}})
    assert info.value.field == "setpoint.omega_d"
    # A section built alone names the key relative to it, as every section does.
    with pytest.raises(ConfigError) as info:
        SetpointConfig(omega_d=[(3.0, 2.0), (1.0, 6.0)])
    assert info.value.field == "omega_d"


def test_a_point_that_is_not_a_pair_is_a_clear_error():
    with pytest.raises(ConfigError) as info:
        Config.from_dict({"setpoint": {"omega_d": [[0.0, 2.0, 3.0]]}})
    assert info.value.field == "setpoint.omega_d"
    assert "setpoint.omega_d[0] must be a pair [t, value]" in str(info.value)
    assert "got 3 entries" in str(info.value)
    with pytest.raises(ConfigTypeError, match="list of pairs"):
        Config.from_dict({"setpoint": {"f_0": 120e3}})
    with pytest.raises(ConfigError, match=r"setpoint.omega_d\[0\] value = 110.0 .*not rpm"):
        Config.from_dict({"setpoint": {"omega_d": [[0.0, 110.0]]}})
    with pytest.raises(ConfigError, match="at most 16"):
        Config.from_dict({"setpoint": {"f_0": [[float(i), 1e5] for i in range(17)]}})


def test_sensors_need_a_sampled_controller_and_whole_samples():
    with pytest.raises(ConfigError) as info:
        Config(sensors=SensorsConfig(bit_speed_noise=0.1))
    assert info.value.field == "sensors.bit_speed_noise"
    assert "controller.period > 0" in str(info.value)
    pi = ControllerConfig(kind="pi", period=0.01)
    Config(controller=pi, sensors=SensorsConfig(bit_speed_noise=0.1))
    with pytest.raises(ConfigError) as info:
        Config(controller=pi, sensors=SensorsConfig(wob_delay=0.015))
    assert info.value.field == "sensors.wob_delay"
    assert "whole multiple of controller.period" in str(info.value)
    # The observer-based LQR with a period is a valid configuration (run continuous for now).
    Config(controller=ControllerConfig(kind="lqr_observer", period=0.01))
    with pytest.raises(ConfigError) as info:
        dataclasses.replace(pi, period=-1.0)
    assert info.value.field == "period"


@pytest.mark.parametrize("interpolation", INTERPOLATIONS)
def test_the_python_schedule_is_the_one_the_core_integrates(interpolation):
    """SetpointConfig.at (what the plots draw) against omega_d(t) as the core's Simulator sees
    it, on and between the points, before the first and after the last."""
    import drillstring as ds

    points = ((1.0, 3.0), (4.0, 9.0), (6.0, 5.0))
    cfg = Config.paper("lqr").replace({"run.t_end": 8.0})
    cfg = dataclasses.replace(
        cfg, setpoint=SetpointConfig(omega_d=points, interpolation=interpolation)
    )
    sim = ds.Simulator(cfg, recording="summary")
    times = [0.5, 1.0, 2.5, 4.0, 4.7, 6.0, 7.5]
    seen = []
    for t in times:
        sim.advance_to(t)
        seen.append(sim.measurement().omega_d)
    want = cfg.setpoint.at("omega_d", times, cfg.params.omega_d)
    np.testing.assert_allclose(seen, want, rtol=1e-12)
    assert want[2] == (6.0 if interpolation == "linear" else 3.0)
    np.testing.assert_array_equal(
        SetpointConfig().at("omega_d", times, 11.6), np.full(len(times), 11.6)
    )
