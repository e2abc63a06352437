"""Studies under hostile conditions: tampered, foreign or stale chunk files are recomputed and
never trusted; a garbage specification is a clean error; a second writer is refused by the
directory's lock and nothing is lost; a starting run removes only stale temporaries of its own
kind; Ctrl-C leaves a resumable study; foreign or tampered result files are rejected."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from drillstring import study as study_module
from drillstring.config import Config
from drillstring.dirlock import LOCK_FILE, exclusive
from drillstring.errors import ConfigError, FileFormatError, StudyError
from drillstring.formation import LogNormal
from drillstring.result import Result
from drillstring.study import (
    InvalidChunk,
    Study,
    check_chunk,
    chunk_path,
    chunk_schema,
    load_study,
    run_study,
)

T_END = 2.0


def small_study(seed: int = 7, n_cases: int = 12, chunk_size: int = 4) -> Study:
    cfg = Config.paper("lqr")
    cfg = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, t_end=T_END, dt=0.01))
    return Study(base=cfg, n_cases=n_cases, seed=seed, chunk_size=chunk_size,
                 distributions={"k_c": LogNormal(median=2.5e7, sigma=0.5)})  # fmt: skip


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> tuple[Study, pd.DataFrame]:
    spec = small_study()
    out = tmp_path_factory.mktemp("reference")
    run_study(spec, out, progress=False)
    return spec, load_study(out)


def fresh(tmp_path: Path, spec: Study) -> Path:
    out = tmp_path / "study"
    run_study(spec, out, progress=False)
    return out


def rewrite(path: Path, table: pa.Table) -> None:
    pq.write_table(table, path, write_page_checksum=True)


# --- chunks that must not be trusted ------------------------------------------------------------


def footer_range(data: bytes) -> range:
    """Byte offsets of a Parquet file's footer (file metadata, schema, key-value metadata)."""
    n = int.from_bytes(data[-8:-4], "little")
    return range(len(data) - 8 - n, len(data) - 8)


def test_a_byte_flip_anywhere_in_the_footer_is_never_trusted(tmp_path, reference):
    spec, expected = reference
    out = fresh(tmp_path, spec)
    path = chunk_path(out, 1)
    original = path.read_bytes()
    footer = footer_range(original)
    fingerprint = spec.fingerprint()
    rng = np.random.default_rng(0)
    positions = sorted(set(rng.choice(footer, size=min(150, len(footer)), replace=False)))
    names = [i for i in footer if original.startswith(b"peak_bit_speed", i)]
    positions += names  # the case: a column name that is no longer UTF-8
    outcomes = {"rejected": 0, "identical": 0}
    rejected = []
    for pos in positions:
        data = bytearray(original)
        data[pos] ^= 0xFF
        path.write_bytes(bytes(data))
        try:
            table = study_module._read_chunk(path, spec, 1, fingerprint)
        except InvalidChunk:
            outcomes["rejected"] += 1
            rejected.append(pos)
            with pytest.raises(StudyError, match="1 of 3 chunks missing or invalid"):
                load_study(out)
            continue
        # Accepted only if it decodes to exactly this chunk (e.g. a flip in unused statistics).
        outcomes["identical"] += 1
        got = load_study(out)
        pd.testing.assert_frame_equal(got, expected, check_exact=True)
        assert table.schema.equals(chunk_schema(spec), check_metadata=False)
    print(f"footer byte flips: {outcomes}")
    assert outcomes["rejected"] > len(positions) // 2, outcomes
    assert names[0] in rejected  # the schema's name of the column
    data = bytearray(original)
    data[names[0]] ^= 0xFF
    path.write_bytes(bytes(data))
    report = run_study(spec, out, progress=False)
    assert report.computed == [1]
    pd.testing.assert_frame_equal(load_study(out), expected, check_exact=True)


