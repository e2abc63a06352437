"""Tolerance study (issue 16): what a study's accuracy setting costs and what it changes.

The same study -- ``examples/study_formation.toml`` (the 30 s Table 1 closed loop, output grid
0.01 s, k_c, s_0, mu, zeta random) cut to ``--cases`` cases (default 2,000) -- is run end to
end (draws, batch engine, Parquet) at each rtol of ``--rtols`` (default 1e-4 ... 1e-8) and at a
tight reference ``--reference`` (default 1e-10); atol stays the base's 1e-9. Measured per rtol:

* cost: wall time (best of ``--rounds`` interleaved rounds) and cases/s, and the mean number of
  right-hand-side evaluations per case (``n_rhs``, which does not depend on the machine's load);
* per-case error against the reference, over the cases that finished in both: the median and
  95th percentile of |difference| of each summary metric -- relative (|d| / |reference|) for
  the metrics with a scale (peak and mean speeds, torques, WOB, peak lateral displacement, table
  speed deviation), absolute for the fractions of time and ``min_bit_speed`` (rad/s, which
  crosses zero) -- and the fraction of cases whose count of impacts / lift-offs differs;
* statistical error: for the population mean of every metric and the probability of each
  indicator of ``drillstring.safemap.indicators`` (stick-slip, bit bounce, wall impacts), the
  difference from the reference in units of the reference's Monte Carlo standard error
  (std / sqrt(n); sqrt(p (1 - p) / n) for a probability);
* verdicts: the fraction of cases whose stick-slip / bit-bounce / wall-impact indicator flips.

With ``--atol-check`` it also runs the rtols with atol = rtol x 1e-3 (looser than the base's 1e-9
above rtol 1e-6, tighter below), to see whether atol limits the step.

Writes ``<out>/tolerance.json`` (every number, the command, date and machine),
``<out>/tolerance.png`` (cost against error) and, with ``--write-docs``, the table between the
``<!-- bench:begin tolerance -->`` markers of ``docs/studies.md`` (rendered from the JSON by
:func:`render_table`; ``tests/test_study_accuracy.py`` checks that the docs quote the JSON).

    python benches/bench_tolerance.py --write-docs            # 2,000 cases, 2 threads, 1 round
    python benches/bench_tolerance.py --cases 200 --out /tmp/tol   # a quick look
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from drillstring.safemap import INDICATORS, indicators
from drillstring.study import (
    COUNT_METRICS,
    FLOAT_METRICS,
    STUDY_RTOL,
    load_study,
    load_study_spec,
    package_version,
    run_study,
)

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "study_formation.toml"
DOCS = ROOT / "docs" / "studies.md"
#: Metrics compared by absolute difference (fractions of time; a speed that crosses zero).
ABSOLUTE = ("min_bit_speed", "stick_fraction", "off_bottom_fraction", "wall_contact_fraction")
_BLOCK = re.compile(r"(<!-- bench:begin tolerance -->\n)(.*?)(<!-- bench:end -->)", re.S)


def study_at(base, n_cases: int, rtol: float, atol: float | None = None):
    study = dataclasses.replace(base, n_cases=n_cases, chunk_size=min(500, n_cases), rtol=rtol)
    if atol is not None:
        solver = dataclasses.replace(study.base.solver, atol=atol)
        study = dataclasses.replace(study, base=dataclasses.replace(study.base, solver=solver))
    return study


def run_once(study, out: Path, threads: int) -> float:
    t0 = time.perf_counter()
    run_study(study, out, threads=threads, progress=False)
    return time.perf_counter() - t0


def compare(df, ref) -> dict:
    """Errors of the study ``df`` against the reference study ``ref`` (same cases)."""
    ok = df["ok"].to_numpy(bool) & ref["ok"].to_numpy(bool)
    a, r = df[ok], ref[ok]
    n = int(ok.sum())
    per_case = {}
    for name in FLOAT_METRICS:
        d = np.abs(a[name].to_numpy(float) - r[name].to_numpy(float))
        kind = "absolute"
        if name not in ABSOLUTE:
            scale = np.abs(r[name].to_numpy(float))
            d = np.where(scale > 0, d / np.where(scale > 0, scale, 1.0), d)
            kind = "relative"
        per_case[name] = {
            "kind": kind,
            "median": float(np.median(d)),
            "p95": float(np.percentile(d, 95)),
            "max": float(d.max()),
        }
    for name in COUNT_METRICS:
        d = np.abs(a[name].to_numpy(float) - r[name].to_numpy(float))
        per_case[name] = {
            "kind": "count",
            "differs": float(np.mean(d > 0)),
            "mean_abs": float(d.mean()),
        }
    stats = {}
    for name in FLOAT_METRICS + COUNT_METRICS:
        x, y = a[name].to_numpy(float), r[name].to_numpy(float)
        se = float(np.std(y, ddof=1) / np.sqrt(n))
        diff = float(x.mean() - y.mean())
        stats[f"mean {name}"] = {
            "value": float(x.mean()),
            "reference": float(y.mean()),
            "se": se,
            "z": diff / se if se > 0 else (0.0 if diff == 0 else float("inf")),
        }
    fa, fr = indicators(a), indicators(r)
    flips = {}
    for name in INDICATORS:
        p, q = float(fa[name].mean()), float(fr[name].mean())
        se = float(np.sqrt(q * (1 - q) / n))
        stats[f"P({name})"] = {
            "value": p,
            "reference": q,
            "se": se,
            "z": (p - q) / se if se > 0 else (0.0 if p == q else float("inf")),
        }
        flips[name] = float(np.mean(fa[name].to_numpy() != fr[name].to_numpy()))
    return {"n_compared": n, "per_case": per_case, "stats": stats, "flips": flips}


def summarize(row: dict) -> dict:
    """The headline numbers of one rtol: the worst metric of each kind."""
    cmp = row["compare"]
    scaled = [v for v in cmp["per_case"].values() if v["kind"] != "count"]
    rel = [v for v in cmp["per_case"].values() if v["kind"] == "relative"]
    return {
        "worst_median": max(v["median"] for v in scaled),
        "worst_p95_relative": max(v["p95"] for v in rel),
        "worst_p95": max(v["p95"] for v in scaled),
        "max_abs_z": max(abs(v["z"]) for v in cmp["stats"].values()),
        "max_flip": max(cmp["flips"].values()),
    }


def _g(x: float) -> str:
    return f"{x:.1e}".replace("e-0", "e-").replace("e+0", "e+")


def render_table(data: dict) -> str:
    """The Markdown table of ``docs/studies.md`` from the benchmark's JSON."""
    rows = [r for r in data["runs"] if r["atol"] is None]
    base = next((r for r in rows if r["rtol"] == 1e-6), rows[-1])
    lines = [
        "| rtol | wall (s) | cases/s | speed-up vs 1e-6 | RHS evals / case (vs 1e-6) |"
        " per-case error,"
        " median (worst metric) | per-case error, p95 (worst relative metric) | largest"
        " \\|Δ\\| of a mean or probability (Monte Carlo SE) | verdict flips (stick-slip /"
        " bounce / impacts) | failed |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: |",
    ]
    for r in rows:
        cases_s = data["n_cases"] / r["wall"]
        speed = base["wall"] / r["wall"]
        if r["reference"]:
            err = ("reference",) * 3 + ("–",)
        else:
            s = r["summary"]
            f = r["compare"]["flips"]
            flips = " / ".join(f"{100 * f[k]:.2f} %" for k in INDICATORS)
            err = (_g(s["worst_median"]), _g(s["worst_p95_relative"]),
                   f"{s['max_abs_z']:.2f}", flips)  # fmt: skip
        lines.append(
            f"| {_g(r['rtol'])} | {r['wall']:.1f} | {cases_s:.0f} | {speed:.2f}× |"
            f" {r['mean_n_rhs']:.0f} ({r['mean_n_rhs'] / base['mean_n_rhs']:.2f}) |"
            f" {err[0]} | {err[1]} | {err[2]} | {err[3]} | {r['n_failed']} |"
        )
    meta = (
        f"\n{data['n_cases']} cases of `examples/study_formation.toml`, {data['threads']}"
        f" engine threads, best of {data['rounds']} round(s), atol 1e-9; {data['date']},"
        f" drillstring {data['version']}, `{data['command']}`.\n"
    )
    return "\n".join(lines) + "\n" + meta


