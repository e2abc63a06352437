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

Then (unless ``--no-map``) the safe map ``examples/study_safe_map.toml`` (open loop and LQR,
54 points x 32 formations, 30 s) at the same rtols: verdict flips per controller and the map
cells whose probability changes -- the open loop's verdicts are the most sensitive to the
tolerance.

Writes ``<out>/tolerance.json`` (every number, the command, date and machine),
``<out>/tolerance.png`` (cost against error) and, with ``--write-docs``, the tables between the
``<!-- bench:begin tolerance -->`` markers of ``docs/studies.md`` and the paragraph on the
default between its ``<!-- bench:begin tolerance-verdict -->`` markers (rendered from the JSON
by :func:`render_docs` and :func:`render_verdict`, whose criterion is :func:`justified_rtol`;
``tests/test_study_accuracy.py`` checks that the docs quote the JSON and that the default it
justifies is ``STUDY_RTOL``).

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
import textwrap
import time
from pathlib import Path

import numpy as np
from drillstring.safemap import INDICATORS, indicators, load_map_spec, run_map
from drillstring.study import (
    COUNT_METRICS,
    ENGINES,
    FLOAT_METRICS,
    STUDY_RTOL,
    load_study,
    load_study_spec,
    package_version,
    run_study,
)

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "study_formation.toml"
MAP = ROOT / "examples" / "study_safe_map.toml"
DOCS = ROOT / "docs" / "studies.md"
#: Metrics compared by absolute difference (fractions of time; a speed that crosses zero).
ABSOLUTE = ("min_bit_speed", "stick_fraction", "off_bottom_fraction", "wall_contact_fraction")
_BLOCK = re.compile(r"(<!-- bench:begin tolerance -->\n)(.*?)(<!-- bench:end -->)", re.S)
#: The verdict paragraph after the figure (:func:`render_verdict`).
_VERDICT = re.compile(
    r"(<!-- bench:begin tolerance-verdict -->\n)(.*?)(<!-- bench:end -->)", re.S
)


def study_at(base, n_cases: int, rtol: float, atol: float | None, engine: str):
    study = dataclasses.replace(
        base, n_cases=n_cases, chunk_size=min(500, n_cases), rtol=rtol, engine=engine
    )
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


def map_runs(rtols: list[float], reference: float, threads: int, engine: str, tmp: Path) -> dict:
    """The safe map of ``examples/study_safe_map.toml`` (open loop and LQR, 54 points x 32
    formations) at each rtol against ``reference``: per controller and indicator the fraction
    of cases whose verdict flips, the cells whose probability changes and the largest change."""
    spec = load_map_spec(MAP)
    frames, walls, rhs = {}, {}, {}
    for rtol in [reference, *rtols]:
        out = tmp / f"map-{rtol:g}"
        t0 = time.perf_counter()
        run_map(dataclasses.replace(spec, rtol=rtol, engine=engine), out, threads=threads,
                progress=False)  # fmt: skip
        walls[rtol] = time.perf_counter() - t0
        frames[rtol] = {k: load_study(out / k) for k in spec.controllers}
        rhs[rtol] = float(np.mean([f["n_rhs"].astype(float).mean()
                                   for f in frames[rtol].values()]))  # fmt: skip
        print(f"map: rtol {rtol:g}: {walls[rtol]:.1f} s", file=sys.stderr, flush=True)
    rows = []
    for rtol in rtols:
        row = {"rtol": rtol, "wall": walls[rtol], "mean_n_rhs": rhs[rtol], "controllers": {}}
        for kind in spec.controllers:
            df, ref = frames[rtol][kind], frames[reference][kind]
            ok = df["ok"].to_numpy(bool) & ref["ok"].to_numpy(bool)
            fa, fr = indicators(df[ok]), indicators(ref[ok])
            point = df["point"].to_numpy()[ok]
            count = np.bincount(point)
            cells = count > 0  # cells with a case that finished in both
            per = {}
            for name in INDICATORS:
                a, b = fa[name].to_numpy(float), fr[name].to_numpy(float)
                pa = np.bincount(point, a)[cells] / count[cells]
                pb = np.bincount(point, b)[cells] / count[cells]
                per[name] = {
                    "p": float(a.mean()),
                    "p_reference": float(b.mean()),
                    "flips": float(np.mean(a != b)),
                    "cells_changed": int(np.sum(pa != pb)),
                    "max_dp": float(np.max(np.abs(pa - pb))),
                }
            row["controllers"][kind] = {
                "n_cases": int(ok.sum()),
                "n_cells": int(cells.sum()),
                "cases_per_point": spec.cases_per_point,
                "n_failed": int((~df["ok"]).sum()),
                "indicators": per,
            }
        rows.append(row)
    return {"reference": reference, "wall_reference": walls[reference],
            "mean_n_rhs_reference": rhs[reference], "runs": rows}  # fmt: skip