def _tampered(table: pa.Table, how: str) -> pa.Table:
    meta = table.schema.metadata
    if how == "missing column":
        table = table.drop_columns(["rms_top_torque"])
    elif how == "extra column":
        table = table.append_column("extra", pa.array(np.zeros(table.num_rows)))
    elif how == "retyped column":
        i = table.schema.get_field_index("n_impacts")
        table = table.set_column(i, "n_impacts", pc_cast(table.column("n_impacts")))
    elif how == "renamed column":
        table = table.rename_columns(["Case", *table.column_names[1:]])
    elif how == "reordered columns":
        names = table.column_names
        table = table.select([names[1], names[0], *names[2:]])
    elif how == "changed input":
        i = table.schema.get_field_index("params.k_c")
        values = table.column("params.k_c").to_numpy().copy()
        values[0] *= 1.0 + 1e-15
        table = table.set_column(i, "params.k_c", pa.array(values))
    elif how == "shifted cases":
        table = table.set_column(0, "case", pa.array(table.column("case").to_numpy() + 1))
    elif how == "no version":
        meta = {k: v for k, v in meta.items() if k != b"drillstring.version"}
    elif how == "another version":
        meta = {**meta, b"drillstring.version": b"0.0.1"}
    elif how == "another study":
        meta = {**meta, b"drillstring.study": b"0" * 64}
    elif how == "null ok":
        i = table.schema.get_field_index("ok")
        table = table.set_column(i, "ok", pa.array([None] * table.num_rows, type=pa.bool_()))
    return table.replace_schema_metadata(meta)


def pc_cast(column):
    import pyarrow.compute as pc

    return pc.cast(column, pa.float64())


TAMPERINGS = ["missing column", "extra column", "retyped column", "renamed column",
              "reordered columns", "changed input", "shifted cases", "no version",
              "another version", "another study", "null ok"]  # fmt: skip


@pytest.mark.parametrize("how", TAMPERINGS)
def test_a_chunk_of_the_wrong_schema_or_version_is_recomputed(tmp_path, reference, capsys, how):
    spec, expected = reference
    out = fresh(tmp_path, spec)
    path = chunk_path(out, 2)
    rewrite(path, _tampered(pq.read_table(path), how))
    with pytest.raises(StudyError, match="1 of 3 chunks missing or invalid"):
        load_study(out)
    capsys.readouterr()
    report = run_study(spec, out, progress=False)
    assert report.computed == [2] and report.skipped == [0, 1]
    err = capsys.readouterr().err
    assert f"{path}: not a valid chunk of this study (" in err and "recomputing it" in err
    pd.testing.assert_frame_equal(load_study(out), expected, check_exact=True)


def test_check_chunk_accepts_exactly_a_valid_chunk(reference, tmp_path):
    spec, _ = reference
    out = fresh(tmp_path, spec)
    table = pq.read_table(chunk_path(out, 0))
    check_chunk(table, spec, 0, spec.fingerprint())  # valid: no exception
    with pytest.raises(InvalidChunk, match="3 rows instead of 4"):
        check_chunk(table.slice(0, 3), spec, 0, spec.fingerprint())
    with pytest.raises(InvalidChunk, match="column 'case' is not this chunk's"):
        check_chunk(table, spec, 1, spec.fingerprint())  # chunk 0's table as chunk 1


def test_a_chunk_that_is_not_a_file_is_recomputed(tmp_path, reference, capsys):
    spec, expected = reference
    out = fresh(tmp_path, spec)
    path = chunk_path(out, 0)
    path.unlink()
    path.mkdir()
    with pytest.raises(StudyError, match="not a regular file"):
        load_study(out)
    path.rmdir()
    os.mkfifo(path)  # reading it must not block
    with pytest.raises(StudyError, match="not a regular file"):
        load_study(out)
    path.unlink()
    assert run_study(spec, out, progress=False).computed == [0]
    pd.testing.assert_frame_equal(load_study(out), expected, check_exact=True)


# --- specifications -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "garbage",
    [b"\xff\xfe\x00garbage", b"[study\n", b"[study]\nn_cases = 'x'\nseed = 1\n",
     b"x = " + b"[" * 1000 + b"]" * 1000, os.urandom(512)],
)  # fmt: skip
def test_a_garbage_study_toml_is_a_clean_error(tmp_path, reference, garbage):
    spec, _ = reference
    out = fresh(tmp_path, spec)
    (out / "study.toml").write_bytes(garbage)
    with pytest.raises(StudyError, match="study.toml is not a valid study specification"):
        load_study(out)
    with pytest.raises(StudyError, match="study.toml is not a valid study specification"):
        run_study(spec, out, progress=False)  # chunks there: it is not overwritten
    assert (out / "study.toml").read_bytes() == garbage


