"""The paper's figures (Figs. 2-11) for one run, and overlays for comparing runs.

Each panel function draws into a given matplotlib ``Axes`` (or a new one) and returns it; each
figure function returns an :class:`InlineFigure` (a :class:`matplotlib.figure.Figure`).
Figures are built with the object-oriented API (not ``pyplot``), so nothing here needs a
display or a particular backend and no global figure list grows in a long script. In Jupyter a
figure that ends a cell shows inline, once, with no ``%matplotlib`` magic (it has a PNG repr),
and ``fig.show()`` displays it there; elsewhere ``fig.show()`` hands it to ``pyplot`` and its
GUI backend. :func:`figure_set` returns a :class:`FigureSet`, which shows all its figures. To
draw into your own ``pyplot`` layout, pass ``ax=``::

    import drillstring as ds
    from drillstring import plot

    res = ds.simulate(ds.Config.paper("lqr"))
    figs = plot.figure_set(res)            # {"speeds": Fig. 7, "wob": Fig. 8, ...}
    plot.save_figures(figs, "out/", formats=("png", "pdf"))
    plot.overview(res).savefig("lqr.png")  # all panels on one page

Display units: WOB in kN, torques in kN m, axial displacement in mm, lateral displacement in cm;
speeds in rad/s, time in s.

Paper figure  | panel             | function
------------- | ----------------- | -------------------------------------------------
Fig. 2 / 7    | bit, table speed  | :func:`plot_speeds` (solid bit, dashed table)
Fig. 3 / 8    | WOB               | :func:`plot_wob`
Fig. 4 / 9    | TOB, top torque   | :func:`plot_torques` (solid TOB, dashed top torque)
Fig. 5 / 10   | axial at the bit  | :func:`plot_axial`
Fig. 6 / 11   | lateral motion    | :func:`plot_lateral` (r(t)) and :func:`plot_orbit` (X, Y)
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ._extras import missing_extra

try:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle
except ImportError as exc:
    raise missing_extra(exc, "plot", "drillstring.plot") from exc

from .display import case_title, reading_label, setpoint_label
from .params import Params
from .progress import in_jupyter

if TYPE_CHECKING:
    from .config import Config
    from .result import Result

__all__ = [
    "FIGURE_NAMES",
    "FigureSet",
    "InlineFigure",
    "case_title",
    "compare_figure",
    "controller_label",
    "figure_set",
    "overview",
    "plot_axial",
    "plot_lateral",
    "plot_orbit",
    "plot_run",
    "plot_speeds",
    "plot_torques",
    "plot_wob",
    "reading_label",
    "save_figures",
]

#: Names of the figures of :func:`figure_set`, in the paper's order (Figs. 2-6 / 7-11).
FIGURE_NAMES = ("speeds", "wob", "torque", "axial", "lateral")

#: Paper figure numbers (open loop, closed loop) of each figure of :func:`figure_set`.
PAPER_FIGURES = {
    "speeds": (2, 7),
    "wob": (3, 8),
    "torque": (4, 9),
    "axial": (5, 10),
    "lateral": (6, 11),
}

_KN = 1e-3  # N -> kN and N m -> kN m
_MM = 1e3  # m -> mm
_CM = 1e2  # m -> cm

_BIT = {"color": "C0", "lw": 0.8}
_TABLE = {"color": "C3", "lw": 1.0, "ls": "--"}
_REFERENCE = {"color": "0.45", "lw": 0.8, "ls": ":"}

_CONTROLLER_NAMES = {
    "open_loop": "open loop",
    "lqr": "LQR",
    "lqr_observer": "LQR + observer",
    "pi": "PI speed loop",
    "torque_feedback": "torque feedback",
}


# --- display ------------------------------------------------------------------------------------


class InlineFigure(Figure):
    """A :class:`matplotlib.figure.Figure` that displays itself without ``pyplot``.

    IPython shows an object by its ``_repr_png_`` when no formatter is registered for its type
    (``%matplotlib inline`` registers one for every Figure; either way the figure shows once).
    """

    def _repr_png_(self) -> bytes:
        """The figure as PNG bytes, at the ``savefig.dpi`` of the matplotlib settings."""
        buf = io.BytesIO()
        self.savefig(buf, format="png")
        return buf.getvalue()

    def show(self, warn: bool = True) -> None:
        """In Jupyter, displays the figure in the output of the cell. Elsewhere hands it to
        ``pyplot`` (matplotlib ≥ 3.11 adopts a figure it did not make) and shows its window as
        :meth:`matplotlib.figure.Figure.show` does with a GUI backend (non-blocking: end a
        script with ``matplotlib.pyplot.show()``)."""
        if in_jupyter():
            from IPython.display import display

            display(self)
            return
        if self.canvas.manager is None:
            import matplotlib.pyplot as plt

            try:
                plt.figure(self)
            except ValueError as exc:
                raise RuntimeError(
                    "fig.show() outside Jupyter needs matplotlib >= 3.11 (older versions cannot"
                    " hand a figure to pyplot); save it with fig.savefig(path) instead"
                ) from exc
        super().show(warn)


class FigureSet(dict[str, InlineFigure]):
    """The figures of :func:`figure_set` by name; in Jupyter, as the last expression of a cell,
    displays each figure in turn (one ``image/png`` output each)."""

    def _ipython_display_(self) -> None:
        for fig in self.values():
            fig.show()

    def show(self) -> None:
        """Shows every figure (:meth:`InlineFigure.show`)."""
        for fig in self.values():
            fig.show()


# --- titles -------------------------------------------------------------------------------------


def controller_label(config: Config) -> str:
    """A short name of the controller of ``config`` (``"LQR"``, ``"open loop"``, ...)."""
    return _CONTROLLER_NAMES.get(config.controller.kind, config.controller.kind)


def _status(res: Result) -> str:
    if res.failure is None:
        return ""
    from .result import failure_time

    return f" (FAILED {failure_time(res.failure, digits=4)}: {res.failure['kind']})"


# --- panels -------------------------------------------------------------------------------------


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    fig = InlineFigure(figsize=(8, 3.2), layout="constrained")
    return fig.add_subplot()


def _mark_failure(ax: Axes, res: Result) -> None:
    if res.failure is not None and res.failure.get("t") is not None:
        ax.axvline(res.failure["t"], color="k", lw=1.0, ls="-.", label="integration failure")


def _finish_time_axis(ax: Axes, res: Result, ylabel: str) -> None:
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    if len(res.t):
        ax.set_xlim(res.t[0], res.t[-1] if res.failure is None else res.config.run.t_end)
    ax.grid(True, lw=0.3, alpha=0.6)
    _mark_failure(ax, res)


def _setpoint(res: Result, name: str) -> np.ndarray:
    """ω_d(t) or F_0(t) of the run on its time grid (the constant of Table 1 if unscheduled)."""
    return res.config.setpoint.at(name, res.t, getattr(res.config.params, name))


def _headroom(ax: Axes, frac: float = 0.2) -> None:
    """Room above the curves for the legend."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + frac * (hi - lo))