def render_map(data: dict) -> str:
    """The safe-map table (empty if the benchmark ran with ``--no-map``)."""
    m = data.get("map")
    if not m:
        return ""
    first = next(iter(m["runs"][0]["controllers"].values()))
    n_cells, per = first["n_cells"], first["cases_per_point"]
    lines = [
        f"\nThe safe map (`examples/study_safe_map.toml`: {n_cells} points × {per} formations,"
        f" each controller) against rtol {_g(m['reference'])}, one round: verdict flips"
        f" (fraction of cases), cells whose probability changes (of {n_cells}) and the largest"
        f" change of a cell's probability (one case is 1/{per} = {1 / per:.3f}):\n",
        "| rtol | wall (s) | RHS evals / case | controller | stick-slip: flips · cells ·"
        " largest \\|Δp\\| | bounce: flips · cells · largest \\|Δp\\| | impacts: flips ·"
        " cells · largest \\|Δp\\| |",
        "| ---: | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    lines.append(f"| {_g(m['reference'])} | {m['wall_reference']:.1f} |"
                 f" {m['mean_n_rhs_reference']:.0f} | both | reference | reference | reference |")
    for r in m["runs"]:
        for j, (kind, c) in enumerate(r["controllers"].items()):
            head = (f"| {_g(r['rtol'])} | {r['wall']:.1f} | {r['mean_n_rhs']:.0f}" if j == 0
                    else "| | |")  # fmt: skip
            cells = [
                f"{100 * v['flips']:.2f} % · {v['cells_changed']} · {v['max_dp']:.3f}"
                for v in c["indicators"].values()
            ]
            lines.append(f"{head} | {kind} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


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
        f" threads of the {data['engine']} engine, best of {data['rounds']} round(s), atol 1e-9;"
        f" {data['date']},"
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
    # The metrics the benchmark measured (a JSON written before a metric existed lacks it).
    measured = rows[rtols[0]]["compare"]["per_case"]
    for name in (n for n in FLOAT_METRICS + COUNT_METRICS if n in measured):
        kind = measured[name]["kind"]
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
    return text + render_atol(data) + render_map(data)


#: The study size the default must hold up to: ``examples/study_formation.toml``'s n_cases.
VERDICT_CASES = 10_000


def _t(x: float) -> str:
    """``1e-5`` (a tolerance in prose)."""
    return f"{x:.0e}".replace("e-0", "e-").replace("e+0", "e+")


def _n(x: int) -> str:
    """``10 000`` (a count in prose)."""
    return f"{x:,}".replace(",", "\u00a0")  # not broken by textwrap; a space in the output


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def _worst_stat(row: dict) -> tuple[str, float]:
    """The population statistic farthest from the reference: its label and |z|."""
    name, st = max(row["compare"]["stats"].items(), key=lambda kv: abs(kv[1]["z"]))
    if name.startswith("P("):
        return f"P({INDICATORS[name[2:-1]]})", abs(st["z"])
    return f"the mean of `{name.removeprefix('mean ')}`", abs(st["z"])


def justified_rtol(data: dict, n_cases: int = VERDICT_CASES) -> float:
    """The loosest rtol of the benchmark (atol 1e-9) such that at it and at every tighter rtol
    the largest statistical error stays below one Monte Carlo standard error at ``n_cases``
    cases, counting the whole difference from the reference as systematic: it does not shrink
    with n while the standard error does, so its size in standard errors grows as sqrt(n)."""
    scale = np.sqrt(n_cases / data["n_cases"])
    rows = sorted((r for r in data["runs"] if r["atol"] is None and not r["reference"]),
                  key=lambda r: r["rtol"])  # fmt: skip
    best = None
    for r in rows:  # tightest first
        if r["summary"]["max_abs_z"] * scale >= 1:
            break
        best = r["rtol"]
    if best is None:
        raise ValueError("no rtol of the benchmark keeps the statistical error below 1 SE")
    return best


def render_verdict(data: dict) -> str:
    """The paragraph after the tables: the default the measurement justifies and why, every
    number from the JSON (so it cannot drift from it)."""
    plain = {r["rtol"]: r for r in data["runs"] if r["atol"] is None and not r["reference"]}
    n, big = data["n_cases"], VERDICT_CASES
    scale = np.sqrt(big / n)
    best = justified_rtol(data)
    looser = [t for t in plain if t > best]
    loose = max(looser) if looser else None
    single = 1e-6
    b, s = plain[best], plain[single]
    label_b, z_b = _worst_stat(b)
    flips_b = b["compare"]["flips"]
    worst_flip = max(flips_b, key=flips_b.get)
    clean = [t for t in sorted(plain) if all(
        plain[u]["summary"]["max_flip"] == 0 for u in plain if u <= t)]  # fmt: skip
    text = [
        f"**The default the measurement justifies: rtol {_t(best)}**"
        f"{' (`STUDY_RTOL`)' if best == STUDY_RTOL else ''}, the loosest tolerance whose"
        " largest statistical error stays below one Monte Carlo standard error up to"
        f" {_n(big)} cases (the size of `examples/study_formation.toml`) even if that"
        " error is wholly systematic — it does not average out while the standard error"
        f" shrinks as 1/√n, so in standard errors it grows by √({_n(big)}/{_n(n)}) ="
        f" {scale:.2f}. At rtol {_t(best)} the largest is {z_b:.2f} SE at {_n(n)} cases"
        f" ({label_b}), {z_b * scale:.2f} at {_n(big)}",
    ]
    if loose is not None:
        label_l, z_l = _worst_stat(plain[loose])
        what = "the same statistic" if label_l == label_b else label_l
        text.append(f"; at rtol {_t(loose)} it is already {z_l:.2f} SE at {_n(n)} cases"
                    f" ({what}), {z_l * scale:.2f} at {_n(big)}")  # fmt: skip
    text.append(
        f". Against the single-run default {_t(single)}, a case at rtol {_t(best)} costs"
        f" {b['mean_n_rhs'] / s['mean_n_rhs']:.2f} × the right-hand-side evaluations"
        f" ({s['wall'] / b['wall']:.2f}× the cases per second in this run)"
    )
    if loose is not None:
        pl = plain[loose]
        text.append(f", a case at {_t(loose)} {pl['mean_n_rhs'] / s['mean_n_rhs']:.2f} ×")
    text.append(
        f". Verdicts flip in at most {_pct(flips_b[worst_flip])} of the cases at"
        f" {_t(best)} ({INDICATORS[worst_flip]})"
    )
    if loose is not None:
        text.append(f", {_pct(plain[loose]['summary']['max_flip'])} at {_t(loose)}")
    if clean:
        text.append(f", and in none at {_t(max(clean))}"
                    f"{' and tighter' if max(clean) > min(plain) else ''}")  # fmt: skip
    text.append(".")
    m = data.get("map")
    if m:
        runs = {r["rtol"]: r for r in m["runs"]}
        mb, ms = runs[best], runs[single]
        kind, ind = max(((k, i) for k, c in mb["controllers"].items() for i in c["indicators"]),
                        key=lambda ki: mb["controllers"][ki[0]]["indicators"][ki[1]]["flips"])
        per = mb["controllers"][kind]["cases_per_point"]
        tight = min(runs)

        def cell(r, k=kind, i=ind):
            return r["controllers"][k]["indicators"][i]

        def max_dp(r):
            return max(v["max_dp"] for c in r["controllers"].values()
                       for v in c["indicators"].values())  # fmt: skip

        title = {"open_loop": "open loop", "lqr": "LQR"}.get(kind, kind)
        text.append(
            f" In the safe map the most sensitive verdict is the {title}'s"
            f" {INDICATORS[ind]}: it flips in {_pct(cell(mb)['flips'])} of the cases at"
            f" {_t(best)}, {_pct(cell(ms)['flips'])} at {_t(single)} (the accuracy of the map"
            f' of "Safe-operating maps") and {_pct(cell(runs[tight])["flips"])} at {_t(tight)}'
        )
        if cell(runs[tight])["flips"] > 0:
            text.append(" — marginal cases that no practical tolerance settles")
        se = f"a cell's standard error is {np.sqrt(0.25 / per):.2f} at p = 0.5"
        if max_dp(mb) == max_dp(ms):
            text.append(
                f"; the largest change of a cell's probability is {max_dp(mb):.3f} at both"
                f" {_t(best)} and {_t(single)} ({round(max_dp(mb) * per)} of {per} cases; {se})"
            )
        else:
            text.append(
                f"; the largest change of a cell's probability is {max_dp(mb):.3f} at"
                f" {_t(best)} and {max_dp(ms):.3f} at {_t(single)} ({round(max_dp(mb) * per)}"
                f" and {round(max_dp(ms) * per)} of {per} cases; {se})"
            )
        if loose is not None:
            ml = runs[loose]
            text.append(
                f"; at {_t(loose)} its probability changes in {cell(ml)['cells_changed']} of"
                f" the {mb['controllers'][kind]['n_cells']} cells, by up to"
                f" {cell(ml)['max_dp']:.3f}"
            )
        text.append(".")
    text.append(
        " A study that compares cases one by one, or wants a case to agree with a single run"
        f" of the same configuration, sets `rtol = {_t(single)}`, as `examples/study_safe_map.toml`"
        " and `examples/study_layered.toml` do."
    )
    text = textwrap.fill("".join(text), 100, break_long_words=False, break_on_hyphens=False)
    return text.replace("\u00a0", " ") + "\n"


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
    from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

    rows = [r for r in data["runs"] if r["atol"] is None and not r["reference"]]
    ref = next(r for r in data["runs"] if r["reference"])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    cost = [r["mean_n_rhs"] for r in rows]  # the machine's load does not enter
    z = [r["summary"]["max_abs_z"] for r in rows]
    ax1.plot(cost, z, "o-", label="largest |Δ| of a population mean or probability")
    for r, c, y in zip(rows, cost, z, strict=True):
        ax1.annotate(f"rtol {_g(r['rtol'])}", (c, y), textcoords="offset points",
                     xytext=(5, 3), fontsize=8)  # fmt: skip
        if r["rtol"] == STUDY_RTOL:
            ax1.plot([c], [y], "o", ms=12, mfc="none", mec="C3", label="study default")
    ax1.axhline(1.0, color="0.4", ls="--", lw=0.8, label="1 Monte Carlo standard error")
    ax1.axvline(ref["mean_n_rhs"], color="0.5", ls=":", label=f"reference rtol {_g(ref['rtol'])}")
    ax1.set(xscale="log", yscale="log", ylabel="Monte Carlo standard errors",
            xlabel="right-hand-side evaluations per case (mean)",
            title=f"statistical error vs cost, {data['n_cases']} cases")  # fmt: skip
    ax1.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax1.xaxis.set_major_formatter(ScalarFormatter())
    ax1.xaxis.set_minor_formatter(NullFormatter())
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


def write(data: dict, out: Path, docs: bool, source: Path | None = None) -> None:
    """The JSON (unless it is the file given), the figure, the table on stdout and, with
    ``docs``, the block of ``docs/studies.md``."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "tolerance.json"
    if source is None or path.resolve() != source.resolve():
        path.write_text(json.dumps(data, indent=1) + "\n")
    from drillstring import plot

    for path in plot.save_figures({"tolerance": figure(data)}, out, dpi=90, palette=64):
        print(f"wrote {path}", file=sys.stderr)
    print(render_docs(data))
    print(render_verdict(data))
    if docs:
        text = DOCS.read_text()
        for block, render in ((_BLOCK, render_docs), (_VERDICT, render_verdict)):
            text, n = block.subn(lambda m, r=render: m.group(1) + r(data) + m.group(3), text)
            if n != 1:
                raise SystemExit(f"{DOCS}: expected one {block.pattern[:40]}... block, found {n}")
        new = text
        DOCS.write_text(new)
        print(f"updated {DOCS}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=1, help="timing rounds (best is kept)")
    parser.add_argument("--rtols", type=float, nargs="+", default=[1e-4, 1e-5, 1e-6, 1e-7, 1e-8])
    parser.add_argument("--reference", type=float, default=1e-10)
    parser.add_argument("--engine", choices=ENGINES, default="ensemble",
                        help="the batch engine of every run (study and map)")  # fmt: skip
    parser.add_argument("--atol-check", action="store_true",
                        help="also run with atol = rtol x 1e-3")  # fmt: skip
    parser.add_argument("--no-map", action="store_true", help="skip the safe map")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    parser.add_argument("--write-docs", action="store_true",
                        help="rewrite the table in docs/studies.md")  # fmt: skip
    parser.add_argument("--from-json", type=Path, metavar="FILE",
                        help="do not run: redraw the figure and the docs from FILE")  # fmt: skip
    args = parser.parse_args(argv)
    if args.from_json is not None:
        data = json.loads(args.from_json.read_text())
        write(data, args.out, args.write_docs, source=args.from_json)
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
                study = study_at(spec, args.cases, rtol, atol, args.engine)
                wall = run_once(study, out, args.threads)
                walls[i].append(wall)
                if k == 0:
                    frames[i] = load_study(out)
                print(f"round {k}: rtol {rtol:g} atol {atol or 1e-9:g}: {wall:.1f} s",
                      file=sys.stderr, flush=True)  # fmt: skip
        safe_map = None
        if not args.no_map:
            safe_map = map_runs(args.rtols, args.reference, args.threads, args.engine, Path(tmp))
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
        "engine": args.engine,
        "date": datetime.date.today().isoformat(),
        "version": package_version(),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python"
        f" {platform.python_version()}, load {os.getloadavg()[0]:.1f}",
        "command": cmd,
        "study_rtol": STUDY_RTOL,
        "runs": runs,
        "map": safe_map,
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
