"""The ``drillstring`` command line.

Exit codes (for scripts):

== =====================================================================================
0  success
1  unexpected internal error (a bug; ``--debug`` shows the traceback)
2  bad usage or configuration: unknown option, missing/unreadable file, TOML syntax,
   a value out of range or an unknown key, an output path that cannot be written, an
   unreachable scheduler, a study directory in use or holding another study (one line on
   stderr naming the field or argument; long values shortened)
3  an integration did not reach its end time (time, where there is one, and cause on stderr;
   the summary up to the failure is still printed and the figures still written)
130 interrupted (Ctrl-C); a study is left resumable
== =====================================================================================

``docs/limits.md`` lists the limits and failure modes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import re
import sys
import tempfile
import time
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config, load, preset
from .errors import MAX_SHOWN, ConfigError, FileFormatError, StudyError, shorten

__all__ = ["main", "EXIT_OK", "EXIT_ERROR", "EXIT_USAGE", "EXIT_FAILURE", "EXIT_INTERRUPTED"]

EXIT_OK = 0
EXIT_ERROR = 1
EXIT_USAGE = 2
EXIT_FAILURE = 3
EXIT_INTERRUPTED = 130

#: Longest error line written, characters (values in it are shortened first).
_MAX_LINE = 400
#: Resolution of raster figures accepted by ``--dpi``, dots per inch.
DPI_RANGE = (10.0, 600.0)

PRESETS = ("paper", "paper_open_loop", "paper_closed_loop", "paper_fig6", "paper_fig6_closed_loop")

_PROG = "drillstring"

_EPILOG = f"""\
examples:
  drillstring paper --out out/paper          the paper's open- and closed-loop cases + figures
  drillstring simulate examples/paper_closed_loop.toml --plot figs/ --out run.parquet
  drillstring simulate paper --t-end 10      a preset instead of a file
  drillstring lqr paper                      LQR gains vs Table 1, closed-loop eigenvalues
  drillstring info my_rig.toml               Appendix A quantities, critical frequencies
  drillstring compare --paper --out cmp/     open loop, PI, torque feedback, LQR, LQR+observer
  drillstring compare a.toml b.toml          any configurations side by side
  drillstring study examples/study_formation.toml --out runs/formation   Monte Carlo
  drillstring map examples/study_safe_map.toml --out runs/map   safe (omega_d, F_0) map

CONFIG is a TOML file (see examples/) or a preset: {", ".join(PRESETS)}.