def plot_speeds(res: Result, ax: Axes | None = None) -> Axes:
    """Bit speed (solid) and rotary-table speed (dashed), rad/s, with ω_d (Figs. 2 and 7).

    With ``lqr_observer`` the observer's bit-speed estimate is drawn dotted.
    """
    ax = _axes(ax)
    ax.plot(res.t, res["bit_speed"], label="bit speed dφ/dt", **_BIT)
    if "bit_speed_estimate" in res.signals:
        ax.plot(
            res.t,
            res["bit_speed_estimate"],
            color="C2",
            lw=0.8,
            ls=":",
            label="bit speed estimate (observer)",
        )
    ax.plot(res.t, res["table_speed"], label="table speed dφ_rt/dt", **_TABLE)
    omega = res.config.setpoint.describe("omega_d", "rad/s")
    ax.plot(
        res.t,
        _setpoint(res, "omega_d"),
        label=f"ω_d(t) = {omega}" if omega else f"ω_d = {res.config.params.omega_d:g} rad/s",
        **_REFERENCE,
    )
    ax.axhline(0.0, color="k", lw=0.5)
    _finish_time_axis(ax, res, "angular speed [rad/s]")
    _headroom(ax)
    ax.legend(loc="upper right", fontsize="small", ncols=2)
    return ax


