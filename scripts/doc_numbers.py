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
from drillstring import _drillcore
from drillstring.cli import main as cli_main
from drillstring.observer import design_observer
from drillstring.result import STICK_SPEED, Result

ROOT = Path(__file__).resolve().parent.parent
#: The files that quote generated numbers.
FILES = ("README.md", "docs/usage.md", "docs/manoeuvres.md", "docs/controllers.md")
EXAMPLES = ROOT / "examples"
#: Scales of the noise of examples/observer_sensors.toml in the sensor table.
NOISE_SCALES = (0.0, 1.0, 5.0)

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
    #: The start-up ramp (examples/startup_ramp_*.toml), open loop and LQR.
    ramp: dict[str, Result]
    #: examples/startup_ramp_observer.toml, the observer continuous and sampled at 100 Hz.
    observer_ramp: dict[str, Result]
    #: examples/observer_sensors.toml: (period, delay, noise scale, gain) -> run.
    sensors: dict[tuple[float, float, float, str], Result]
    #: What the Python block of docs/controllers.md before its output block prints.
    controllers_output: str

    @classmethod
    def compute(cls) -> Runs:
        noisy = ds.load(EXAMPLES / "observer_sensors.toml")
        sensors = {}
        for period, delay, scale in (
            *((0.002, 0.002, scale) for scale in NOISE_SCALES),
            (0.002, 0.01, 1.0),
            (0.01, 0.0, 1.0),
            (0.01, 0.02, 1.0),
        ):
            cfg = noisy.replace(
                _noise(noisy, scale)
                | {f"sensors.{s}_delay": delay for s in _NOISY}
                | {"controller.period": period}
            )
            sensors[(period, delay, scale, "discrete")] = ds.simulate(cfg)
        # The same loop at 100 Hz with the gain of the continuous observer, discretized.
        cfg = noisy.replace(
            {f"sensors.{s}_delay": 0.0 for s in _NOISY} | {"controller.period": 0.01}
        )
        arrays = dict(cfg.observer_arrays())
        del arrays["period"]
        arrays["L"] = design_observer(cfg.params)[3]
        raw = _drillcore.simulate(cfg.to_core_dict(), arrays)
        sensors[(0.01, 0.0, 1.0, "continuous")] = Result.from_core(cfg, raw)
        return cls(
            open_loop=ds.simulate(ds.Config.paper("open_loop")),
            lqr=ds.simulate(ds.Config.paper("lqr")),
            console=_paper_console(),
            ramp={
                kind: ds.simulate(ds.load(EXAMPLES / f"startup_ramp_{kind}.toml"))
                for kind in ("open_loop", "lqr")
            },
            observer_ramp=observer_ramp_runs(),
            sensors=sensors,
            controllers_output=_doc_code_output(
                ROOT / "docs/controllers.md", "controllers-lqr-output"
            ),
        )


_NOISY = ("table_angle", "table_speed", "current", "top_torque")


def observer_ramp_runs() -> dict[str, Result]:
    """examples/startup_ramp_observer.toml sampled as given (100 Hz) and continuous."""
    sampled = ds.load(EXAMPLES / "startup_ramp_observer.toml")
    return {
        "continuous": ds.simulate(sampled.replace({"controller.period": 0.0})),
        "sampled": ds.simulate(sampled),
    }


def _doc_code_output(path: Path, block: str) -> str:
    """What the last ```python block of ``path`` before the marker of ``block`` prints, run as
    it stands: the code a reader copies is the code that made the output."""
    text = path.read_text()
    head = text[: text.index(f"<!-- numbers:begin {block} -->")]
    start = head.rindex("```python\n") + len("```python\n")
    code = head[start : head.index("```", start)]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, f"{path.name}: the block before {block}", "exec"), {})
    return "```text\n" + out.getvalue() + "```\n"


def _noise(cfg: ds.Config, scale: float) -> dict[str, float]:
    return {f"sensors.{s}_noise": scale * getattr(cfg.sensors, f"{s}_noise") for s in _NOISY}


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


def _last_stick(res: Result) -> float:
    """The last time the bit was stuck (|φ̇| < STICK_SPEED), s; nan if never."""
    stuck = np.abs(res["bit_speed"]) < STICK_SPEED
    return float(res.t[stuck][-1]) if stuck.any() else float("nan")


def _mean_between(res: Result, name: str, t0: float, t1: float) -> float:
    keep = (res.t >= t0) & (res.t <= t1)
    return float(res[name][keep].mean())


