"""Figures through the installed wheel: the paper's figure set for one run, the overlay of
several runs, saving; axes, labels, legends and the plotted data are checked."""

from __future__ import annotations

import dataclasses

import drillstring as ds
import numpy as np
import pytest
from drillstring import plot
from drillstring.config import RunConfig, SolverConfig
from matplotlib.figure import Figure
from matplotlib.patches import Circle

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(kind: str, t_end: float, dt: float = 0.01, **solver) -> ds.Result:
    cfg = ds.Config.paper(kind)
    cfg = dataclasses.replace(cfg, run=RunConfig(t_end=t_end, dt=dt))
    if solver:
        cfg = dataclasses.replace(cfg, solver=SolverConfig(**solver))
    return ds.simulate(cfg)


@pytest.fixture(scope="module")
def open_loop() -> ds.Result:
    res = _run("open_loop", 8.0)
    assert res.ok and res.summary["n_lift_offs"] > 0  # bit bounce starts at about 4 s
    return res


@pytest.fixture(scope="module")
def closed_loop() -> ds.Result:
    res = _run("lqr", 12.0)  # the two light wall impacts of the transient are at about 9 s
    assert res.ok and res.summary["n_impacts"] >= 1
    return res


def _legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None, "axes has no legend"
    return [t.get_text() for t in legend.get_texts()]


def test_figure_set_has_the_papers_figures_with_units_and_titles(open_loop):
    figs = plot.figure_set(open_loop)
    assert tuple(figs) == plot.FIGURE_NAMES == ("speeds", "wob", "torque", "axial", "lateral")
    assert all(isinstance(f, Figure) for f in figs.values())
    expected = {
        "speeds": ("angular speed [rad/s]", "Fig. 2"),
        "wob": ("WOB [kN]", "Fig. 3"),
        "torque": ("torque [kN m]", "Fig. 4"),
        "axial": ("axial displacement [mm]", "Fig. 5"),
    }
    for name, (ylabel, paper_fig) in expected.items():
        (ax,) = figs[name].axes
        assert ax.get_ylabel() == ylabel
        assert ax.get_xlabel() == "time t [s]"
        title = figs[name].get_suptitle()
        assert paper_fig in title and "open loop" in title and "Table 1" in title
    lateral = figs["lateral"].axes
    assert len(lateral) == 2  # r(t) and the orbit
    assert lateral[0].get_ylabel() == "lateral displacement r [cm]"
    assert (lateral[1].get_xlabel(), lateral[1].get_ylabel()) == ("X [cm]", "Y [cm]")
    assert "Fig. 6" in figs["lateral"].get_suptitle()


def test_closed_loop_titles_cite_figs_7_to_11(closed_loop):
    figs = plot.figure_set(closed_loop)
    numbers = {name: f.get_suptitle() for name, f in figs.items()}
    for name, n in zip(plot.FIGURE_NAMES, (7, 8, 9, 10, 11), strict=True):
        assert f"Fig. {n})" in numbers[name]
        assert "LQR K = [-20, 10, 1.6, 5.7, 0.013]" in numbers[name]


def test_speeds_solid_bit_dashed_table_and_the_data_is_the_result(open_loop):
    ax = plot.plot_speeds(open_loop)
    lines = {line.get_label(): line for line in ax.get_lines()}
    bit, table = lines["bit speed dφ/dt"], lines["table speed dφ_rt/dt"]
    assert bit.get_linestyle() == "-" and table.get_linestyle() == "--"
    np.testing.assert_array_equal(bit.get_xdata(), open_loop.t)
    np.testing.assert_array_equal(bit.get_ydata(), open_loop["bit_speed"])
    np.testing.assert_array_equal(table.get_ydata(), open_loop["table_speed"])
    assert "ω_d = 11.6 rad/s" in _legend_texts(ax)
    # the whole bit-speed range (stick at ~0 to slip at ~29 rad/s) is inside the axes
    lo, hi = ax.get_ylim()
    assert lo <= open_loop["bit_speed"].min() and hi >= open_loop["bit_speed"].max()