def plot_wob(res: Result, ax: Axes | None = None) -> Axes:
    """Weight on bit, kN, with F_0 (Figs. 3 and 8). WOB = 0 is bit bounce (bit off bottom)."""
    ax = _axes(ax)
    ax.plot(res.t, res["wob"] * _KN, label="WOB", **_BIT)
    wob = res.config.setpoint.describe("f_0", "kN", _KN)
    f0 = res.config.params.f_0 * _KN
    ax.plot(
        res.t,
        _setpoint(res, "f_0") * _KN,
        label=f"F_0(t) = {wob}" if wob else f"F_0 = {f0:g} kN",
        **_REFERENCE,
    )
    _finish_time_axis(ax, res, "WOB [kN]")
    ax.set_ylim(bottom=min(-0.03 * ax.get_ylim()[1], ax.get_ylim()[0]))
    _headroom(ax)
    ax.legend(loc="upper right", fontsize="small", ncols=2)
    return ax


def plot_torques(res: Result, ax: Axes | None = None) -> Axes:
    """Torque on bit (solid) and top torque k_T (φ_rt − φ) (dashed), kN m (Figs. 4 and 9)."""
    ax = _axes(ax)
    ax.plot(res.t, res["tob"] * _KN, label="TOB", **_BIT)
    ax.plot(res.t, res["top_torque"] * _KN, label="top torque", **_TABLE)
    _finish_time_axis(ax, res, "torque [kN m]")
    _headroom(ax)
    ax.legend(loc="upper right", fontsize="small", ncols=2)
    return ax


def plot_axial(res: Result, ax: Axes | None = None) -> Axes:
    """Axial displacement of the bit x, mm, positive into the formation (Figs. 5 and 10).

    The formation surface s = s_0 sin(n_b φ) (Eq. 10) is drawn thin and grey: the bit is off
    bottom (bit bounce) where x < s.
    """
    ax = _axes(ax)
    p = res.config.params
    surface = p.s_0 * np.sin(p.n_b * res["phi"])
    ax.plot(res.t, surface * _MM, color="0.6", lw=0.5, label="formation surface s")
    ax.plot(res.t, res["x"] * _MM, label="bit displacement x", **_BIT)
    _finish_time_axis(ax, res, "axial displacement [mm]")
    _headroom(ax)
    ax.legend(loc="upper right", fontsize="small", ncols=2)
    return ax


def _impacts(res: Result) -> np.ndarray:
    """Times of the collar/wall impacts in the event log."""
    ev = res.events
    if len(ev) == 0:
        return np.empty(0)
    return ev.loc[ev["kind"] == "impact", "t"].to_numpy(dtype=float)


def _at(res: Result, times: np.ndarray, name: str) -> np.ndarray:
    return np.interp(times, res.t, res[name]) if len(res.t) else np.empty(0)