def test_a_foreign_directory_is_not_a_study(tmp_path):
    with pytest.raises(StudyError, match="holds no study"):
        load_study(tmp_path)
    spec = small_study(n_cases=4)
    out = fresh(tmp_path, spec)
    pq.write_table(pa.table({"a": [1, 2]}), chunk_path(out, 0))
    with pytest.raises(StudyError, match="belongs to another study"):
        load_study(out)
    with pytest.raises(StudyError, match="no column 'nope'"):
        load_study(out, columns=["nope"], allow_partial=True)


# --- the lock -----------------------------------------------------------------------------------


def test_a_second_writer_is_refused_naming_the_directory_and_holder(tmp_path):
    out = tmp_path / "study"
    out.mkdir()
    with exclusive(out):
        with pytest.raises(StudyError) as exc:
            run_study(small_study(n_cases=4), out, progress=False)
        message = str(exc.value)
        assert str(out) in message and "is in use by another drillstring run" in message
        assert f"pid {os.getpid()} on " in message and "since " in message
    assert not list(out.glob("chunk-*"))  # the refused run wrote nothing
    run_study(small_study(n_cases=4), out, progress=False)  # free once released
    assert (out / LOCK_FILE).exists()


STUDY_TOML = """
[study]
n_cases = {n_cases}
seed = {seed}
chunk_size = {chunk_size}
[base]
preset = "{preset}"
[base.run]
t_end = {t_end}
dt = 0.01
[distributions]
k_c = {{ kind = "lognormal", median = 2.5e7, sigma = 0.5 }}
"""


def spec_file(path: Path, seed: int, n_cases: int = 20, chunk_size: int = 2, t_end: float = 5.0,
              preset: str = "paper_closed_loop") -> Path:  # fmt: skip
    path.write_text(STUDY_TOML.format(seed=seed, n_cases=n_cases, chunk_size=chunk_size,
                                      t_end=t_end, preset=preset))  # fmt: skip
    return path


#: About 27 ms per case of 300 s open loop (stick-slip and bit bounce) on one thread.
SLOW = {"t_end": 300.0, "preset": "paper_open_loop"}


def cli(*argv: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "drillstring.cli", *argv, "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RAYON_NUM_THREADS": "1"},
    )


@pytest.mark.parametrize("trial", range(3))
def test_two_processes_starting_different_studies_on_one_directory(tmp_path, trial):
    out = tmp_path / "shared"
    a = spec_file(tmp_path / "a.toml", seed=1)
    b = spec_file(tmp_path / "b.toml", seed=2)
    pa_, pb = cli("study", str(a), "--out", str(out)), cli("study", str(b), "--out", str(out))
    (_, err_a), (_, err_b) = pa_.communicate(timeout=300), pb.communicate(timeout=300)
    codes = {pa_.returncode, pb.returncode}
    assert codes == {0, 2}, (err_a, err_b)
    winner, loser_err = (a, err_b) if pa_.returncode == 0 else (b, err_a)
    line = loser_err.strip().splitlines()
    assert len(line) == 1 and "Traceback" not in loser_err
    assert "is in use by another drillstring run" in line[0] or "holds a different study" in line[0]
    # Nothing lost: the winner's study is complete and equals a run of it alone.
    df = load_study(out)
    assert list(df["case"]) == list(range(20))
    alone = tmp_path / "alone"
    proc = cli("study", str(winner), "--out", str(alone))
    assert proc.wait(timeout=300) == 0
    pd.testing.assert_frame_equal(df, load_study(alone), check_exact=True)
    # The loser, rerun, is refused again (another study is there), and changes nothing.
    loser = b if winner == a else a
    proc = cli("study", str(loser), "--out", str(out))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 2 and "holds a different study" in err
    pd.testing.assert_frame_equal(load_study(out), df, check_exact=True)


