"""Stochastic studies: reproducible draws, determinism across threads, chunking and a Dask
LocalCluster, resume after an interruption or a kill, corrupt-chunk detection, failing cases."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from drillstring import _drillcore
from drillstring.config import Config
from drillstring.errors import ConfigError
from drillstring.formation import (
    LogNormal,
    Normal,
    RandomLayers,
    TruncatedNormal,
    Uniform,
    case_rng,
    distribution_from_dict,
)
from drillstring.study import (
    SUMMARY_METRICS,
    Study,
    StudyError,
    chunk_path,
    load_series,
    load_study,
    load_study_spec,
    run_study,
)

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
T_END = 5.0  # short runs keep each test to a few seconds; the study machinery is the same


def short(controller: str = "lqr") -> Config:
    cfg = Config.paper(controller)
    return dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, t_end=T_END, dt=0.01))


def formation_study(n_cases: int = 40, chunk_size: int = 16, seed: int = 7, **kw) -> Study:
    return Study(
        base=short(),
        n_cases=n_cases,
        seed=seed,
        chunk_size=chunk_size,
        distributions={
            "k_c": LogNormal(median=2.5e7, sigma=0.5),
            "mu": TruncatedNormal(mean=0.3, std=0.1, low=0.05, high=0.6),
            "params.zeta": Uniform(low=0.05, high=0.15),
        },
        **kw,
    )


# --- draws ------------------------------------------------------------------------------------


def test_draws_depend_only_on_seed_and_case():
    study = formation_study(n_cases=30)
    whole = study.inputs(range(30))
    parts = [study.inputs(range(a, b)) for a, b in ((0, 7), (7, 8), (8, 30))]
    for key, values in whole.items():
        np.testing.assert_array_equal(values, np.concatenate([p[key] for p in parts]))
    again = formation_study(n_cases=30, chunk_size=5).inputs(range(30))
    for key in whole:
        np.testing.assert_array_equal(whole[key], again[key])
    other = formation_study(n_cases=30, seed=8).inputs(range(30))
    assert not np.any(other["params.k_c"] == whole["params.k_c"])
    # Each quantity has its own stream: dropping one leaves the others' draws unchanged.
    fewer = dataclasses.replace(
        study, distributions={"params.mu": study.distributions["params.mu"]}
    ).inputs(range(30))
    np.testing.assert_array_equal(fewer["params.mu"], whole["params.mu"])


def test_distributions_have_their_moments_and_bounds():
    rng = case_rng(1, 0, "x")
    n = 20_000
    normal = np.array([Normal(mean=2.0, std=0.5).draw(rng) for _ in range(n)])
    assert abs(normal.mean() - 2.0) < 0.02 and abs(normal.std() - 0.5) < 0.02
    logn = np.array([LogNormal(median=3.0, sigma=0.4).draw(rng) for _ in range(n)])
    assert abs(np.median(logn) / 3.0 - 1.0) < 0.02
    assert abs(np.log(logn).std() - 0.4) < 0.01
    uni = np.array([Uniform(low=-1.0, high=3.0).draw(rng) for _ in range(n)])
    assert uni.min() >= -1.0 and uni.max() < 3.0 and abs(uni.mean() - 1.0) < 0.03
    trunc = TruncatedNormal(mean=0.0, std=1.0, low=0.0, high=math.inf)
    half = np.array([trunc.draw(rng) for _ in range(n)])
    assert half.min() >= 0.0
    assert abs(half.mean() - math.sqrt(2.0 / math.pi)) < 0.02  # half-normal mean


def test_distribution_errors_name_the_key():
    with pytest.raises(ConfigError, match=r"distributions.params.k_c.sigma = -1.0 is out of"):
        distribution_from_dict("distributions.params.k_c", {"kind": "lognormal", "sigma": -1.0})
    with pytest.raises(ConfigError, match="kind = 'gauss' is not allowed"):
        distribution_from_dict("d", {"kind": "gauss"})
    with pytest.raises(ConfigError, match="unknown key d.'scale'"):
        distribution_from_dict("d", {"kind": "normal", "scale": 1.0})
    with pytest.raises(ConfigError, match="not a numeric configuration key"):
        Study(base=short(), n_cases=2, seed=0, distributions={"controller.kind": Normal()})
    with pytest.raises(ConfigError, match="positive values"):
        RandomLayers(n_layers=2, thickness=Normal(mean=0.1, std=0.01))


def test_the_engine_is_checked_and_recorded():
    with pytest.raises(ConfigError, match="engine = 'gpu': allowed are 'ensemble' or 'scalar'"):
        Study(base=short(), n_cases=2, seed=0, engine="gpu")
    scalar = Study(base=short(), n_cases=2, seed=0, engine="scalar")
    assert Study.from_dict(scalar.to_dict()).engine == "scalar"
    # Another engine gives other bits: it is another study (resuming is refused).
    assert scalar.fingerprint() != Study(base=short(), n_cases=2, seed=0).fingerprint()


def test_random_layers_draws():
    layers = RandomLayers(
        n_layers=3,
        thickness=Uniform(low=0.01, high=0.05),
        properties={"k_c": LogNormal(median=2.5e7, sigma=1.0)},
    )
    a, b = layers.draw(3, 5), layers.draw(3, 5)
    np.testing.assert_array_equal(a["thickness"], b["thickness"])
    assert a["thickness"][-1] == math.inf and np.all(a["thickness"][:-1] > 0.01)
    assert a["k_c"].shape == (3,)
    study = Study(base=short(), n_cases=4, seed=3, layers=layers)
    inputs = study.inputs(range(4))
    assert inputs["formation.k_c.2"][0] == layers.draw(3, 0)["k_c"][2]


# --- specification ----------------------------------------------------------------------------


def test_example_studies_load():
    for path in sorted(EXAMPLES.glob("study_*.toml")):
        text = path.read_text()
        if "[map]" in text:
            continue  # a safe-map specification (drillstring.safemap)
        study = load_study_spec(path)
        again = Study.from_dict(study.to_dict())
        assert again.fingerprint() == study.fingerprint(), path.name


def test_sweep_points_and_common_draws():
    study = Study(
        base=short(),
        n_cases=12,
        seed=2,
        sweep={"omega_d": [8.0, 11.6], "f_0": [80e3, 100e3, 120e3]},
        distributions={"k_c": LogNormal(median=2.5e7, sigma=0.3)},
    )
    assert study.n_points == 6 and study.cases_per_point == 2
    inputs = study.inputs(range(12))
    np.testing.assert_array_equal(inputs["params.omega_d"], np.repeat([8.0, 11.6], 6))
    np.testing.assert_array_equal(inputs["params.f_0"], np.tile(np.repeat([80e3, 1e5, 12e4], 2), 2))
    # Every point sees the same formations (common random numbers).
    np.testing.assert_array_equal(inputs["params.k_c"], np.tile(inputs["params.k_c"][:2], 6))
    with pytest.raises(ConfigError, match="not a multiple of the 6 sweep points"):
        dataclasses.replace(study, n_cases=13)


# --- running ----------------------------------------------------------------------------------


def test_results_match_single_runs_and_one_thread_equals_two(tmp_path):
    study = formation_study()
    run_study(study, tmp_path / "t1", threads=1, progress=False)
    run_study(study, tmp_path / "t2", threads=2, progress=False)
    one, two = load_study(tmp_path / "t1"), load_study(tmp_path / "t2")
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    assert list(one["case"]) == list(range(40)) and one["ok"].all()
    # Other chunking, same cases.
    run_study(dataclasses.replace(study, chunk_size=40), tmp_path / "c40", progress=False)
    pd.testing.assert_frame_equal(one, load_study(tmp_path / "c40"), check_exact=True)
    # On the scalar engine a row is exactly the standalone simulation of its inputs; the
    # default (ensemble) engine agrees with it to round-off.
    run_study(dataclasses.replace(study, engine="scalar"), tmp_path / "s", progress=False)
    scalar = load_study(tmp_path / "s")
    row = scalar.iloc[13]
    core = study.base.to_core_dict()
    for key in ("params.k_c", "params.mu", "params.zeta"):
        core[key] = float(row[key])
    summary = _drillcore.simulate(core)["summary"]
    for name in SUMMARY_METRICS:
        assert row[name] == summary[name], name
        np.testing.assert_allclose(one[name], scalar[name], rtol=1e-4, atol=1e-12, err_msg=name)


def test_dask_local_cluster_gives_identical_parquet(tmp_path):
    distributed = pytest.importorskip("distributed")
    study = formation_study(n_cases=24, chunk_size=6)
    run_study(study, tmp_path / "local", threads=2, progress=False)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        report = run_study(study, tmp_path / "dask", client=client, progress=False)
        # More chunks than tasks in flight: submitted as others complete.
        one_by_one = run_study(
            study, tmp_path / "dask1", client=client, progress=False, max_in_flight=1
        )
    assert sorted(report.computed) == sorted(one_by_one.computed) == list(range(4))
    local = load_study(tmp_path / "local")
    pd.testing.assert_frame_equal(local, load_study(tmp_path / "dask"), check_exact=True)
    pd.testing.assert_frame_equal(local, load_study(tmp_path / "dask1"), check_exact=True)


class Interrupt(Exception):
    pass


def test_resume_after_interruption_skips_completed_chunks(tmp_path):
    study = formation_study(n_cases=40, chunk_size=10)
    seen = []

    def stop_after_first(done):
        seen.append(done.chunk)
        raise Interrupt

    with pytest.raises(Interrupt):
        run_study(study, tmp_path, progress=False, on_chunk=stop_after_first)
    assert seen == [0] and chunk_path(tmp_path, 0).exists()
    assert not chunk_path(tmp_path, 1).exists()
    with pytest.raises(StudyError, match="3 of 4 chunks missing"):
        load_study(tmp_path)
    partial = load_study(tmp_path, allow_partial=True, columns=["params.k_c", "ok"])
    assert list(partial["case"]) == list(range(10))
    assert list(partial.columns) == ["case", "point", "replicate", "params.k_c", "ok"]
    mtime = chunk_path(tmp_path, 0).stat().st_mtime_ns
    report = run_study(study, tmp_path, progress=False)
    assert report.skipped == [0] and report.computed == [1, 2, 3]
    assert chunk_path(tmp_path, 0).stat().st_mtime_ns == mtime  # not rewritten
    df = load_study(tmp_path)
    assert list(df["case"]) == list(range(40))
    run_study(study, tmp_path / "fresh", progress=False)
    pd.testing.assert_frame_equal(df, load_study(tmp_path / "fresh"), check_exact=True)


def test_resume_after_the_process_is_killed(tmp_path):
    out = tmp_path / "killed"
    spec = tmp_path / "study.toml"
    # 30 s cases, so the study runs long enough to be killed part way.
    spec.write_text(
        textwrap.dedent(
            """
            [study]
            n_cases = 200
            seed = 11
            chunk_size = 10
            [base]
            preset = "paper_open_loop"
            [base.run]
            dt = 0.01
            [distributions]
            k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.3 }
            """
        )
    )
    code = (
        "import sys; from drillstring.study import load_study_spec, run_study;"
        "run_study(load_study_spec(sys.argv[1]), sys.argv[2], threads=1, progress=False)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(spec), str(out)])
    try:
        deadline = time.monotonic() + 60
        while not chunk_path(out, 1).exists():
            assert proc.poll() is None, "the study finished or failed before it was killed"
            assert time.monotonic() < deadline
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    done_before = {p.name for p in out.glob("chunk-*.parquet")}
    assert 2 <= len(done_before) < 20
    report = run_study(load_study_spec(spec), out, progress=False)
    assert len(report.skipped) == len(done_before)
    assert len(report.skipped) + len(report.computed) == 20
    df = load_study(out)
    assert list(df["case"]) == list(range(200))
    assert not list(out.glob(".*.tmp"))


def test_corrupt_chunk_is_detected_and_recomputed(tmp_path):
    study = formation_study(n_cases=30, chunk_size=10)
    run_study(study, tmp_path, progress=False)
    reference = load_study(tmp_path)
    truncated = chunk_path(tmp_path, 1)
    data = truncated.read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    garbage = chunk_path(tmp_path, 2)
    garbage.write_bytes(b"PAR1" + b"\0" * 100)
    with pytest.raises(StudyError, match="2 of 3 chunks missing or invalid"):
        load_study(tmp_path)
    report = run_study(study, tmp_path, progress=False)
    assert report.skipped == [0] and report.computed == [1, 2]
    pd.testing.assert_frame_equal(reference, load_study(tmp_path), check_exact=True)
    # A valid Parquet file with the wrong cases (or of another study) is not accepted either.
    table = pq.read_table(chunk_path(tmp_path, 0))
    pq.write_table(table.slice(0, 9), chunk_path(tmp_path, 0))
    assert run_study(study, tmp_path, progress=False).computed == [0]


def test_another_study_in_the_directory_is_refused(tmp_path):
    run_study(formation_study(n_cases=4, chunk_size=4), tmp_path, progress=False)
    with pytest.raises(StudyError, match="holds a different study"):
        run_study(formation_study(n_cases=4, chunk_size=4, seed=99), tmp_path, progress=False)


def test_a_specification_the_engine_rejects_fails_before_any_chunk(tmp_path):
    # wall.k_w is a compliant-wall setting; the base uses the impact wall.
    bad = Study(base=short(), n_cases=4, seed=0, distributions={"wall.k_w": Uniform(1e7, 1e8)})
    with pytest.raises(ConfigError, match="wall.k_w"):
        run_study(bad, tmp_path, progress=False)
    assert not list(tmp_path.glob("chunk-*"))
    good = formation_study(n_cases=4, chunk_size=4)  # the directory is free to reuse
    assert run_study(good, tmp_path, progress=False).computed == [0]


def test_failing_cases_are_recorded_and_do_not_affect_the_others(tmp_path):
    # k_c = 1e30 N/m: the step size underflows; k_c = -1: rejected by the core's validation.
    study = Study(
        base=short(),
        n_cases=6,
        seed=0,
        chunk_size=3,
        sweep={"k_c": [2.5e7, 1e30, -1.0]},
        distributions={"mu": Uniform(low=0.25, high=0.35)},
    )
    report = run_study(study, tmp_path, progress=False)
    assert report.n_failed == 4
    df = load_study(tmp_path).set_index("case")
    assert list(df["ok"]) == [True, True, False, False, False, False]
    stiff = df.loc[[2, 3]]
    assert (stiff["failure_kind"] == "step_size_too_small").all()
    assert (stiff["failure_t"] > 0).all() and (stiff["failure_t"] < T_END).all()
    assert stiff["failure_message"].str.contains("step size").all()
    assert stiff["peak_bit_speed"].notna().all()  # the outputs up to the failure are kept
    assert (stiff["t_reached"] <= stiff["failure_t"]).all() and stiff["n_rhs"].isna().all()
    bad = df.loc[[4, 5]]
    assert (bad["failure_kind"] == "invalid_config").all()
    assert bad["failure_message"].str.contains("k_c").all()
    assert bad["peak_bit_speed"].isna().all() and bad["n_impacts"].isna().all()
    assert df.loc[[0, 1], "failure_kind"].isna().all()
    # The good cases are exactly what a study of only them gives.
    good = load_study(_run(dataclasses.replace(study, sweep={"k_c": [2.5e7]}, n_cases=2), tmp_path))
    columns = [c for c in good.columns if c not in ("case", "point", "replicate")]
    pd.testing.assert_frame_equal(
        df.loc[[0, 1], columns].reset_index(drop=True), good[columns], check_exact=True
    )


def _run(study: Study, tmp_path: Path) -> Path:
    out = tmp_path / f"study-{study.fingerprint()[:8]}"
    run_study(study, out, progress=False)
    return out


def test_random_layered_formation_runs_through_the_engine(tmp_path):
    # ROP = 4.4 mm/s at Table 1, so in 5 s the bit drills 22 mm: through both interfaces.
    layers = RandomLayers(
        n_layers=3,
        thickness=Uniform(low=0.002, high=0.006),
        properties={"k_c": LogNormal(median=2.5e7, sigma=0.5)},
    )
    study = Study(base=short(), n_cases=8, seed=4, chunk_size=4, layers=layers, engine="scalar")
    run_study(study, tmp_path, progress=False)
    df = load_study(tmp_path)
    assert df["ok"].all() and (df["final_layer"] == 2).all()
    assert (df["formation.thickness.2"] == math.inf).all()
    row = df.iloc[5]
    core = study.base.to_core_dict()
    core["formation.thickness"] = [float(row[f"formation.thickness.{j}"]) for j in range(3)]
    core["formation.k_c"] = [float(row[f"formation.k_c.{j}"]) for j in range(3)]
    raw = _drillcore.simulate(core)
    assert list(raw["events"]["kind"]).count("layer_change") == 2
    for name in SUMMARY_METRICS:
        assert row[name] == raw["summary"][name], name


def test_a_study_without_random_inputs_runs_every_case(tmp_path):
    study = Study(base=short(), n_cases=3, seed=0, chunk_size=2)
    run_study(study, tmp_path, progress=False)
    df = load_study(tmp_path)
    assert len(df) == 3 and df["ok"].all() and df["peak_bit_speed"].nunique() == 1


def test_decimated_series_are_kept_per_case(tmp_path):
    study = dataclasses.replace(
        formation_study(n_cases=6, chunk_size=4),
        series={"signals": ["bit_speed", "wob"], "every": 10},
        engine="scalar",  # rows equal to single runs bit for bit
    )
    run_study(study, tmp_path, progress=False)
    t, bit = load_series(tmp_path, "bit_speed")
    _, wob = load_series(tmp_path, "wob")
    assert bit.shape == wob.shape == (6, t.size) and t.size == 51
    df = load_study(tmp_path)
    assert not [c for c in df.columns if c.startswith("series.")]
    core = study.base.to_core_dict()
    for key in study.distributions:
        core[key] = float(df.loc[4, key])
    raw = _drillcore.simulate(core)
    np.testing.assert_array_equal(t, raw["t"][::10])
    np.testing.assert_array_equal(bit[4], raw["outputs"].signals()["bit_speed"][::10])
    np.testing.assert_array_equal(wob[4], raw["outputs"].signals()["wob"][::10])
    assert run_study(study, tmp_path, progress=False).skipped == [0, 1]
    with pytest.raises(StudyError, match="no series 'x'"):
        load_series(tmp_path, "x")
    with pytest.raises(ConfigError, match="series.signals"):
        dataclasses.replace(study, series={"signals": ["speed"]})
    with pytest.raises(ConfigError, match="run.t_end varies"):
        dataclasses.replace(study, distributions={"run.t_end": Uniform(low=4.0, high=5.0)})
