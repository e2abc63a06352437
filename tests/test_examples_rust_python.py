"""One configuration means one run from Rust and from Python (issue 21, Must show 4): every
run configuration in ``examples/`` runs through the core's own assembly
(``RunConfig::simulate``: ``_drillcore.simulate`` of the configuration alone, the observer of
``lqr_observer`` designed in the core) and through Python (``ds.simulate(ds.load(path))``,
which hands the core the matrices of ``Config.observer_arrays()``), with the same short
``run.t_end`` on both sides, and the summaries are bit for bit the same.

Study and map specifications (a ``[study]`` or ``[map]`` table) are not run configurations
and are skipped by content; ``test_every_example_is_classified`` says which.
"""

from __future__ import annotations

import struct
from pathlib import Path

import drillstring as ds
import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.tomlio import read_toml

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.toml"))
T_END = 2.0  # s: every example, on both sides
SPEC_TABLES = ("study", "map")


def _is_spec(path: Path) -> bool:
    return any(table in read_toml(path, "example") for table in SPEC_TABLES)


RUNS = [p for p in EXAMPLES if not _is_spec(p)]


def _bits(value: object) -> object:
    """A summary value as bits: floats by their IEEE-754 representation (NaN included)."""
    if isinstance(value, float):
        return struct.pack("<d", value)
    return value


def test_every_example_is_classified():
    specs = [p.name for p in EXAMPLES if _is_spec(p)]
    assert specs == ["study_formation.toml", "study_layered.toml", "study_safe_map.toml"]
    kinds = {p.name: ds.load(p).controller.kind for p in RUNS}
    # The observer examples are there, sampled and (by a changed period) continuous below.
    assert kinds["observer_sensors.toml"] == "lqr_observer"
    assert ds.load(EXAMPLES[0].parent / "observer_sensors.toml").controller.period > 0


def _variants(path: Path) -> list[tuple[str, ds.Config]]:
    cfg = ds.load(path).replace({"run.t_end": T_END})
    out = [(path.name, cfg)]
    if cfg.controller.kind == "lqr_observer":
        # The same observer example run continuous (ideal sensors) and sampled at 100 Hz.
        base = ds.Config.paper("lqr_observer").replace({"run.t_end": T_END})
        out.append((f"{path.name}[continuous]", base))
        out.append((f"{path.name}[sampled 0.01]", base.replace({"controller.period": 0.01})))
    return out


CASES = [case for p in RUNS for case in _variants(p)]


@pytest.mark.parametrize("name,cfg", CASES, ids=[c[0] for c in CASES])
def test_rust_and_python_runs_are_bitwise_identical(name, cfg):
    python = ds.simulate(cfg)
    rust = _drillcore.simulate(cfg.to_core_dict())
    assert python.failure is None and rust["failure"] is None, name
    got, want = dict(rust["summary"]), dict(python.summary)
    assert sorted(got) == sorted(want)
    assert {k: _bits(v) for k, v in got.items()} == {k: _bits(v) for k, v in want.items()}
    signals = rust["outputs"].signals()
    observer = cfg.controller.kind == "lqr_observer"
    assert ("bit_speed_estimate" in signals) == observer, name
    if observer:
        # The observer's law, not the open loop K_m n omega_d.
        open_loop = cfg.params.n * cfg.params.k_m * cfg.params.omega_d
        assert np.abs(signals["v_c"] - open_loop).max() > 1.0
        np.testing.assert_array_equal(signals["v_c"], python["v_c"])