def test_a_second_process_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "shared"
    a = spec_file(tmp_path / "a.toml", seed=1, n_cases=200, chunk_size=4, **SLOW)  # ~5 s
    b = spec_file(tmp_path / "b.toml", seed=2)
    first = cli("study", str(a), "--out", str(out))
    try:
        deadline = time.monotonic() + 120
        while not chunk_path(out, 0).exists():
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
        second = cli("study", str(b), "--out", str(out))
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2
        assert f"{out} is in use by another drillstring run (pid {first.pid} on " in err
        assert first.wait(timeout=300) == 0
    finally:
        first.kill()
        first.wait()
    assert list(load_study(out)["case"]) == list(range(200))


# --- temporary files ----------------------------------------------------------------------------


def test_a_starting_run_removes_only_stale_temporaries_of_its_own(tmp_path):
    spec = small_study(n_cases=4)
    out = tmp_path / "study"
    out.mkdir()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        dead = subprocess.Popen([sys.executable, "-c", "pass"])
        dead.wait()
        live = out / f".chunk-000000.parquet.{sleeper.pid}-0123abcd.tmp"
        stale = out / f".chunk-000001.parquet.{dead.pid}-89abcdef.tmp"
        stale_spec = out / f".study.toml.{dead.pid}-00000000.tmp"
        foreign = out / ".notes.tmp"
        for p in (live, stale, stale_spec, foreign):
            p.write_bytes(b"partial")
        run_study(spec, out, progress=False)
        assert live.exists() and foreign.exists()  # a live process's file and a stranger's
        assert not stale.exists() and not stale_spec.exists()
    finally:
        sleeper.kill()
        sleeper.wait()


# --- Ctrl-C -------------------------------------------------------------------------------------


def test_sigint_stops_a_study_cleanly_and_the_resume_is_exact(tmp_path):
    out = tmp_path / "interrupted"
    # 5 chunks of 40 cases, about a second each.
    spec = spec_file(tmp_path / "s.toml", seed=5, n_cases=200, chunk_size=40, **SLOW)
    proc = cli("study", str(spec), "--out", str(out))
    deadline = time.monotonic() + 120
    while not chunk_path(out, 1).exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.01)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    waited = time.monotonic() - sent
    print(f"SIGINT to exit: {waited:.2f} s")
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("drillstring: interrupted; ")
    assert "rerun the same command" in lines[0]
    done = len(list(out.glob("chunk-*.parquet")))
    assert 2 <= done < 5 and f"{done} of 5 chunks are complete" in lines[0]
    assert waited < 3
    assert not list(out.glob(".*.tmp"))
    resumed = cli("study", str(spec), "--out", str(out))
    stdout, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert "already complete" in stdout
    whole = tmp_path / "whole"
    uninterrupted = cli("study", str(spec), "--out", str(whole))
    assert uninterrupted.wait(timeout=300) == 0
    pd.testing.assert_frame_equal(load_study(out), load_study(whole), check_exact=True)


def test_sigint_stops_a_long_single_run_from_the_command_line_within_a_second(tmp_path):
    path = tmp_path / "long.toml"
    # About 18 s of computation (6 s per 1e5 s simulated at dt = 1 s).
    path.write_text("[run]\nt_end = 3e5\ndt = 1.0\n[solver]\nmax_steps = 100000000\n")
    proc = cli("simulate", str(path))
    time.sleep(2.5)  # imports done, integrating
    assert proc.poll() is None
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        proc.communicate(timeout=4)
    finally:
        proc.kill()
        proc.wait()
    assert time.monotonic() - sent < 1.5 and proc.returncode == 130


# --- result files -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> Path:
    import drillstring as ds

    cfg = Config.paper("lqr")
    cfg = dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, t_end=0.5))
    path = tmp_path_factory.mktemp("result") / "run.parquet"
    ds.simulate(cfg).save(path)
    return path


def _with_meta(saved: Path, path: Path, meta: bytes | None, drop: str | None = None) -> Path:
    table = pq.read_table(saved)
    if drop:
        table = table.drop_columns([drop])
    table = table.replace_schema_metadata({} if meta is None else {b"drillstring": meta})
    pq.write_table(table, path)
    return path