def plot_lateral(res: Result, ax: Axes | None = None) -> Axes:
    """Radial displacement r of the collar centre, cm, with the wall at the clearance
    (d_h − d_o)/2 and the impacts marked (Figs. 6 and 11, time series)."""
    ax = _axes(ax)
    clearance = 0.5 * (res.config.params.d_h - res.config.params.d_o)
    ax.plot(res.t, res["r"] * _CM, label="radial displacement r", **_BIT)
    ax.axhline(clearance * _CM, color="k", lw=1.2, label=f"wall (clearance {clearance * _CM:g} cm)")
    hits = _impacts(res)
    if len(hits):
        ax.plot(
            hits,
            np.full(len(hits), clearance * _CM),
            "v",
            color="C3",
            ms=5,
            label=f"impacts ({len(hits)})",
        )
    _finish_time_axis(ax, res, "lateral displacement r [cm]")
    ax.set_ylim(0.0, clearance * _CM * 1.3)
    ax.legend(loc="upper left", fontsize="small", ncols=3)
    return ax


def plot_orbit(res: Result, ax: Axes | None = None) -> Axes:
    """Orbit (X, Y) = r (cos θ, sin θ) of the collar centre, cm, inside the clearance circle
    (Figs. 6 and 11, whirl)."""
    ax = _axes(ax)
    clearance = 0.5 * (res.config.params.d_h - res.config.params.d_o)
    r, theta = res["r"], res["theta"]
    ax.plot(r * np.cos(theta) * _CM, r * np.sin(theta) * _CM, color="C0", lw=0.4)
    ax.add_patch(Circle((0.0, 0.0), clearance * _CM, fill=False, color="k", lw=1.2))
    hits = _impacts(res)
    if len(hits):
        rh, th = _at(res, hits, "r"), _at(res, hits, "theta")
        ax.plot(
            rh * np.cos(th) * _CM, rh * np.sin(th) * _CM, "v", color="C3", ms=5, label="impacts"
        )
        ax.legend(loc="upper right", fontsize="small")
    lim = clearance * _CM * 1.08
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("X [cm]")
    ax.set_ylabel("Y [cm]")
    ax.grid(True, lw=0.3, alpha=0.6)
    return ax


# --- figures for one run -----------------------------------------------------------------------


def _paper_number(name: str, res: Result) -> str:
    open_fig, closed_fig = PAPER_FIGURES[name]
    open_loop = res.law is None and res.config.controller.kind == "open_loop"
    return f"cf. Fig. {open_fig if open_loop else closed_fig}"


def figure_set(res: Result, title: str | None = None) -> FigureSet:
    """The paper's figure set for one run, one Figure each: ``speeds``, ``wob``, ``torque``,
    ``axial`` and ``lateral`` (r(t) above the orbit), as in Figs. 2-6 / 7-11.

    Parameters
    ----------
    res : Result
    title : str, optional
        The case; default :func:`case_title` of the run's configuration.
    """
    title = (title or case_title(res.config, res.law)) + _status(res)
    figs = FigureSet()
    what = {
        "speeds": ("Bit and rotary table speeds", plot_speeds),
        "wob": ("Weight on bit", plot_wob),
        "torque": ("Torque on bit and top torque", plot_torques),
        "axial": ("Axial displacement at the bit", plot_axial),
    }
    for name, (heading, draw) in what.items():
        fig = InlineFigure(figsize=(8, 3.4), layout="constrained")
        draw(res, fig.add_subplot())
        fig.suptitle(f"{heading} ({_paper_number(name, res)})\n{title}", fontsize="medium")
        figs[name] = fig
    fig = InlineFigure(figsize=(8, 8.2), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=(1, 1.7))
    plot_lateral(res, top.add_subplot())
    plot_orbit(res, bottom.add_subplot())
    fig.suptitle(
        f"Lateral motion of the collars ({_paper_number('lateral', res)})\n{title}",
        fontsize="medium",
    )
    figs["lateral"] = fig
    return figs


