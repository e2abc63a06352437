"""Stochastic drilling studies: Monte Carlo over the formation and sweeps over operating points,
run in chunks, written incrementally to Parquet, resumable, locally or on a Dask cluster.

A :class:`Study` is a base configuration, the per-case random inputs (distributions of flat
configuration keys and, optionally, a random layered formation), an optional deterministic
sweep, the number of cases, the seed and the chunk size. :func:`run_study` splits the cases into
chunks; each chunk is one call of the batch engine and one Parquet file in the output
directory. :func:`load_study` reads them back as one DataFrame.

Cases and draws
    Case ``i`` (0-based) belongs to sweep point ``i // cases_per_point`` and is replicate
    ``i % cases_per_point`` there. Its random inputs are drawn with
    :func:`drillstring.streams.case_rng` from ``(seed, replicate, name)``: they depend only
    on the seed and the case index, never on chunking, threads or workers. Every sweep point sees
    the same formations (common random numbers), so differences between points are the effect of
    the operating point, not of sampling noise. A study without a sweep has one point and
    ``replicate = case``.

Output directory
    ``study.toml`` (the resolved specification, written first) and one
    ``chunk-NNNNNN.parquet`` per chunk of ``chunk_size`` cases. A chunk is written to a
    temporary name and renamed when complete, with page checksums; on a rerun a chunk is
    skipped only if it is valid Parquet carrying this study's fingerprint and exactly its cases,
    otherwise it is recomputed. A directory holding a different study is refused.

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

import hashlib
import itertools
import json
import math
import os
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
from .config import Config, preset, read_toml
from .config import _check_int as _int
from .errors import ConfigError, ConfigTypeError
from .formation import Distribution, RandomLayers, distribution_from_dict
from .progress import Progress
from .streams import case_draws

__all__ = [
    "COUNT_METRICS",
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


class StudyError(RuntimeError):
    """A study cannot run or be loaded: the output directory holds another study, or cases are
    missing or duplicated."""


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
    """

    base: Config
    n_cases: int
    seed: int
    chunk_size: int = 1000
    distributions: Mapping[str, Distribution] = field(default_factory=dict)
    layers: RandomLayers | None = None
    sweep: Mapping[str, Sequence[float]] = field(default_factory=dict)
    series: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.base, Config):
            raise ConfigTypeError(
                f"base must be a Config, got {type(self.base).__name__}", field="base"
            )
        for name in ("n_cases", "chunk_size"):
            object.__setattr__(self, name, _int(f"study.{name}", getattr(self, name), 1))
        object.__setattr__(self, "seed", _int("study.seed", self.seed, 0))
        core = self.base.to_core_dict()

        def numeric(where: str, key: str) -> str:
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
            arr = np.asarray(values, dtype=float)
            if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
                raise ConfigError(
                    f"sweep.{key} must be a non-empty list of finite numbers, got {values!r}",
                    field=f"sweep.{key}",
                    value=values,
                    allowed="a non-empty list of finite numbers",
                )
            sweep[flat] = tuple(float(v) for v in arr)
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
        if self.n_cases % self.n_points:
            raise ConfigError(
                f"study.n_cases = {self.n_cases} is not a multiple of the {self.n_points} sweep"
                " points",
                field="study.n_cases",
                value=self.n_cases,
                allowed=f"a multiple of {self.n_points}",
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
        ``base.file``."""
        _reject(data, ("study", "base", "distributions", "layers", "sweep", "series"), "")
        head = data.get("study", {})
        _reject(head, ("n_cases", "cases_per_point", "seed", "chunk_size"), "study")
        sweep = dict(data.get("sweep", {}))
        n_points = math.prod(len(v) for v in sweep.values() if isinstance(v, list))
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
        return cls(
            base=base_config(data.get("base", {}), root),
            n_cases=n_cases,
            seed=head["seed"],
            chunk_size=head.get("chunk_size", 1000),
            distributions=dict(data.get("distributions", {})),
            layers=None if layers is None else RandomLayers.from_dict(layers),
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
        raise ConfigTypeError("[base] must be a table", field="base")
    table = dict(table)
    name, path = table.pop("preset", None), table.pop("file", None)
    if name is not None and path is not None:
        raise ConfigError("give base.preset or base.file, not both", field="base.file")
    if name is not None:
        start = preset(name).to_dict()
    elif path is not None:
        from .config import load

        start = load((root or Path.cwd()) / path).to_dict()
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


def load_study_spec(path: str | Path) -> Study:
    """Read a study specification from a TOML file."""
    path = Path(path)
    return Study.from_dict(read_toml(path, "study"), root=path.parent)


def _reject(table: object, allowed: Sequence[str], where: str) -> None:
    if not isinstance(table, Mapping):
        raise ConfigTypeError(f"[{where}] must be a table", field=where)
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
) -> dict[str, Any]:
    """One batch call: ``_drillcore.simulate_batch`` (rayon, GIL released; see
    ``_drillcore.pyi``)."""
    from . import _drillcore

    extra = {} if series is None else {"series": {"signals": list(series["signals"]),
                                                   "every": series["every"]}}  # fmt: skip
    return _drillcore.simulate_batch(
        dict(base), dict(overrides), threads, formation=formation, **extra
    )


def _engine_overrides(study: Study, inputs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The per-case scalar keys the engine reads: the sweep and drawn configuration keys."""
    keys = (*study.sweep, *study.distributions)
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
    meta = {_META_KEY: study.fingerprint().encode()}
    if study.series is not None:
        t = np.asarray(outputs["series.t"], dtype=float)
        meta[_SERIES_T_KEY] = json.dumps(t.tolist()).encode()
        for name in study.series["signals"]:
            values = np.ascontiguousarray(outputs[f"series.{name}"], dtype=float)
            flat = pa.array(values.reshape(-1), type=pa.float64())
            arrays[f"series.{name}"] = pa.FixedSizeListArray.from_arrays(flat, t.size)
    return pa.table(arrays).replace_schema_metadata(meta)


_INDEX = ("case", "point", "replicate")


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
    """What :func:`run_study` did; ``n_failed`` counts the failed cases of all chunks."""

    out_dir: Path
    n_cases: int
    n_chunks: int
    computed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    n_failed: int = 0


def chunk_path(out_dir: Path, chunk: int) -> Path:
    return out_dir / f"chunk-{chunk:06d}.parquet"


def _read_chunk(path: Path, study: Study, chunk: int, fingerprint: str) -> pa.Table | None:
    """The table in chunk file ``path`` if it is valid Parquet of this study holding exactly
    the chunk's cases (page checksums verified), else None."""
    if not path.exists():
        return None
    try:
        table = pq.read_table(path, page_checksum_verification=True)
        meta = table.schema.metadata or {}
        if meta.get(_META_KEY) != fingerprint.encode():
            return None
        cases = table.column("case").to_numpy()
        expected = study.chunk_range(chunk)
        if not np.array_equal(cases, np.arange(expected.start, expected.stop)):
            return None
        return table
    except (OSError, pa.ArrowException, KeyError, ValueError):
        return None


def _n_failed(table: pa.Table) -> int:
    return table.num_rows - pc.sum(table.column("ok")).as_py()


def _write_atomic(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:8]}.tmp")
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