def _meta(saved: Path, **changes) -> bytes:
    meta = json.loads(pq.read_table(saved).schema.metadata[b"drillstring"])
    for key, value in changes.items():
        if value is KeyError:
            del meta[key]
        else:
            meta[key] = value
    return json.dumps(meta).encode()


def test_a_saved_result_loads(saved):
    res = Result.load(saved)
    assert res.ok and len(res.t) == 501 and res.states.shape == (501, 11)


@pytest.mark.parametrize(
    "case, expected",
    [
        ("not parquet", "not a readable Parquet file"),
        ("plain table", "no drillstring metadata"),
        ("bad json", "its metadata do not decode (JSONDecodeError)"),
        ("not utf-8", "its metadata do not decode"),
        ("deep json", "its metadata do not decode (RecursionError)"),
        ("a list", "its metadata are a list"),
        ("missing config", "its metadata lack 'config'"),
        ("missing events", "its metadata lack 'events'"),
        ("bad events", "its event log lacks one of the columns"),
        ("bad summary", "its summary is not a table of numbers"),
        ("bad failure", "its failure is not a table"),
        ("bad config", "its configuration is invalid"),
        ("deep config", "its configuration is invalid"),
        ("missing state", "missing columns ['x_dot']"),
        ("string column", "column 'x' is string, not numbers"),
        ("directory", "is a directory, not a file"),
        ("fifo", "is a FIFO (named pipe), not a file"),
    ],
)
def test_a_foreign_or_tampered_result_file_is_rejected(tmp_path, saved, case, expected):
    path = tmp_path / "r.parquet"
    if case == "not parquet":
        path.write_bytes(b"PAR1 not really")
    elif case == "plain table":
        pq.write_table(pa.table({"t": [0.0, 1.0]}), path)
    elif case == "bad json":
        _with_meta(saved, path, b"{not json")
    elif case == "not utf-8":
        _with_meta(saved, path, b'{"config": "\xff"}')
    elif case == "deep json":
        _with_meta(saved, path, b"[" * 100_000 + b"]" * 100_000)
    elif case == "a list":
        _with_meta(saved, path, b"[1, 2]")
    elif case == "missing config":
        _with_meta(saved, path, _meta(saved, config=KeyError))
    elif case == "missing events":
        _with_meta(saved, path, _meta(saved, events=KeyError))
    elif case == "bad events":
        _with_meta(saved, path, _meta(saved, events={"kind": "x"}))
    elif case == "bad summary":
        _with_meta(saved, path, _meta(saved, summary={"peak_bit_speed": "fast"}))
    elif case == "bad failure":
        _with_meta(saved, path, _meta(saved, failure=[1]))
    elif case == "bad config":
        _with_meta(saved, path, _meta(saved, config="[params]\nf_0 = -1.0\n"))
    elif case == "deep config":
        _with_meta(saved, path, _meta(saved, config="x = " + "[" * 900 + "]" * 900))
    elif case == "missing state":
        _with_meta(saved, path, _meta(saved), drop="x_dot")
    elif case == "string column":
        table = pq.read_table(saved)
        i = table.schema.get_field_index("x")
        table = table.set_column(i, "x", pa.array(["a"] * table.num_rows))
        pq.write_table(table, path)
    elif case == "directory":
        path.mkdir()
    elif case == "fifo":
        os.mkfifo(path)
    with pytest.raises(FileFormatError) as exc:
        Result.load(path)
    assert str(path) in str(exc.value) and expected in str(exc.value), str(exc.value)
    assert exc.value.path == path
    assert isinstance(exc.value, ValueError)  # old `except ValueError` code still catches it


def test_config_errors_stay_config_errors(tmp_path):
    with pytest.raises(ConfigError):
        Study(base=Config.paper(), n_cases=1, seed=2**63)


def test_the_study_file_of_a_spec_with_the_largest_seed_reads_back(tmp_path):
    spec = dataclasses.replace(small_study(n_cases=4), seed=2**63 - 1)
    out = fresh(tmp_path, spec)
    assert list(load_study(out)["case"]) == [0, 1, 2, 3]
    text = (out / "study.toml").read_text()
    assert f"seed = {2**63 - 1}" in textwrap.dedent(text)