exit codes: 0 ok, 2 bad usage or configuration, 3 integration failure, 1 internal error.
"""


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Wraps one-paragraph descriptions to the terminal; keeps multi-line text (the examples
    of the epilogs) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" in text:
            return super()._fill_text(text, width, indent)
        return argparse.HelpFormatter._fill_text(self, text, width, indent)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (naming the argument, the value
    shortened) pointing at ``--help``, with exit code 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(
            EXIT_USAGE,
            f"{self.prog}: error: {shorten(message, _MAX_LINE)} (see {self.prog} --help)\n",
        )


class _UsageError(Exception):
    """A bad command line or output path: exit code 2 with this message."""


# --- helpers ------------------------------------------------------------------------------------


def _config(arg: str) -> Config:
    """A preset name or a TOML file."""
    if arg in PRESETS and not Path(arg).is_file():
        return preset(arg)
    path = Path(arg)
    try:
        exists = path.exists() or path.is_symlink()  # a dangling link: read_toml says why
    except OSError:  # a name too long, ...: read_toml says why
        exists = True
    if not exists:
        raise ConfigError(
            f"no configuration file {shorten(arg)!r} (CONFIG is a TOML file or one of the"
            f" presets {', '.join(PRESETS)})"
        )
    return load(path)  # refuses directories, FIFOs, devices, bad bytes (tomlio)


#: ``scheme:/`` at the start of a path: a URL (``s3://bucket/x``; ``Path`` folds the ``//``).
#: Two letters at least, so that a drive letter (``C:/``) is not one.
_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]+:/")


def reject_url(path: str | Path, option: str) -> None:
    """Refuse an output path that is a URL (``s3://bucket/x``, ``file:///tmp/x``): outputs go
    to local files only, and ``Path`` would silently make a local directory ``s3:/bucket/x``
    of it. Raises :class:`ConfigError` naming ``option``."""
    match = _URL.match(str(path))
    if match:
        scheme = match.group(0).split(":")[0]
        raise ConfigError(
            f"{option} {shorten(str(path))!r} is a URL ({scheme}://...): outputs are written to"
            " local paths only (object stores are not supported); give a local path",
            field=option,
            value=str(path),
            allowed="a local file system path",
        )


def output_dir(path: str | Path, option: str) -> Path:
    """Create directory ``path`` (an output argument such as ``--out``) if needed and check
    that a file can be written in it, before any computation. Raises :class:`ConfigError`
    naming ``option`` (a URL, :func:`reject_url`, too)."""
    reject_url(path, option)
    path = Path(path)
    shown = shorten(str(path))
    try:
        if path.exists() and not path.is_dir():
            raise ConfigError(f"{option} {shown!r} is a file, not a directory", field=option)
        blocker = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
        if blocker is not None:
            raise ConfigError(
                f"{option} {shown!r}: {shorten(str(blocker))!r} is a file, not a directory",
                field=option,
            )
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise ConfigError(
            f"{option} {shown!r}: cannot write there ({exc.strerror or exc})", field=option
        ) from None
    return path


def _is_dir(path: Path) -> bool:
    try:
        return path.is_dir()
    except OSError:  # e.g. a name too long: output_dir says why
        return False


def output_file(path: str | Path, option: str) -> Path:
    """Check that file ``path`` can be written (its directory is created), before any
    computation; raises :class:`ConfigError` naming ``option`` (a URL, :func:`reject_url`,
    too)."""
    reject_url(path, option)
    path = Path(path)
    if _is_dir(path):
        raise ConfigError(
            f"{option} {shorten(str(path))!r} is a directory, not a file name", field=option
        )
    output_dir(path.parent, f"{option} (its directory)")
    try:
        if not path.exists():  # the name itself (too long, ...): create it and take it back
            with open(path, "xb"):
                pass
            path.unlink()
        elif not os.access(path, os.W_OK):
            raise PermissionError(13, "Permission denied")
    except OSError as exc:
        raise ConfigError(
            f"{option} {shorten(str(path))!r}: cannot write there ({exc.strerror or exc})",
            field=option,
        ) from None
    return path


def _with_t_end(cfg: Config, t_end: float | None) -> Config:
    if t_end is None:
        return cfg
    try:
        run = dataclasses.replace(cfg.run, t_end=t_end, dt=min(cfg.run.dt, t_end))
    except ConfigError as exc:
        raise exc.with_prefix("--t-end (run)") from None
    return dataclasses.replace(cfg, run=run)


def _formats(text: str) -> list[str]:
    formats = [f.strip().lower().lstrip(".") for f in text.split(",") if f.strip()]
    allowed = ("png", "pdf", "svg")
    bad = [f for f in formats if f not in allowed]
    if bad or not formats:
        raise argparse.ArgumentTypeError(
            f"unsupported figure format {','.join(bad) or text!r}: allowed a comma-separated"
            f" list of {', '.join(allowed)}"
        )
    return formats


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {shorten(text)!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(
            f"must be a positive number of seconds, got {shorten(text)!r}"
        )
    return value


def _dpi(text: str) -> float:
    lo, hi = DPI_RANGE
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {shorten(text)!r}") from None
    if not lo <= value <= hi:  # NaN fails too
        raise argparse.ArgumentTypeError(
            f"{shorten(text)!r} is out of range: allowed {lo:g} to {hi:g} dots per inch"
        )
    return value


def _fmt(value: Any) -> str:
    """A number for a table: 5 significant digits, no exponent between 1e-3 and 1e7."""
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "-"
        if v == 0.0:
            return "0"
        if v.is_integer() and abs(v) < 1e7:
            return str(int(v))
        if 1e-3 <= abs(v) < 1e7:
            return np.format_float_positional(
                v, precision=5, unique=False, fractional=False, trim="-"
            )
        return f"{v:.3e}"
    return str(value)


def _table(rows: Sequence[Sequence[str]], header: Sequence[str], align: str = "") -> str:
    """A plain-text table; ``align`` has one letter per column, ``l`` or ``r`` (default: the
    first column left, the others right)."""
    ncol = len(header)
    align = (align or "l" + "r" * (ncol - 1)).ljust(ncol, "r")
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(ncol)]

    def line(cells: Sequence[str], head: bool = False) -> str:
        out = []
        for c, w, a in zip(cells, widths, align, strict=True):
            out.append(str(c).ljust(w) if a == "l" or head else str(c).rjust(w))
        return "  ".join(out).rstrip()

    lines = [line(header, head=True), "  ".join("-" * w for w in widths)]
    lines += [line(row) for row in rows]
    return "\n".join(lines)


class _Progress:
    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet

    def __call__(self, message: str) -> None:
        if not self.quiet:
            print(message, file=sys.stderr, flush=True)


def _write_figures(write, what: str, progress: _Progress) -> Any:
    """Run ``write()`` (which saves figures), mapping OS errors to a usage error."""
    start = time.perf_counter()
    try:
        out = write()
    except OSError as exc:
        raise _UsageError(f"cannot write {what}: {exc.strerror or exc}") from None
    progress(f"wrote {what} ({time.perf_counter() - start:.1f} s)")
    return out


def _failure_line(label: str, res) -> str:
    """``<label>: integration failed at t = ... s (<kind>): <cause>``; a failure before the
    first step (an initial state that is not finite, ...) has no time."""
    from .result import failure_time

    f = res.failure
    message = str(f.get("message", "")).removeprefix("integration failed: ")
    cause = shorten(message, 200)
    return f"{label}: integration failed {failure_time(f)} ({f.get('kind')}): {cause}"


# --- simulate -----------------------------------------------------------------------------------


def _cmd_simulate(args: argparse.Namespace) -> int:
    import drillstring as ds

    from . import plot
    from .compare import METRIC_UNITS, summary_table

    cfg = _with_t_end(_config(args.config), args.t_end)
    if args.out is not None:
        output_file(args.out, "--out")
    if args.plot is not None:
        output_dir(args.plot, "--plot")
    start = time.perf_counter()
    res = ds.simulate(cfg)
    elapsed = time.perf_counter() - start
    table = summary_table({"run": res})
    row = table.loc["run"]
    if args.json:
        print(
            json.dumps(
                _jsonable(
                    {
                        "config": args.config,
                        "ok": res.ok,
                        "failure": res.failure,
                        "summary": {k: row[k] for k in (*METRIC_UNITS, "stick_slip", "bit_bounce")},
                        "stats": dict(res.stats),
                        "elapsed_s": elapsed,
                    }
                ),
                indent=2,
                allow_nan=False,  # strict JSON: NaN and infinities are null (_jsonable)
            )
        )
    else:
        print(f"{args.config}: {plot.case_title(cfg)}")
        print(
            f"t_end = {cfg.run.t_end:g} s, {len(res.t)} samples, {elapsed * 1e3:.0f} ms;"
            f" {_stats_line(res)}"
        )
        print()
        rows = [(m, _fmt(row[m]), METRIC_UNITS[m]) for m in METRIC_UNITS]
        rows += [
            ("stick_slip", _fmt(row["stick_slip"]), ""),
            ("bit_bounce", _fmt(row["bit_bounce"]), ""),
        ]
        print(_table(rows, ("metric", "value", "unit"), "lrl"))
        print(f"\nstatus: {row['status']}")
    progress = _Progress(args.quiet or args.json)
    if args.out is not None:
        _write_figures(lambda: res.save(args.out), f"result {args.out}", progress)
    if args.plot is not None:
        _write_figures(
            lambda: plot.plot_run(res, args.plot, formats=args.format, dpi=args.dpi),
            f"figures to {args.plot}/",
            progress,
        )
    if not res.ok:
        print(f"{_PROG}: {_failure_line(args.config, res)}", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def _jsonable(value: Any) -> Any:
    """``value`` as strict JSON data (RFC 8259 has no NaN or infinity): numpy scalars as
    Python ones, a number that is not finite (NaN: undefined, e.g. a metric of a run without
    samples; +-inf) as ``None`` (null), tables and lists element by element."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _stats_line(res) -> str:
    s = res.stats
    return (
        f"{s.get('n_accepted', 0)} steps ({s.get('n_rejected', 0)} rejected),"
        f" {s.get('n_rhs', 0)} RHS evaluations, {len(res.events)} events"
    )


# --- lqr ----------------------------------------------------------------------------------------


def _cmd_lqr(args: argparse.Namespace) -> int:
    from .lqr import TABLE1_GAINS, TABLE1_Q, TABLE1_R, closed_loop_eigenvalues, design

    cfg = _config(args.config)
    q = tuple(args.q) if args.q is not None else TABLE1_Q
    r = args.r if args.r is not None else TABLE1_R
    if any(not math.isfinite(v) or v < 0 for v in q):
        raise _UsageError(f"--q: weights must be finite and >= 0, got {list(q)}")
    if not (math.isfinite(r) and r > 0):
        raise _UsageError(f"--r: the input weight must be finite and > 0, got {r}")
    try:
        gains = design(cfg.params, q, r)
    except ValueError as exc:
        raise _UsageError(str(exc)) from None
    p = cfg.params
    print(f"{args.config}: LQR on the reduced model (Eqs. 18-20), ω_d = {p.omega_d:g} rad/s")
    print(
        "state z = (φ - φ_rt, φ_rt - ω_d t, dφ_rt/dt - ω_d, dφ/dt - ω_d, I),"
        " u = V_c - K_m n ω_d = -K z (Eq. 21)"
    )
    print(
        f"weights Q = diag({', '.join(f'{v:g}' for v in q)}), R = {r:g}"
        + ("  (docs/model.md)" if q == TABLE1_Q and r == TABLE1_R else "")
    )
    print()
    units = ("V/rad", "V/rad", "V s/rad", "V s/rad", "V/A")
    header = ["gain", "designed", "Table 1", "difference", "unit"]
    configured = cfg.controller.gains
    show_configured = configured is not None and tuple(configured) != TABLE1_GAINS
    if show_configured:
        header.insert(3, "configured")
    rows = []
    for i, (k, k1, u) in enumerate(zip(gains, TABLE1_GAINS, units, strict=True)):
        row = [
            f"K{i + 1}",
            _fmt(float(k)),
            _fmt(k1),
            f"{round(100 * (k - k1) / abs(k1), 1) + 0.0:+.1f} %",
            u,
        ]
        if show_configured:
            row.insert(3, _fmt(configured[i]))
        rows.append(row)
    print(_table(rows, header, "l" + "r" * (len(header) - 2) + "l"))
    worst = max(abs(k - k1) / abs(k1) for k, k1 in zip(gains, TABLE1_GAINS, strict=True))
    print(f"\nlargest difference from Table 1: {100 * worst:.1f} %")
    print("\nclosed-loop eigenvalues of the reduced model, 1/s:")
    cases = [("designed", gains), ("Table 1", TABLE1_GAINS)]
    if show_configured:
        cases.append(("configured", configured))
    for name, k in cases:
        eig = np.sort_complex(closed_loop_eigenvalues(p, k))
        stable = bool(np.all(eig.real < 0))
        text = ", ".join(_complex(e) for e in eig)
        verdict = "all in the left half-plane" if stable else "UNSTABLE"
        print(f"  {name:<10} {text}  ({verdict})")
    if args.toml:
        print('\n[controller]\nkind = "lqr"')
        print("gains = [" + ", ".join(f"{float(k):.6g}" for k in gains) + "]")
    return EXIT_OK


def _complex(z: complex) -> str:
    if abs(z.imag) < 1e-9 * max(1.0, abs(z.real)):
        return f"{z.real:.4g}"
    return f"{z.real:.4g}{z.imag:+.4g}j"


# --- info ---------------------------------------------------------------------------------------

#: Appendix A quantities: core name -> (symbol, unit, meaning).
_DERIVED_UNITS = {
    "i_a": ("I_A", "m^4", "area moment of inertia of the collars"),
    "i_p": ("I_p", "m^4", "polar moment of inertia of the drill pipe"),
    "shear_modulus": ("G", "Pa", "shear modulus E / (2 (1 + nu))"),
    "j": ("J", "kg m^2", "drillstring mass moment of inertia (A.1)"),
    "m": ("m", "kg", "effective mass of the collars (A.2)"),
    "m_f": ("m_f", "kg", "added fluid mass (A.3)"),
    "m_lat": ("m + m_f", "kg", "lateral mass"),
    "k_0": ("k_0", "N/m", "bending stiffness k at zero WOB and TOB (A.4)"),
    "k_tob": ("pi^3/(2 l_1^2)", "1/m^2", "TOB coefficient of k (A.4)"),
    "k_wob": ("pi^2/(2 l_1)", "1/m", "WOB coefficient of k (A.4)"),
    "k_t": ("k_T", "N m/rad", "torsional stiffness (A.5)"),
    "c_h": ("c_h", "N s^2/m^2", "hydrodynamic damping (A.6)"),
    "c_v": ("c_v", "N m s", "viscous damping (A.7)"),
    "m_a": ("m_a", "kg", "effective axial mass (A.8)"),
    "k_a": ("k_a", "N/m", "effective axial stiffness (A.9)"),
    "clearance": ("c", "m", "radial clearance (d_h - d_o) / 2"),
    "r_collar": ("R", "m", "collar radius d_o / 2"),
    "r_h": ("r_h", "m", "bit radius d_h / 2"),
    "rop": ("ROP", "m/s", "rate of penetration (Eq. 13)"),
    "delta_c": ("delta_c", "m", "depth of cut per revolution (Eq. 12)"),
    "tob_cutting": ("zeta sqrt(r_h delta_c)", "m", "cutting term of the TOB (Eq. 11)"),
    "j_drive": ("J_rt + n^2 J_m", "kg m^2", "drive inertia at the table (Eq. 4)"),
    "n_k_m": ("n K_m", "N m/A", "motor torque constant at the table"),
}

#: Critical frequencies: core key -> (label, paper value in rad/s, Section 4).
_FREQUENCIES = {
    "omega_axial": ("axial", 3.97),
    "omega_torsional": ("torsional", 1.3),
    "omega_whirl": ("whirl (bending)", 6.65),
    "omega_axial_contact": ("axial with the bit in contact", 26.3),
}


def _cmd_info(args: argparse.Namespace) -> int:
    import drillstring as ds

    from .display import case_title
    from .params import Params

    cfg = _config(args.config)
    d = ds.derived(cfg)
    p = cfg.params
    print(f"{args.config}: {case_title(cfg)}")
    print(
        f"controller {cfg.controller.kind}, wall model {cfg.wall.model}, TOB model"
        f" {cfg.model.tob_model}, t_end = {cfg.run.t_end:g} s, dt = {cfg.run.dt:g} s"
    )
    print("\nAppendix A and operating point:")
    rows = []
    for key, value in d.items():
        if key in _FREQUENCIES:
            continue
        symbol, unit, meaning = _DERIVED_UNITS.get(key, (key, "", ""))
        rows.append((symbol, _fmt(value), unit, meaning))
    print(_table(rows, ("quantity", "value", "unit", "meaning"), "lrll"))
    table1 = p == Params.table1()
    print(f"\ncritical frequencies (rad/s), desired speed ω_d = {p.omega_d:g} rad/s:")
    header = ["mode", "ω [rad/s]", "ω [rpm]", "ω_d / ω"]
    if table1:
        header.append("paper (Section 4)")
    rows = []
    for key, (label, paper_value) in _FREQUENCIES.items():
        if key not in d:
            continue
        w = float(d[key])
        row = [label, _fmt(w), _fmt(w * 60 / (2 * math.pi)), f"{p.omega_d / w:.2f}"]
        if table1:
            row.append(_fmt(paper_value))
        rows.append(row)
    print(_table(rows, header))
    return EXIT_OK


# --- paper and compare --------------------------------------------------------------------------


def _print_comparison(table, file=None) -> None:
    from .compare import METRIC_UNITS

    file = file or sys.stdout
    labels = list(table.index)
    rows = [
        (m, *(_fmt(table.loc[label, m]) for label in labels), METRIC_UNITS[m]) for m in METRIC_UNITS
    ]
    for extra in ("stick_slip", "bit_bounce"):
        rows.append((extra, *(_fmt(table.loc[label, extra]) for label in labels), ""))
    print(_table(rows, ("metric", *labels, "unit"), "l" + "r" * len(labels) + "l"), file=file)
    for label in labels:
        if table.loc[label, "status"] != "ok":
            print(f"\n{label}: {table.loc[label, 'status']}", file=file)


def _cmd_paper(args: argparse.Namespace) -> int:
    from . import plot
    from .compare import run_configs

    progress = _Progress(args.quiet)
    fig6 = args.reading == "fig6"
    names = ("paper_fig6", "paper_fig6_closed_loop") if fig6 else ("paper_open_loop",
                                                                   "paper_closed_loop")
    configs = {
        "open loop": _with_t_end(preset(names[0]), args.t_end),
        "LQR (Table 1 gains)": _with_t_end(preset(names[1]), args.t_end),
    }
    if args.out is not None:
        output_dir(args.out, "--out")
    cmp = run_configs(configs, progress)
    print(f"The paper's Table 1 case, ω_d = 11.6 rad/s, F_0 = 100 kN, {_t_end(configs)} s:")
    print("open loop = Figs. 2-6 (V_c = K_m n ω_d), LQR = Figs. 7-11 (Eq. 21, Table 1 gains)")
    if fig6:
        print(
            "Fig. 6 reading: friction arm 2 r_h/3 (flat bit) in Eq. 11 and the drag (A.6) with the"
            " collar radius d_o/2.\nA qualitative reproduction of the open-loop wall impacts of"
            " Fig. 6, not agreement with the paper's numbers."
        )
    print()
    _print_comparison(cmp.table)
    _verdicts(cmp.table)
    if args.out is None:
        progress("no figures written: add --out DIR for both figure sets and the comparison")
    if args.out is not None:
        out = Path(args.out)
        for label, sub in zip(configs, ("open_loop", "closed_loop"), strict=True):
            res = cmp.results[label]
            _write_figures(
                lambda res=res, sub=sub: plot.plot_run(res, out / sub, args.format, dpi=args.dpi),
                f"figures to {out / sub}/",
                progress,
            )
        title = "Table 1: open loop (Figs. 2-6) vs LQR state feedback (Figs. 7-11)"
        if fig6:
            title += "\nFig. 6 reading (arm 2 r_h/3, c_h with d_o/2): qualitative reproduction"
        fig = plot.compare_figure(cmp.results, title=title)
        _write_figures(
            lambda: plot.save_figures({"compare": fig}, out, args.format, dpi=args.dpi),
            f"comparison figure to {out}/",
            progress,
        )
    return _failures(cmp)


def _t_end(configs) -> str:
    values = {c.run.t_end for c in configs.values()}
    return "/".join(f"{v:g}" for v in sorted(values))


def _verdicts(table) -> None:
    print()
    for label in table.index:
        row = table.loc[label]
        if row["status"].startswith("not available"):
            continue
        stick = (
            f"stick-slip (bit below 0.1 rad/s {100 * row['stick_fraction']:.1f} % of the time)"
            if row["stick_slip"]
            else "no stick-slip (bit never below 0.1 rad/s)"
        )
        stick += (
            f", bit speed {row['min_bit_speed']:.2f} to {row['peak_bit_speed']:.1f} rad/s,"
            f" std {row['bit_speed_std_last_half']:.2f} rad/s over the second half"
        )
        bounce = (
            f"bit bounce ({int(row['n_lift_offs'])} lift-offs, off bottom"
            f" {100 * row['off_bottom_fraction']:.1f} % of the time)"
            if row["bit_bounce"]
            else "no bit bounce"
        )
        impacts = int(row["n_impacts"])
        print(
            f"{label}: {stick}; {bounce}; {impacts} wall impact{'s' * (impacts != 1)};"
            f" peak r = {100 * row['peak_lateral']:.1f} cm"
        )


def _failures(cmp) -> int:
    failed = [label for label, res in cmp.results.items() if not res.ok]
    for label in failed:
        print(f"{_PROG}: {_failure_line(label, cmp.results[label])}", file=sys.stderr)
    return EXIT_FAILURE if failed else EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from . import plot
    from .compare import compare_controllers, run_configs

    progress = _Progress(args.quiet)
    if args.paper and args.configs:
        raise _UsageError("compare: give CONFIG files/presets or --paper, not both")
    if not args.paper and not args.configs:
        raise _UsageError("compare: give one or more CONFIG files/presets, or --paper")
    configs = {}
    for arg in args.configs:
        cfg = _with_t_end(_config(arg), args.t_end)
        label = Path(arg).stem if arg not in PRESETS else arg
        base, i = label, 2
        while label in configs:
            label, i = f"{base}#{i}", i + 1
        configs[label] = cfg
    if args.out is not None:
        output_dir(args.out, "--out")
    if args.paper:
        cmp = compare_controllers(t_end=args.t_end, progress=progress)
        print(
            f"Controller comparison on the Table 1 case, ω_d = 11.6 rad/s, F_0 = 100 kN,"
            f" {args.t_end or 30:g} s, default gains\n"
        )
    else:
        cmp = run_configs(configs, progress)
    _print_comparison(cmp.table)
    _verdicts(cmp.table)
    if args.out is not None:
        out = Path(args.out)
        if cmp.results:
            fig = cmp.figure()
            _write_figures(
                lambda: plot.save_figures({"compare": fig}, out, args.format, dpi=args.dpi),
                f"comparison figure to {out}/",
                progress,
            )
        _write_figures(
            lambda: _save_csv(cmp.table, out / "compare.csv"),
            f"table to {out / 'compare.csv'}",
            progress,
        )
    return _failures(cmp)


def _save_csv(table, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(path)


# --- parser -------------------------------------------------------------------------------------


#: Commands implemented in other modules, imported only when chosen (they pull in pyarrow and
#: friends): name -> (module, function adding the arguments, main(args) -> exit code, help,
#: description).
_EXTERNAL = {
    "study": (
        "drillstring.study",
        "add_study_arguments",
        "study_main",
        "Monte Carlo study over formation randomness (resumable)",
        "Run (or resume) a Monte Carlo study over formation randomness described by a TOML"
        " specification; results are chunked Parquet files in the output directory"
        " (see drillstring.study).",
    ),
    "map": (
        "drillstring.safemap",
        "add_map_arguments",
        "map_main",
        "safe operating map over (omega_d, F_0)",
        "Sweep the desired speed and the applied WOB with Monte Carlo over the formation for"
        " each controller; write the probabilities of stick-slip, bit bounce and wall impact"
        " per point and their heat maps (see drillstring.safemap).",
    ),
    "fmu": (
        "drillstring.fmu",
        "add_fmu_arguments",
        "fmu_main",
        "package the plant as an FMI 2.0 Co-Simulation FMU",
        "Write an FMU (FMI 2.0 Co-Simulation) of the configuration: input the motor voltage"
        " v_c, outputs the measurements, r and the event counters, parameters every plant key"
        " with the configuration's values as start values (see docs/fmu.md).",
    ),
}


def _add_external(sub, name: str, parents: list, chosen: str | None) -> None:
    module_name, add, main_name, help_line, description = _EXTERNAL[name]
    p = sub.add_parser(name, parents=parents, help=help_line, description=description,
                       formatter_class=_Formatter)  # fmt: skip
    if chosen != name:
        return  # not parsed: only the chosen subcommand's arguments are needed
    try:
        import importlib

        module = importlib.import_module(module_name)
        getattr(module, add)(p)
        command_main = getattr(module, main_name)
    except (ImportError, AttributeError) as exc:
        reason = f"{type(exc).__name__}: {exc}"
        p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)

        def unavailable(args: argparse.Namespace) -> int:
            raise _UsageError(
                f"drillstring {name} is not available in this installation ({reason})"
            )

        p.set_defaults(func=unavailable)
        return
    p.set_defaults(func=command_main)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser (exposed for documentation and tests). ``argv`` is only looked at
    for which external command (``study``, ``map``) to import."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-q", "--quiet", action="store_true", help="no progress messages on stderr")
    common.add_argument(
        "--debug", action="store_true", help="show the Python traceback of an internal error"
    )
    figures = argparse.ArgumentParser(add_help=False)
    figures.add_argument(
        "--format",
        type=_formats,
        default=["png"],
        metavar="FMT[,FMT]",
        help="figure formats: png, pdf, svg (default png)",
    )
    figures.add_argument(
        "--dpi",
        type=_dpi,
        default=110.0,
        help=f"resolution of raster figures, {DPI_RANGE[0]:g} to {DPI_RANGE[1]:g} dots per inch"
        " (default 110)",
    )
    t_end = argparse.ArgumentParser(add_help=False)
    t_end.add_argument(
        "--t-end",
        type=_positive_float,
        metavar="SECONDS",
        help="simulated time, overriding run.t_end of the configuration",
    )

    parser = _Parser(
        prog=_PROG,
        description="Coupled axial, lateral and torsional vibrations of an actively controlled"
        " drillstring (the lumped model of 'Fully coupled vibrations of actively controlled"
        " drillstrings', integrated in Rust).",
        epilog=_EPILOG,
        formatter_class=_Formatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    raw = _Formatter

    p = sub.add_parser(
        "simulate",
        parents=[common, figures, t_end],
        formatter_class=raw,
        help="run one configuration, print its summary",
        description="Run one configuration and print its summary metrics and integrator"
        " statistics. Exit code 3 (with the time and cause on stderr) if the integration did"
        " not reach t_end; the summary of the part computed is still printed.",
        epilog="examples:\n  drillstring simulate paper_closed_loop\n"
        "  drillstring simulate examples/paper_open_loop.toml --plot figs/ --format png,pdf\n"
        "  drillstring simulate my_rig.toml --out run.parquet --json",
    )
    p.add_argument("config", metavar="CONFIG", help=f"TOML file or preset ({', '.join(PRESETS)})")
    p.add_argument(
        "--plot",
        metavar="DIR",
        help="write the paper's figure set (speeds, wob, torque, axial, lateral,"
        " overview) into DIR",
    )
    p.add_argument(
        "--out",
        metavar="RESULT.parquet",
        help="save the result (time series, events, summary, config) as Parquet;"
        " load it with drillstring.Result.load",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the summary as JSON instead (strict JSON: a non-finite number is null)",
    )
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser(
        "lqr",
        parents=[common],
        formatter_class=raw,
        help="design the LQR of Eq. 21, compare with Table 1",
        description="Design the LQR state feedback of Eq. 21 on the reduced model (Eqs. 18-20)"
        " for the configuration's parameters, with the weights of docs/model.md"
        " Q = diag(50, 100, 75, 300, 1e-4), R = 1 unless given; print the gains against"
        " Table 1 and the closed-loop eigenvalues.",
        epilog="examples:\n  drillstring lqr paper\n"
        "  drillstring lqr my_rig.toml --q 50 100 75 300 1e-4 --r 2 --toml",
    )
    p.add_argument("config", metavar="CONFIG", help=f"TOML file or preset ({', '.join(PRESETS)})")
    p.add_argument(
        "--q",
        type=float,
        nargs=5,
        metavar=("Q1", "Q2", "Q3", "Q4", "Q5"),
        help="diagonal state weights (default 50 100 75 300 1e-4)",
    )
    p.add_argument("--r", type=float, metavar="R", help="input weight, 1/V^2 (default 1)")
    p.add_argument(
        "--toml",
        action="store_true",
        help="also print a [controller] table with the designed gains",
    )
    p.set_defaults(func=_cmd_lqr)

    p = sub.add_parser(
        "info",
        parents=[common],
        formatter_class=raw,
        help="derived parameters and critical frequencies",
        description="Print the Appendix A lumped parameters, ROP and depth of cut, and the"
        " critical frequencies (axial, torsional, whirl, axial in contact) against ω_d.",
        epilog="example:\n  drillstring info examples/paper_open_loop.toml",
    )
    p.add_argument("config", metavar="CONFIG", help=f"TOML file or preset ({', '.join(PRESETS)})")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser(
        "paper",
        parents=[common, figures, t_end],
        formatter_class=raw,
        help="the paper's open- and closed-loop cases with figures",
        description="Run the paper's Table 1 case open loop (Figs. 2-6) and with the Table 1"
        " LQR gains (Figs. 7-11), print their summaries and, with --out, write both figure"
        " sets (DIR/open_loop/, DIR/closed_loop/) and the comparison DIR/compare.png.",
        epilog="examples:\n  drillstring paper --out out/paper\n"
        "  drillstring paper --reading fig6 --out out/fig6",
    )
    p.add_argument("--out", metavar="DIR", help="directory for the figures")
    p.add_argument(
        "--reading",
        choices=("default", "fig6"),
        default="default",
        help="default: the documented readings; fig6: the flat-bit friction arm and the drag"
        " with the collar radius (presets paper_fig6, paper_fig6_closed_loop), a qualitative"
        " reproduction of the open-loop wall impacts of Fig. 6",
    )
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser(
        "compare",
        parents=[common, figures, t_end],
        formatter_class=raw,
        help="compare controllers or configurations",
        description="Run several configurations and print their summary metrics side by side;"
        " with --paper, the controllers open loop, PI speed loop, torque feedback, LQR and LQR"
        " with the bit-speed observer on the Table 1 case (a controller the installed core"
        " does not support is listed as not available). With --out, write DIR/compare.png and"
        " DIR/compare.csv.",
        epilog="examples:\n  drillstring compare --paper --out cmp/\n"
        "  drillstring compare paper_open_loop paper_closed_loop my_rig.toml",
    )
    p.add_argument(
        "configs", metavar="CONFIG", nargs="*", help=f"TOML files or presets ({', '.join(PRESETS)})"
    )
    p.add_argument("--paper", action="store_true", help="the five controllers on the Table 1 case")
    p.add_argument("--out", metavar="DIR", help="directory for the figure and the CSV table")
    p.set_defaults(func=_cmd_compare)

    chosen = next((a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")),
                  None)  # fmt: skip
    for name in _EXTERNAL:
        _add_external(sub, name, [common], chosen)
    return parser


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("drillstring")
    except Exception:  # a version string is never worth a crash
        return "unknown"


def error_line(exc: BaseException) -> str:
    """The message of ``exc`` as one line of at most about ``_MAX_LINE`` characters, its
    offending value (``exc.value``, when it has one) shortened to ``MAX_SHOWN``."""
    text = str(exc)
    value = getattr(exc, "value", None)
    if value is not None and len(text) > MAX_SHOWN:
        try:
            shown = repr(value)
        except (RecursionError, ValueError):  # a value nested too deep, an int too long
            shown = ""
        if len(shown) > MAX_SHOWN:
            text = text.replace(shown, shorten(shown))
    return shorten(text, _MAX_LINE)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``drillstring`` console script; returns the exit code."""
    parser = build_parser(argv)
    args = parser.parse_args(argv)  # exits 2 on bad usage, 0 on --help
    debug = getattr(args, "debug", False)
    try:
        return args.func(args)
    except (ConfigError, _UsageError, StudyError, FileFormatError) as exc:
        print(f"{_PROG}: error: {error_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except ImportError as exc:  # an optional dependency (drillstring._extras) is missing
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(
            f"{_PROG}: interrupted{getattr(args, 'interrupted_note', '')}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. `drillstring info paper | head`
        sys.stderr.close()
        return EXIT_OK
    except (SystemExit, GeneratorExit):
        raise
    except BaseException as exc:  # noqa: B036 -- the last line of defence for scripts, which
        # also catches a Rust panic (pyo3_runtime.PanicException is a BaseException)
        if debug:
            traceback.print_exc()
        hint = "" if debug else " (rerun with --debug for the traceback)"
        first = str(exc).splitlines()[0] if str(exc) else ""
        print(
            f"{_PROG}: internal error: {type(exc).__name__}: {shorten(first, _MAX_LINE)}{hint}",
            file=sys.stderr,
        )
        return EXIT_ERROR


if __name__ == "__main__":
    sys.exit(main())
