"""Cost of stepping (issue 12, Must show 2): a sampled-data controller against the continuous law.

The 30 s Table 1 closed loop (output grid 1 ms) is run with the LQR of Eq. 21

* continuous: the law inside every right-hand side (``ds.simulate(Config.paper("lqr"))``);
* sampled in Rust: the built-in law with ``controller.period`` = 10 ms and 1 ms (a zero-order
  hold on the ideal sensors, ``ds.simulate``);
* sampled in Python: the same law written by a user on the measurements, run by
  ``Simulator.run(controller, period)`` at 10 ms and 1 ms.

Counted: right-hand-side evaluations (``stats["n_rhs"]``, independent of the machine's load)
against the issue's bounds -- at 100 Hz at most 1.5 x the continuous run's, at 1 kHz at most
6.5 x the number of samples + the continuous run's (one DP5 step per sample, no restarts).
Timed (best of ``--rounds`` interleaved rounds): the overhead of a Python controller per sample,
from a trivial controller (a constant voltage) run by ``Simulator.run`` against the same hold
sampled in Rust (``controller.kind = "open_loop"`` with ``controller.period``, through the same
``Simulator`` and recording), which stops the integration at the same instants.

Writes ``<out>/stepping.json`` and, with ``--write-docs``, the table between the
``<!-- bench:begin stepping -->`` markers of ``docs/performance.md``.

    python benches/bench_stepping.py --write-docs          # 7 rounds
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import sys
import time
from pathlib import Path

import drillstring as ds

ROOT = Path(__file__).resolve().parent.parent
K1, K2, K3, K4, K5 = -20.0, 10.0, 1.6, 5.7, 0.013  # Table 1 gains of Eq. 21
PERIODS = (0.01, 0.001)
_BLOCK = re.compile(r"(<!-- bench:begin stepping -->\n)(.*?)(<!-- bench:end -->)", re.S)


def paper(kind: str, period: float = 0.0) -> ds.Config:
    return ds.Config.paper(kind).replace({"controller.period": period})


def eq21(cfg: ds.Config):
    """Eq. 21 on the measurements (the twist from the top torque), as tests/test_simulator.py."""
    k_t = ds.derived(cfg)["k_t"]
    n_k_m = cfg.params.n * cfg.params.k_m

    def lqr(m: ds.Measurement) -> float:
        return (
            n_k_m * m.omega_d
            + K1 * m.top_torque / k_t
            - K2 * (m.table_angle - m.angle)
            - K3 * (m.table_speed - m.omega_d)
            - K4 * (m.bit_speed - m.omega_d)
            - K5 * m.current
        )

    return lqr


def python_run(cfg: ds.Config, controller, period: float) -> tuple[float, ds.Result]:
    start = time.perf_counter()
    sim = ds.Simulator(cfg, recording="summary")
    sim.run(controller, period=period)
    res = sim.finish()
    return time.perf_counter() - start, res


def rust_run(cfg: ds.Config) -> tuple[float, ds.Result]:
    """The built-in law of ``cfg`` (sampled if ``controller.period > 0``) through the same
    ``Simulator`` and recording as :func:`python_run`."""
    start = time.perf_counter()
    sim = ds.Simulator(cfg, recording="summary")
    sim.advance_to(sim.t_end)
    res = sim.finish()
    return time.perf_counter() - start, res


def counts() -> dict:
    """RHS evaluations of every variant (deterministic) and the bounds of the issue."""
    continuous = ds.simulate(paper("lqr"))
    t_end = continuous.config.run.t_end
    rows = {"continuous": _row(continuous)}
    for period in PERIODS:
        hz = f"{1 / period:g} Hz"
        rows[f"rust {hz}"] = _row(ds.simulate(paper("lqr", period)))
        rows[f"python {hz}"] = _row(python_run(paper("lqr"), eq21(paper("lqr")), period)[1])
    n_c = rows["continuous"]["n_rhs"]
    samples = {p: round(t_end / p) + 1 for p in PERIODS}
    bounds = {"100 Hz": 1.5 * n_c, "1000 Hz": 6.5 * samples[0.001] + n_c}
    return {"rows": rows, "samples": {f"{1 / p:g} Hz": n for p, n in samples.items()},
            "bounds": bounds}  # fmt: skip


def _row(res: ds.Result) -> dict:
    v = res.verdicts
    return {
        "n_rhs": res.stats["n_rhs"],
        "n_accepted": res.stats["n_accepted"],
        "n_rejected": res.stats["n_rejected"],
        "stick_slip": v["stick_slip"],
        "n_lift_offs": v["n_lift_offs"],
        "mean_bit_speed_last_half": res.summary["mean_bit_speed_last_half"],
    }


def overhead(rounds: int) -> dict:
    """Python-callback overhead per sample, µs: a constant-voltage controller in Python against
    the same hold sampled in Rust (best of ``rounds``)."""
    out = {}
    for period in PERIODS:
        cfg = paper("open_loop")
        v = cfg.params.n * cfg.params.k_m * cfg.params.omega_d
        n = round(cfg.run.t_end / period) + 1
        py, rust = [], []
        for _ in range(rounds):
            py.append(python_run(cfg, lambda m, v=v: v, period)[0])
            rust.append(rust_run(paper("open_loop", period))[0])
        out[f"{1 / period:g} Hz"] = {
            "samples": n,
            "python_s": min(py),
            "rust_s": min(rust),
            "us_per_sample": 1e6 * (min(py) - min(rust)) / n,
        }
    return out


def render(data: dict) -> str:
    c, o = data["counts"], data["overhead"]
    rows = c["rows"]
    n_c = rows["continuous"]["n_rhs"]
    lines = [
        f"Measured {data['date']} with `{data['command']}` ({data['rounds']} rounds; RHS counts"
        " do not depend on the machine's load, times are the best round).",
        "",
        "| 30 s Table 1, LQR of Eq. 21 | RHS evaluations | × continuous | bound of issue 12 |"
        " stick–slip | lift-offs | mean bit speed 15–30 s |",
        "| --- | ---: | ---: | ---: | --- | ---: | ---: |",
    ]
    for name, r in rows.items():
        hz = name.split(" ", 1)[1] if " " in name else ""
        bound = c["bounds"].get(hz)
        lines.append(
            f"| {name} | {r['n_rhs']:,} | {r['n_rhs'] / n_c:.2f} |"
            f" {'' if bound is None else f'{bound:,.0f}'} |"
            f" {'yes' if r['stick_slip'] else 'no'} | {r['n_lift_offs']} |"
            f" {r['mean_bit_speed_last_half']:.3f} rad/s |"
        )
    lines += [
        "",
        "| Python controller, trivial law | samples | Python `Simulator.run` | Rust sampled |"
        " overhead per sample |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for hz, r in o.items():
        lines.append(
            f"| {hz} | {r['samples']:,} | {1e3 * r['python_s']:.1f} ms |"
            f" {1e3 * r['rust_s']:.1f} ms | {r['us_per_sample']:.2f} µs |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--write-docs", action="store_true")
    args = parser.parse_args(argv)
    command = "python benches/bench_stepping.py " + " ".join(argv or sys.argv[1:])
    data = {
        "command": command.strip(),
        "date": datetime.date.today().isoformat(),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "rounds": args.rounds,
        "counts": counts(),
        "overhead": overhead(args.rounds),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "stepping.json").write_text(json.dumps(data, indent=1) + "\n")
    text = render(data)
    print(text)
    if args.write_docs:
        path = ROOT / "docs" / "performance.md"
        doc = path.read_text()
        if not _BLOCK.search(doc):
            raise SystemExit(f"{path} has no <!-- bench:begin stepping --> block")
        path.write_text(_BLOCK.sub(lambda m: m.group(1) + text + m.group(3), doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
