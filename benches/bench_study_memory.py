"""Memory benchmark of streamed studies (issue 5): the peak resident memory of a study does not
grow with the number of cases.

Each measurement runs in its own subprocess, which reports its own peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) after the study: a baseline that only imports
the package, then summary-only Monte Carlo studies of 1,000 and 100,000 cases (same chunk
size, same formation randomness, written to Parquet in a temporary directory).

The runs are short (``--t-end``, default 2 s of simulated time instead of the paper's 30 s) so
that 100,000 cases take about a minute: memory per case in flight does not depend on the run
length, since the batch engine keeps summaries only (no time series).

    python benches/bench_study_memory.py
    python benches/bench_study_memory.py --cases 1000 100000 --t-end 2 --threads 2 --json m.json
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, resource, sys, time
from pathlib import Path
n_cases, t_end, threads, chunk, out = (int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]),
                                       int(sys.argv[4]), sys.argv[5])
from drillstring.config import preset
from drillstring.formation import LogNormal, TruncatedNormal, Uniform
from drillstring.study import Study, load_study, run_study
import dataclasses
if n_cases > 0:
    base = preset("paper_closed_loop")
    base = dataclasses.replace(base, run=dataclasses.replace(base.run, t_end=t_end, dt=0.01))
    study = Study(base=base, n_cases=n_cases, seed=1, chunk_size=chunk, distributions={
        "k_c": LogNormal(median=2.5e7, sigma=0.5),
        "mu": TruncatedNormal(mean=0.3, std=0.06, low=0.15, high=0.45),
        "zeta": Uniform(low=0.05, high=0.15)})
    t0 = time.perf_counter()
    report = run_study(study, out, threads=threads, progress=False)
    wall = time.perf_counter() - t0
    n_files = len(list(Path(out).glob("chunk-*.parquet")))
else:
    import drillstring.study  # noqa: F401  (the baseline: imports only)
    wall, n_files = 0.0, 0
rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
print(json.dumps({"n_cases": n_cases, "peak_rss_mib": rss_kib / 1024, "wall_s": wall,
                  "n_files": n_files}))
"""


def measure(n_cases: int, t_end: float, threads: int, chunk: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-c", CHILD, str(n_cases), str(t_end), str(threads), str(chunk),
               f"{tmp}/study"]  # fmt: skip
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, nargs="+", default=[1000, 100_000])
    parser.add_argument("--t-end", type=float, default=2.0, help="simulated s per case")
    parser.add_argument("--threads", type=int, default=0, help="engine threads (0: all CPUs)")
    parser.add_argument("--chunk-size", type=int, default=1000)
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()

    rows = [measure(0, args.t_end, args.threads, args.chunk_size)]
    for n in args.cases:
        t0 = time.perf_counter()
        rows.append(measure(n, args.t_end, args.threads, args.chunk_size))
        print(f"  {n} cases done in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    base = rows[0]["peak_rss_mib"]
    print(f"summary-only studies, t_end = {args.t_end:g} s, chunk_size = {args.chunk_size},"
          f" threads = {args.threads or 'all'}")  # fmt: skip
    print("| cases | peak RSS (MiB) | above import-only baseline (MiB) | wall (s) | cases/s |"
          " Parquet files |")  # fmt: skip
    print("| ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        label = "baseline (import only)" if r["n_cases"] == 0 else f"{r['n_cases']:,}"
        rate = f"{r['n_cases'] / r['wall_s']:,.0f}" if r["wall_s"] else "-"
        print(f"| {label} | {r['peak_rss_mib']:.1f} | {r['peak_rss_mib'] - base:.1f} |"
              f" {r['wall_s']:.1f} | {rate} | {r['n_files']} |")  # fmt: skip
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"settings": vars(args), "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
