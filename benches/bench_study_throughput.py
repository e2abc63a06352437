"""Throughput benchmark of studies (issue 5): cases per second of a Monte Carlo study of the
30 s Table 1 case with formation randomness, end to end (draws, batch engine, Parquet writes),
at 1 and 2 engine threads and on a 2-worker Dask LocalCluster (processes, one thread each).

The study is ``examples/study_formation.toml`` (closed loop, k_c, s_0, mu, zeta random, output
grid 0.01 s) with ``--cases`` cases (default 10,000) and ``--chunk-size`` (default 500). The
Dask figure excludes the cluster start-up (reported separately). Beside them, for scale, a
Python loop calling ``_drillcore.simulate`` once per case (1 thread, full time series returned)
on the first ``--loop-cases`` cases, and the batch engine alone (``_drillcore.simulate_batch``
on inputs drawn beforehand, one call for all cases) at 1 and 2 threads: the study's scaling
from 1 to 2 threads is the engine's diluted by its serial Python part (draws, Parquet).

    python benches/bench_study_throughput.py
    python benches/bench_study_throughput.py --cases 2000 --json t.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from drillstring import _drillcore
from drillstring.study import load_study, load_study_spec, run_study

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "study_formation.toml"


def timed_study(study, out: Path, **kw) -> float:
    t0 = time.perf_counter()
    run_study(study, out, progress=False, **kw)
    return time.perf_counter() - t0


def python_loop(study, n: int) -> float:
    inputs = study.inputs(range(n))
    core = study.base.to_core_dict()
    t0 = time.perf_counter()
    for j in range(n):
        case = dict(core)
        for key in study.distributions:
            case[key] = float(inputs[key][j])
        _drillcore.simulate(case)
    return time.perf_counter() - t0


def engine_only(study, n: int, threads: int) -> float:
    inputs = study.inputs(range(n))
    core = study.base.to_core_dict()
    overrides = {key: np.asarray(inputs[key], dtype=float) for key in study.distributions}
    t0 = time.perf_counter()
    _drillcore.simulate_batch(core, overrides, threads)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--chunk-size", type=int, default=500)
    parser.add_argument("--loop-cases", type=int, default=1000)
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()

    spec = load_study_spec(EXAMPLE)
    study = dataclasses.replace(spec, n_cases=args.cases, chunk_size=args.chunk_size)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for threads in (1, 2):
            wall = timed_study(study, tmp / f"t{threads}", threads=threads)
            rows.append((f"local, {threads} engine thread{'s' * (threads > 1)}", args.cases, wall))
            print(f"  {rows[-1][0]}: {wall:.1f} s", file=sys.stderr)
        reference = load_study(tmp / "t1")
        pd.testing.assert_frame_equal(reference, load_study(tmp / "t2"), check_exact=True)
        startup = None
        if not args.no_dask:
            from distributed import Client, LocalCluster

            t0 = time.perf_counter()
            with (
                LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
                ) as cluster,
                Client(cluster) as client,
            ):
                client.run(lambda: __import__("drillstring.study"))  # warm the workers' imports
                startup = time.perf_counter() - t0
                wall = timed_study(study, tmp / "dask", client=client)
            rows.append(("Dask LocalCluster, 2 workers x 1 thread", args.cases, wall))
            print(f"  {rows[-1][0]}: {wall:.1f} s", file=sys.stderr)
            pd.testing.assert_frame_equal(reference, load_study(tmp / "dask"), check_exact=True)
        wall = python_loop(study, args.loop_cases)
        rows.append(("Python loop over _drillcore.simulate, 1 thread", args.loop_cases, wall))
        for threads in (1, 2):
            wall = engine_only(study, args.cases, threads)
            label = f"engine alone (simulate_batch), {threads} thread{'s' * (threads > 1)}"
            rows.append((label, args.cases, wall))
            print(f"  {label}: {wall:.1f} s", file=sys.stderr)

    print(
        f"{args.cases:,}-case study of {EXAMPLE.name} (30 s closed loop, dt 0.01 s, k_c, s_0,"
        f" mu, zeta random), chunk_size {args.chunk_size}; {platform.processor() or '?'},"
        f" {os.cpu_count()} CPUs"
    )
    print("| run | cases | wall (s) | cases/s | ms/case |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for label, n, wall in rows:
        print(f"| {label} | {n:,} | {wall:.1f} | {n / wall:,.0f} | {1e3 * wall / n:.2f} |")
    if startup is not None:
        print(f"(Dask cluster start-up, not included: {startup:.1f} s; results identical to the"
              " local runs)")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"settings": vars(args), "rows": rows, "dask_startup_s": startup}, fh)


if __name__ == "__main__":
    main()