def overview(res: Result, title: str | None = None) -> InlineFigure:
    """All panels of the paper's figure set on one page (3 x 2): speeds, WOB, torques, axial
    displacement, r(t) and the orbit."""
    fig = InlineFigure(figsize=(12, 9.5), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    speeds = fig.add_subplot(grid[0, 0])
    wob = fig.add_subplot(grid[0, 1], sharex=speeds)
    torque = fig.add_subplot(grid[1, 0], sharex=speeds)
    axial = fig.add_subplot(grid[1, 1], sharex=speeds)
    lateral = fig.add_subplot(grid[2, 0], sharex=speeds)
    orbit = fig.add_subplot(grid[2, 1])
    plot_speeds(res, speeds)
    plot_wob(res, wob)
    plot_torques(res, torque)
    plot_axial(res, axial)
    plot_lateral(res, lateral)
    plot_orbit(res, orbit)
    for ax, heading in (
        (speeds, "bit and table speed"),
        (wob, "weight on bit"),
        (torque, "TOB and top torque"),
        (axial, "axial displacement at the bit"),
        (lateral, "lateral displacement"),
        (orbit, "orbit in the borehole"),
    ):
        ax.set_title(heading, fontsize="medium")
    fig.suptitle((title or case_title(res.config, res.law)) + _status(res), fontsize="large")
    return fig


# --- comparing runs -----------------------------------------------------------------------------


def _labelled(results: Mapping[str, Result] | Sequence[Result]) -> list[tuple[str, Result]]:
    if isinstance(results, Mapping):
        return list(results.items())
    return [(r.law or controller_label(r.config), r) for r in results]


#: Signals overlaid by :func:`compare_figure`: name -> (axis label, display scale).
COMPARE_SIGNALS = {
    "bit_speed": ("bit speed [rad/s]", 1.0),
    "wob": ("WOB [kN]", _KN),
    "top_torque": ("top torque [kN m]", _KN),
    "tob": ("TOB [kN m]", _KN),
    "table_speed": ("table speed [rad/s]", 1.0),
    "x": ("bit displacement x [mm]", _MM),
    "r": ("lateral displacement r [cm]", _CM),
    "v_c": ("control voltage V_c [V]", 1.0),
}


#: Line colours and styles of the runs in :func:`compare_figure`: the first (the reference,
#: usually the open loop) grey, then the colour cycle without its blue; from the fifth run on
#: dashed, so that two runs that nearly coincide (LQR with and without the observer) both show.
_RUN_COLOURS = ("0.45", "C1", "C2", "C3", "C0", "C4", "C5", "C6", "C8", "C9")


def compare_figure(
    results: Mapping[str, Result] | Sequence[Result],
    signals: Iterable[str] = ("bit_speed", "wob", "top_torque", "r"),
    title: str | None = None,
) -> InlineFigure:
    """Overlay several runs (open vs closed loop, several controllers), one panel per signal.

    Parameters
    ----------
    results : mapping label -> Result, or sequence of Result
        The runs; a sequence is labelled by controller.
    signals : iterable of str
        Keys of :data:`COMPARE_SIGNALS`; default bit speed, WOB, top torque and r.
    title : str, optional
        Default: "Comparison: <labels>" and the shared operating point.

    Returns
    -------
    Figure
        One row per signal, shared time axis, a legend naming every run.
    """
    runs = _labelled(results)
    if not runs:
        raise ValueError("compare_figure: no results to compare")
    signals = list(signals)
    unknown = [s for s in signals if s not in COMPARE_SIGNALS]
    if unknown or not signals:
        raise ValueError(
            f"compare_figure: signals must be a non-empty subset of {tuple(COMPARE_SIGNALS)},"
            f" got {tuple(signals)}"
        )
    fig = InlineFigure(figsize=(10, 2.3 * len(signals) + 1.0), layout="constrained")
    axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0]
    # The first run (usually the open loop) is drawn widest and underneath, so that the
    # controlled runs on top of it stay visible.
    for i, (label, res) in enumerate(runs):
        style = {
            "color": _RUN_COLOURS[i % len(_RUN_COLOURS)],
            "ls": "-" if i < 4 else "--",
            "lw": 1.0 if i == 0 else 0.8,
            "zorder": 2 + i,
            "alpha": 0.8 if i == 0 else 0.9,
        }
        for ax, name in zip(axes, signals, strict=True):
            ax.plot(
                res.t, res[name] * COMPARE_SIGNALS[name][1], label=label + _status(res), **style
            )
    first = runs[0][1]
    for ax, name in zip(axes, signals, strict=True):
        ax.set_ylabel(COMPARE_SIGNALS[name][0])
        ax.grid(True, lw=0.3, alpha=0.6)
        p = first.config.params
        if name in ("bit_speed", "table_speed"):
            ax.plot(first.t, _setpoint(first, "omega_d"), **_REFERENCE)
        elif name == "wob":
            ax.plot(first.t, _setpoint(first, "f_0") * _KN, **_REFERENCE)
        elif name == "r":
            ax.axhline(0.5 * (p.d_h - p.d_o) * _CM, color="k", lw=1.2)
    axes[-1].set_xlabel("time t [s]")
    axes[-1].set_xlim(0.0, max(r.config.run.t_end for _, r in runs))
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="outside lower center", ncols=min(len(runs), 5), fontsize="small"
    )
    if title is None:
        p = first.config.params
        where = "Table 1" if p == Params.table1() else "custom parameters"
        title = f"{where}, {setpoint_label(first.config)}"
    fig.suptitle(title, fontsize="medium")
    return fig