def ramp_table(r: Runs) -> str:
    """docs/manoeuvres.md: the start-up ramp, open loop against LQR."""
    rows = [
        "| examples/startup_ramp_*.toml | open loop | LQR (Eq. 21, Table 1 gains) |",
        "| --- | --- | --- |",
    ]
    o, c = r.ramp["open_loop"], r.ramp["lqr"]

    def both(f: Callable[[Result], str]) -> str:
        return f"{f(o)} | {f(c)} |"

    kinks = [
        " and ".join(f"{t:g}" for t in res.events[res.events["kind"] == "setpoint"]["t"])
        for res in (o, c)
    ]
    rows += [
        "| schedule kinks located (event `setpoint`), t in s | " + " | ".join(kinks) + " |",
        "| bit stuck (speed below 0.1 rad/s), share of the 30 s | "
        + both(lambda x: f"{100 * x.summary['stick_fraction']:.1f} %"),
        "| last stick phase ends at | " + both(lambda x: f"t = {_last_stick(x):.1f} s"),
        "| bit bounce | " + both(lambda x: f"{x.summary['n_lift_offs']} lift-offs"),
        "| peak bit speed | " + both(lambda x: f"{x.summary['peak_bit_speed']:.1f} rad/s"),
        "| table speed at t = 5 s (ω_d(5) = 6.8 rad/s) | "
        + both(lambda x: f"{np.interp(5.0, x.t, x['table_speed']):.2f} rad/s"),
        "| mean bit speed over 25–30 s (ω_d = 11.6 rad/s) | "
        + both(lambda x: f"{_mean_between(x, 'bit_speed', 25.0, 30.0):.2f} rad/s"),
        "| peak top torque | " + both(lambda x: f"{x.summary['peak_top_torque'] / 1e3:.1f} kN m"),
    ]
    return "\n".join(rows) + "\n"


def observer_ramp_table(r: Runs) -> str:
    """docs/manoeuvres.md: the observer-based LQR on the start-up ramp."""
    c, s = r.observer_ramp["continuous"], r.observer_ramp["sampled"]
    rows = [
        "| examples/startup_ramp_observer.toml | continuous observer | sampled at 100 Hz |",
        "| --- | --- | --- |",
    ]

    def both(f: Callable[[Result], str]) -> str:
        return f"{f(c)} | {f(s)} |"

    def error(x: Result) -> np.ndarray:
        return np.abs(x["bit_speed_estimate"] - x["bit_speed"])

    def worst(x: Result) -> str:
        e = error(x)
        return f"{e.max():.2f} rad/s at t = {x.t[e.argmax()]:.2f} s"

    def span(name: str, scale: float, unit: str) -> Callable[[Result], str]:
        return lambda x: _minus(f"{x[name].min() / scale:.1f} … {x[name].max() / scale:.1f} {unit}")

    rows += [
        "| bit-speed estimate at t = 0 (true: ω_d(0) = 2 rad/s) | "
        + both(lambda x: f"{x['bit_speed_estimate'][0]:.3f} rad/s"),
        "| largest estimate error | " + both(worst),
        "| largest estimate error after t = 1 s | "
        + both(lambda x: f"{error(x)[x.t > 1.0].max():.2f} rad/s"),
        "| table speed | " + both(span("table_speed", 1.0, "rad/s")),
        "| motor current | " + both(span("current", 1.0, "A")),
        "| bit stuck, share of the 30 s | "
        + both(lambda x: f"{100 * x.summary['stick_fraction']:.1f} %"),
        "| bit bounce | " + both(lambda x: f"{x.summary['n_lift_offs']} lift-offs"),
    ]
    return "\n".join(rows) + "\n"


def sensor_table(r: Runs) -> str:
    """docs/manoeuvres.md: the observer-based LQR on noisy, delayed measurements."""
    rows = [
        "| sampled | delay | noise (× the example's σ) | observer gain | RMS error of the"
        " bit-speed estimate | stick–slip | lift-offs | mean bit speed 15–30 s |",
        "| ---: | ---: | ---: | --- | ---: | --- | ---: | ---: |",
    ]
    for (period, delay, scale, gain), res in r.sensors.items():
        v = res.verdicts
        if res.failure is None:
            err = res["bit_speed_estimate"] - res["bit_speed"]
            rms = f"{float(np.sqrt(np.mean(err**2))):.3g} rad/s"
            tail = (
                f"{'yes' if v['stick_slip'] else 'no'} | {v['n_lift_offs']} |"
                f" {res.summary['mean_bit_speed_last_half']:.3f} rad/s"
            )
        else:
            rms = "—"
            tail = f"the loop diverges: the run fails at t = {res.failure['t']:.2f} s | | "
        design = "designed for T" if gain == "discrete" else "continuous, discretized"
        rows.append(
            f"| {1 / period:g} Hz | {1e3 * delay:g} ms | {scale:g} | {design} | {rms} | {tail} |"
        )
    return "\n".join(rows) + "\n"


def controllers_lqr_output(r: Runs) -> str:
    """docs/controllers.md: the output of its Python LQR block."""
    return r.controllers_output


#: Block name -> renderer.
BLOCKS: dict[str, Callable[[Runs], str]] = {
    "paper-table": paper_table,
    "paper-console": paper_console,
    "paper-open-loop": open_loop_prose,
    "paper-lqr": lqr_prose,
    "ramp-table": ramp_table,
    "observer-ramp-table": observer_ramp_table,
    "sensor-table": sensor_table,
    "controllers-lqr-output": controllers_lqr_output,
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
