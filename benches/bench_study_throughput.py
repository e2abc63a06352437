"""Throughput benchmark of studies (issue 5): cases per second of a Monte Carlo study of the
30 s Table 1 case with formation randomness, end to end (draws, batch engine, Parquet writes),
at 1 and 2 engine threads and on a 2-worker Dask LocalCluster (processes, one thread each).

The study is ``examples/study_formation.toml`` (closed loop, k_c, s_0, mu, zeta random, output
grid 0.01 s) with ``--cases`` cases (default 10,000) and ``--chunk-size`` (default 500). Beside
it, the batch engine alone (``_drillcore.simulate_batch`` on inputs drawn beforehand, one call
for all cases) at 1 and 2 threads -- the study's scaling from 1 to 2 threads is the engine's
diluted by its serial Python part (draws, Parquet) -- and, for scale, a Python loop calling
``_drillcore.simulate`` once per case (1 thread, full time series returned) on the first
``--loop-cases`` cases.

The machine's speed drifts between minutes, so the configurations run interleaved:
``--rounds`` rounds (default 3), each running every configuration once, a 1-thread run always
next to its 2-thread partner (which of the two goes first alternates, the order of the pairs
rotates); the table gives the median and the minimum wall time, and the 2-thread / 1-thread
throughput ratio is computed within each round from the adjacent pair. The Dask cluster is
started once (its start-up is reported, not included).

    python benches/bench_study_throughput.py
    python benches/bench_study_throughput.py --cases 2000 --rounds 5 --no-dask --json t.json
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import platform
import statistics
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


def _ratios(walls: dict[str, list[float]], one: str, two: str) -> list[float]:
    """Per-round throughput ratio of configuration ``two`` over ``one``."""
    return [w1 / w2 for w1, w2 in zip(walls[one], walls[two], strict=True)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--chunk-size", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--loop-cases", type=int, default=1000)
    parser.add_argument("--no-dask", action="store_true")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error("--rounds must be >= 1")

    spec = load_study_spec(EXAMPLE)
    study = dataclasses.replace(spec, n_cases=args.cases, chunk_size=args.chunk_size)
    labels = {
        "study1": "local, 1 engine thread",
        "study2": "local, 2 engine threads",
        "dask": "Dask LocalCluster, 2 workers x 1 thread",
        "engine1": "engine alone (simulate_batch), 1 thread",
        "engine2": "engine alone (simulate_batch), 2 threads",
    }
    walls: dict[str, list[float]] = {key: [] for key in labels}
    startup = None
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        tmp = Path(tmp)
        client = None
        if args.no_dask:
            del labels["dask"], walls["dask"]
        else:
            from distributed import Client, LocalCluster

            t0 = time.perf_counter()
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
                )
            )
            client = stack.enter_context(Client(cluster))
            client.run(lambda: __import__("drillstring.study"))  # warm the workers' imports
            startup = time.perf_counter() - t0
        runs = {
            "study1": lambda out: timed_study(study, out, threads=1),
            "study2": lambda out: timed_study(study, out, threads=2),
            "dask": lambda out: timed_study(study, out, client=client),
            "engine1": lambda out: engine_only(study, args.cases, 1),
            "engine2": lambda out: engine_only(study, args.cases, 2),
        }
        # Each 1-thread run sits next to its 2-thread partner (which goes first alternates), and
        # the groups rotate from round to round.
        groups = [("study1", "study2"), ("engine1", "engine2"), ("dask",)]
        groups = [g for g in groups if all(key in labels for key in g)]
        reference = None
        for r in range(args.rounds):
            rotated = groups[r % len(groups):] + groups[: r % len(groups)]
            for key in [k for g in rotated for k in (g if r % 2 == 0 else g[::-1])]:
                out = tmp / f"{key}-{r}"
                walls[key].append(runs[key](out))
                print(f"  round {r + 1}: {labels[key]}: {walls[key][-1]:.1f} s", file=sys.stderr)
                if key.startswith("engine"):
                    continue
                table = load_study(out)
                if reference is None:
                    reference = table
                else:  # every study run gives the same table
                    pd.testing.assert_frame_equal(reference, table, check_exact=True)
        loop = python_loop(study, args.loop_cases)

    print(
        f"{args.cases:,}-case study of {EXAMPLE.name} (30 s closed loop, dt 0.01 s, k_c, s_0,"
        f" mu, zeta random), chunk_size {args.chunk_size}, {args.rounds} interleaved rounds;"
        f" {platform.processor() or '?'}, {os.cpu_count()} CPUs"
    )
    print("| run | cases | median wall (s) | min wall (s) | cases/s (median) | ms/case |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    rows = []
    for key, label in labels.items():
        med, low = statistics.median(walls[key]), min(walls[key])
        rows.append({"run": label, "cases": args.cases, "walls": walls[key]})
        print(f"| {label} | {args.cases:,} | {med:.1f} | {low:.1f} | {args.cases / med:,.0f} |"
              f" {1e3 * med / args.cases:.2f} |")  # fmt: skip
    print(f"| Python loop over _drillcore.simulate, 1 thread | {args.loop_cases:,} | {loop:.1f} |"
          f" {loop:.1f} | {args.loop_cases / loop:,.0f} | {1e3 * loop / args.loop_cases:.2f} |")
    rows.append({"run": "python loop", "cases": args.loop_cases, "walls": [loop]})
    ratios = {
        "study, 2 / 1 threads": _ratios(walls, "study1", "study2"),
        "engine alone, 2 / 1 threads": _ratios(walls, "engine1", "engine2"),
    }
    if "dask" in walls:
        ratios["Dask / local 2 threads"] = _ratios(walls, "study2", "dask")
    for name, values in ratios.items():
        per_round = ", ".join(f"{v:.2f}" for v in values)
        print(f"throughput {name}: median {statistics.median(values):.2f} (rounds: {per_round})")
    if startup is not None:
        print(f"(Dask cluster start-up, not included: {startup:.1f} s; results identical to the"
              " local runs)")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"settings": vars(args), "rows": rows, "ratios": ratios,
                       "dask_startup_s": startup}, fh)  # fmt: skip


if __name__ == "__main__":
    main()