def test_wob_and_torques_are_in_kilo_units(open_loop):
    ax = plot.plot_wob(open_loop)
    wob = next(line for line in ax.get_lines() if line.get_label() == "WOB")
    np.testing.assert_allclose(wob.get_ydata(), open_loop["wob"] / 1e3)
    assert "F_0 = 100 kN" in _legend_texts(ax)
    assert ax.get_ylim()[0] < 0.0 < 300.0 < ax.get_ylim()[1]  # bit bounce (0) and the peaks
    ax = plot.plot_torques(open_loop)
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert lines["TOB"].get_linestyle() == "-" and lines["top torque"].get_linestyle() == "--"
    np.testing.assert_allclose(lines["top torque"].get_ydata(), open_loop["top_torque"] / 1e3)


def test_axial_panel_shows_the_bit_and_the_formation_surface(open_loop):
    ax = plot.plot_axial(open_loop)
    lines = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_allclose(lines["bit displacement x"].get_ydata(), open_loop["x"] * 1e3)
    s = lines["formation surface s"].get_ydata()
    assert np.max(np.abs(s)) <= 1.0 + 1e-12  # s_0 = 1 mm
    # bit bounce: the bit is above the surface somewhere
    assert np.any(lines["bit displacement x"].get_ydata() < s)


@pytest.fixture(scope="module")
def impacting() -> ds.Result:
    # docs/model.md, "Impact / sustained-contact case": whirl near resonance, many impacts
    res = ds.simulate(
        ds.loads("[params]\nomega_d = 6.5\ne_0 = 0.03\n[run]\nt_end = 15.0\ndt = 0.01")
    )
    assert res.ok and res.summary["n_impacts"] >= 5
    return res


@pytest.mark.parametrize("case", ["closed_loop", "impacting"])
def test_lateral_panels_draw_the_wall_and_mark_the_impacts(request, case):
    res = request.getfixturevalue(case)
    fig = plot.figure_set(res)["lateral"]
    series, orbit = fig.axes
    n_impacts = int(res.summary["n_impacts"])
    assert f"impacts ({n_impacts})" in _legend_texts(series)
    assert "wall (clearance 10 cm)" in _legend_texts(series)
    circles = [p for p in orbit.patches if isinstance(p, Circle)]
    assert len(circles) == 1 and circles[0].get_radius() == pytest.approx(10.0)
    assert orbit.get_aspect() == 1.0
    markers = next(line for line in orbit.get_lines() if line.get_label() == "impacts")
    assert len(markers.get_xdata()) == n_impacts
    radius = np.hypot(markers.get_xdata(), markers.get_ydata())
    # impacts are on the wall (the marker position is interpolated between output samples)
    np.testing.assert_allclose(radius, 10.0, atol=0.1)
    trace = orbit.get_lines()[0]
    # inside the circle (the core keeps r - c below about 2e-8 m = 2e-6 cm in contact)
    assert np.hypot(trace.get_xdata(), trace.get_ydata()).max() <= 10.0 + 1e-5


def test_overview_has_six_panels(open_loop):
    fig = plot.overview(open_loop)
    assert len(fig.axes) == 6
    assert [ax.get_title() for ax in fig.axes] == [
        "bit and table speed",
        "weight on bit",
        "TOB and top torque",
        "axial displacement at the bit",
        "lateral displacement",
        "orbit in the borehole",
    ]
    assert fig.get_suptitle().startswith("Table 1, open loop")


def test_panels_draw_into_a_given_axes(open_loop):
    fig = Figure()
    ax = fig.add_subplot()
    assert plot.plot_wob(open_loop, ax) is ax
    assert fig.axes == [ax]


def test_plot_run_saves_every_figure_in_every_format(tmp_path, open_loop):
    paths = plot.plot_run(open_loop, tmp_path / "figs", formats=("png", "pdf"), dpi=50)
    assert set(paths) == {*plot.FIGURE_NAMES, "overview"}
    for name in paths:
        png = tmp_path / "figs" / f"{name}.png"
        pdf = tmp_path / "figs" / f"{name}.pdf"
        assert paths[name] == png
        assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 5_000
        assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 5_000


