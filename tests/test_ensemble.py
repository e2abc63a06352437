"""The batch engines through the wheel: the ensemble (cases side by side in SIMD lanes) gives a
case the same bits whatever the thread count, the chunking, the order of the cases or the lane
width, and agrees with the scalar engine to round-off; a bad engine name is a ValueError naming
the choices."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.errors import ConfigError
from drillstring.safemap import SafeMap, load_map_spec
from drillstring.study import STUDY_ENGINE, load_study_spec
from repo_scripts import load_script

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _study_inputs(n: int):
    study = load_study_spec(EXAMPLES / "study_formation.toml")
    core = study.base.to_core_dict()
    core["run.t_end"] = 3.0
    inputs = study.inputs(range(n))
    over = {k: np.asarray(v, float) for k, v in inputs.items() if k.startswith("params.")}
    # A few cases that cannot run (invalid k_c) keep their place.
    over["params.k_c"][[5, 17]] = -1.0
    return core, over


def _columns(out: dict) -> dict:
    return {k: np.asarray(v) for k, v in out.items()}


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if a[k].dtype.kind == "f":
            assert np.array_equal(a[k], b[k], equal_nan=True), k
        else:
            assert np.array_equal(a[k], b[k]), k


def test_a_case_does_not_depend_on_threads_chunks_order_or_width():
    n = 120
    core, over = _study_inputs(n)
    run = lambda o, threads, engine: _columns(  # noqa: E731
        _drillcore.simulate_batch(core, o, threads, engine=engine))
    ref = run(over, 1, "lanes4")
    assert ref["ok"].sum() == n - 2 and not ref["ok"][5] and not ref["ok"][17]
    for engine in ("auto", "lanes4", "lanes8"):
        _assert_same(ref, run(over, 2, engine))
    parts = [run({k: v[s:s + 37] for k, v in over.items()}, 2, "auto") for s in range(0, n, 37)]
    _assert_same(ref, {k: np.concatenate([p[k] for p in parts]) for k in ref})
    perm = np.random.default_rng(3).permutation(n)
    shuffled = run({k: v[perm] for k, v in over.items()}, 1, "lanes8")
    back = np.argsort(perm)
    _assert_same(ref, {k: v[back] for k, v in shuffled.items()})


def test_the_ensemble_agrees_with_the_scalar_engine():
    n = 120
    core, over = _study_inputs(n)
    lanes = _columns(_drillcore.simulate_batch(core, over, 2, engine="auto"))
    scalar = _columns(_drillcore.simulate_batch(core, over, 2, engine="scalar"))
    assert np.array_equal(lanes["ok"], scalar["ok"])
    assert np.array_equal(lanes["failure_kind"], scalar["failure_kind"])
    ok = scalar["ok"].astype(bool)
    for key in ("mean_bit_speed_last_half", "rms_top_torque", "peak_lateral"):
        rel = np.abs(lanes[key][ok] - scalar[key][ok]) / np.abs(scalar[key][ok])
        assert rel.max() < 1e-4, key  # round-off, grown by the dynamics
        assert np.median(rel) < 1e-10, key


def test_an_unknown_engine_is_a_value_error():
    core, over = _study_inputs(20)
    with pytest.raises(ValueError, match="engine = \"gpu\": allowed are 'auto', 'scalar'"):
        _drillcore.simulate_batch(core, over, 1, engine="gpu")


def test_a_map_passes_its_engine_to_every_controller(tmp_path):
    spec = load_map_spec(EXAMPLES / "study_safe_map.toml")
    assert spec.engine == "scalar"  # pinned: the engine of the map docs/studies.md shows
    assert {spec.study(k).engine for k in spec.controllers} == {"scalar"}
    text = (EXAMPLES / "study_safe_map.toml").read_text()
    (tmp_path / "d.toml").write_text(text.replace('\nengine = "scalar"', '\n# engine = "scalar"'))
    assert load_map_spec(tmp_path / "d.toml").engine == STUDY_ENGINE == "ensemble"
    with pytest.raises(ConfigError, match="^map.engine = 'gpu': allowed are 'ensemble' or") as info:
        SafeMap(base=spec.base, omega_d=[10.0], f_0=[1e5], cases_per_point=1, seed=0, engine="gpu")
    assert info.value.field == "map.engine"


def test_the_docs_quote_the_ensemble_benchmark_output():
    bench = load_script("benches/bench_ensemble.py")
    blocks = bench._BLOCK.findall((ROOT / "docs" / "performance.md").read_text())
    data = {
        name: json.loads((ROOT / "docs" / "figures" / f"{name}.json").read_text())
        for _, name, _, _ in blocks
    }
    assert set(data) >= {"ensemble", "ensemble-avx2"}
    for _, name, text, _ in blocks:
        assert text == bench.render(data[name]), (
            f"docs/performance.md does not quote docs/figures/{name}.json; rerun `python"
            f" benches/bench_ensemble.py --from-json docs/figures/{name}.json --write-docs`"
        )
        # What the page says of the measurement holds in it.
        det = data[name]["determinism"]
        assert all(not bad for bad in det["differing_columns"].values()), name
        assert det["ensemble_vs_scalar"]["same_failures"], name
    # Measured on an AVX-512 and an AVX2 machine: the same results (one arithmetic, any ISA).
    first, second = (
        data[name]["determinism"] | {"map_flips": data[name]["map_flips"]}
        for name in ("ensemble", "ensemble-avx2")
    )
    assert first == second
