"""Evidence for the Fig. 6 reading: the open-loop wall impacts against the friction arm of Eq. 11.

Eq. 11 prints no length on the friction term mu f(dphi) of the TOB. The default arm is the bit
radius r_h; the flat-bit arm 2 r_h/3 with the drag of (A.6) taken with the collar radius
(preset ``paper_fig6``) makes the open loop of Table 1 hit the borehole wall, as in the paper's
Fig. 6. This script regenerates what docs/model.md ("The open-loop wall impacts of Fig. 6")
quotes:

(a) a sweep of the open-loop peak radial displacement over 30 s against the friction arm, for
    both drag readings, with the bit speed at the first lift-off (figure ``fig6_sweep.png``);
(b) the sensitivity of the impacts to the start: initial offset r0, its direction theta0 and the
    bit angle phi0;
(c) the paper's figure set (one page each) for the Fig. 6 reading, open and closed loop
    (``fig6_open_loop.png``, ``fig6_closed_loop.png``), and the default and Fig. 6 readings side
    by side (``fig6_side_by_side.png``).

    python scripts/fig6_reading.py [--out docs/figures] [--points 41] [--no-figures]

It is a qualitative reproduction of Fig. 6 (wall impacts in the open loop), not agreement with
the paper's numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import drillstring as ds
import numpy as np
from drillstring import plot
from drillstring.config import Config, ModelConfig, preset

TABLE1 = preset("paper_open_loop")
R_H = TABLE1.params.d_h / 2  # bit radius, m
R_COLLAR = TABLE1.params.d_o / 2  # collar radius, m
CLEARANCE = (TABLE1.params.d_h - TABLE1.params.d_o) / 2  # m
AXIAL_IN_CONTACT = ds.derived(TABLE1)["omega_axial_contact"]  # rad/s
DRAGS = {"diameter": "c_h with d_o (default)", "radius": "c_h with d_o/2 (Fig. 6 reading)"}


@dataclasses.dataclass
class Run:
    """What the evidence needs from one open-loop run."""

    peak_r: float  # m
    impacts: int
    first_impact: float  # s, NaN without impact
    first_lift_off: float  # s, NaN without lift-off
    speed_at_lift_off: float  # rad/s: largest bit speed up to the first lift-off


def run(cfg: Config) -> Run:
    res = ds.simulate(cfg)
    res.raise_for_failure()
    ev = res.events
    impacts = ev.t[ev.kind == "impact"].to_numpy()
    lift_offs = ev.t[ev.kind == "lift_off"].to_numpy()
    first = lift_offs[0] if len(lift_offs) else math.nan
    speed = res.signals["bit_speed"]
    return Run(
        peak_r=res.summary["peak_lateral"],
        impacts=len(impacts),
        first_impact=impacts[0] if len(impacts) else math.nan,
        first_lift_off=first,
        speed_at_lift_off=float(speed[res.t <= first].max()) if len(lift_offs) else math.nan,
    )


def with_arm(arm: float, drag: str) -> Config:
    return dataclasses.replace(
        TABLE1, model=ModelConfig(tob_model="arm", friction_arm=arm, drag_length=drag)
    )


def with_start(cfg: Config, **start: float) -> Config:
    return dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, **start))


def _t(v: float) -> str:
    return "-" if math.isnan(v) else f"{v:.2f}"


# --- (a) the sweep ------------------------------------------------------------------------------


def sweep(points: int) -> tuple[np.ndarray, dict[str, list[Run]]]:
    marked = (R_COLLAR, 2 * R_H / 3, R_H)
    arms = np.unique(np.concatenate([np.linspace(0.10, 0.30, points), marked]))
    runs = {drag: [run(with_arm(a, drag)) for a in arms] for drag in DRAGS}
    print("(a) open loop, Table 1, 30 s: peak radial displacement r against the friction arm a")
    print(f"    (clearance {CLEARANCE * 1e3:.0f} mm; r_h = {R_H * 1e3:.1f} mm,"
          f" 2 r_h/3 = {2 * R_H / 3 * 1e3:.1f} mm, d_o/2 = {R_COLLAR * 1e3:.1f} mm)")
    print("      a mm   a/r_h | drag d_o: peak r mm  impacts  first s | drag d_o/2: peak r mm"
          "  impacts  first s | first lift-off s  bit speed up to it rad/s")
    for i, a in enumerate(arms):
        d, h = runs["diameter"][i], runs["radius"][i]
        note = {R_COLLAR: "  d_o/2", 2 * R_H / 3: "  flat bit", R_H: "  r_h (default)"}.get(a, "")
        print(f"    {a * 1e3:6.1f}  {a / R_H:6.3f} | {d.peak_r * 1e3:18.1f}  {d.impacts:7d}"
              f"  {_t(d.first_impact):>7} | {h.peak_r * 1e3:20.1f}  {h.impacts:7d}"
              f"  {_t(h.first_impact):>7} | {_t(h.first_lift_off):>16}"
              f"  {h.speed_at_lift_off:24.2f}{note}")
    for drag, label in DRAGS.items():
        hit = [a for a, r in zip(arms, runs[drag], strict=True) if r.impacts]
        print(f"    {label}: impacts at {len(hit)} of {len(arms)} arms"
              + (f", a in {', '.join(f'{a * 1e3:.1f}' for a in hit)} mm" if hit else ""))
    below = [a for a, r in zip(arms, runs["radius"], strict=True)
             if r.speed_at_lift_off < AXIAL_IN_CONTACT]
    print(f"    first lift-off before the bit reaches {AXIAL_IN_CONTACT:.2f} rad/s (drag d_o/2):"
          f" {len(below)} of {len(arms)} arms")
    return arms, runs


def sweep_figure(arms: np.ndarray, runs: dict[str, list[Run]]):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 7.6), layout="constrained")
    top, middle, bottom = fig.subplots(3, 1, sharex=True, height_ratios=(1.7, 0.8, 1))
    styles = {"diameter": ("tab:blue", "o", -1), "radius": ("tab:orange", "s", 1)}
    for drag, label in DRAGS.items():
        colour, marker, side = styles[drag]
        peak = np.array([r.peak_r for r in runs[drag]]) * 1e3
        hit = np.array([r.impacts > 0 for r in runs[drag]])
        top.plot(arms * 1e3, peak, "-", color=colour, marker=marker, ms=3, label=label)
        top.plot(arms[hit] * 1e3, peak[hit], linestyle="none", marker=marker, ms=9,
                 mfc="none", mec="tab:red", mew=1.5)
        middle.bar(arms * 1e3 + side * 0.9, [r.impacts for r in runs[drag]], width=1.8,
                   color=colour, label=label)
        speed = [r.speed_at_lift_off for r in runs[drag]]
        bottom.plot(arms * 1e3, speed, "-", color=colour, marker=marker, ms=3, label=label)
    top.plot([], [], linestyle="none", marker="o", ms=9, mfc="none", mec="tab:red", mew=1.5,
             label="wall impacts in 30 s")
    top.axhline(CLEARANCE * 1e3, color="k", lw=0.8, ls="--")
    top.text(222, CLEARANCE * 1e3 + 2, "wall (clearance 100 mm)", fontsize="small")
    bottom.axhline(AXIAL_IN_CONTACT, color="k", lw=0.8, ls="--")
    bottom.text(arms[-1] * 1e3, AXIAL_IN_CONTACT - 0.55, "in-contact axial frequency 26.3",
                fontsize="small", ha="right")
    for ax in (top, middle, bottom):
        for a, name in ((R_COLLAR, "d_o/2"), (2 * R_H / 3, "flat bit 2r_h/3"),
                        (R_H, "r_h (default)")):
            ax.axvline(a * 1e3, color="0.5", lw=0.8, ls=":")
            if ax is top:
                ax.text(a * 1e3, 5, " " + name, rotation=90, fontsize="small", color="0.3",
                        va="bottom")
        ax.grid(alpha=0.3)
    top.set_ylim(0, CLEARANCE * 1e3 * 1.1)
    top.set_ylabel("peak r over 30 s, mm")
    top.legend(loc="lower right", fontsize="small")
    middle.set_ylabel("wall impacts\nin 30 s")
    bottom.set_ylabel("bit speed up to the\nfirst lift-off, rad/s")
    bottom.set_xlabel("friction arm a of Eq. 11, mm  (T = F [μ f(φ̇) a + ζ √(r_h δ_c)])")
    fig.suptitle("Open loop, Table 1: peak whirl against the friction arm of the TOB",
                 fontsize="medium")
    return fig


# --- (b) the start ------------------------------------------------------------------------------


def sensitivity() -> None:
    readings = {
        "default (r_h, c_h with d_o)": TABLE1,
        "flat bit, c_h with d_o": dataclasses.replace(TABLE1, model=ModelConfig("flat_bit")),
        "Fig. 6 reading (flat bit, c_h with d_o/2)": preset("paper_fig6"),
    }
    starts = (
        [{"r0": r0} for r0 in (0.5e-3, 1e-3, 2e-3, 5e-3, 10e-3, 30e-3)]
        + [{"theta0": k * math.pi / 2} for k in (1, 2, 3)]
        + [{"phi0": k * math.pi / 6} for k in range(1, 12)]
    )
    print("\n(b) sensitivity to the start (default start r0 = 1 mm, theta0 = phi0 = 0; one value"
          " changed at a time)")
    for label, cfg in readings.items():
        rows = [(s, run(with_start(cfg, **s))) for s in [{}, *starts]]
        hits = sum(r.impacts > 0 for _, r in rows)
        firsts = [r.first_impact for _, r in rows if r.impacts]
        print(f"  {label}: impacts in {hits} of {len(rows)} starts"
              + (f", first impact {min(firsts):.2f}-{max(firsts):.2f} s" if firsts else "")
              + f", peak r {min(r.peak_r for _, r in rows) * 1e3:.1f}"
              f"-{max(r.peak_r for _, r in rows) * 1e3:.1f} mm")
        cells = []
        for s, r in rows:
            (name, value), = s.items() if s else (("start", 0.0),)
            what = ("default start" if not s else f"r0 {value * 1e3:g} mm" if name == "r0"
                    else f"{name} {value / math.pi:.3g}π")
            cells.append(f"{what}: {r.impacts} ({_t(r.first_impact)} s, {r.peak_r * 1e3:.1f} mm)")
        for i in range(0, len(cells), 3):
            print("      " + ";  ".join(cells[i:i + 3]))


# --- (c) the figure set -------------------------------------------------------------------------


def side_by_side(default, fig6):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 10), layout="constrained")
    cols = fig.subfigures(1, 2)
    for col, res, heading in ((cols[0], default, "default reading (arm r_h, c_h with d_o)"),
                              (cols[1], fig6, "Fig. 6 reading (arm 2r_h/3, c_h with d_o/2)")):
        speeds, lateral, orbit = col.subplots(3, 1, height_ratios=(1, 1, 1.7))
        plot.plot_speeds(res, speeds)
        plot.plot_lateral(res, lateral)
        plot.plot_orbit(res, orbit)
        col.suptitle(heading, fontsize="medium")
    fig.suptitle("Open loop, Table 1, 30 s (cf. Figs. 2 and 6): a qualitative reproduction of"
                 " the wall impacts, not agreement", fontsize="large")
    return fig


def figure_set(out: Path) -> None:
    results = {name: ds.simulate(preset(name)) for name in
               ("paper_open_loop", "paper_fig6", "paper_closed_loop", "paper_fig6_closed_loop")}
    print("\n(c) the presets, 30 s, outputs every 1 ms")
    for name, res in results.items():
        s = res.summary
        impacts = res.events.t[res.events.kind == "impact"]
        when = f" ({impacts.min():.2f}-{impacts.max():.2f} s)" if len(impacts) else ""
        late = res.signals["bit_speed"][res.t >= 25.0].mean()
        print(f"  {name}: {s['n_impacts']} wall impacts{when}, peak r"
              f" {s['peak_lateral'] * 1e3:.1f} mm, {s['n_lift_offs']} lift-offs, bit speed"
              f" {s['min_bit_speed']:.2f} to {s['peak_bit_speed']:.1f} rad/s, mean over 25-30 s"
              f" {late:.3f} rad/s ({100 * (late / res.config.params.omega_d - 1):+.2f} %)")
    if out is None:
        return
    figs = {
        "fig6_open_loop": plot.overview(results["paper_fig6"]),
        "fig6_closed_loop": plot.overview(results["paper_fig6_closed_loop"]),
        "fig6_side_by_side": side_by_side(results["paper_open_loop"], results["paper_fig6"]),
    }
    for path in plot.save_figures(figs, out, dpi=80, palette=64):
        print(f"  wrote {path}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures"), help="figure directory")
    ap.add_argument("--points", type=int, default=41, help="arms in the sweep (default 41)")
    ap.add_argument("--no-figures", action="store_true", help="print the numbers only")
    args = ap.parse_args(argv)
    out = None if args.no_figures else args.out
    arms, runs = sweep(args.points)
    if out is not None:
        for path in plot.save_figures({"fig6_sweep": sweep_figure(arms, runs)}, out, dpi=90,
                                      palette=64):
            print(f"    wrote {path}")
    sensitivity()
    figure_set(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
