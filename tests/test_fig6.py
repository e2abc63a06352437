"""The friction arm of Eq. 11 and the drag of (A.6) as configuration readings, and the
``paper_fig6`` preset: the default has no open-loop wall impact in 30 s, the Fig. 6 reading has
several; both keep the critical frequencies and the closed-loop settling."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import drillstring as ds
import numpy as np
import pytest
from drillstring import _drillcore, cli, plot
from drillstring.config import FIG6_READING, ModelConfig, RunConfig, load, loads, preset

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PAPER_FREQUENCIES = {
    "omega_axial": 3.97,
    "omega_torsional": 1.3,
    "omega_whirl": 6.65,
    "omega_axial_contact": 26.3,
}


@pytest.fixture(scope="module")
def runs():
    names = ("paper_open_loop", "paper_closed_loop", "paper_fig6", "paper_fig6_closed_loop")
    return {name: ds.simulate(preset(name)) for name in names}


def test_the_fig6_preset_and_example_are_the_flat_bit_arm_with_radius_drag():
    cfg = preset("paper_fig6")
    assert cfg.model == ModelConfig(**FIG6_READING)
    assert cfg.model == ModelConfig(tob_model="flat_bit", drag_length="radius")
    assert load(EXAMPLES / "paper_fig6.toml") == cfg
    assert cfg.params == preset("paper").params and cfg.controller.kind == "open_loop"
    assert preset("paper_fig6_closed_loop").controller == preset("paper_closed_loop").controller
    assert loads(cfg.dumps()) == cfg


def test_default_has_no_open_loop_impact_and_the_fig6_reading_several(runs):
    default, fig6 = runs["paper_open_loop"], runs["paper_fig6"]
    assert default.ok and fig6.ok
    assert default.summary["n_impacts"] == 0
    assert default.summary["peak_lateral"] < 0.07
    impacts = fig6.events[fig6.events.kind == "impact"]
    assert len(impacts) == fig6.summary["n_impacts"] >= 5
    first_lift_off = fig6.events.t[fig6.events.kind == "lift_off"].iloc[0]
    assert impacts.t.iloc[0] > first_lift_off  # stick-slip, bounce, then the wall


@pytest.mark.parametrize("name", ["paper_open_loop", "paper_fig6"])
def test_both_readings_keep_the_critical_frequencies(name):
    d = ds.derived(preset(name))
    for key, paper in PAPER_FREQUENCIES.items():
        assert abs(d[key] / paper - 1) < 0.015, (key, d[key])


@pytest.mark.parametrize("name", ["paper_closed_loop", "paper_fig6_closed_loop"])
def test_the_closed_loop_settles_within_one_percent_of_omega_d(runs, name):
    res = runs[name]
    late = res.signals["bit_speed"][res.t >= 25.0]
    omega_d = res.config.params.omega_d
    assert abs(late.mean() / omega_d - 1) < 0.01, late.mean()
    assert res.summary["n_lift_offs"] == 0


def test_a_given_arm_equal_to_the_flat_bit_one_is_the_same_run():
    cfg = dataclasses.replace(preset("paper_fig6"), run=RunConfig(t_end=10.0, dt=1e-2))
    r_h = cfg.params.d_h / 2
    arm = dataclasses.replace(cfg, model=ModelConfig("arm", friction_arm=2 * r_h / 3,
                                                     drag_length="radius"))
    assert ds.simulate(arm).summary == ds.simulate(cfg).summary


@pytest.mark.parametrize(
    ("text", "field", "fragment"),
    [
        ('tob_model = "arm"\nfriction_arm = 0.0', "model.friction_arm", "> 0 m"),
        ('tob_model = "arm"\nfriction_arm = -0.1', "model.friction_arm", "> 0 m"),
        ('tob_model = "arm"\nfriction_arm = nan', "model.friction_arm", "finite"),
        ("friction_arm = 0.2", "model.friction_arm", "not used by tob_model 'radius_scaled'"),
        ('tob_model = "flat"', "model.tob_model", "'flat_bit'"),
        ('drag_length = "radii"', "model.drag_length", "'radius'"),
    ],
)
def test_bad_readings_name_the_key(text, field, fragment):
    with pytest.raises(ds.ConfigError) as err:
        loads("[model]\n" + text)
    assert err.value.field == field
    assert fragment in str(err.value), str(err.value)


def test_the_core_rejects_bad_readings_naming_the_key():
    base = ds.Config.paper().to_core_dict()
    for arm in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ds.ConfigError, match=r"model\.friction_arm") as err:
            _drillcore.simulate({**base, "model.tob_model": "arm", "model.friction_arm": arm})
        assert err.value.field == "model.friction_arm"
    with pytest.raises(ds.ConfigError, match="model.friction_arm is not used by tob_model"):
        _drillcore.simulate({**base, "model.friction_arm": 0.2})
    with pytest.raises(ds.ConfigError, match="model.drag_length") as err:
        _drillcore.simulate({**base, "model.drag_length": "radii"})
    assert err.value.field == "model.drag_length"
    with pytest.raises(ds.ConfigError, match="model.tob_model"):
        _drillcore.simulate({**base, "model.tob_model": "flat"})
    with pytest.raises(ds.ConfigError, match=r"run\.phi0") as err:
        _drillcore.simulate({**base, "run.phi0": math.nan})
    assert err.value.field == "run.phi0"


def test_the_start_angles_reach_the_core():
    cfg = dataclasses.replace(preset("paper"), run=RunConfig(t_end=0.5, r0=2e-3,
                                                                theta0=1.0, phi0=2.0))
    y0, _ = ds.initial_state(cfg)
    assert y0[0] == pytest.approx(2e-3) and y0[2] == pytest.approx(1.0)
    assert y0[4] == 2.0
    # the formation surface phase moves the initial axial position, x(0) = s(phi(0)) + F_0/k_c
    p = cfg.params
    assert y0[9] == pytest.approx(p.s_0 * np.sin(2.0) + p.f_0 / p.k_c)


def test_titles_and_the_paper_command_say_the_reading_is_qualitative(capsys):
    assert plot.case_title(preset("paper")).endswith("kN")
    assert "Fig. 6 reading" in plot.case_title(preset("paper_fig6"))
    assert "qualitative" in plot.reading_label(preset("paper_fig6"))
    other = dataclasses.replace(preset("paper"), model=ModelConfig("arm", friction_arm=0.15))
    assert plot.reading_label(other) == "; arm 0.15 m"
    code = cli.main(["paper", "--reading", "fig6", "--t-end", "12", "-q"])
    out, _ = capsys.readouterr()
    assert code == 0
    assert "qualitative reproduction" in out and "not agreement" in out
    open_loop = next(line for line in out.splitlines() if line.startswith("open loop:"))
    impacts = int(open_loop.split(" wall impact")[0].rsplit(" ", 1)[1])
    assert impacts >= 5, open_loop
