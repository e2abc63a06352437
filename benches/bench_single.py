"""Single-run benchmark (issue 6): the project against scipy ``solve_ivp`` (RK45, DOP853, LSODA)
and a numba-compiled Dormand-Prince, on the same model, tolerances and events.

Cases: the 30 s Table 1 run, open loop and closed loop (Eq. 21 with the Table 1 gains), rtol
1e-6, atol 1e-9, max_step 0.05 s, outputs on a 1 ms grid, summary metrics from the outputs.
Runs are interleaved (every implementation in every round; the fast ones, below 50 ms, several
times per round, cycling through them with the order rotated) and the median wall time per
implementation is reported, so drift hits all alike.

    python benches/bench_single.py                 # everything (needs the installed wheel)
    python benches/bench_single.py --peers-only    # scipy and numba only
    python benches/bench_single.py --rounds 3 --json out.json

Ratios: ``x RK45`` = (median time of scipy RK45) / (median time of the row), likewise ``x numba``;
larger is faster. ``ns/RHS`` = wall time / RHS evaluations (all overhead included).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import statistics
import sys
import time

# Everything timed here is single-threaded; idle BLAS worker threads (numpy/scipy's OpenBLAS)
# spinning on a 2-core machine would only add noise. Set before numpy is imported.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers"))

import numba_peer  # noqa: E402
import scipy_peer  # noqa: E402

#: name -> (title, controller, parameter overrides). "impacts" is the impact / sustained-contact
#: case of docs/model.md (omega_d = 6.5 rad/s near the whirl frequency, e_0 = 0.03 m); it is not
#: run by default.
CASES = {
    "open_loop": ("30 s Table 1, open loop", "open_loop", {}),
    "lqr": ("30 s Table 1, closed loop (Eq. 21, Table 1 gains)", "lqr", {}),
    "impacts": ("30 s impact-heavy case (omega_d = 6.5, e_0 = 0.03), open loop", "open_loop",
                {"omega_d": 6.5, "e_0": 0.03}),
}
DEFAULT_CASES = ("open_loop", "lqr")
SCIPY_METHODS = ("RK45", "DOP853", "LSODA")
SETTINGS = {"t_end": 30.0, "rtol": 1e-6, "atol": 1e-9, "max_step": 0.05, "dt": 1e-3}

#: Summary metrics compared between implementations (names of the Rust ``Summary``).
METRICS = ("peak_bit_speed", "min_bit_speed", "off_bottom_fraction", "n_lift_offs",
           "n_impacts", "peak_lateral", "rms_top_torque", "peak_top_torque",
           "mean_wob_last_half", "max_table_speed_deviation", "wall_contact_fraction")


# --- the project -----------------------------------------------------------------------------


def _project_entries() -> tuple[dict, str]:
    """``({name: callable taking a Config}, description)`` for the project.

    ``"project"`` is the public API ``drillstring.simulate(config)`` (returns a ``Result``);
    ``"project (binding)"`` is the extension call underneath it,
    ``drillstring._drillcore.simulate(config.to_core_dict())`` (returns a dict), which shows
    what the Python wrapping costs. While the API does not exist only the binding is used, as
    ``"project"``. ``"project (summary only)"`` is one case of the batch engine
    (``_drillcore.simulate_batch``, one thread): the same integration and summary on the
    output grid, but no time series stored or returned. A ``Result`` derives its states and
    signals on first access, so ``"project (all outputs read)"`` also reads ``states``,
    ``signals`` and ``events``: the cost of every time series in numpy.
    """
    try:
        import drillstring
        from drillstring import config as _cfg  # noqa: F401
    except ImportError as exc:
        return {}, f"drillstring not importable ({exc})"
    where = os.path.dirname(drillstring.__file__)
    try:
        from drillstring import _drillcore
    except ImportError as exc:
        return {}, f"the extension drillstring._drillcore is not importable ({exc})"
    if not hasattr(_drillcore, "simulate"):
        return {}, "drillstring._drillcore has no simulate yet"

    def binding(c):
        return _drillcore.simulate(c.to_core_dict())

    entries = {}
    try:
        entries["project"] = drillstring.simulate

        def all_outputs(c):
            res = drillstring.simulate(c)
            res.states, res.signals, res.events  # noqa: B018 (derived on access)
            return res

        entries["project (all outputs read)"] = all_outputs
        entries["project (binding)"] = binding
        why = f"drillstring.simulate and drillstring._drillcore.simulate from {where}"
    except AttributeError:
        entries["project"] = binding
        why = f"drillstring._drillcore.simulate (binding; no drillstring.simulate yet) from {where}"
    if hasattr(_drillcore, "simulate_batch"):
        def summary_only(c):
            cols = _drillcore.simulate_batch(c.to_core_dict(), {}, 1)
            row = {k: (v[0] if len(v) else None) for k, v in cols.items()}
            stats = {k: int(row[k]) for k in ("n_rhs", "n_accepted", "n_rejected", "n_events")}
            summary = {k: row.get(k) for k in METRICS}
            failure = None if row["ok"] else f"{row['failure_kind']}: {row['failure_message']}"
            return {"stats": stats, "summary": summary, "failure": failure}

        entries["project (summary only)"] = summary_only
        why += "; summary-only runs through drillstring._drillcore.simulate_batch (1 case)"
    return entries, why


def project_available() -> tuple[bool, str]:
    """Whether the project can be run, and how."""
    entries, why = _project_entries()
    return bool(entries), why


def _get(obj, name):
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


def run_project(controller: str, t_end: float, rtol: float, atol: float, max_step: float,
                dt: float, entry: str = "project", **overrides: float) -> dict:
    """The project (``entry`` of :func:`_project_entries`), returning the peers' fields.

    Checked against ``drillstring.simulate(config) -> Result`` of commit 6846666: ``.stats``
    (``n_rhs``, ``n_accepted``, ``n_rejected``, ``n_events``) and ``.summary`` (the Rust
    ``Summary`` fields) are dicts; attributes would work too. Adjust here if the API changes.
    The timed region is the call on a ready configuration, as a user runs a case; the peers'
    timings include their (much cheaper, ~0.01 ms) setup and their outputs. Building and
    validating the ``Config`` (~0.14 ms) is not timed.
    """
    from drillstring import config as cfg

    sim = _project_entries()[0].get(entry)
    if sim is None:
        raise RuntimeError(f"{entry} is not available (see project_available())")
    c = cfg.Config.paper("open_loop" if controller == "open_loop" else "lqr")
    c = dataclasses.replace(
        c,
        params=dataclasses.replace(c.params, **overrides),
        solver=dataclasses.replace(c.solver, rtol=rtol, atol=atol, max_step=max_step),
        run=dataclasses.replace(c.run, t_end=t_end, dt=dt),
    )
    start = time.perf_counter()
    res = sim(c)
    wall = time.perf_counter() - start
    failure = _get(res, "failure")
    if failure:
        raise RuntimeError(f"project run failed: {failure}")
    stats = _get(res, "stats")
    summ = _get(res, "summary")
    summary = {k: _get(summ, k) for k in METRICS}
    return {
        "impl": entry,
        "controller": controller,
        "wall_time": wall,
        "n_rhs": _get(stats, "n_rhs"),
        "n_accepted": _get(stats, "n_accepted"),
        "n_rejected": _get(stats, "n_rejected"),
        "n_events": _get(stats, "n_events"),
        "summary": summary,
    }


# --- running ---------------------------------------------------------------------------------


def runners(peers_only: bool, methods) -> dict:
    """name -> run(case) for every implementation."""
    out = {}
    if not peers_only:
        def project_runner(entry):
            def run(case):
                _, ctrl, over = CASES[case]
                return run_project(ctrl, **SETTINGS, entry=entry, **over)

            return run

        for entry in _project_entries()[0]:
            out[entry] = project_runner(entry)

    def scipy_runner(meth):
        def run(case):
            _, ctrl, over = CASES[case]
            return scipy_peer.run_scipy(meth, controller=ctrl, **SETTINGS, **over)

        return run

    for meth in methods:
        out[f"scipy {meth}"] = scipy_runner(meth)

    def numba_run(case):
        _, ctrl, over = CASES[case]
        return numba_peer.run_numba(controller=ctrl, **SETTINGS, **over)

    out["numba DP5"] = numba_run
    return out


def measure(case: str, run: dict, rounds: int, fast_repeats: int, log) -> dict:
    """Interleaved rounds. One untimed run of each implementation first (warm caches, and tells
    the fast ones, below 50 ms, from the slow); then each round runs every slow implementation
    once and cycles ``fast_repeats`` times through the fast ones, the order rotated every time,
    so that drift and contention hit all alike."""
    names = list(run)
    last = {name: run[name](case) for name in names}
    fast = [n for n in names if last[n]["wall_time"] < 0.05]
    slow = [n for n in names if n not in fast]
    times = {n: [] for n in names}

    def once(name):
        res = run[name](case)
        times[name].append(res["wall_time"])
        last[name] = res

    for r in range(rounds):
        k = r % max(len(slow), 1)
        for name in slow[k:] + slow[:k]:
            once(name)
        for j in range(fast_repeats):
            k = (r * fast_repeats + j) % max(len(fast), 1)
            for name in fast[k:] + fast[:k]:
                once(name)
        log(f"  round {r + 1}/{rounds} done")
    out = {}
    for name in names:
        res = dict(last[name])
        res.pop("t", None)
        res.pop("states", None)
        res.pop("event_log", None)
        res["median"] = statistics.median(times[name])
        res["min"] = min(times[name])
        res["n_runs"] = len(times[name])
        out[name] = res
    return out


# --- printing --------------------------------------------------------------------------------


def _fmt_int(v):
    return "-" if v is None else f"{int(v)}"


def _fmt_ms(seconds):
    ms = seconds * 1e3
    return f"{ms:.1f}" if ms >= 100 else (f"{ms:.2f}" if ms >= 1 else f"{ms:.3f}")


def timing_table(res: dict) -> str:
    ref = res.get("scipy RK45")
    nb = res.get("numba DP5")
    head = ("| implementation | median ms | min ms | runs | x RK45 | x numba | n_rhs | rhs/RK45 "
            "| accepted | rejected | events | ns/RHS |")
    lines = [head, "|" + "---|" * 12]
    for name, r in res.items():
        x_rk = ref["median"] / r["median"] if ref else math.nan
        x_nb = nb["median"] / r["median"] if nb else math.nan
        rhs_rel = r["n_rhs"] / ref["n_rhs"] if ref and r["n_rhs"] else math.nan
        ns = r["median"] / r["n_rhs"] * 1e9 if r["n_rhs"] else math.nan
        lines.append(
            f"| {name} | {_fmt_ms(r['median'])} | {_fmt_ms(r['min'])} | {r['n_runs']} "
            f"| {x_rk:.1f} | {x_nb:.2f} | {_fmt_int(r['n_rhs'])} | {rhs_rel:.3f} "
            f"| {_fmt_int(r['n_accepted'])} | {_fmt_int(r['n_rejected'])} "
            f"| {_fmt_int(r['n_events'])} | {ns:.0f} |")
    return "\n".join(lines)


def agreement_table(res: dict) -> str:
    names = list(res)
    ref_name = "project" if "project" in res else "scipy RK45"
    head = "| metric | " + " | ".join(names) + f" | max rel. diff vs {ref_name} |"
    lines = [head, "|" + "---|" * (len(names) + 2)]
    for key in METRICS:
        vals = [res[n]["summary"].get(key) for n in names]
        ref = res[ref_name]["summary"].get(key)
        diffs = []
        for v in vals:
            if v is None or ref is None:
                continue
            scale = max(abs(ref), 1e-300)
            diffs.append(abs(v - ref) / scale if ref != 0 else abs(v - ref))
        cells = ["-" if v is None else (f"{v}" if isinstance(v, int) else f"{v:.6g}")
                 for v in vals]
        worst = f"{max(diffs):.2e}" if diffs else "-"
        lines.append(f"| {key} | " + " | ".join(cells) + f" | {worst} |")
    return "\n".join(lines)


def machine() -> str:
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numba
    import numpy
    import scipy

    return (f"{os.cpu_count()} CPUs ({cpu}), {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"scipy {scipy.__version__}, numba {numba.__version__}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--peers-only", action="store_true", help="skip the project")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument("--fast-repeats", type=int, default=10,
                    help="runs per round of implementations faster than 50 ms (default 10)")
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help=f"comma-separated, of {', '.join(CASES)} (default open_loop,lqr)")
    ap.add_argument("--methods", default=",".join(SCIPY_METHODS), help="RK45,DOP853,LSODA")
    ap.add_argument("--dt", type=float, default=SETTINGS["dt"],
                    help="output interval, s (default 1e-3; larger isolates the integration)")
    ap.add_argument("--json", help="write the results to this file")
    args = ap.parse_args(argv)

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    SETTINGS["dt"] = args.dt
    cases = [c for c in args.cases.split(",") if c]
    for case in cases:
        if case not in CASES:
            ap.error(f"unknown case {case!r}; choose from {', '.join(CASES)}")
    methods = [m for m in args.methods.split(",") if m]
    if "RK45" not in methods:
        methods.insert(0, "RK45")
    peers_only = args.peers_only
    if not peers_only:
        ok, why = project_available()
        if not ok:
            log(f"project skipped: {why} (use --peers-only to silence this)")
            peers_only = True
        else:
            log(why)
    run = runners(peers_only, methods)
    log("compiling the numba peer ...")
    t0 = time.perf_counter()
    numba_peer.warm_up()
    log(f"  {time.perf_counter() - t0:.1f} s")
    for name in run:
        if name.startswith("project"):
            run[name](cases[0])  # load the extension (and pandas) before timing

    print(f"Machine: {machine()}")
    print(f"Settings: {SETTINGS}, {args.rounds} interleaved rounds")
    print(f"numba peer RHS alone: {numba_peer.rhs_ns():.0f} ns per evaluation "
          "(compiled loop, bit on bottom)")
    results = {}
    for case in cases:
        log(f"case {case}:")
        res = measure(case, run, args.rounds, args.fast_repeats, log)
        results[case] = res
        print()
        print(f"### {CASES[case][0]}")
        print()
        print(timing_table(res))
        print()
        print(f"Summary metrics (output grid {SETTINGS['dt']:g} s):")
        print()
        print(agreement_table(res))
        sys.stdout.flush()
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine(), "settings": SETTINGS, "results": results}, f,
                      indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
