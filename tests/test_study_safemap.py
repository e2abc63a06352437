"""Safe-operating maps and the command-line entry functions of studies and maps."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest
from drillstring.errors import ConfigError
from drillstring.safemap import (
    INDICATORS,
    PAPER_POINT,
    SafeMap,
    add_map_arguments,
    indicators,
    load_map,
    load_map_spec,
    map_main,
    map_probabilities,
    plot_map,
    run_map,
)
from drillstring.study import add_study_arguments, load_study, study_main

matplotlib.use("Agg")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

SMALL_MAP = """
[map]
omega_d = [8.0, 11.6]
f_0 = [80e3, 100e3, 120e3]
cases_per_point = 4
seed = 3
chunk_size = 8
[base]
preset = "paper_open_loop"
[base.run]
t_end = 5.0
dt = 0.01
[distributions]
k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.5 }
mu = { kind = "truncnormal", mean = 0.3, std = 0.06, low = 0.15, high = 0.45 }
"""


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    root = tmp_path_factory.mktemp("map")
    spec_path = root / "small_map.toml"
    spec_path.write_text(SMALL_MAP)
    spec = load_map_spec(spec_path)
    out = root / "out"
    run_map(spec, out, progress=False)
    return spec, out


def test_example_map_specification_loads():
    spec = load_map_spec(EXAMPLES / "study_safe_map.toml")
    assert PAPER_POINT[0] in spec.omega_d and PAPER_POINT[1] in spec.f_0
    assert spec.controllers == ("open_loop", "lqr")
    closed = spec.study("lqr")
    assert closed.base.controller.gains == (-20.0, 10.0, 1.6, 5.7, 0.013)
    assert closed.n_points == len(spec.omega_d) * len(spec.f_0)


def test_map_specification_errors():
    base = load_map_spec(EXAMPLES / "study_safe_map.toml").base
    with pytest.raises(ConfigError, match="not a controller kind"):
        SafeMap(base=base, omega_d=[10.0], f_0=[1e5], cases_per_point=1, seed=0,
                controllers=("open_loop", "lqg"))  # fmt: skip
    with pytest.raises(ConfigError, match="unknown key 'map.cases'"):
        SafeMap.from_dict({"map": {"omega_d": [1.0], "f_0": [1e5], "cases": 3, "seed": 0}})


def test_probabilities_follow_the_indicator_definitions(small_map):
    spec, out = small_map
    for kind in spec.controllers:
        df = load_study(out / kind)
        flags = indicators(df)
        assert (flags["stick_slip"] == (df["min_bit_speed"] < 0.1)).all()
        assert (flags["bit_bounce"] == (df["n_lift_offs"] > 0)).all()
        assert (flags["wall_impact"] == (df["n_impacts"] > 0)).all()
        probs = map_probabilities(df)
        assert len(probs) == 6 and (probs["n_ok"] == 4).all() and (probs["n_failed"] == 0).all()
        for name in INDICATORS:
            expected = flags[name].groupby(df["point"]).mean().to_numpy()
            np.testing.assert_array_equal(probs[f"p_{name}"].to_numpy(), expected)
        assert list(zip(probs["omega_d"], probs["f_0"], strict=True)) == [
            (o, f) for o in spec.omega_d for f in spec.f_0
        ]
    # Every point and controller sees the same formations.
    a, b = load_study(out / "open_loop"), load_study(out / "lqr")
    np.testing.assert_array_equal(a["params.k_c"], b["params.k_c"])
    np.testing.assert_array_equal(a["params.k_c"].to_numpy().reshape(6, 4)[0], a["params.k_c"][:4])


def test_failed_cases_are_left_out_of_the_probabilities():
    df = pd.DataFrame(
        {
            "point": [0, 0, 0],
            "params.omega_d": [11.6] * 3,
            "params.f_0": [1e5] * 3,
            "ok": [True, True, False],
            "stick_fraction": [0.1, 0.0, np.nan],
            "min_bit_speed": [0.0, 5.0, np.nan],
            "n_lift_offs": pd.array([0, 2, None], dtype="Int64"),
            "n_impacts": pd.array([0, 0, None], dtype="Int64"),
        }
    )
    probs = map_probabilities(df)
    assert probs.loc[0, "n_ok"] == 2 and probs.loc[0, "n_failed"] == 1
    assert probs.loc[0, "p_stick_slip"] == 0.5 and probs.loc[0, "p_bit_bounce"] == 0.5
    assert probs.loc[0, "p_wall_impact"] == 0.0


def test_plot_map_has_a_panel_per_indicator_and_controller(small_map, tmp_path):
    _, out = small_map
    probs = load_map(out)
    fig = plot_map(probs, tmp_path / "map.png")
    assert (tmp_path / "map.png").stat().st_size > 10_000
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 6
    titles = {ax.get_title() for ax in panels}
    assert "stick-slip: open loop" in titles
    assert "wall impacts: closed loop (LQR, Table 1 gains)" in titles
    for ax in panels:
        (marker,) = [line for line in ax.get_lines() if line.get_label().startswith("paper")]
        assert tuple(marker.get_xydata()[0]) == (PAPER_POINT[0], PAPER_POINT[1] / 1e3)


def _parse(add, argv):
    parser = argparse.ArgumentParser()
    parser.add_argument("-q", "--quiet", action="store_true")
    add(parser)
    return parser.parse_args(argv)


def test_map_main_writes_table_and_figure(tmp_path, capsys):
    spec_path = tmp_path / "m.toml"
    spec_path.write_text(SMALL_MAP)
    args = _parse(add_map_arguments, [str(spec_path), "--out", str(tmp_path / "o"), "-q"])
    assert map_main(args) == 0
    assert (tmp_path / "o" / "safe_map.png").exists()
    table = pd.read_csv(tmp_path / "o" / "probabilities.csv")
    assert set(table["controller"]) == {"open_loop", "lqr"} and len(table) == 12
    assert "at the paper's point" in capsys.readouterr().out


def test_study_main_runs_and_resumes(tmp_path, capsys):
    spec_path = tmp_path / "s.toml"
    spec_path.write_text(
        textwrap.dedent(
            """
            [study]
            n_cases = 12
            seed = 1
            chunk_size = 5
            [base]
            preset = "paper_closed_loop"
            [base.run]
            t_end = 5.0
            dt = 0.01
            [distributions]
            k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.5 }
            """
        )
    )
    args = _parse(add_study_arguments, [str(spec_path), "--out", str(tmp_path / "r"), "-q"])
    assert study_main(args) == 0
    assert "3 chunks computed, 0 already complete); 0 failed" in capsys.readouterr().out
    assert study_main(args) == 0
    assert "0 chunks computed, 3 already complete" in capsys.readouterr().out
    spec_path.write_text(spec_path.read_text().replace("seed = 1", "seed = 2"))
    assert study_main(args) == 2
    assert "holds a different study" in capsys.readouterr().err


# --- issue 21: every controller of a map runs as the base samples it ---------------------------


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_each_controller_of_a_sampled_base_keeps_its_period_and_sensors(noise):
    from drillstring.config import Config

    base = Config.paper("lqr").replace(
        {"controller.period": 0.01, "controller.gains": [-25.0, 12.0, 2.0, 6.0, 0.02],
         "sensors.table_speed_noise": noise, "sensors.current_delay": 0.02,
         "run.t_end": 0.5, "run.dt": 0.01}
    )  # fmt: skip
    # main: with noise a ConfigError blaming the sensors; without, every study continuous
    spec = SafeMap(base=base, omega_d=[11.6], f_0=[1e5], cases_per_point=1, seed=1,
                   controllers=("open_loop", "lqr", "pi"))  # fmt: skip
    for kind in spec.controllers:
        cfg = spec.study(kind).base
        assert cfg.controller.kind == kind and cfg.controller.period == 0.01, kind
        assert cfg.sensors == base.sensors
    assert spec.study("lqr").base.controller.gains == (-25.0, 12.0, 2.0, 6.0, 0.02)
    assert spec.study("pi").base.controller.kp == 50.0  # the kind's default


def test_the_maps_are_titled_with_the_gains_that_ran(tmp_path, monkeypatch):
    # main: a base with its own LQR gains ran Table 1 gains, titled "Table 1 gains"; now the
    # base's gains run, and the heading says which.
    import drillstring.safemap as safemap

    spec = tmp_path / "map.toml"
    spec.write_text(textwrap.dedent("""
        [map]
        omega_d = [11.6]
        f_0 = [1e5]
        cases_per_point = 1
        seed = 1
        [base]
        preset = "paper_closed_loop"
        [base.controller]
        gains = [-25.0, 12.0, 2.0, 6.0, 0.02]
        [base.run]
        t_end = 0.2
        dt = 0.01
    """))
    figures = []
    real = safemap.plot_map
    monkeypatch.setattr(safemap, "plot_map",
                        lambda *a, **kw: figures.append(real(*a, **kw)) or figures[-1])  # fmt: skip
    args = argparse.Namespace(config=str(spec), out=str(tmp_path / "out"), figure=None,
                              threads=1, scheduler=None, quiet=True)  # fmt: skip
    assert map_main(args) == 0
    titles = [ax.get_title() for ax in figures[0].axes if ax.get_title()]
    assert "stick-slip: LQR K = [-25, 12, 2, 6, 0.02]" in titles
    assert "stick-slip: open loop" in titles
    assert not any("Table 1" in t for t in titles)
    lqr = load_study(tmp_path / "out" / "lqr")
    assert len(lqr) == 1 and lqr["ok"].all()
