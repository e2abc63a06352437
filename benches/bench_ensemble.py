"""Ensemble throughput (issue 16): cases per second per core of the batch engine with cases side
by side in SIMD lanes (``lanes4``, ``lanes8``) against the scalar engine and a numba loop over
the same cases, all in one process, at 1 and 2 threads, on two studies:

* ``formation``: ``examples/study_formation.toml`` (30 s closed loop, 0.01 s grid, k_c, s_0, mu,
  zeta random, the study rtol 1e-5), the first ``--cases`` cases;
* ``safe map``: ``examples/study_safe_map.toml`` (omega_d x F_0 grid x 32 formations, open loop
  and Eq. 21, rtol 1e-6), the first ``--map-cases`` cases of each controller.

Inputs are drawn beforehand; the project rows time one ``_drillcore.simulate_batch`` call, the
numba rows a loop of the compiled peer (``benches/peers/numba_peer.py``: the same model,
Dormand-Prince, events, outputs and summary in ``@njit(nogil=True)`` code; its per-case inputs
are built beforehand too) on a thread pool. Rounds are interleaved (every configuration once per
round); the table gives medians.

Then the determinism and agreement checks of the issue, on the formation cases: the ensemble's
per-case results at 1 and 2 threads, at 4 and 8 lanes, in chunks of 500 and 137 cases and in a
shuffled order are compared (every column, exactly); against the scalar engine, the
distribution of the per-case relative differences and the population statistics of both
engines with their Monte Carlo standard errors.

    python benches/bench_ensemble.py                      # 2000 + 2x576 cases, 3 rounds
    python benches/bench_ensemble.py --cases 400 --map-cases 96 --rounds 1
    python benches/bench_ensemble.py --json docs/figures/ensemble.json --write-docs
    python benches/bench_ensemble.py --from-json docs/figures/ensemble.json --write-docs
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
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from drillstring import _drillcore
from drillstring.safemap import INDICATORS, indicators, load_map_spec
from drillstring.study import _engine_overrides, load_study_spec

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benches" / "peers"))
import model_numpy as mn  # noqa: E402

#: The blocks of docs/performance.md this benchmark writes (``--write-docs``): block ``NAME``
#: quotes ``docs/figures/NAME.json`` (one per machine measured: ``ensemble``, ``ensemble-avx2``).
_BLOCK = re.compile(r"(<!-- bench:begin (ensemble[\w-]*) -->\n)(.*?)(<!-- bench:end -->)", re.S)

ENGINES = ("scalar", "lanes4", "lanes8")
NUMBA_KEYS = ("k_c", "s_0", "mu", "zeta", "omega_d", "f_0")


def batch_inputs(study, cases) -> tuple[dict, dict, dict]:
    """``cases`` of ``study`` as its chunks give them to the engine: the per-case inputs, the
    core dict and the per-case overrides (the study's own ``_engine_overrides``)."""
    inputs = study.inputs(cases)
    return inputs, study.base.to_core_dict(), _engine_overrides(study, inputs)


def verdicts(cols: dict) -> pd.DataFrame:
    """The per-case indicators of ``drillstring.safemap`` (stick-slip, bit bounce, wall
    impacts) of a batch call's summary columns."""
    return indicators(pd.DataFrame(cols))


class Workload:
    """One study's first n cases: the core dict, the per-case overrides, the numba inputs."""

    def __init__(self, name: str, studies: list, n: int) -> None:
        self.name = name
        self.parts = []
        for study in studies:
            _, core, over = batch_inputs(study, range(n))
            self.parts.append((core, over, self._numba_args(core, over, n)))
        self.n = n * len(studies)

    @staticmethod
    def _numba_args(core: dict, over: dict, n: int) -> list:
        import numba_peer

        ctrl = "open_loop" if core["controller.kind"] == "open_loop" else "lqr"
        t_end, dt = core["run.t_end"], core["run.dt"]
        rtol, atol = core["solver.rtol"], core["solver.atol"]
        grid = mn.output_times(t_end, dt)
        args = []
        for i in range(n):
            case = {k.removeprefix("params."): float(v[i]) for k, v in over.items()}
            assert set(case) <= set(NUMBA_KEYS), case
            m = mn.Model(ctrl, **case)
            args.append((numba_peer.params_array(m), 0 if ctrl == "open_loop" else 1,
                         np.array(m.gains), m.initial_state(), t_end, rtol, atol,
                         core["solver.max_step"], grid))
        return args

    def project(self, engine: str, threads: int) -> float:
        t0 = time.perf_counter()
        for core, over, _ in self.parts:
            _drillcore.simulate_batch(core, over, threads, engine=engine)
        return time.perf_counter() - t0

    def numba(self, threads: int) -> float:
        import numba_peer

        def one(a):
            p, ctrl, gains, y0, t_end, rtol, atol, max_step, grid = a
            out = np.empty((len(grid), 11))
            mode = np.zeros(len(grid), dtype=np.int8)
            stats = np.zeros(7, dtype=np.int64)
            summ = np.zeros(11)
            numba_peer.run_compiled(p, ctrl, gains, y0, t_end, rtol, atol, max_step, grid, out,
                                    mode, stats, summ)
            return stats[6]

        every = [a for _, _, args in self.parts for a in args]
        t0 = time.perf_counter()
        if threads == 1:
            status = [one(a) for a in every]
        else:
            with ThreadPoolExecutor(threads) as pool:
                status = list(pool.map(one, every, chunksize=16))
        wall = time.perf_counter() - t0
        failed = sum(int(s != 0) for s in status)
        if failed:
            print(f"  (numba: {failed} cases failed)", file=sys.stderr)
        return wall


def throughput(workloads: list[Workload], rounds: int) -> dict:
    configs = [(eng, th) for eng in (*ENGINES, "numba") for th in (1, 2)]
    walls: dict = {(w.name, c): [] for w in workloads for c in configs}
    for r in range(rounds):
        for w in workloads:
            order = configs[r % len(configs):] + configs[:r % len(configs)]
            for eng, th in order:
                wall = w.numba(th) if eng == "numba" else w.project(eng, th)
                walls[(w.name, (eng, th))].append(wall)
                print(f"  round {r + 1} {w.name:9s} {eng:7s} {th} thread(s): {wall:6.2f} s "
                      f"({w.n / wall:6.0f} cases/s)", file=sys.stderr)
    out = {}
    for w in workloads:
        rows = {}
        for eng, th in configs:
            med = statistics.median(walls[(w.name, (eng, th))])
            rows[f"{eng}/{th}"] = {"median_s": med, "cases_per_s": w.n / med,
                                   "per_core": w.n / med / th}
        out[w.name] = {"cases": w.n, "rows": rows}
    return out


def render(data: dict) -> str:
    """The docs block: throughput tables, determinism, ensemble vs scalar, the map's flips."""
    lines = []
    for name, r in data["throughput"].items():
        rows = r["rows"]
        lines += [f"**{name}** ({r['cases']} cases; median of {data['rounds']} rounds)", "",
                  "| engine | threads | cases/s | per core | × numba loop | × scalar engine |",
                  "| --- | ---: | ---: | ---: | ---: | ---: |"]
        for eng in (*ENGINES, "numba"):
            for th in (1, 2):
                row = rows[f"{eng}/{th}"]
                xn = row["cases_per_s"] / rows[f"numba/{th}"]["cases_per_s"]
                xs = row["cases_per_s"] / rows[f"scalar/{th}"]["cases_per_s"]
                label = "numba loop" if eng == "numba" else eng
                lines.append(f"| {label} | {th} | {row['cases_per_s']:.0f} | "
                             f"{row['per_core']:.0f} | {xn:.2f} | {xs:.2f} |")
        lines.append("")
    det = data["determinism"]
    lines += [f"**Determinism** ({det['cases']} formation cases on the ensemble, every column "
              "compared exactly with the 1-thread, 8-lane run): "
              + "; ".join(f"{k}: {', '.join(v) or 'identical'}"
                          for k, v in det["differing_columns"].items()) + ".", ""]
    d = det["ensemble_vs_scalar"]
    lines += [f"**Ensemble vs scalar engine**, per case ({det['cases']} cases; same failures: "
              f"{'yes' if d['same_failures'] else 'no'}; stick–slip verdicts that flip: "
              f"{d['stick_slip_verdict_flips']}), relative difference:", "",
              "| metric | cases identical | median | 90 % | 99 % | max |",
              "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for k in METRICS:
        r = d[k]
        lines.append(f"| `{k}` | {100 * r['identical']:.0f} % | {r['q50']:.1e} | {r['q90']:.1e} "
                     f"| {r['q99']:.1e} | {r['max']:.1e} |")
    lines += ["", r"| statistic | ensemble | scalar | \|difference\| / Monte Carlo SE |",
              "| --- | ---: | ---: | ---: |"]
    se, sc = det["statistics"]["ensemble"], det["statistics"]["scalar"]
    for k, (m, e) in se.items():
        m2 = sc[k][0]
        lines.append(f"| {k} | {m:.6g} ± {e:.2g} | {m2:.6g} | {abs(m - m2) / e if e else 0:.3f} |")
    lines += ["", "**The safe map on both engines** (`examples/study_safe_map.toml`, every case):",
              "", "| controller, verdict | cases | verdicts that flip | cells whose probability "
              "changes |", "| --- | ---: | ---: | ---: |"]
    for k, v in data["map_flips"].items():
        lines.append(f"| {k} | {v['cases']} | {v['flips']} | {v['cells_changed']} of "
                     f"{v['cells']} |")
    reach = []
    for name, r in data["throughput"].items():
        rows = r["rows"]
        for th in (1, 2):
            best = max(rows[f"{e}/{th}"]["cases_per_s"] for e in ENGINES if e != "scalar")
            reach.append(f"{name}, {th} thread{'s' if th > 1 else ''}: "
                         f"{best / rows[f'numba/{th}']['cases_per_s']:.2f}× the numba loop, "
                         f"{best / rows[f'scalar/{th}']['cases_per_s']:.2f}× the scalar engine")
    m = data["meta"]
    lines += ["", "Best ensemble width per row: " + "; ".join(reach) + ".", "",
              f"{m['date']}, {m['machine']}; `{m['command']}`.", ""]
    return "\n".join(lines)


def columns(out: dict) -> dict:
    return {k: np.asarray(v) for k, v in out.items() if not k.startswith("series")}


def same(a: dict, b: dict) -> list[str]:
    """The columns in which a and b differ (exactly; NaN equals NaN)."""
    bad = []
    for k in a:
        x, y = a[k], b[k]
        if x.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                bad.append(k)
        elif not np.array_equal(x, y):
            bad.append(k)
    return bad


METRICS = ("mean_bit_speed_last_half", "stick_fraction", "off_bottom_fraction", "peak_lateral",
           "rms_top_torque", "peak_top_torque", "min_bit_speed", "n_impacts", "n_lift_offs")


def determinism(study, n: int) -> dict:
    """The ensemble's per-case results under other threads, chunks, orders and widths (exact),
    and against the scalar engine: the distribution of per-case differences and the study
    statistics of both with their Monte Carlo standard errors."""
    _, core, over = batch_inputs(study, range(n))
    run = lambda o, th=1, engine="auto": columns(  # noqa: E731
        _drillcore.simulate_batch(core, o, th, engine=engine))
    ref = run(over)
    checks = {"2 threads": run(over, 2), "lanes4, 2 threads": run(over, 2, "lanes4")}
    for size in (500, 137):
        parts = [run({k: v[s:s + size] for k, v in over.items()}, 2) for s in range(0, n, size)]
        checks[f"chunks of {size}"] = {k: np.concatenate([p[k] for p in parts]) for k in ref}
    perm = np.random.default_rng(16).permutation(n)
    shuffled = run({k: v[perm] for k, v in over.items()}, 2)
    back = np.empty(n, dtype=int)
    back[perm] = np.arange(n)
    checks["shuffled order"] = {k: v[back] for k, v in shuffled.items()}
    report = {name: same(ref, got) for name, got in checks.items()}
    scalar = run(over, 2, "scalar")
    ok = ref["ok"].astype(bool) & scalar["ok"].astype(bool)
    diffs = {"same_failures": bool(np.array_equal(ref["failure_kind"], scalar["failure_kind"]))}
    for k in METRICS:
        a, b = ref[k][ok].astype(float), scalar[k][ok].astype(float)
        rel = np.abs(a - b) / np.maximum(np.abs(b), 1e-300)
        rel[(a == b)] = 0.0
        diffs[k] = {"identical": float((a == b).mean()),
                    **{f"q{q}": float(np.quantile(rel, q / 100)) for q in (50, 90, 99)},
                    "max": float(rel.max())}
    stick = {name: verdicts(cols)["stick_slip"].to_numpy()[ok]
             for name, cols in (("ensemble", ref), ("scalar", scalar))}
    diffs["stick_slip_verdict_flips"] = int((stick["ensemble"] != stick["scalar"]).sum())
    stats = {}
    for name, cols in (("ensemble", ref), ("scalar", scalar)):
        s = {}
        for k in ("mean_bit_speed_last_half", "stick_fraction", "peak_lateral", "rms_top_torque"):
            v = cols[k][ok]
            s[f"mean {k}"] = (float(v.mean()), float(v.std(ddof=1) / np.sqrt(len(v))))
        p = float(stick[name].mean())
        s["P(stick-slip)"] = (p, float(np.sqrt(p * (1 - p) / ok.sum())))
        stats[name] = s
    return {"cases": n, "differing_columns": report, "ensemble_vs_scalar": diffs,
            "statistics": stats}


def map_flips(safe) -> dict:
    """The whole safe map on both engines: verdicts that flip per case and cells whose
    probability changes (the indicators of drillstring.safemap)."""
    out = {}
    for c in safe.controllers:
        st = safe.study(c)
        inputs, core, over = batch_inputs(st, range(st.n_cases))
        ind = {e: verdicts(columns(_drillcore.simulate_batch(core, over, 2, engine=e)))
               for e in ("auto", "scalar")}
        point = np.asarray(inputs["point"])
        for key, label in INDICATORS.items():
            a, b = ind["auto"][key].to_numpy(), ind["scalar"][key].to_numpy()
            cells = [p for p in np.unique(point) if a[point == p].mean() != b[point == p].mean()]
            out[f"{c} {label}"] = {"cases": int(len(a)), "flips": int((a != b).sum()),
                                   "cells_changed": len(cells),
                                   "cells": int(len(np.unique(point)))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=2000)
    ap.add_argument("--map-cases", type=int, default=576)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path, help="write the results there")
    ap.add_argument("--from-json", type=Path, help="render saved results instead of measuring")
    ap.add_argument("--write-docs", action="store_true",
                    help="write the tables into docs/performance.md, block <json file's stem>")
    args = ap.parse_args()
    source = args.from_json or args.json
    if args.write_docs and source is None:
        raise SystemExit("--write-docs needs --json or --from-json (the block is its stem)")
    if args.from_json:
        data = json.loads(args.from_json.read_text())
    else:
        data = measure(args, sys.argv[1:])
    text = render(data)
    print(text)
    if args.json and not args.from_json:
        args.json.write_text(json.dumps(data, indent=1) + "\n")
    if args.write_docs:
        path = ROOT / "docs" / "performance.md"
        doc, name = path.read_text(), source.stem
        if not any(m.group(2) == name for m in _BLOCK.finditer(doc)):
            raise SystemExit(f"{path} has no <!-- bench:begin {name} --> block")
        path.write_text(_BLOCK.sub(
            lambda m: m.group(1) + text + m.group(4) if m.group(2) == name else m.group(0), doc))


def measure(args, argv: list[str]) -> dict:
    import numba
    import numba_peer

    print("compiling the numba peer ...", file=sys.stderr)
    numba_peer.warm_up()
    formation = load_study_spec(ROOT / "examples" / "study_formation.toml")
    safe = load_map_spec(ROOT / "examples" / "study_safe_map.toml")
    workloads = [Workload("formation study", [formation], args.cases),
                 Workload("safe map", [safe.study(c) for c in safe.controllers], args.map_cases)]
    res = throughput(workloads, args.rounds)
    det = determinism(formation, args.cases)
    flips = map_flips(safe)
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                if ln.startswith("model name")), platform.processor())
    flags = open("/proc/cpuinfo").read()
    isa = "AVX-512" if " avx512f" in flags else "AVX2" if " avx2" in flags else "baseline"
    cmd = " ".join(["python benches/bench_ensemble.py", *argv])
    return {
        "throughput": res,
        "rounds": args.rounds,
        "determinism": det,
        "map_flips": flips,
        "meta": {
            "date": datetime.date.today().isoformat(),
            "machine": f"{os.cpu_count()} CPUs, {cpu} ({isa}), Python "
                       f"{platform.python_version()}, numba {numba.__version__}",
            "command": cmd,
        },
    }


if __name__ == "__main__":
    main()