# --- saving -------------------------------------------------------------------------------------


def save_figures(
    figures: Mapping[str, Figure],
    directory: str | Path,
    formats: Iterable[str] = ("png",),
    dpi: float = 110,
    prefix: str = "",
    palette: int | None = None,
) -> list[Path]:
    """Save each figure as ``<directory>/<prefix><name>.<format>``; returns the paths written.

    Parameters
    ----------
    figures : mapping name -> Figure
    directory : path
        Created (with its parents) if needed; a local path (a URL such as ``s3://bucket/x`` is
        a :class:`~drillstring.errors.ConfigError`, not a local directory ``s3:``).
    formats : iterable of str
        File extensions matplotlib can write (``png``, ``pdf``, ``svg``, ...).
    dpi : float
        Resolution of raster formats.
    prefix : str
        Prepended to every file name.
    palette : int, optional
        Write PNGs as palette images of at most this many colours (2-256, via Pillow), about
        a third of the size: for figures committed to a repository or sent by mail.
    """
    from .cli import reject_url

    reject_url(directory, "directory")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    formats = list(formats)
    if palette is not None and not 2 <= palette <= 256:
        raise ValueError(f"palette must be between 2 and 256 colours, got {palette}")
    paths = []
    for name, fig in figures.items():
        for fmt in formats:
            path = directory / f"{prefix}{name}.{fmt}"
            if fmt == "png" and palette is not None:
                _save_palette_png(fig, path, dpi, palette)
            else:
                fig.savefig(path, dpi=dpi, format=fmt)
            paths.append(path)
    return paths


def _save_palette_png(fig: Figure, path: Path, dpi: float, colours: int) -> None:
    import io

    from PIL import Image  # a dependency of matplotlib

    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format="png")
    image = Image.open(buffer).convert("RGB")
    image.quantize(colors=colours, method=Image.Quantize.FASTOCTREE).save(path, optimize=True)


def plot_run(
    res: Result,
    directory: str | Path,
    formats: Iterable[str] = ("png",),
    prefix: str = "",
    title: str | None = None,
    dpi: float = 110,
    palette: int | None = None,
) -> dict[str, Path]:
    """Write the figure set of one run (and the one-page ``overview``) into ``directory``.

    Returns ``{figure name: path of the first format}``; every format is written. ``dpi`` and
    ``palette`` as in :func:`save_figures`.
    """
    figs = figure_set(res, title)
    figs["overview"] = overview(res, title)
    formats = list(formats)
    paths = save_figures(figs, directory, formats, dpi=dpi, prefix=prefix, palette=palette)
    return dict(zip(figs, paths[:: len(formats)], strict=True))