def render_metrics(data: dict, rtols: tuple[float, ...]) -> str:
    """Per-metric errors at ``rtols`` (a second table)."""
    rows = {r["rtol"]: r for r in data["runs"] if r["atol"] is None and not r["reference"]}
    rtols = tuple(t for t in rtols if t in rows)
    head = "| metric | kind | " + " | ".join(
        f"rtol {_g(t)}: median · p95 · Δmean (SE)" for t in rtols
    )
    lines = [head + " |", "| --- | --- |" + " ---: |" * len(rtols)]
    for name in FLOAT_METRICS + COUNT_METRICS:
        kind = rows[rtols[0]]["compare"]["per_case"][name]["kind"]
        cells = []
        for t in rtols:
            pc = rows[t]["compare"]["per_case"][name]
            z = rows[t]["compare"]["stats"][f"mean {name}"]["z"]
            if kind == "count":
                cells.append(f"{100 * pc['differs']:.1f} % of cases differ · {z:+.2f}")
            else:
                cells.append(f"{_g(pc['median'])} · {_g(pc['p95'])} · {z:+.2f}")
        lines.append(f"| `{name}` | {kind} | " + " | ".join(cells) + " |")
    for name in INDICATORS:
        cells = []
        for t in rtols:
            st = rows[t]["compare"]["stats"][f"P({name})"]
            flip = rows[t]["compare"]["flips"][name]
            cells.append(f"P = {st['value']:.4f} (ref. {st['reference']:.4f}), flips"
                         f" {100 * flip:.2f} % · {st['z']:+.2f}")  # fmt: skip
        label = name.replace("_", " ")
        lines.append(f"| P({label}) | probability | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def render_docs(data: dict) -> str:
    """The block of ``docs/studies.md``: the table and the per-metric errors at 1e-4, the
    study default and the single-run default 1e-6."""
    shown = tuple(dict.fromkeys((1e-4, STUDY_RTOL, 1e-6)))
    text = render_table(data) + "\nPer metric:\n\n" + render_metrics(data, shown)
    return text + render_atol(data)


def render_atol(data: dict) -> str:
    """The ``--atol-check`` runs against the same rtol at the base's atol 1e-9 (empty without
    them)."""
    plain = {r["rtol"]: r for r in data["runs"] if r["atol"] is None}
    scaled = [r for r in data["runs"] if r["atol"] is not None]
    if not scaled:
        return ""
    lines = [
        "\nWith atol = rtol × 1e-3 instead of 1e-9 (`--atol-check`):\n",
        "| rtol | atol | RHS evals / case (vs atol 1e-9) | largest \\|Δ\\| of a mean or"
        " probability (Monte Carlo SE) | per-case error, median (worst metric) |",
        "| ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in scaled:
        ratio = r["mean_n_rhs"] / plain[r["rtol"]]["mean_n_rhs"]
        lines.append(
            f"| {_g(r['rtol'])} | {_g(r['atol'])} | {r['mean_n_rhs']:.0f} ({ratio:.2f}) |"
            f" {r['summary']['max_abs_z']:.2f} | {_g(r['summary']['worst_median'])} |"
        )
    return "\n".join(lines) + "\n"


def figure(data: dict):
    """Left: the statistical error against the cost; right: the per-case errors and the
    verdict flips against rtol."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import ScalarFormatter

    rows = [r for r in data["runs"] if r["atol"] is None and not r["reference"]]
    ref = next(r for r in data["runs"] if r["reference"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    cost = [r["wall"] / data["n_cases"] * 1e3 for r in rows]
    z = [r["summary"]["max_abs_z"] for r in rows]
    ax1.plot(cost, z, "o-", label="largest |Δ| of a population mean or probability")
    for r, c, y in zip(rows, cost, z, strict=True):
        ax1.annotate(f"rtol {_g(r['rtol'])}", (c, y), textcoords="offset points",
                     xytext=(5, 3), fontsize=8)  # fmt: skip
        if r["rtol"] == STUDY_RTOL:
            ax1.plot([c], [y], "o", ms=12, mfc="none", mec="C3", label="study default")
    ax1.axhline(1.0, color="0.4", ls="--", lw=0.8, label="1 Monte Carlo standard error")
    ref_cost = ref["wall"] / data["n_cases"] * 1e3
    ax1.axvline(ref_cost, color="0.5", ls=":", label=f"reference rtol {_g(ref['rtol'])}")
    ax1.set(xscale="log", yscale="log", ylabel="Monte Carlo standard errors",
            xlabel=f"wall time per case (ms, {data['threads']} engine threads)",
            title=f"statistical error vs cost, {data['n_cases']} cases")  # fmt: skip
    ax1.xaxis.set_major_formatter(ScalarFormatter())
    ax1.xaxis.set_minor_formatter(ScalarFormatter())
    ax1.tick_params(axis="x", which="minor", labelsize=7)
    ax1.legend(fontsize=7, loc="upper right")
    rtol = [r["rtol"] for r in rows]
    ax2.plot(rtol, [r["summary"]["worst_median"] for r in rows], "o-",
             label="per-case |Δ|, median (worst metric)")  # fmt: skip
    ax2.plot(rtol, [r["summary"]["worst_p95_relative"] for r in rows], "s-",
             label="per-case relative |Δ|, 95th percentile (worst metric)")  # fmt: skip
    flips = [(r["rtol"], r["summary"]["max_flip"]) for r in rows if r["summary"]["max_flip"]]
    if flips:
        ax2.plot(*zip(*flips, strict=True), "^-", color="C2",
                 label="fraction of cases whose verdict flips (worst indicator; 0 where absent)")
    ax2.plot(rtol, rtol, "k:", lw=0.8, label="rtol")
    ax2.axvline(STUDY_RTOL, color="C3", ls="--", lw=0.8, label=f"study default {_g(STUDY_RTOL)}")
    ax2.set(xscale="log", yscale="log", xlabel="rtol",
            title=f"per-case error vs rtol (reference {_g(ref['rtol'])})")  # fmt: skip
    ax2.set_ylim(top=1.0)  # room for the legend above the lines
    ax2.legend(fontsize=7, loc="upper left")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    return fig


def write(data: dict, out: Path, docs: bool) -> None:
    """The JSON (unless it is the file given), the figure, the table on stdout and, with
    ``docs``, the block of ``docs/studies.md``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "tolerance.json").write_text(json.dumps(data, indent=1) + "\n")
    from drillstring import plot

    for path in plot.save_figures({"tolerance": figure(data)}, out, dpi=90, palette=64):
        print(f"wrote {path}", file=sys.stderr)
    print(render_docs(data))
    if docs:
        text = DOCS.read_text()
        new, n = _BLOCK.subn(lambda m: m.group(1) + render_docs(data) + m.group(3), text)
        if n != 1:
            raise SystemExit(f"{DOCS}: expected one tolerance block, found {n}")
        DOCS.write_text(new)
        print(f"updated {DOCS}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=1, help="timing rounds (best is kept)")
    parser.add_argument("--rtols", type=float, nargs="+", default=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8])
    parser.add_argument("--reference", type=float, default=1e-10)
    parser.add_argument("--atol-check", action="store_true",
                        help="also run with atol = rtol x 1e-3")  # fmt: skip
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--write-docs", action="store_true",
                        help="rewrite the table in docs/studies.md")  # fmt: skip
    parser.add_argument("--from-json", type=Path, metavar="FILE",
                        help="do not run: redraw the figure and the docs from FILE")  # fmt: skip
    args = parser.parse_args(argv)
    if args.from_json is not None:
        data = json.loads(args.from_json.read_text())
        write(data, args.out, args.write_docs)
        return 0
    spec = load_study_spec(EXAMPLE)
    configs = [(args.reference, None, True)] + [(t, None, False) for t in args.rtols]
    if args.atol_check:
        configs += [(t, t * 1e-3, False) for t in args.rtols]
    walls: dict[int, list[float]] = {i: [] for i in range(len(configs))}
    frames = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.rounds):
            order = list(range(len(configs)))
            if k % 2:
                order.reverse()
            for i in order:
                rtol, atol, _ = configs[i]
                out = Path(tmp) / f"r{k}-{i}"
                wall = run_once(study_at(spec, args.cases, rtol, atol), out, args.threads)
                walls[i].append(wall)
                if k == 0:
                    frames[i] = load_study(out)
                print(f"round {k}: rtol {rtol:g} atol {atol or 1e-9:g}: {wall:.1f} s",
                      file=sys.stderr, flush=True)  # fmt: skip
    ref = frames[0]
    runs = []
    for i, (rtol, atol, is_ref) in enumerate(configs):
        df = frames[i]
        row = {
            "rtol": rtol,
            "atol": atol,
            "reference": is_ref,
            "wall": min(walls[i]),
            "walls": walls[i],
            "mean_n_rhs": float(df["n_rhs"].astype(float).mean()),
            "n_failed": int((~df["ok"]).sum()),
        }
        if not is_ref:
            row["compare"] = compare(df, ref)
            row["summary"] = summarize(row)
        runs.append(row)
    cmd = "python benches/bench_tolerance.py" + "".join(f" {a}" for a in (argv or sys.argv[1:]))
    data = {
        "n_cases": args.cases,
        "threads": args.threads,
        "rounds": args.rounds,
        "date": datetime.date.today().isoformat(),
        "version": package_version(),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python"
        f" {platform.python_version()}, load {os.getloadavg()[0]:.1f}",
        "command": cmd,
        "study_rtol": STUDY_RTOL,
        "runs": runs,
    }
    write(data, args.out, args.write_docs)
    for r in runs:
        if r["atol"] is not None:
            print(f"atol {r['atol']:g} at rtol {r['rtol']:g}: {r['mean_n_rhs']:.0f} RHS/case,"
                  f" {r['wall']:.1f} s, worst median {r['summary']['worst_median']:.2g},"
                  f" max |z| {r['summary']['max_abs_z']:.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
