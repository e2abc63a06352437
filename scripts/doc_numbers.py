#!/usr/bin/env python3
"""The numbers the README and the docs quote, computed from real runs of the Table 1 cases.

Quoted text lives between markers in the Markdown files::

    <!-- numbers:begin paper-table -->
    ...generated...
    <!-- numbers:end -->

``python scripts/doc_numbers.py`` re-renders every block from fresh runs and rewrites the
files; ``--check`` only compares and exits 1 naming the blocks that differ (what
``tests/test_doc_numbers.py`` does). Timings such as ``(0.03 s)`` are not compared.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import io
import re
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import drillstring as ds
import numpy as np
from drillstring.cli import main as cli_main
from drillstring.result import STICK_SPEED, Result

ROOT = Path(__file__).resolve().parent.parent
#: The files that quote generated numbers.
FILES = ("README.md", "docs/usage.md")

_BLOCK = re.compile(
    r"(<!-- numbers:begin (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- numbers:end -->)", re.S
)
_TIMING = re.compile(r"\(\d+(?:\.\d+)? s\)")


@dataclass
class Runs:
    """The paper's two cases, 30 s each, and what ``drillstring paper`` prints for them."""

    open_loop: Result
    lqr: Result
    console: str

    @classmethod
    def compute(cls) -> Runs:
        return cls(
            open_loop=ds.simulate(ds.Config.paper("open_loop")),
            lqr=ds.simulate(ds.Config.paper("lqr")),
            console=_paper_console(),
        )


def _paper_console() -> str:
    """``drillstring paper --out out/paper`` as a terminal shows it: the progress lines on
    stderr, the tables on stdout, then the lines about the figures written."""
    out, err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / "out" / "paper"
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli_main(["paper", "--out", str(target)])
        if code != 0:
            raise RuntimeError(f"drillstring paper failed ({code}): {err.getvalue()}")
        errs = err.getvalue().replace(str(target), "out/paper").splitlines()
    before = [line for line in errs if line.startswith("[")]
    after = [line for line in errs if not line.startswith("[")]
    lines = ["$ drillstring paper --out out/paper", *before, *out.getvalue().splitlines(), *after]
    return "```console\n" + "\n".join(lines) + "\n```\n"


def _minus(text: str) -> str:
    return text.replace("-", "−")


def _grouped(value: float) -> str:
    return f"{value:,.0f}".replace(",", " ")


def _impacts(n: int) -> str:
    return f"{n} wall impact{'s' * (n != 1)}"


def paper_table(r: Runs) -> str:
    """README: the two cases side by side."""
    o, c = r.open_loop.summary, r.lqr.summary
    axial = ds.derived(r.open_loop.config)["omega_axial_contact"]
    bounce = (
        f"{o['n_lift_offs']} lift-offs, {100 * o['off_bottom_fraction']:.1f} % of the time off"
        f" bottom, the first after the bit speed passes the in-contact axial frequency"
        f" {axial:.1f} rad/s"
        if o["n_lift_offs"]
        else "none"
    )
    closed_bounce = "none" if not c["n_lift_offs"] else f"{c['n_lift_offs']} lift-offs"
    lateral = (
        f"whirl up to {100 * o['peak_lateral']:.1f} cm"
        + (" (no wall impact — see docs/model.md)" if not o["n_impacts"] else "")
        + ("" if not o["n_impacts"] else f", {_impacts(o['n_impacts'])}")
    )
    o_min = _minus(f"{o['min_bit_speed']:.2f}")
    rows = [
        "| | open loop (Figs. 2–6) | LQR, Table 1 gains (Figs. 7–11) |",
        "| --- | --- | --- |",
        f"| bit speed range | {o_min} … {o['peak_bit_speed']:.1f}"
        f" rad/s (stick–slip) | {c['min_bit_speed']:.2f} … {c['peak_bit_speed']:.1f} rad/s,"
        " settling to ω_d |",
        f"| table speed deviation | ≤ {o['max_table_speed_deviation']:.2f} rad/s | transient,"
        " then → ω_d |",
        f"| bit bounce | {bounce} | {closed_bounce}; mean WOB over the second half"
        f" {_grouped(c['mean_wob_last_half'])} N |",
        f"| lateral | {lateral} | {c['n_impacts']} light wall impacts in the transient |",
    ]
    return "\n".join(rows) + "\n"


def paper_console(r: Runs) -> str:
    """docs/usage.md: the output of ``drillstring paper``."""
    return r.console


def _stick_starts(res: Result) -> np.ndarray:
    """Times at which the bit enters a stick phase (|φ̇| < STICK_SPEED) after at least 1 s of
    slipping: one per stick-slip cycle (short re-sticks during the bounce belong to it)."""
    stuck = np.abs(res["bit_speed"]) < STICK_SPEED
    starts = res.t[1:][stuck[1:] & ~stuck[:-1]]
    keep = np.concatenate(([True], np.diff(starts) > 1.0)) if starts.size else starts
    return starts[keep.astype(bool)] if starts.size else starts