def test_compare_figure_overlays_the_runs(tmp_path, open_loop, closed_loop):
    fig = plot.compare_figure({"open loop": open_loop, "LQR": closed_loop})
    assert len(fig.axes) == 4
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert ylabels == [
        "bit speed [rad/s]",
        "WOB [kN]",
        "top torque [kN m]",
        "lateral displacement r [cm]",
    ]
    assert fig.axes[-1].get_xlabel() == "time t [s]"
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["open loop", "LQR"]
    for ax in fig.axes:
        runs = [line for line in ax.get_lines() if line.get_label() in ("open loop", "LQR")]
        assert len(runs) == 2
    # a sequence of results is labelled by controller
    fig = plot.compare_figure([open_loop, closed_loop], signals=("bit_speed",))
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["open loop", "LQR"]
    (path,) = plot.save_figures({"cmp": fig}, tmp_path / "new" / "dir")
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_compare_figure_rejects_bad_input(open_loop):
    with pytest.raises(ValueError, match="no results"):
        plot.compare_figure({})
    with pytest.raises(ValueError, match="signals must be"):
        plot.compare_figure([open_loop], signals=("speed",))


def test_a_failed_run_is_marked(tmp_path):
    res = _run("open_loop", 2.0, max_steps=50)
    assert not res.ok
    figs = plot.figure_set(res)
    assert "FAILED at t = " in figs["speeds"].get_suptitle()
    ax = figs["speeds"].axes[0]
    assert "integration failure" in [line.get_label() for line in ax.get_lines()]
    assert ax.get_xlim()[1] == pytest.approx(2.0)  # the axis still spans the requested run
    plot.plot_run(res, tmp_path, dpi=40)
    assert (tmp_path / "overview.png").stat().st_size > 0


def test_case_titles():
    assert plot.case_title(ds.Config.paper()) == (
        "Table 1, open loop (V_c = K_m n ω_d), ω_d = 11.6 rad/s, F_0 = 100 kN"
    )
    assert plot.case_title(ds.Config.paper("pi")).startswith("Table 1, PI k_p = 50, k_i = 20")
    other = ds.loads("[params]\nomega_d = 6.5\n[controller]\nkind = 'torque_feedback'")
    title = plot.case_title(other)
    assert title.startswith("torque feedback k_p = 50") and "ω_d = 6.5 rad/s" in title
    assert "Table 1" not in title


def test_palette_pngs_are_smaller_and_checked(tmp_path, open_loop):
    from PIL import Image

    fig = plot.overview(open_loop)
    (full,) = plot.save_figures({"full": fig}, tmp_path, dpi=60)
    (small,) = plot.save_figures({"small": fig}, tmp_path, dpi=60, palette=256)
    with Image.open(small) as im, Image.open(full) as ref:
        assert im.mode == "P" and im.size == ref.size
    assert small.stat().st_size < 0.7 * full.stat().st_size
    with pytest.raises(ValueError, match="palette"):
        plot.save_figures({"x": fig}, tmp_path, palette=1)


def test_the_observer_estimate_is_drawn_with_the_bit_speed():
    try:
        res = _run("lqr_observer", 5.0)
    except (ds.ConfigError, TypeError) as exc:  # a core without the observer loop
        pytest.skip(f"lqr_observer not supported by the installed core: {exc}")
    ax = plot.plot_speeds(res)
    lines = {line.get_label(): line for line in ax.get_lines()}
    estimate = lines["bit speed estimate (observer)"]
    np.testing.assert_array_equal(estimate.get_ydata(), res["bit_speed_estimate"])
    assert "LQR on observer estimate" in plot.case_title(res.config)


def test_figures_are_not_saved_under_a_url(tmp_path, monkeypatch, open_loop):
    # main: a local directory "s3:/bucket/figs" was created and written
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ds.ConfigError, match=r"^directory 's3://bucket/figs' is a URL"):
        plot.plot_run(open_loop, "s3://bucket/figs")
    assert list(tmp_path.iterdir()) == []
