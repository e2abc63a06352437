"""Stochastic drilling studies: Monte Carlo over the formation and sweeps over operating points,
run in chunks, written incrementally to Parquet, resumable, locally or on a Dask cluster.

A :class:`Study` is a base configuration, the per-case random inputs (distributions of flat
configuration keys and, optionally, a random layered formation), an optional deterministic
sweep, the number of cases, the seed, the chunk size and the study's accuracy (``rtol``,
default :data:`STUDY_RTOL`, looser than a single run's: see "Accuracy" below).
:func:`run_study` splits the cases into chunks; each chunk is one call of the batch engine and
one Parquet file in the output directory. :func:`load_study` reads them back as one DataFrame.

Cases and draws
    Case ``i`` (0-based) belongs to sweep point ``i // cases_per_point`` and is replicate
    ``i % cases_per_point`` there. Its random inputs are drawn with
    :func:`drillstring.streams.case_rng` from ``(seed, replicate, name)``: they depend only
    on the seed and the case index, never on chunking, threads or workers. Every sweep point sees
    the same formations (common random numbers), so differences between points are the effect of
    the operating point, not of sampling noise. A study without a sweep has one point and
    ``replicate = case``. With a sampled controller on noisy sensors (``controller.period > 0``
    and a ``sensors.*_noise`` > 0) each case also draws the seed of its sensor noise, column
    ``sensors.seed`` (from the same streams, so replicate r has the same noise at every point;
    the base's ``sensors.seed`` is not used unless ``sensors.seed`` is swept): cases get
    independent noise, and a row's inputs rerun it exactly as a single run.

Accuracy
    Every case runs at the study's relative tolerance ``rtol`` (``[study] rtol``), which
    replaces ``solver.rtol`` of the base configuration; its default :data:`STUDY_RTOL` is
    chosen from the tolerance study of ``docs/studies.md`` ("Accuracy of a study",
    ``benches/bench_tolerance.py``): statistics of many cases need less accuracy per case than
    a single run. Precedence: ``[study] rtol`` if given, else ``rtol`` in the study file's own
    ``[base.solver]`` table, else :data:`STUDY_RTOL`; the ``solver.rtol`` of a ``base.file``
    or preset is a single-run setting (a saved configuration lists every key) and does not
    count. In Python, ``Study(rtol=...)`` (default :data:`STUDY_RTOL`) always sets it. The
    rtol used is in ``study.toml`` (``study.rtol``, and ``base.solver.rtol``) and in the
    fingerprint, so resuming with another rtol is refused. ``solver.atol`` stays the base's
    (the state components it guards near zero are not what limits the step; see the docs).

Output directory
    ``study.toml`` (the resolved specification, written first) and one
    ``chunk-NNNNNN.parquet`` per chunk of ``chunk_size`` cases. A chunk is written to a
    temporary name (``.chunk-NNNNNN.parquet.<pid>-<token>.tmp``) and renamed when complete,
    with page checksums; on a rerun a chunk is skipped only if it decodes completely with this
    study's fingerprint, the running package version, exactly the expected schema (column
    names, types, order) and exactly its cases and inputs; otherwise it is recomputed (said on
    stderr). A directory holding a different study is refused, and so is a directory another
    run is writing (an exclusive lock, :mod:`drillstring.dirlock`). These are integrity checks
    against accidents (a crash, a truncated copy, a flipped bit, another version), not
    authentication: a deliberately forged chunk passes them (``docs/limits.md``).

Columns (one row per case)
    ``case``, ``point``, ``replicate``; the inputs (sweep keys and drawn keys, named as the
    configuration keys, e.g. ``params.k_c``; a random layered formation as
    ``formation.thickness.<j>`` (m, the last layer's infinite) and ``formation.<property>.<j>``
    for layer ``j``); the summary metrics of :data:`SUMMARY_METRICS` (``docs/model.md``,
    "Outputs"); ``f_bar`` (N, Eq. 8), ``t_reached`` (s), ``n_touch_downs``,
    ``n_contact_mode_changes``, ``final_layer`` (index of the layer the bit ends in); the solver
    counters ``n_rhs``, ``n_accepted``, ``n_rejected``, ``n_events``,
    ``frictionless_fallbacks``, ``stiff``; ``ok``; ``failure_kind`` (null when ok;
    ``invalid_config``, ``step_size_too_small``, ``too_many_steps``, ``event_accumulation``,
    ``non_finite``, ...), ``failure_t`` (s) and ``failure_message``. A case whose integration
    failed keeps the metrics of the run up to ``t_reached`` (its solver counters are null); an
    ``invalid_config`` case did not run (metrics NaN, counts null). The other cases are
    unaffected: each case is an independent run.

    With ``series``, the chunk files also hold the decimated time series as fixed-size list
    columns ``series.<signal>`` (read them with :func:`load_series`).

Engine
    Each chunk is one ``_drillcore.simulate_batch`` call (Rust, rayon threads, GIL released;
    ``python/drillstring/_drillcore.pyi``), which returns summary columns (and the decimated
    series asked for) only, so memory is bounded by the chunk size whatever the number of cases.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import sys
import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._extras import missing_extra

try:
    import pandas as pd
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq
except ImportError as exc:
    raise missing_extra(exc, "study", "drillstring.study") from exc

from . import _schema
from .config import Config, SolverConfig, preset
from .config import _check_int as _int
from .dirlock import exclusive, pid_alive
from .errors import ConfigError, ConfigTypeError, StudyError, shorten
from .formation import Distribution, RandomLayers, distribution_from_dict
from .progress import Progress
from .streams import case_draws
from .tomlio import read_toml

__all__ = [
    "COUNT_METRICS",
    "ENGINES",
    "FLOAT_METRICS",
    "SUMMARY_METRICS",
    "ChunkDone",
    "Study",
    "StudyError",
    "StudyReport",
    "add_run_arguments",
    "add_study_arguments",
    "dask_client",
    "SERIES_SIGNALS",
    "STUDY_ENGINE",
    "STUDY_RTOL",
    "load_series",
    "load_study",
    "load_study_spec",
    "run_chunk",
    "run_study",
    "study_main",
]

FLOAT_METRICS = _schema.SUMMARY_FLOATS
COUNT_METRICS = _schema.SUMMARY_COUNTS
#: The per-case summary metrics (``docs/model.md``, "Outputs").
SUMMARY_METRICS = FLOAT_METRICS + COUNT_METRICS
# Further columns of the batch engine (``_drillcore.pyi``), named by the core.
_FLOAT_EXTRAS = tuple(n for n in _schema.BATCH_FLOATS if n not in FLOAT_METRICS)
_BATCH_COUNTS = tuple(n for n in _schema.BATCH_COUNTS if n not in COUNT_METRICS)
_SOLVER_COUNTS = ("n_rhs", "n_accepted", "n_rejected", "n_events", "frictionless_fallbacks")
_COUNT_EXTRAS = tuple(n for n in _BATCH_COUNTS if n not in _SOLVER_COUNTS)

#: Signals that can be kept as decimated time series (``_drillcore.simulate_batch``).
SERIES_SIGNALS = _schema.SERIES_SIGNALS
_SERIES_T_KEY = b"drillstring.series_t"

_SPEC_FILE = "study.toml"
_CHUNK_GLOB = "chunk-*.parquet"
_META_KEY = b"drillstring.study"
_VERSION_KEY = b"drillstring.version"
#: Temporary files of this module: ``.<final name>.<pid>-<token>.tmp``.
_TMP_NAME = re.compile(r"^\.(?:chunk-\d{6}\.parquet|study\.toml)\.(\d+)-[0-9a-f]{8}\.tmp$")
#: Most cases in a study, chunk size and values per sweep axis accepted.
MAX_CASES = 10**9
MAX_CHUNK_SIZE = 10**6
MAX_SWEEP_VALUES = 10**4
#: Most memory the decimated series of one chunk may take, bytes.
MAX_SERIES_BYTES = 2 * 2**30
#: Most threads accepted per batch call (``threads``, ``--threads``).
MAX_THREADS = 1024
#: Seconds to wait for a Dask scheduler before giving up (``--scheduler``).
SCHEDULER_TIMEOUT = 10.0
#: The relative tolerance of every case of a study that does not set its own (``[study]
#: rtol``), chosen from the tolerance study in ``docs/studies.md`` ("Accuracy of a study").
STUDY_RTOL = 1e-5
#: The batch engines a study can run on (:attr:`Study.engine`), the first its default.
ENGINES = ("ensemble", "scalar")
#: The engine of a study that does not choose one (``[study] engine``).
STUDY_ENGINE = ENGINES[0]


def package_version() -> str:
    """The version of the installed package (recorded in every chunk)."""
    from . import _drillcore

    return str(_drillcore.__version__)


# --- specification --------------------------------------------------------------------------


def _layer_column(name: str, layer: int) -> str:
    return f"formation.{name}.{layer}"


def _flat_key(key: str) -> str:
    """``"k_c"`` -> ``"params.k_c"``; dotted keys are kept."""
    return key if "." in key else f"params.{key}"


@dataclass(frozen=True)
class Study:
    """A stochastic study (see the module docstring for cases, draws and outputs).

    Attributes
    ----------
    base : Config
        The configuration every case starts from.
    n_cases : int
        Total number of cases, >= 1; a multiple of the number of sweep points.
    seed : int
        Study seed, >= 0.
    chunk_size : int
        Cases per chunk (one batch call and one Parquet file), >= 1; default 1000.
    distributions : mapping of str to Distribution
        Random inputs, keyed by flat configuration key (``"params.k_c"``; a bare Params name
        such as ``"k_c"`` is accepted and qualified). Each must be a numeric key of
        :meth:`Config.to_core_dict`.
    layers : RandomLayers or None
        A random layered formation (the core's ``formation.*`` sequences per case).
    sweep : mapping of str to sequence of float
        Deterministic axes; the points are their Cartesian product, first key slowest.
    series : mapping or None
        Decimated time series to keep per case, ``{"signals": [names], "every": k}``: the
        named signals (:data:`SERIES_SIGNALS`) at every k-th sample of the ``run.dt`` grid,
        stored in the chunk files and read with :func:`load_series`. Needs one time grid:
        ``run.t_end`` and ``run.dt`` must not vary.
    rtol : float
        Relative tolerance of every case, in the range of ``solver.rtol``; default
        :data:`STUDY_RTOL`. It replaces ``base.solver.rtol`` (``study.base`` holds the value
        used); a sweep or distribution of ``solver.rtol`` still sets it per case.
    engine : str
        ``"ensemble"`` (default: several cases side by side in SIMD lanes per thread) or
        ``"scalar"`` (one case at a time, the arithmetic of a single run, so a row equals
        :func:`drillstring.simulate` of its configuration bit for bit). A case's row depends
        only on its inputs and the engine; the two engines agree to round-off
        (docs/performance.md, "Cases in SIMD lanes"). Part of the fingerprint: a study is
        resumed on the engine it started with.
    """

    base: Config
    n_cases: int
    seed: int
    chunk_size: int = 1000
    distributions: Mapping[str, Distribution] = field(default_factory=dict)
    layers: RandomLayers | None = None
    sweep: Mapping[str, Sequence[float]] = field(default_factory=dict)
    series: Mapping[str, Any] | None = None
    rtol: float = STUDY_RTOL
    engine: str = STUDY_ENGINE

    def __post_init__(self) -> None:
        if not isinstance(self.base, Config):
            raise ConfigTypeError(
                f"base must be a Config, got {type(self.base).__name__}", field="base"
            )
        rtol = check_rtol("study.rtol", self.rtol)
        object.__setattr__(self, "rtol", rtol)
        if self.engine not in ENGINES:
            raise ConfigError(
                f"study.engine = {self.engine!r}: allowed are"
                f" {' or '.join(repr(e) for e in ENGINES)}",
                field="study.engine",
            )
        if self.base.solver.rtol != rtol:
            solver = dataclasses.replace(self.base.solver, rtol=rtol)
            object.__setattr__(self, "base", dataclasses.replace(self.base, solver=solver))
        for name, lo, hi in (
            ("n_cases", 1, MAX_CASES),
            ("chunk_size", 1, MAX_CHUNK_SIZE),
            ("seed", 0, 2**63 - 1),  # a TOML integer: study.toml must read back
        ):
            value = _bounded_int(f"study.{name}", getattr(self, name), lo, hi)
            object.__setattr__(self, name, value)
        for name in ("distributions", "sweep"):
            if not isinstance(getattr(self, name), Mapping):
                raise _not_a_table(name, getattr(self, name))
        core = self.base.to_core_dict()

        def numeric(where: str, key: object) -> str:
            if not isinstance(key, str):
                raise ConfigTypeError(
                    f"{where}: key {shorten(repr(key))} must be a string", field=where, value=key
                )
            flat = _flat_key(key)
            value = core.get(flat)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                numeric_keys = [
                    k
                    for k, v in core.items()
                    if isinstance(v, (int, float)) and not isinstance(v, bool)
                ]
                raise ConfigError(
                    f"{where}.{key}: {flat!r} is not a numeric configuration key; allowed: "
                    + ", ".join(numeric_keys),
                    field=f"{where}.{key}",
                    value=key,
                    allowed="a numeric key of Config.to_core_dict()",
                )
            return flat

        dists = {}
        for key, dist in self.distributions.items():
            flat = numeric("distributions", key)
            dists[flat] = distribution_from_dict(f"distributions.{flat}", dist)
        sweep = {}
        for key, values in self.sweep.items():
            flat = numeric("sweep", key)
            if flat in dists:
                raise ConfigError(f"{flat} is both swept and random", field=f"sweep.{key}")
            sweep[flat] = real_list(f"sweep.{key}", values)
        if self.layers is not None:
            if not isinstance(self.layers, RandomLayers):
                raise ConfigTypeError("layers must be a RandomLayers", field="layers")
            for prop in self.layers.properties:
                if f"params.{prop}" in dists or f"params.{prop}" in sweep:
                    raise ConfigError(
                        f"params.{prop} is varied both per layer and per case; vary it in one"
                        " place",
                        field=f"layers.properties.{prop}",
                    )
        object.__setattr__(self, "distributions", dists)
        object.__setattr__(self, "sweep", sweep)
        if self.series is not None:
            object.__setattr__(self, "series", _check_series(self.series, (*dists, *sweep)))
            self._check_series_memory()
        if self.n_cases % self.n_points:
            raise ConfigError(
                f"study.n_cases = {self.n_cases} is not a multiple of the {self.n_points} sweep"
                " points",
                field="study.n_cases",
                value=self.n_cases,
                allowed=f"a multiple of {self.n_points}",
            )

    def _check_series_memory(self) -> None:
        """The decimated series of one chunk must fit :data:`MAX_SERIES_BYTES`."""
        assert self.series is not None
        run = self.base.run
        n_t = math.floor(run.t_end / run.dt / self.series["every"]) + 1
        need = 8.0 * n_t * len(self.series["signals"]) * self.chunk_size
        if need > MAX_SERIES_BYTES:
            raise ConfigError(
                f"series: {len(self.series['signals'])} signals x {n_t} samples x"
                f" {self.chunk_size} cases per chunk need {need / 2**30:.3g} GiB per chunk, more"
                f" than {MAX_SERIES_BYTES / 2**30:g} GiB: raise series.every or lower"
                " study.chunk_size",
                field="series.every",
                value=self.series["every"],
                allowed=f"at most {MAX_SERIES_BYTES / 2**30:g} GiB of series per chunk",
            )

    # --- derived sizes --------------------------------------------------------------------

    @property
    def n_points(self) -> int:
        """Number of sweep points (1 without a sweep)."""
        return math.prod(len(v) for v in self.sweep.values())

    @property
    def cases_per_point(self) -> int:
        return self.n_cases // self.n_points

    @property
    def n_chunks(self) -> int:
        return -(-self.n_cases // self.chunk_size)

    def input_columns(self) -> list[str]:
        """Names of the input columns of the chunk files after ``case``, ``point``,
        ``replicate``, in order (those of :meth:`inputs`)."""
        names = [*self.sweep, *self.distributions]
        if _noisy_sensors(self.base) and SENSOR_SEED not in self.sweep:
            names.append(SENSOR_SEED)
        if self.layers is not None:
            for name in ("thickness", *self.layers.properties):
                names += [_layer_column(name, j) for j in range(self.layers.n_layers)]
        return names

    def chunk_range(self, chunk: int) -> range:
        """The case indices of chunk ``chunk``."""
        if not 0 <= chunk < self.n_chunks:
            raise IndexError(f"chunk {chunk} out of range [0, {self.n_chunks})")
        start = chunk * self.chunk_size
        return range(start, min(start + self.chunk_size, self.n_cases))

    # --- inputs -----------------------------------------------------------------------------

    def sweep_points(self) -> dict[str, np.ndarray]:
        """The sweep values at every point, ``{key: (n_points,)}`` (first key slowest)."""
        if not self.sweep:
            return {}
        grids = np.meshgrid(*[np.asarray(v) for v in self.sweep.values()], indexing="ij")
        return {k: g.ravel() for k, g in zip(self.sweep, grids, strict=True)}

    def inputs(self, cases: range | Sequence[int]) -> dict[str, np.ndarray]:
        """The per-case inputs of ``cases``: ``case``, ``point``, ``replicate``, the sweep
        values, the drawn values and the layer columns, each an array over ``cases``."""
        case = np.asarray(cases, dtype=np.int64)
        point, replicate = np.divmod(case, self.cases_per_point)
        out: dict[str, np.ndarray] = {"case": case, "point": point, "replicate": replicate}
        for key, values in self.sweep_points().items():
            out[key] = values[point]
        for key, dist in self.distributions.items():
            out[key] = np.array(case_draws(self.seed, replicate, key, dist.draw), dtype=float)
        if SENSOR_SEED in self.input_columns() and SENSOR_SEED not in self.sweep:
            out[SENSOR_SEED] = np.array(
                case_draws(self.seed, replicate, SENSOR_SEED, _draw_sensor_seed), dtype=float
            )
        if self.layers is not None:
            drawn = self.layers.draw_cases(self.seed, replicate)
            for name in ("thickness", *self.layers.properties):
                for layer in range(self.layers.n_layers):
                    out[_layer_column(name, layer)] = drawn[name][:, layer]
        return out

    # --- serialisation --------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The specification as a TOML-ready nested dict (base configuration in full)."""
        out: dict[str, Any] = {
            "study": {
                "n_cases": self.n_cases,
                "seed": self.seed,
                "chunk_size": self.chunk_size,
                "rtol": self.rtol,
                "engine": self.engine,
            },
            "base": self.base.to_dict(),
        }
        if self.distributions:
            out["distributions"] = {k: d.to_dict() for k, d in self.distributions.items()}
        if self.layers is not None:
            out["layers"] = self.layers.to_dict()
        if self.sweep:
            out["sweep"] = {k: list(v) for k, v in self.sweep.items()}
        if self.series is not None:
            out["series"] = {"signals": list(self.series["signals"]), "every": self.series["every"]}
        return out

    def fingerprint(self) -> str:
        """SHA-256 of the canonical specification: two studies with the same fingerprint
        produce the same cases."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], root: Path | None = None) -> Study:
        """Build from the TOML layout (see ``docs/studies.md``). ``root`` resolves a relative
        ``base.file``. The rtol is ``study.rtol``, else the study file's ``base.solver.rtol``,
        else :data:`STUDY_RTOL` (the module docstring, "Accuracy")."""
        _reject(data, ("study", "base", "distributions", "layers", "sweep", "series"), "")
        head = data.get("study", {})
        _reject(
            head, ("n_cases", "cases_per_point", "seed", "chunk_size", "rtol", "engine"), "study"
        )
        sweep = data.get("sweep", {})
        distributions = data.get("distributions", {})
        for name, table in (("sweep", sweep), ("distributions", distributions)):
            if not isinstance(table, Mapping):
                raise _not_a_table(name, table)
        sweep = {k: real_list(f"sweep.{k}", v) for k, v in sweep.items()}
        n_points = math.prod(len(v) for v in sweep.values())
        if "n_cases" in head:
            n_cases = head["n_cases"]
            if "cases_per_point" in head:
                raise ConfigError(
                    "give study.n_cases or study.cases_per_point, not both",
                    field="study.cases_per_point",
                )
        elif "cases_per_point" in head:
            n_cases = _int("study.cases_per_point", head["cases_per_point"], 1) * n_points
        else:
            raise ConfigError("study.n_cases is required", field="study.n_cases")
        if "seed" not in head:
            raise ConfigError("study.seed is required", field="study.seed")
        layers = data.get("layers")
        base = base_config(data.get("base", {}), root)
        return cls(
            base=base,
            rtol=study_rtol(head.get("rtol"), data.get("base", {})),
            engine=head.get("engine", STUDY_ENGINE),
            n_cases=n_cases,
            seed=head["seed"],
            chunk_size=head.get("chunk_size", 1000),
            distributions=dict(distributions),
            layers=None if layers is None else random_layers(layers),
            series=data.get("series"),
            sweep=sweep,
        )

    def dumps(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())


def base_config(table: Mapping[str, Any], root: Path | None = None) -> Config:
    """The ``[base]`` table: ``preset = "<name>"`` or ``file = "<path>"`` (relative to
    ``root``), then any configuration sections (``[base.run]``, ...) merged over it; with
    neither, the sections alone (missing keys take their defaults)."""
    if not isinstance(table, Mapping):
        raise _not_a_table("base", table)
    table = dict(table)
    name, path = table.pop("preset", None), table.pop("file", None)
    if name is not None and path is not None:
        raise ConfigError("give base.preset or base.file, not both", field="base.file")
    if name is not None:
        try:
            start = preset(name).to_dict()
        except ConfigError as exc:
            raise exc.with_prefix("base") from None
    elif path is not None:
        if not isinstance(path, str):
            raise ConfigTypeError(
                f"base.file must be a file name (a string), got {type(path).__name__}",
                field="base.file",
                value=path,
            )
        data = read_toml((root or Path.cwd()) / path, "base.file")  # errors name the file
        try:
            start = Config.from_dict(data).to_dict()
        except ConfigError as exc:
            raise exc.with_prefix("base") from None
    else:
        start = {}
    for section, values in table.items():
        if not isinstance(values, Mapping):
            raise ConfigTypeError(f"base.{section} must be a table", field=f"base.{section}")
        merged = dict(start.get(section, {}))
        if section == "controller" and "kind" in values:
            merged = {}  # the gains of another kind do not carry over
        merged.update(values)
        start[section] = merged
    try:
        return Config.from_dict(start)
    except ConfigError as exc:
        raise exc.with_prefix("base") from None


def study_rtol(explicit: object, base: Mapping[str, Any]) -> Any:
    """The rtol of a study (or map) file: ``explicit`` (``study.rtol`` / ``map.rtol``) if
    given, else ``rtol`` in the file's own ``[base.solver]`` table, else :data:`STUDY_RTOL`.
    Called after :func:`base_config` has checked ``base``; the value is checked by
    :class:`Study`."""
    if explicit is not None:
        return explicit
    solver = base.get("solver", {}) if isinstance(base, Mapping) else {}
    if isinstance(solver, Mapping) and "rtol" in solver:
        return solver["rtol"]
    return STUDY_RTOL


def check_rtol(name: str, value: object) -> float:
    """A study's rtol, checked by the core against the range of ``solver.rtol`` (one range,
    the schema's); errors name ``name`` and the allowed range."""
    try:
        solver = SolverConfig(rtol=value)  # type: ignore[arg-type]
    except ConfigError as exc:
        message = str(exc)
        if message.startswith("rtol"):
            message = name + message.removeprefix("rtol")
        else:
            message = f"{name}: {message}"
        raise type(exc)(message, field=name, value=value, allowed=exc.allowed) from None
    return float(solver.rtol)


def load_study_spec(path: str | Path) -> Study:
    """Read a study specification from a TOML file."""
    path = Path(path)
    return Study.from_dict(read_toml(path, "study"), root=path.parent)


def _not_a_table(where: str, value: object) -> ConfigTypeError:
    return ConfigTypeError(
        f"{where} must be a table, got {type(value).__name__} {shorten(_safe_repr(value))}",
        field=where,
        value=value,
        allowed="a table",
    )


def _safe_repr(value: object) -> str:
    try:
        return repr(value)
    except (RecursionError, ValueError):  # nested too deep; an int too long to print
        return f"<{type(value).__name__}>"


def _bounded_int(name: str, value: object, lo: int, hi: int) -> int:
    """An integer setting in ``[lo, hi]``; errors name ``name``."""
    value = _int(name, value, lo)
    if value > hi:
        raise ConfigError(
            f"{name} = {shorten(str(value))} is out of range: allowed an integer in [{lo}, {hi}]",
            field=name,
            value=value,
            allowed=f"an integer in [{lo}, {hi}]",
        )
    return value


def real_list(name: str, values: object) -> tuple[float, ...]:
    """A non-empty list of finite real numbers (sweep axes, map axes) as a tuple of floats;
    anything else is a :class:`ConfigError` naming ``name``."""
    allowed = "a non-empty list of finite numbers"
    ok = isinstance(values, (list, tuple, np.ndarray)) and 0 < len(values) <= MAX_SWEEP_VALUES
    out: list[float] = []
    if ok:
        for v in values:
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
                ok = False
                break
            try:
                f = float(v)
            except (OverflowError, TypeError):
                ok = False
                break
            if not math.isfinite(f):
                ok = False
                break
            out.append(f)
    if not ok:
        raise ConfigError(
            f"{name} must be {allowed} (at most {MAX_SWEEP_VALUES}), got"
            f" {shorten(_safe_repr(values))}",
            field=name,
            value=values,
            allowed=allowed,
        )
    return tuple(out)


def random_layers(table: object) -> RandomLayers:
    """The ``[layers]`` table as :class:`RandomLayers` (shapes checked: errors name the key)."""
    if isinstance(table, RandomLayers):
        return table
    if not isinstance(table, Mapping):
        raise _not_a_table("layers", table)
    properties = table.get("properties", {})
    if not isinstance(properties, Mapping):
        raise _not_a_table("layers.properties", properties)
    return RandomLayers.from_dict(table)


def _reject(table: object, allowed: Sequence[str], where: str) -> None:
    if not isinstance(table, Mapping):
        raise _not_a_table(where or "the specification", table)
    for key in table:
        if key not in allowed:
            name = f"{where}.{key}" if where else key
            raise ConfigError(
                f"unknown key {name!r}; allowed: {', '.join(allowed)}",
                field=name,
                value=table[key],
                allowed=", ".join(allowed),
            )


def _check_series(table: object, varied: Sequence[str]) -> dict[str, Any]:
    _reject(table, ("signals", "every"), "series")
    assert isinstance(table, Mapping)
    signals = table.get("signals")
    if (
        isinstance(signals, (str, bytes))
        or not isinstance(signals, Sequence)
        or not signals
        or any(s not in SERIES_SIGNALS for s in signals)
        or len(set(signals)) != len(signals)
    ):
        raise ConfigError(
            f"series.signals = {signals!r} must be a non-empty list of distinct names among"
            f" {SERIES_SIGNALS}",
            field="series.signals",
            value=signals,
            allowed=f"names among {SERIES_SIGNALS}",
        )
    every = _int("series.every", table.get("every", 1), 1)
    for key in ("run.t_end", "run.dt"):
        if key in varied:
            raise ConfigError(
                f"series need one time grid, but {key} varies from case to case", field=key
            )
    return {"signals": tuple(signals), "every": every}


# --- the engine -----------------------------------------------------------------------------


def _run_engine(
    base: Mapping[str, float | str],
    overrides: Mapping[str, np.ndarray],
    formation: Mapping[str, np.ndarray] | None,
    threads: int,
    series: Mapping[str, Any] | None = None,
    observer: Mapping[str, np.ndarray] | None = None,
    engine: str = STUDY_ENGINE,
) -> dict[str, Any]:
    """One batch call: ``_drillcore.simulate_batch`` (rayon, GIL released; see
    ``_drillcore.pyi``) on ``engine`` (:attr:`Study.engine`). ``observer``: the matrices of
    ``lqr_observer``, designed on the base parameters (``Config.observer_arrays()``); each
    case's gains act on its estimate."""
    from . import _drillcore

    extra: dict[str, Any] = {}
    if series is not None:
        extra["series"] = {"signals": list(series["signals"]), "every": series["every"]}
    if observer:
        extra["observer"] = dict(observer)
    return _drillcore.simulate_batch(
        dict(base),
        dict(overrides),
        threads,
        formation=formation,
        engine="auto" if engine == "ensemble" else "scalar",
        **extra,
    )


#: The per-case key of the sensor noise's seed (drawn when the base has noisy sensors).
SENSOR_SEED = "sensors.seed"


def _noisy_sensors(base: Config) -> bool:
    """Whether ``base`` runs a sampled controller on a sensor with noise."""
    s = base.sensors
    return base.controller.period > 0 and any(
        getattr(s, f.name) > 0 for f in dataclasses.fields(s) if f.name.endswith("_noise")
    )


def _draw_sensor_seed(rng: np.random.Generator) -> int:
    """A case's seed of the sensor noise: uniform over the range of ``sensors.seed``."""
    return int(rng.integers(0, 2**32))


def _engine_overrides(study: Study, inputs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The per-case scalar keys the engine reads: the sweep and drawn configuration keys, and
    the drawn seed of the sensor noise."""
    keys = (*study.sweep, *study.distributions, *([SENSOR_SEED] if SENSOR_SEED in inputs else []))
    out = {k: np.ascontiguousarray(inputs[k], dtype=float) for k in keys}
    if not out and study.layers is None:  # nothing varies: the engine still needs the count
        out["params.f_0"] = np.full(len(inputs["case"]), study.base.params.f_0)
    return out


def _engine_formation(
    study: Study, inputs: Mapping[str, np.ndarray]
) -> dict[str, np.ndarray] | None:
    """The per-case layers, ``{field: (n_cases, n_layers)}``, or None (homogeneous)."""
    if study.layers is None:
        return None
    n = study.layers.n_layers
    return {
        name: np.column_stack([inputs[_layer_column(name, j)] for j in range(n)])
        for name in ("thickness", *study.layers.properties)
    }


def run_chunk(spec: Mapping[str, Any], chunk: int, threads: int = 0) -> pa.Table:
    """Compute chunk ``chunk`` of the study ``spec`` (:meth:`Study.to_dict`) and return its
    table (the Parquet schema of the study, with the fingerprint in the metadata).

    A pure function of its arguments, importable as ``drillstring.study.run_chunk``: this is
    the task a Dask worker runs.
    """
    study = Study.from_dict(spec)
    cases = study.chunk_range(chunk)
    inputs = study.inputs(cases)
    outputs = _run_engine(
        study.base.to_core_dict(),
        _engine_overrides(study, inputs),
        _engine_formation(study, inputs),
        threads,
        study.series,
        study.base.observer_arrays(),
        study.engine,
    )
    return _to_table(study, inputs, outputs)


def _to_table(
    study: Study, inputs: Mapping[str, np.ndarray], outputs: Mapping[str, Any]
) -> pa.Table:
    ok = np.asarray(outputs["ok"], dtype=bool)
    kind = [k or None for k in outputs["failure_kind"]]  # the engine's "" when ok -> null
    invalid = np.array([k == "invalid_config" for k in kind], dtype=bool)
    arrays: dict[str, pa.Array] = {}
    for name, values in inputs.items():
        arrays[name] = pa.array(values, type=pa.int64() if name in _INDEX else pa.float64())
    for name in FLOAT_METRICS + _FLOAT_EXTRAS:
        arrays[name] = pa.array(np.asarray(outputs[name], dtype=float), type=pa.float64())
    for name in COUNT_METRICS + _COUNT_EXTRAS:  # not counted when the case did not run
        counts = np.asarray(outputs[name], dtype=np.int64)
        arrays[name] = pa.array(counts, type=pa.int64(), mask=invalid)
    for name in _SOLVER_COUNTS:  # the integrator returns no statistics on failure
        counts = np.asarray(outputs[name], dtype=np.int64)
        arrays[name] = pa.array(counts, type=pa.int64(), mask=~ok)
    arrays["stiff"] = pa.array(np.asarray(outputs["stiff"], dtype=bool), mask=~ok)
    arrays["ok"] = pa.array(ok, type=pa.bool_())
    arrays["failure_kind"] = pa.array(kind, type=pa.string())
    arrays["failure_t"] = pa.array(np.asarray(outputs["failure_t"], dtype=float))
    message = [m or None for m in outputs["failure_message"]]
    arrays["failure_message"] = pa.array(message, type=pa.string())
    meta = {_META_KEY: study.fingerprint().encode(), _VERSION_KEY: package_version().encode()}
    n_t = 0
    if study.series is not None:
        t = np.asarray(outputs["series.t"], dtype=float)
        n_t = t.size
        meta[_SERIES_T_KEY] = json.dumps(t.tolist()).encode()
        for name in study.series["signals"]:
            values = np.ascontiguousarray(outputs[f"series.{name}"], dtype=float)
            flat = pa.array(values.reshape(-1), type=pa.float64())
            arrays[f"series.{name}"] = pa.FixedSizeListArray.from_arrays(flat, n_t)
    schema = chunk_schema(study, n_t)
    return pa.table(arrays, schema=schema).replace_schema_metadata(meta)


_INDEX = ("case", "point", "replicate")


def chunk_schema(study: Study, n_t: int = 0) -> pa.Schema:
    """The columns of a chunk file of ``study``, in order, with their types (the series as
    fixed-size lists of ``n_t`` samples); see the module docstring."""
    fields = [pa.field(n, pa.int64()) for n in _INDEX]
    fields += [pa.field(n, pa.float64()) for n in study.input_columns()]
    fields += [pa.field(n, pa.float64()) for n in FLOAT_METRICS + _FLOAT_EXTRAS]
    fields += [pa.field(n, pa.int64()) for n in COUNT_METRICS + _COUNT_EXTRAS + _SOLVER_COUNTS]
    fields += [
        pa.field("stiff", pa.bool_()),
        pa.field("ok", pa.bool_()),
        pa.field("failure_kind", pa.string()),
        pa.field("failure_t", pa.float64()),
        pa.field("failure_message", pa.string()),
    ]
    if study.series is not None:
        fields += [
            pa.field(f"series.{n}", pa.list_(pa.float64(), n_t)) for n in study.series["signals"]
        ]
    return pa.schema(fields)


# --- running --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChunkDone:
    """Passed to ``on_chunk`` after a chunk is on disk (or found complete)."""

    chunk: int
    n_cases: int
    n_failed: int
    skipped: bool
    path: Path


@dataclass
class StudyReport:
    """What :func:`run_study` did; ``n_failed`` counts the failed cases of all chunks,
    ``n_invalid`` those among them that did not run (``invalid_config``), and
    ``first_invalid`` is the message of the first of these (by case), or None."""

    out_dir: Path
    n_cases: int
    n_chunks: int
    computed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    n_failed: int = 0
    n_invalid: int = 0
    first_invalid: str | None = None
    _first_case: int | None = field(default=None, repr=False, compare=False)

    def count(self, table: pa.Table) -> int:
        """Adds the failed and invalid cases of the chunk ``table``; returns its failed."""
        n_failed = _n_failed(table)
        self.n_failed += n_failed
        invalid = pc.equal(table.column("failure_kind"), "invalid_config")
        n_invalid = pc.sum(invalid).as_py() or 0
        self.n_invalid += n_invalid
        if n_invalid:
            first = table.filter(invalid).sort_by("case")
            case, message = first["case"][0].as_py(), first["failure_message"][0].as_py()
            if self._first_case is None or case < self._first_case:
                self.first_invalid, self._first_case = f"case {case}: {message}", case
        return n_failed

    @property
    def all_invalid(self) -> bool:
        """Whether no case of the study ran: every one is ``invalid_config``."""
        return self.n_cases > 0 and self.n_invalid == self.n_cases


def chunk_path(out_dir: Path, chunk: int) -> Path:
    return out_dir / f"chunk-{chunk:06d}.parquet"


class InvalidChunk(Exception):
    """A chunk file is not a valid chunk of the study; the message says why."""


def _read_chunk(path: Path, study: Study, chunk: int, fingerprint: str) -> pa.Table:
    """The table in chunk file ``path``, decoded completely (page checksums verified) and
    checked by :func:`check_chunk`; raises :class:`InvalidChunk` saying why it is not
    acceptable (FileNotFoundError if there is no file)."""
    if not path.exists():
        raise FileNotFoundError(path)
    try:
        if not path.is_file():
            raise InvalidChunk("not a regular file")
        table = pq.read_table(path, page_checksum_verification=True)
        check_chunk(table, study, chunk, fingerprint)
        return table
    except InvalidChunk:
        raise
    except (OSError, pa.ArrowException, ValueError, TypeError, KeyError, IndexError) as exc:
        # A truncated or corrupted file, a name that is not UTF-8, ...
        raise InvalidChunk(f"does not decode ({type(exc).__name__}: {shorten(str(exc))})") from None


def check_chunk(table: pa.Table, study: Study, chunk: int, fingerprint: str) -> None:
    """Raise :class:`InvalidChunk` unless ``table`` is chunk ``chunk`` of ``study``: this
    study's fingerprint and the running package version in its metadata, exactly the schema
    of :func:`chunk_schema`, exactly the chunk's cases and the inputs they draw."""
    meta = table.schema.metadata or {}
    if meta.get(_META_KEY) != fingerprint.encode():
        raise InvalidChunk("it belongs to another study (fingerprint)")
    version = meta.get(_VERSION_KEY)
    if version != package_version().encode():
        written = "an unknown version" if version is None else shorten(repr(version)[2:-1])
        raise InvalidChunk(f"written by drillstring {written}, this is {package_version()}")
    n_t = 0
    if study.series is not None:
        try:
            t = json.loads(meta[_SERIES_T_KEY])
            n_t = len(t)
            np.asarray(t, dtype=float)
        except (KeyError, TypeError, ValueError, RecursionError):
            raise InvalidChunk("its series time grid does not decode") from None
    expected = chunk_schema(study, n_t)
    if not table.schema.equals(expected, check_metadata=False):
        have, want = table.schema.names, expected.names
        missing = [n for n in want if n not in have]
        extra = [n for n in have if n not in want]
        what = (
            f"missing columns {shorten(str(missing))}" if missing
            else f"unexpected columns {shorten(str(extra))}" if extra
            else "columns of another type or order"
        )  # fmt: skip
        raise InvalidChunk(f"its schema differs: {what}")
    cases = study.chunk_range(chunk)
    if table.num_rows != len(cases):
        raise InvalidChunk(f"{table.num_rows} rows instead of {len(cases)}")
    inputs = study.inputs(cases)
    for name, values in inputs.items():
        column = table.column(name)
        if column.null_count or not np.array_equal(column.to_numpy(), values):
            raise InvalidChunk(f"its column {name!r} is not this chunk's")
    if table.column("ok").null_count:
        raise InvalidChunk("its column 'ok' has nulls")


def _n_failed(table: pa.Table) -> int:
    return table.num_rows - pc.sum(table.column("ok")).as_py()


def _tmp_path(path: Path) -> Path:
    """A temporary name next to ``path``, unique to this process and call (:data:`_TMP_NAME`)."""
    return path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")


def _write_atomic(table: pa.Table, path: Path) -> None:
    """Writes chunk ``path`` through a temporary file; an OS error (a full disk, a lost
    mount, permissions) is a :class:`StudyError` naming the file (the chunk is then simply
    missing: a rerun resumes)."""
    tmp = _tmp_path(path)
    try:
        try:
            pq.write_table(table, tmp, write_page_checksum=True)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        dir_fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    except OSError as exc:
        raise _write_error(path, exc) from None


def _write_error(path: Path, exc: OSError) -> StudyError:
    return StudyError(f"cannot write {shorten(str(path))}: {exc.strerror or exc}")


def _remove_stale_temporaries(out_dir: Path) -> None:
    """Remove the temporary files a crashed run of this module left (named by
    :data:`_TMP_NAME` with the id of a process that no longer exists); any other file stays."""
    for path in out_dir.glob(".*.tmp"):
        match = _TMP_NAME.match(path.name)
        if match and not pid_alive(int(match.group(1))):
            path.unlink(missing_ok=True)


def _prepare(study: Study, out_dir: Path) -> str:
    """Check ``out_dir`` (created and locked by the caller); returns the fingerprint. A
    directory with another study's specification but no chunk yet (e.g. the first chunk failed
    on a bad specification) is taken over."""
    fingerprint = study.fingerprint()
    spec_path = out_dir / _SPEC_FILE
    has_chunks = any(out_dir.glob(_CHUNK_GLOB))
    if spec_path.exists() and has_chunks:
        existing = _saved_study(out_dir)
        if existing.fingerprint() != fingerprint:
            raise StudyError(
                f"{shorten(str(out_dir))} holds a different study (fingerprint"
                f" {existing.fingerprint()[:12]} != {fingerprint[:12]}); use another output"
                " directory"
            )
    else:
        tmp = _tmp_path(spec_path)
        try:
            try:
                tmp.write_text(study.dumps(), encoding="utf-8")
                os.replace(tmp, spec_path)
            finally:
                tmp.unlink(missing_ok=True)
        except OSError as exc:
            raise _write_error(spec_path, exc) from None
    _remove_stale_temporaries(out_dir)
    return fingerprint


def _make_dir(out_dir: Path) -> None:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StudyError(
            f"cannot create the output directory {shorten(str(out_dir))}:"
            f" {exc.strerror or exc}"
        ) from None
    if not out_dir.is_dir():
        raise StudyError(f"the output directory {shorten(str(out_dir))} is not a directory")


def run_study(
    study: Study,
    out_dir: str | Path,
    *,
    threads: int = 0,
    client: Any = None,
    progress: bool = True,
    on_chunk: Callable[[ChunkDone], None] | None = None,
    max_in_flight: int | None = None,
) -> StudyReport:
    """Run ``study`` into ``out_dir``, resuming whatever an earlier run completed.

    Parameters
    ----------
    study : Study
        The specification.
    out_dir : path
        Output directory (created). If it already holds this study, its valid chunks are
        kept (an invalid one is recomputed, said on stderr); a different study there, or
        another run writing there (the directory's lock, :mod:`drillstring.dirlock`), is
        refused with :class:`StudyError`.
    threads : int
        Threads of the batch engine per chunk, 0 to :data:`MAX_THREADS` (0: rayon's default,
        the available parallelism or ``RAYON_NUM_THREADS``). With ``client``, the threads each
        task uses on its worker; 0 there means 1, as Dask already runs one task per worker
        thread. Results do not depend on it.
    client : dask.distributed.Client, optional
        Run the chunks as tasks (:func:`run_chunk`) on the cluster; the results come back to
        this process, which writes them. Without it, chunks run here one after another.
    progress : bool
        Report progress on stderr (:class:`~drillstring.progress.Progress`: a bar or counter
        in a terminal or Jupyter, one line per chunk in a log file).
    on_chunk : callable, optional
        Called with a :class:`ChunkDone` after each chunk is on disk or found complete
        (monitoring; an exception raised there stops the run like Ctrl-C would).
    max_in_flight : int, optional
        With ``client``: chunks submitted at a time (default twice the cluster's threads),
        which bounds the memory of this process.

    Returns
    -------
    StudyReport
        The chunks computed and skipped and the number of failed cases in the study.
    """
    from .cli import reject_url

    reject_url(out_dir, "out_dir")
    out_dir = Path(out_dir)
    threads = _bounded_int("threads", threads, 0, MAX_THREADS)
    _make_dir(out_dir)
    with exclusive(out_dir):
        return _run_locked(study, out_dir, threads, client, progress, on_chunk, max_in_flight)


def _run_locked(
    study: Study,
    out_dir: Path,
    threads: int,
    client: Any,
    progress: bool,
    on_chunk: Callable[[ChunkDone], None] | None,
    max_in_flight: int | None,
) -> StudyReport:
    fingerprint = _prepare(study, out_dir)
    report = StudyReport(out_dir=out_dir, n_cases=study.n_cases, n_chunks=study.n_chunks)
    todo = []
    bar = Progress(study.n_cases, desc=out_dir.name or "study", enabled=progress)
    try:
        for chunk in range(study.n_chunks):
            path = chunk_path(out_dir, chunk)
            try:
                table = _read_chunk(path, study, chunk, fingerprint)
            except FileNotFoundError:
                todo.append(chunk)
                continue
            except InvalidChunk as exc:
                print(f"drillstring: {path}: not a valid chunk of this study ({exc});"
                      " recomputing it", file=sys.stderr)  # fmt: skip
                todo.append(chunk)
                continue
            n_failed = report.count(table)
            report.skipped.append(chunk)
            n = len(study.chunk_range(chunk))
            bar.update(n)
            if on_chunk is not None:
                on_chunk(ChunkDone(chunk, n, n_failed, True, path))
        spec = study.to_dict()
        for chunk, table in _execute(spec, todo, threads, client, max_in_flight):
            try:  # what is written must read back as valid (a worker of another version...)
                check_chunk(table, study, chunk, fingerprint)
            except InvalidChunk as exc:
                raise StudyError(f"chunk {chunk} as computed is not valid: {exc}") from None
            path = chunk_path(out_dir, chunk)
            _write_atomic(table, path)
            n_failed = report.count(table)
            report.computed.append(chunk)
            bar.update(table.num_rows)
            if on_chunk is not None:
                on_chunk(ChunkDone(chunk, table.num_rows, n_failed, False, path))
    finally:
        bar.close()
    done = sorted(report.computed + report.skipped)
    if done != list(range(study.n_chunks)):  # a safety net: every chunk exactly once
        missing = sorted(set(range(study.n_chunks)) - set(done))
        raise StudyError(f"{out_dir}: chunks {missing} were not completed")
    return report


def _execute(
    spec: dict[str, Any],
    chunks: list[int],
    threads: int,
    client: Any,
    max_in_flight: int | None,
) -> Iterator[tuple[int, pa.Table]]:
    if client is None:
        for chunk in chunks:
            yield chunk, run_chunk(spec, chunk, threads)
        return
    from distributed import as_completed

    if max_in_flight is None:
        max_in_flight = 2 * max(1, sum(client.nthreads().values()))
    task_threads = threads if threads > 0 else 1
    pending = iter(chunks)
    running: dict[str, tuple[int, Any]] = {}

    def submit(chunk: int) -> Any:
        # The specification is a few kB of plain data: sent with each task (no scatter, whose
        # hashed key two runs of one study would share and release under each other).
        fut = client.submit(run_chunk, spec, chunk, task_threads, pure=False)
        running[fut.key] = (chunk, fut)
        return fut

    # The client's own loop: ``as_completed`` would otherwise look for a default client, and
    # the CLI's client is not one (``dask_client``: ``set_as_default=False``).
    window = as_completed(
        [submit(c) for c in itertools.islice(pending, max_in_flight)], loop=client.loop
    )
    try:
        for fut in window:
            table = fut.result()
            chunk, _ = running.pop(fut.key)
            fut.release()
            nxt = next(pending, None)
            if nxt is not None:
                window.add(submit(nxt))
            yield chunk, table
    finally:
        if running:  # interrupted: do not leave work queued on the cluster
            client.cancel([fut for _, fut in running.values()])


# --- loading --------------------------------------------------------------------------------


def load_study(
    out_dir: str | Path,
    *,
    columns: Sequence[str] | None = None,
    allow_partial: bool = False,
) -> pd.DataFrame:
    """The results of the study in ``out_dir`` as one DataFrame, one row per case, sorted by
    ``case`` (see the module docstring for the columns). Count columns are nullable integers
    and ``stiff`` a nullable boolean (missing where the case did not run or did not finish);
    ``case``, ``point``, ``replicate`` are int64 and ``ok`` bool.

    ``columns`` selects columns (``case``, ``point``, ``replicate`` are always included), so
    that a large study can be read a few columns at a time; by default all but the time series
    (:func:`load_series`). Raises :class:`StudyError` if a
    chunk is missing or invalid (unless ``allow_partial``: then the complete chunks only) or if
    a case appears more than once.
    """
    out_dir = Path(out_dir)
    study = _saved_study(out_dir)
    fingerprint = study.fingerprint()
    if columns is not None:
        known = chunk_schema(study).names
        unknown = [c for c in columns if c not in known]
        if unknown:
            raise StudyError(
                f"{shorten(str(out_dir))}: no column {shorten(str(unknown[0]))!r} in this study;"
                f" known: {shorten(', '.join(known), 400)}"
            )
    tables, missing, reasons = [], [], []
    for chunk in range(study.n_chunks):
        path = chunk_path(out_dir, chunk)
        try:
            table = _read_chunk(path, study, chunk, fingerprint)
        except FileNotFoundError:
            missing.append(chunk)
            continue
        except InvalidChunk as exc:
            missing.append(chunk)
            reasons.append(f"{path.name}: {exc}")
            continue
        if columns is None:  # the scalar columns; time series through load_series
            names = [c for c in table.column_names if not c.startswith("series.")]
        else:
            names = [*_INDEX, *(c for c in columns if c not in _INDEX)]
        tables.append(table.select(names))
    if missing and not allow_partial:
        first = f"; {reasons[0]}" if reasons else ""
        raise StudyError(
            f"{shorten(str(out_dir))}: {len(missing)} of {study.n_chunks} chunks missing or"
            f" invalid (first {missing[:5]}{first}); rerun the study to complete it"
        )
    if not tables:
        return pd.DataFrame()
    table = pa.concat_tables(tables)
    df = table.to_pandas(types_mapper=_nullable)
    for name in _INDEX:
        df[name] = df[name].astype(np.int64)
    if "ok" in df:
        df["ok"] = df["ok"].astype(bool)
    if df["case"].duplicated().any():
        raise StudyError(f"{out_dir}: duplicated cases")
    return df.sort_values("case", ignore_index=True)


def load_series(out_dir: str | Path, signal: str) -> tuple[np.ndarray, np.ndarray]:
    """The decimated time series ``signal`` of every case of a study run with ``series``:
    ``(t, values)`` with ``t`` of shape ``(n_points,)`` (s) and ``values`` of shape
    ``(n_cases, n_points)`` in case order (NaN after the last sample a case reached, and for
    cases that did not run). Raises :class:`StudyError` if the study is incomplete or did not
    keep ``signal``."""
    out_dir = Path(out_dir)
    study = _saved_study(out_dir)
    if study.series is None or signal not in study.series["signals"]:
        kept = () if study.series is None else study.series["signals"]
        raise StudyError(f"{out_dir}: no series {signal!r} (kept: {', '.join(kept) or 'none'})")
    fingerprint = study.fingerprint()
    t, rows = None, []
    for chunk in range(study.n_chunks):
        try:
            table = _read_chunk(chunk_path(out_dir, chunk), study, chunk, fingerprint)
        except (FileNotFoundError, InvalidChunk) as exc:
            why = "missing" if isinstance(exc, FileNotFoundError) else f"invalid: {exc}"
            raise StudyError(f"{out_dir}: chunk {chunk} {why}; rerun the study") from None
        t = np.array(json.loads(table.schema.metadata[_SERIES_T_KEY]), dtype=float)
        column = table.column(f"series.{signal}").combine_chunks()
        rows.append(column.flatten().to_numpy().reshape(len(table), t.size))
    return t, np.concatenate(rows)


def _saved_study(out_dir: Path) -> Study:
    """The specification saved in ``out_dir``; :class:`StudyError` if it is missing or is not
    a valid specification (garbage, another program's file)."""
    spec_path = out_dir / _SPEC_FILE
    if not spec_path.exists():
        raise StudyError(f"{shorten(str(out_dir))} holds no study ({_SPEC_FILE} is missing)")
    try:
        return Study.from_dict(read_toml(spec_path, "study"))
    except ConfigError as exc:
        raise StudyError(
            f"{shorten(str(spec_path))} is not a valid study specification:"
            f" {shorten(str(exc), 200)}"
        ) from None


def _nullable(arrow_type: pa.DataType) -> Any:
    return {pa.int64(): pd.Int64Dtype(), pa.bool_(): pd.BooleanDtype()}.get(arrow_type)


# --- command line ---------------------------------------------------------------------------


def add_run_arguments(parser: Any) -> None:
    """``--threads`` and ``--scheduler`` (shared by ``drillstring study`` and ``map``)."""
    parser.add_argument(
        "--threads",
        type=_threads,
        default=0,
        metavar="N",
        help=f"threads of the batch engine, 0 to {MAX_THREADS} (default 0: all CPUs; with"
        " --scheduler, per task, 0 meaning 1)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on the Dask cluster at ADDRESS (e.g. tcp://host:8786); needs"
        " dask[distributed]",
    )


def _threads(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {shorten(text)!r}") from None
    if not 0 <= value <= MAX_THREADS:
        raise argparse.ArgumentTypeError(
            f"{shorten(text)} is out of range: allowed 0 to {MAX_THREADS}"
        )
    return value


def add_study_arguments(parser: Any) -> None:
    """The arguments of ``drillstring study CONFIG`` (for :func:`study_main`)."""
    parser.add_argument("config", metavar="CONFIG", help="study specification (TOML)")
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (default: ./<CONFIG stem>); rerun with the same DIR to resume",
    )
    add_run_arguments(parser)


def dask_client(address: str | None, timeout: float | None = None) -> Any:
    """A ``dask.distributed.Client`` connected to ``address``, or a null context for None.

    Waits at most ``timeout`` seconds (default :data:`SCHEDULER_TIMEOUT`); an address that is
    malformed, unreachable or not a Dask scheduler is a :class:`ConfigError` naming
    ``--scheduler``.
    """
    import contextlib

    timeout = SCHEDULER_TIMEOUT if timeout is None else timeout
    if address is None:
        return contextlib.nullcontext(None)
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "--scheduler needs dask.distributed: pip install 'drillstring[dask]'",
            field="--scheduler",
        ) from None
    from distributed.comm import get_address_host_port

    try:
        get_address_host_port(address)  # the syntax first: a Client would linger on it
    except (ValueError, TypeError) as exc:
        raise ConfigError(
            f"--scheduler {shorten(str(address))!r} is not a scheduler address"
            f" ({shorten(str(exc), 160)}); e.g. tcp://host:8786",
            field="--scheduler",
            value=address,
        ) from None
    class QuietClient(Client):
        """A client whose clean-up after a failed connection neither waits long nor prints
        a traceback (``Client.__del__`` does both after, e.g., a peer that is not Dask)."""

        def __del__(self) -> None:
            with contextlib.suppress(Exception):
                self.close(timeout=1)

    try:
        return QuietClient(address, timeout=timeout, set_as_default=False)
    except Exception as exc:  # unreachable (OSError), not a Dask scheduler (anything)
        reason = f"{type(exc).__name__}: {shorten(str(exc), 160)}"
    raise ConfigError(
        f"--scheduler {shorten(str(address))!r}: cannot connect within {timeout:g} s ({reason})",
        field="--scheduler",
        value=address,
    )


def out_path(out: str | None, config: str) -> Path:
    """The output directory of ``--out`` (default ``./<CONFIG stem>``); a URL is refused
    before ``Path`` folds its ``//`` (:func:`drillstring.cli.reject_url`)."""
    from .cli import reject_url

    if out:
        reject_url(out, "--out")
        return Path(out)
    return Path(Path(config).stem)


def no_case_ran(report: StudyReport, what: str = "the study") -> int:
    """Exit code 2 with the reason of the first case, when every case of a study (``what``)
    is ``invalid_config`` (the base with each case's values is not a valid configuration):
    the results hold no run, which is not a success."""
    print(
        f"drillstring: error: no case of {what} ran: all {report.n_cases} are invalid"
        f" configurations ({shorten(str(report.first_invalid), 300)})",
        file=sys.stderr,
    )
    return 2


def check_out_dir(out: Path) -> None:
    """Refuse an output directory that cannot be created or written, before any computation
    (:class:`ConfigError` naming ``--out``)."""
    from .cli import output_dir

    output_dir(out, "--out")


def interrupted(out: Path, n_chunks: int) -> int:
    """Report an interrupted run (Ctrl-C): what is on disk and how to resume; exit code 130."""
    done = len(list(out.glob(_CHUNK_GLOB))) if out.is_dir() else 0
    print(
        f"drillstring: interrupted; {done} of {n_chunks} chunks are complete in {out}/:"
        " rerun the same command to resume",
        file=sys.stderr,
    )
    return 130


def study_main(args: Any) -> int:
    """``drillstring study CONFIG``: run (or resume) the study, print where the results are.

    ``args`` has the attributes of :func:`add_study_arguments` and optionally ``quiet``
    (no progress bar). Returns the exit code: 0 when every case is on disk (failed cases are
    results, counted in the message), 2 if the output directory holds another study, a file
    cannot be written or no case ran (every one ``invalid_config``, :func:`no_case_ran`).
    :class:`ConfigError` (bad specification, an output URL) propagates to the caller.
    """
    study = load_study_spec(args.config)
    out = out_path(args.out, args.config)
    quiet = getattr(args, "quiet", False)
    check_out_dir(out)
    try:
        with dask_client(args.scheduler) as client:
            report = run_study(study, out, threads=args.threads, client=client, progress=not quiet)
    except StudyError as exc:
        print(f"drillstring: error: {shorten(str(exc), 400)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return interrupted(out, study.n_chunks)
    if report.all_invalid:
        return no_case_ran(report)
    failed = report.n_failed
    print(
        f"{study.n_cases} cases in {out}/ ({len(report.computed)} chunks computed,"
        f" {len(report.skipped)} already complete); {failed} failed"
        f"{' (see failure_kind, failure_message)' if failed else ''}."
        f" Load with drillstring.study.load_study({str(out)!r})."
    )
    return 0