def _prepare(study: Study, out_dir: Path) -> str:
    """Create or check ``out_dir``; returns the fingerprint. A directory with another study's
    specification but no chunk yet (e.g. the first chunk failed on a bad specification) is
    taken over."""
    fingerprint = study.fingerprint()
    out_dir.mkdir(parents=True, exist_ok=True)
    spec_path = out_dir / _SPEC_FILE
    has_chunks = any(out_dir.glob(_CHUNK_GLOB))
    if spec_path.exists() and has_chunks:
        try:
            existing = Study.from_dict(read_toml(spec_path, "study"))
        except ConfigError as exc:
            raise StudyError(f"{spec_path} is not a study specification: {exc}") from None
        if existing.fingerprint() != fingerprint:
            raise StudyError(
                f"{out_dir} holds a different study (fingerprint {existing.fingerprint()[:12]}"
                f" != {fingerprint[:12]}); use another output directory"
            )
    else:
        tmp = spec_path.with_name(f".{_SPEC_FILE}.{os.getpid()}.tmp")
        tmp.write_text(study.dumps(), encoding="utf-8")
        os.replace(tmp, spec_path)
    for stale in out_dir.glob(".*.tmp"):  # left by a crash during a write
        stale.unlink(missing_ok=True)
    return fingerprint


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
        kept; a different study there is refused with :class:`StudyError`.
    threads : int
        Threads of the batch engine per chunk (0: rayon's default, the available parallelism
        or ``RAYON_NUM_THREADS``). With ``client``, the threads each task uses on its worker;
        0 there means 1, as Dask already runs one task per worker thread. Results do not
        depend on it.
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
    out_dir = Path(out_dir)
    fingerprint = _prepare(study, out_dir)
    report = StudyReport(out_dir=out_dir, n_cases=study.n_cases, n_chunks=study.n_chunks)
    todo = []
    bar = Progress(study.n_cases, desc=out_dir.name or "study", enabled=progress)
    try:
        for chunk in range(study.n_chunks):
            path = chunk_path(out_dir, chunk)
            table = _read_chunk(path, study, chunk, fingerprint)
            if table is None:
                todo.append(chunk)
                continue
            n_failed = _n_failed(table)
            report.skipped.append(chunk)
            report.n_failed += n_failed
            n = len(study.chunk_range(chunk))
            bar.update(n)
            if on_chunk is not None:
                on_chunk(ChunkDone(chunk, n, n_failed, True, path))
        spec = study.to_dict()
        for chunk, table in _execute(spec, todo, threads, client, max_in_flight):
            path = chunk_path(out_dir, chunk)
            _write_atomic(table, path)
            n_failed = _n_failed(table)
            report.computed.append(chunk)
            report.n_failed += n_failed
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

    window = as_completed([submit(c) for c in itertools.islice(pending, max_in_flight)])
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
    tables, missing = [], []
    for chunk in range(study.n_chunks):
        path = chunk_path(out_dir, chunk)
        table = _read_chunk(path, study, chunk, fingerprint)
        if table is None:
            missing.append(chunk)
        else:
            if columns is None:  # the scalar columns; time series through load_series
                names = [c for c in table.column_names if not c.startswith("series.")]
            else:
                names = [*_INDEX, *(c for c in columns if c not in _INDEX)]
            tables.append(table.select(names))
    if missing and not allow_partial:
        raise StudyError(
            f"{out_dir}: {len(missing)} of {study.n_chunks} chunks missing or invalid (first"
            f" {missing[:5]}); rerun the study to complete it"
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
        table = _read_chunk(chunk_path(out_dir, chunk), study, chunk, fingerprint)
        if table is None:
            raise StudyError(f"{out_dir}: chunk {chunk} missing or invalid; rerun the study")
        t = np.array(json.loads(table.schema.metadata[_SERIES_T_KEY]), dtype=float)
        column = table.column(f"series.{signal}").combine_chunks()
        rows.append(column.flatten().to_numpy().reshape(len(table), t.size))
    return t, np.concatenate(rows)


def _saved_study(out_dir: Path) -> Study:
    spec_path = out_dir / _SPEC_FILE
    if not spec_path.exists():
        raise StudyError(f"{out_dir} holds no study ({_SPEC_FILE} is missing)")
    return Study.from_dict(read_toml(spec_path, "study"))


def _nullable(arrow_type: pa.DataType) -> Any:
    return {pa.int64(): pd.Int64Dtype(), pa.bool_(): pd.BooleanDtype()}.get(arrow_type)


# --- command line ---------------------------------------------------------------------------


def add_run_arguments(parser: Any) -> None:
    """``--threads`` and ``--scheduler`` (shared by ``drillstring study`` and ``map``)."""
    parser.add_argument(
        "--threads",
        type=int,
        default=0,
        metavar="N",
        help="threads of the batch engine (default 0: all CPUs; with --scheduler, per task, 0"
        " meaning 1)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on the Dask cluster at ADDRESS (e.g. tcp://host:8786); needs"
        " dask[distributed]",
    )


def add_study_arguments(parser: Any) -> None:
    """The arguments of ``drillstring study CONFIG`` (for :func:`study_main`)."""
    parser.add_argument("config", metavar="CONFIG", help="study specification (TOML)")
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (default: ./<CONFIG stem>); rerun with the same DIR to resume",
    )
    add_run_arguments(parser)