def open_loop_prose(r: Runs) -> str:
    """docs/usage.md: what the open-loop figures show."""
    res = r.open_loop
    s, p = res.summary, res.config.params
    period = float(np.mean(np.diff(_stick_starts(res))))
    torque = res["top_torque"] / 1e3
    axial = ds.derived(res.config)["omega_axial_contact"]
    t_min = _minus(f"{torque.min():.1f}")
    events = res.events
    lift = events[events["kind"] == "lift_off"]["t"].to_numpy()
    first = f"first at t ≈ {lift[0]:.1f} s, " if lift.size else ""
    walls = (
        "in this model the open-loop case has no wall impact (unlike the paper's Fig. 6, see\n"
        "`docs/model.md`)."
        if not s["n_impacts"]
        else f"the collars hit the wall {s['n_impacts']} times."
    )
    return (
        "*Open loop (cf. Figs. 2–6).* The table speed stays within"
        f" {s['max_table_speed_deviation']:.1f} rad/s of ω_d while the bit\n"
        f"sticks and slips with a period of about {period:.1f} s (from one stick phase to the"
        f" next),\nup to {s['peak_bit_speed']:.0f} rad/s"
        f" ({s['peak_bit_speed'] / p.omega_d:.1f} ω_d); the top torque\n"
        f"swings between {t_min} and {torque.max():.1f} kN m. Once the"
        " bit speed passes the in-contact axial frequency\n"
        f"({axial:.1f} rad/s) the bit bounces (WOB drops to 0, up to"
        f" {res['wob'].max() / 1e3:.0f} kN on touch-down; x below the formation\n"
        f"surface), {first}{s['n_lift_offs']} lift-offs in {res.config.run.t_end:g} s. The"
        f" collars whirl up to {100 * s['peak_lateral']:.1f} cm from the axis;\n"
        f"{walls}\n"
    )


def lqr_prose(r: Runs) -> str:
    """docs/usage.md: what the closed-loop figures show."""
    res = r.lqr
    s = res.summary
    t_end = res.config.run.t_end
    last = res.t >= t_end - 5.0
    wob = res["wob"] / 1e3
    torque = 0.5 * (res["tob"][last].mean() + res["top_torque"][last].mean()) / 1e3
    events = res.events
    impacts = events[events["kind"] == "impact"]
    times = " and ".join(f"{t:.1f}" for t in impacts["t"])
    v = impacts["approach_velocity"].to_numpy()
    kind = "rolling" if impacts["rolling"].all() else "sliding"
    wall = (
        f"During the transient\nthe whirl grows and the collars touch the wall"
        f" {len(impacts)} times (t ≈ {times} s, light {kind} impacts at\n"
        f"{v.min():.2f}–{v.max():.2f} m/s), then the lateral motion decays slowly"
        if len(impacts)
        else "The lateral motion decays slowly"
    )
    return (
        "*LQR with the Table 1 gains (cf. Figs. 7–11).* After the bit nearly stops once in the"
        " first\n"
        f"second ({s['min_bit_speed']:.2f} rad/s), the controller slows the table (down to about"
        f" {res['table_speed'].min():.1f} rad/s) to unwind the\n"
        "pipe, and bit and table speed converge to ω_d; "
        + (
            "no bit bounce (WOB stays between about"
            if not s["n_lift_offs"]
            else f"{s['n_lift_offs']} lift-offs (WOB between"
        )
        + f" {wob.min():.0f} and\n{wob.max():.0f} kN and settles about F_0), the TOB and top"
        f" torque settle near {torque:.1f} kN m. {wall}"
        f" (r below {100 * res['lateral_r'][last].max():.1f} cm over the last 5 s).\n"
    )


#: Block name -> renderer.
BLOCKS: dict[str, Callable[[Runs], str]] = {
    "paper-table": paper_table,
    "paper-console": paper_console,
    "paper-open-loop": open_loop_prose,
    "paper-lqr": lqr_prose,
}


def render(text: str, runs: Runs) -> str:
    """``text`` with every marker block re-rendered."""

    def one(m: re.Match[str]) -> str:
        name = m["name"]
        if name not in BLOCKS:
            raise KeyError(f"unknown numbers block {name!r}; known: {', '.join(BLOCKS)}")
        return m.group(1) + BLOCKS[name](runs) + m.group(4)

    return _BLOCK.sub(one, text)


def block_names(text: str) -> list[str]:
    """Names of the marker blocks in ``text``, in order."""
    return [m["name"] for m in _BLOCK.finditer(text)]


def stale(root: Path, runs: Runs) -> dict[str, str]:
    """File -> unified diff (timings masked) for every file whose blocks differ from fresh
    renders."""
    out = {}
    for name in FILES:
        text = (root / name).read_text()
        old, new = _TIMING.sub("(… s)", text), _TIMING.sub("(… s)", render(text, runs))
        if old != new:
            out[name] = "".join(
                difflib.unified_diff(
                    old.splitlines(True), new.splitlines(True), name, f"{name} (computed)"
                )
            )
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 if stale")
    args = parser.parse_args(argv)
    runs = Runs.compute()
    if args.check:
        diffs = stale(ROOT, runs)
        for diff in diffs.values():
            sys.stdout.write(diff)
        return 1 if diffs else 0
    for name in FILES:
        path = ROOT / name
        text = path.read_text()
        new = render(text, runs)
        if new != text:
            path.write_text(new)
            print(f"updated {name}: {', '.join(block_names(text))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
