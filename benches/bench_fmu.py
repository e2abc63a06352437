"""Cost of the FMU (issue 27, Must show 5): FMPy driving the FMU at 1 kHz against
``drillstring.Simulator`` at 1 kHz, in one process.

The Table 1 case, closed by Eq. 21 with the Table 1 gains written in Python on the
measurements, sampled every 1 ms for ``--t-end`` s:

* ``Simulator.run``: ``ds.Simulator(cfg).run(law, period=1e-3)`` (the core calls the law);
* FMPy: a Python loop over ``FMU2Slave`` (``getReal`` of the measurements, ``setReal`` of
  ``v_c``, ``doStep``) at the same instants, the loop of docs/fmu.md;

and, for scale, the open loop both ways (``ds.simulate`` with the continuous law, and FMPy's
``simulate_fmu`` with 1 ms communication steps). Rounds are interleaved; the table gives the
medians and the ratios FMU / Simulator.

Writes ``<out>/fmu.json`` and, with ``--write-docs``, the table between the
``<!-- bench:begin fmu -->`` markers of ``docs/fmu.md``.

    scripts/build-fmu && python benches/bench_fmu.py --write-docs
    python benches/bench_fmu.py --from-json docs/figures/fmu.json --write-docs
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import drillstring as ds
from drillstring.fmu import build_fmu, default_library
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parent.parent
_BLOCK = re.compile(r"(<!-- bench:begin fmu -->\n)(.*?)(<!-- bench:end -->)", re.S)
OUTPUTS = ("table_angle", "table_speed", "current", "top_torque", "bit_speed")
PERIOD = 1e-3


def eq21(cfg: ds.Config):
    """Eq. 21 with the Table 1 gains on the measurements (the twist from the top torque)."""
    k1, k2, k3, k4, k5 = ds.Config.paper("lqr").controller.gains
    p = cfg.params
    k_t, w, open_loop = p.derived().k_t, p.omega_d, p.k_m * p.n * p.omega_d

    def law(m) -> float:
        return (
            open_loop
            + k1 * m.top_torque / k_t
            - k2 * (m.table_angle - w * m.t)
            - k3 * (m.table_speed - w)
            - k4 * (m.bit_speed - w)
            - k5 * m.current
        )

    return law


def simulator_loop(cfg: ds.Config) -> float:
    sim = ds.Simulator(cfg, recording="summary")
    start = time.perf_counter()
    sim.run(eq21(cfg), period=PERIOD)
    return time.perf_counter() - start


def fmu_loop(path: Path, cfg: ds.Config, unzipped: str) -> float:
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs, v_c = [vr[o] for o in OUTPUTS], [vr["v_c"]]
    law = eq21(cfg)
    t_end = cfg.run.t_end
    n = round(t_end / PERIOD)
    start = time.perf_counter()
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="plant",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=t_end)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    for k in range(n + 1):
        t = k * PERIOD
        m = SimpleNamespace(t=t, **dict(zip(OUTPUTS, fmu.getReal(outs), strict=True)))
        fmu.setReal(v_c, [law(m)])
        if k < n:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * PERIOD - t)
    fmu.terminate()
    fmu.freeInstance()
    return time.perf_counter() - start


def open_loop_simulate(cfg: ds.Config) -> float:
    start = time.perf_counter()
    ds.simulate(cfg)
    return time.perf_counter() - start


def open_loop_fmu(path: Path, cfg: ds.Config) -> float:
    start = time.perf_counter()
    simulate_fmu(
        str(path),
        stop_time=cfg.run.t_end,
        step_size=PERIOD,
        output_interval=PERIOD,
        output=["bit_speed", "wob", "r"],
    )
    return time.perf_counter() - start


def measure(t_end: float, rounds: int, library: Path) -> dict:
    cfg = ds.Config.paper("open_loop").replace({"run.t_end": t_end})
    times: dict[str, list[float]] = {k: [] for k in ("simulator", "fmu", "simulate", "fmpy")}
    with tempfile.TemporaryDirectory() as tmp:
        path = build_fmu(cfg, Path(tmp) / "plant.fmu", library)
        unzipped = extract(str(path), str(Path(tmp) / "unzipped"))
        for _ in range(rounds):
            times["simulator"].append(simulator_loop(cfg))
            times["fmu"].append(fmu_loop(path, cfg, unzipped))
            times["simulate"].append(open_loop_simulate(cfg))
            times["fmpy"].append(open_loop_fmu(path, cfg))
    median = {k: statistics.median(v) for k, v in times.items()}
    return {
        "t_end": t_end,
        "period": PERIOD,
        "rounds": rounds,
        "median_s": median,
        "machine": f"{platform.machine()}, {os.cpu_count()} cores,"
        f" Python {platform.python_version()}",
        "date": datetime.date.today().isoformat(),
    }


def render(data: dict) -> str:
    m = data["median_s"]
    n = round(data["t_end"] / data["period"])
    rows = [
        ("Eq. 21 in Python at 1 kHz", "`Simulator.run`", m["simulator"], "FMPy loop", m["fmu"]),
        ("open loop, 1 ms outputs", "`ds.simulate`", m["simulate"], "`simulate_fmu`", m["fmpy"]),
    ]
    lines = [
        f"{data['t_end']:g} s of the Table 1 case ({n} communication steps), median of"
        f" {data['rounds']} interleaved rounds ({data['machine']}, {data['date']}):",
        "",
        "| case | drillstring | s | FMU | s | FMU / drillstring |",
        "|---|---|---:|---|---:|---:|",
    ]
    for case, a, ta, b, tb in rows:
        lines.append(f"| {case} | {a} | {ta:.3f} | {b} | {tb:.3f} | {tb / ta:.1f} |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=30.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--library", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--from-json", type=Path, help="render a saved measurement")
    parser.add_argument("--write-docs", action="store_true")
    args = parser.parse_args(argv)
    if args.from_json:
        data = json.loads(args.from_json.read_text())
    else:
        data = measure(args.t_end, args.rounds, args.library or default_library())
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "fmu.json").write_text(json.dumps(data, indent=2) + "\n")
    text = render(data)
    print(text)
    if args.write_docs:
        path = ROOT / "docs" / "fmu.md"
        doc = path.read_text()
        if not _BLOCK.search(doc):
            print(f"{path} has no bench:begin fmu block", file=sys.stderr)
            return 1
        path.write_text(_BLOCK.sub(lambda m: m.group(1) + text + m.group(3), doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