def dask_client(address: str | None) -> Any:
    """A ``dask.distributed.Client`` connected to ``address``, or a null context for None."""
    import contextlib

    if address is None:
        return contextlib.nullcontext(None)
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "--scheduler needs dask.distributed: pip install 'drillstring[dask]'"
        ) from None
    return Client(address)


def study_main(args: Any) -> int:
    """``drillstring study CONFIG``: run (or resume) the study, print where the results are.

    ``args`` has the attributes of :func:`add_study_arguments` and optionally ``quiet``
    (no progress bar). Returns the exit code: 0 when every case is on disk (failed cases are
    results, counted in the message), 2 if the output directory holds another study.
    :class:`ConfigError` (bad specification) propagates to the caller.
    """
    study = load_study_spec(args.config)
    out = Path(args.out) if args.out else Path(Path(args.config).stem)
    quiet = getattr(args, "quiet", False)
    try:
        with dask_client(args.scheduler) as client:
            report = run_study(study, out, threads=args.threads, client=client, progress=not quiet)
    except StudyError as exc:
        print(f"drillstring: error: {exc}", file=sys.stderr)
        return 2
    failed = report.n_failed
    print(
        f"{study.n_cases} cases in {out}/ ({len(report.computed)} chunks computed,"
        f" {len(report.skipped)} already complete); {failed} failed"
        f"{' (see failure_kind, failure_message)' if failed else ''}."
        f" Load with drillstring.study.load_study({str(out)!r})."
    )
    return 0
