"""The batch binding ``_drillcore.simulate_batch`` through the installed wheel: columns,
thread-count independence, per-case failures as data, per-case layered formations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from drillstring import _drillcore as core
from drillstring.config import Config
from drillstring.errors import ConfigError

T_END = 3.0


@pytest.fixture(scope="module")
def base() -> dict:
    d = Config().to_core_dict()
    d["run.t_end"] = T_END
    return d


FLOAT_COLUMNS = (
    "peak_bit_speed",
    "min_bit_speed",
    "stick_fraction",
    "off_bottom_fraction",
    "peak_lateral",
    "rms_top_torque",
    "peak_top_torque",
    "mean_wob_last_half",
    "mean_bit_speed_last_half",
    "max_table_speed_deviation",
    "wall_contact_fraction",
    "peak_v_c",
    "peak_current",
    "out_of_range_fraction",
    "f_bar",
    "t_reached",
    "failure_t",
)
INT_COLUMNS = (
    "n_impacts",
    "n_lift_offs",
    "n_touch_downs",
    "n_contact_mode_changes",
    "final_layer",
    "n_rhs",
    "n_accepted",
    "n_rejected",
    "n_events",
    "frictionless_fallbacks",
)


def test_columns_match_single_runs_and_do_not_depend_on_threads(base):
    omega = np.array([9.0, 10.5, 11.6, 13.0])
    mu = np.array([0.25, 0.3, 0.35, 0.3])
    ov = {"params.omega_d": omega, "params.mu": mu}
    # The scalar engine has the arithmetic of a single run (the ensemble's agreement with it is
    # tests/test_ensemble.py).
    one = core.simulate_batch(base, ov, threads=1, engine="scalar")
    two = core.simulate_batch(base, ov, threads=2, engine="scalar")
    for name in FLOAT_COLUMNS:
        assert one[name].dtype == np.float64 and one[name].shape == (4,), name
    for name in INT_COLUMNS:
        assert one[name].dtype == np.int64 and one[name].shape == (4,), name
    assert one["ok"].dtype == np.bool_ and one["ok"].all()
    assert one["failure_kind"] == [""] * 4 and one["failure_message"] == [""] * 4
    assert np.isnan(one["failure_t"]).all()
    for name in FLOAT_COLUMNS + INT_COLUMNS + ("ok", "stiff"):
        np.testing.assert_array_equal(one[name], two[name], err_msg=name)
    # Case 2 is the single run with the same overrides.
    cfg = dict(base, **{"params.omega_d": 11.6, "params.mu": 0.35})
    single = core.simulate(cfg)
    for name, value in single["summary"].items():
        assert one[name][2] == value, name
    assert one["n_rhs"][2] == single["stats"]["n_rhs"]
    assert one["t_reached"][2] == T_END


def test_failing_cases_are_data_and_leave_the_others_unchanged(base):
    k_c = np.array([2.5e7, -1.0, 2.5e7])
    max_step = np.array([0.05, 0.05, -0.1])
    good = core.simulate_batch(base, {"params.k_c": np.full(3, 2.5e7)})
    got = core.simulate_batch(base, {"params.k_c": k_c, "solver.max_step": max_step})
    assert got["ok"].tolist() == [True, False, False]
    assert got["failure_kind"][1:] == ["invalid_config", "invalid_config"]
    assert "k_c" in got["failure_message"][1]
    assert "max_step" in got["failure_message"][2]
    assert math.isnan(got["peak_bit_speed"][1]) and got["n_rhs"][1] == 0
    assert got["peak_bit_speed"][0] == good["peak_bit_speed"][0]
    assert got["n_rhs"][0] == good["n_rhs"][0]


def test_integration_failure_keeps_the_partial_summary(base):
    cfg = dict(base, **{"solver.max_steps": 30.0})
    failed = core.simulate_batch(cfg, {"params.mu": np.array([0.3])})
    assert failed["failure_kind"] == ["too_many_steps"]
    assert 0.0 < failed["failure_t"][0] < T_END
    assert 0.0 < failed["t_reached"][0] <= failed["failure_t"][0]
    assert failed["n_rhs"][0] == 0  # the integrator returns no counters on failure


def test_per_case_layered_formation(base):
    rop = core.derived(base)["rop"]
    n = 3
    thickness = np.array([[1.0 * rop, np.inf], [2.0 * rop, np.inf], [np.nan, np.nan]])
    k_c = np.array([[np.nan, 2.5e6], [np.nan, 2.5e6], [np.nan, np.nan]])
    got = core.simulate_batch(
        base,
        {"params.mu": np.full(n, 0.3)},
        threads=2,
        formation={"thickness": thickness, "k_c": k_c},
        engine="scalar",
    )
    assert got["ok"].all()
    # Rows 0 and 1 reach the soft layer; row 2 (all NaN) is homogeneous.
    assert got["final_layer"].tolist() == [1, 1, 0]
    # Same as a single run with formation.* keys in the flat dict.
    cfg = dict(base)
    cfg["formation.thickness"] = [2.0 * rop, math.inf]
    cfg["formation.k_c"] = [math.nan, 2.5e6]
    single = core.simulate(cfg)
    assert single["summary"]["peak_bit_speed"] == got["peak_bit_speed"][1]
    kinds = single["events"]["kind"]
    i = kinds.index("layer_change")
    assert single["events"]["layer"][i] == 1
    assert abs(single["events"]["t"][i] - 2.0) < 1e-9
    # Arrays of shape (n_layers,): the same layers for every case.
    same = core.simulate_batch(
        base,
        {"params.mu": np.full(n, 0.3)},
        formation={"thickness": np.array([2.0 * rop, math.inf]), "k_c": np.array([np.nan, 2.5e6])},
        engine="scalar",
    )
    assert same["final_layer"].tolist() == [1, 1, 1]
    assert same["peak_bit_speed"][1] == got["peak_bit_speed"][1]


def test_bad_layer_is_a_failure_of_that_case(base):
    got = core.simulate_batch(
        base,
        {},
        formation={
            "thickness": np.array([[1.0, np.inf], [1.0, np.inf]]),
            "k_c": np.array([[np.nan, 1e6], [np.nan, -1.0]]),
        },
    )
    assert got["ok"].tolist() == [True, False]
    assert got["failure_kind"][1] == "invalid_config"
    assert "layer 1 `k_c`" in got["failure_message"][1]


def test_api_misuse_raises(base):
    # The same messages as a single run with the key.
    with pytest.raises(ConfigError, match="unknown key 'run.nonsense'"):
        core.simulate_batch(base, {"run.nonsense": np.ones(2)})
    with pytest.raises(ConfigError, match="lqr"):
        core.simulate_batch(base, {"controller.gains[0]": np.ones(2)})
    with pytest.raises(ValueError, match="expected 2 cases"):
        core.simulate_batch(base, {"params.mu": np.ones(2), "params.zeta": np.ones(3)})
    with pytest.raises(ValueError, match=r"\(n_cases,\)"):
        core.simulate_batch(base, {"params.mu": np.ones((2, 2))})
    with pytest.raises(ConfigError, match="unknown formation field"):
        core.simulate_batch(base, {}, formation={"thickness": np.ones(2), "hardness": np.ones(2)})
    bad = dict(base)
    bad["formation.thickness"] = [1.0, 1.0]
    bad["formation.k_c"] = [1e6, -2.0]
    with pytest.raises(ConfigError, match=r"formation\.k_c\[1\]"):
        core.simulate(bad)


def test_decimated_series(base):
    ov = {"params.omega_d": np.array([10.0, 11.6]), "params.k_c": np.array([2.5e7, -1.0])}
    got = core.simulate_batch(
        base,
        ov,
        threads=2,
        series={"signals": ["bit_speed", "x", "wob"], "every": 100},
        engine="scalar",
    )
    dt = base["run.dt"]
    t = got["series.t"]
    np.testing.assert_allclose(t, np.arange(0.0, T_END + dt / 2, 100 * dt))
    assert got["series.bit_speed"].shape == (2, t.size)
    assert np.isnan(got["series.x"][1]).all()  # the invalid case did not run
    single = core.simulate(dict(base, **{"params.omega_d": 10.0}))
    idx = np.arange(0, single["t"].size, 100)
    signals, states = single["outputs"].signals(), single["outputs"].states()
    np.testing.assert_array_equal(got["series.bit_speed"][0], signals["bit_speed"][idx])
    np.testing.assert_array_equal(got["series.x"][0], states[idx, 9])
    np.testing.assert_array_equal(got["series.wob"][0], signals["wob"][idx])
    with pytest.raises(ConfigError, match="unknown series signal"):
        core.simulate_batch(base, ov, series={"signals": ["nope"]})
    with pytest.raises(ConfigError, match="one time grid"):
        core.simulate_batch(base, {"run.t_end": np.ones(2)}, series={"signals": ["wob"]})
