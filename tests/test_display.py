"""Text and HTML representations (REPL, Jupyter) and figures that display without pyplot."""

from __future__ import annotations

import dataclasses
import warnings

import drillstring as ds
import matplotlib
import pytest
from drillstring import display, plot

matplotlib.use("Agg")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs():
    short = {}
    for kind in ("open_loop", "lqr"):
        cfg = ds.Config.paper(kind)
        short[kind] = ds.simulate(cfg)
    return short


def test_result_repr_states_the_verdicts_from_the_summary(runs):
    o, c = runs["open_loop"], runs["lqr"]
    assert repr(o).startswith("<Result open_loop, 30001 samples to t = 30 s: stick-slip,")
    assert f"bit bounce ({o.summary['n_lift_offs']} lift-offs)" in repr(o)
    assert f"no stick-slip, no bit bounce, {c.summary['n_impacts']} wall impacts; ok>" in repr(c)
    assert len(repr(o)) < 120


def test_result_html_has_verdicts_and_the_summary_table(runs):
    o, c = runs["open_loop"]._repr_html_(), runs["lqr"]._repr_html_()
    pct = 100 * runs["open_loop"].summary["off_bottom_fraction"]
    assert f"{runs['open_loop'].summary['n_lift_offs']} lift-offs, {pct:.1f} % off bottom" in o
    assert "stick-slip</th><td>yes" in o and "stick-slip</th><td>no" in c
    assert f"wall impacts</th><td>{runs['lqr'].summary['n_impacts']}<" in c
    assert "integration failure</th><td>none" in c
    for key in runs["lqr"].summary:
        assert f">{key}</th>" in c


def test_a_failed_run_says_when_and_why(runs):
    res = runs["lqr"]
    failed = ds.Result(
        res.config, res.t, res.states, res.signals, res.events, res.stats, res.summary,
        {"kind": "step_size_too_small", "t": 9.5, "message": "step size 1e-15 < 10 ulp"},
    )  # fmt: skip
    assert repr(failed).endswith("FAILED at t = 9.5 s (step_size_too_small)>")
    assert "at t = 9.5 s: step_size_too_small: step size 1e-15 &lt; 10 ulp" in failed._repr_html_()


def test_config_repr_is_short_and_names_what_changed():
    base = ds.Config.paper("lqr")
    assert display.config_repr(base) == (
        "<Config Table 1, LQR K = [-20, 10, 1.6, 5.7, 0.013], ω_d = 11.6 rad/s, F_0 = 100 kN,"
        " t_end = 30 s; otherwise the defaults>"
    )
    heavy = dataclasses.replace(base, params=dataclasses.replace(base.params, f_0=150e3, mu=0.4))
    assert display.config_changes(heavy) == {
        "controller.kind": "lqr",
        "controller.gains": base.controller.gains,
        "params.f_0": 150e3,
        "params.mu": 0.4,
    }
    text = display.config_repr(heavy)
    assert text.startswith("<Config LQR K = [")  # no longer the Table 1 parameters
    assert "F_0 = 150 kN" in text and text.endswith("also changed: params.mu = 0.4>")
    html = display.config_html(heavy)
    assert "<th style='text-align:left;padding-right:1.5em'>params.mu</th><td>0.4</td>" in html
    assert html.count("<details>") == len(dataclasses.fields(heavy))


def test_figures_have_a_png_repr_and_figure_sets_show_every_figure(runs):
    res = runs["lqr"]
    fig = plot.overview(res)
    assert isinstance(fig, plot.InlineFigure)
    assert fig._repr_png_().startswith(PNG_MAGIC)
    figs = plot.figure_set(res)
    assert isinstance(figs, plot.FigureSet) and list(figs) == list(plot.FIGURE_NAMES)
    shown = []
    for f in figs.values():
        f.show = lambda f=f: shown.append(f)  # what Jupyter would display, in order
    figs._ipython_display_()
    assert shown == list(figs.values())


def test_show_outside_jupyter_hands_the_figure_to_pyplot(runs):
    import matplotlib.pyplot as plt

    fig = plot.overview(runs["lqr"])
    assert fig.canvas.manager is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Agg: "cannot be shown" (no window on a CI machine)
        fig.show()
    assert fig.canvas.manager is not None and fig.number in plt.get_fignums()
    plt.close(fig)
