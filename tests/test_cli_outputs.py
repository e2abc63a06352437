"""What the command line writes, and where, is what the user asked for or an error (issue 21):
an output URL is refused (not a local directory ``s3:``), a full disk mid-study is one line
naming the file (exit 2, not an internal error), ``--json`` is strict JSON, and a study or map
none of whose cases ran is an error naming the first case's key."""

from __future__ import annotations

import errno
import json
import math
from pathlib import Path

import drillstring as ds
import pytest
from drillstring import cli, study
from drillstring.errors import ConfigError

ERROR = "drillstring: error: "

STUDY = """
[study]
n_cases = 4
seed = 1
chunk_size = 2
[base]
preset = "paper_open_loop"
[base.run]
t_end = 0.2
dt = 0.01
[distributions]
k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.3 }
"""

MAP = """
[map]
omega_d = [8.0, 11.6]
f_0 = [80e3, 100e3]
cases_per_point = 1
seed = 1
[base]
preset = "paper_open_loop"
[base.run]
t_end = 0.2
dt = 0.01
"""


def run(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err
    assert lines[0].startswith(ERROR)
    return lines[0]


# --- item 8: a URL is not a local path ----------------------------------------------------------

URL_CASES = [
    ("simulate", ["paper", "--t-end", "0.1"], "--out", "s3://bucket/run.parquet"),
    ("simulate", ["paper", "--t-end", "0.1"], "--plot", "gs://bucket/figs"),
    ("paper", ["--t-end", "0.1"], "--out", "s3://bucket/paper"),
    ("compare", ["paper_open_loop", "--t-end", "0.1"], "--out", "https://example.org/cmp"),
    ("study", ["{study}"], "--out", "s3://bucket/x"),
    ("map", ["{map}"], "--out", "s3://bucket/x"),
    ("map", ["{map}", "--out", "{tmp}/m"], "--figure", "file:///tmp/map.png"),
    ("fmu", ["paper"], "--out", "s3://bucket/plant.fmu"),
]


@pytest.mark.parametrize(("command", "argv", "option", "url"), URL_CASES)
def test_an_output_url_is_refused_naming_the_option(capsys, tmp_path, monkeypatch, command,
                                                    argv, option, url):  # fmt: skip
    monkeypatch.chdir(tmp_path)  # a URL taken for a path would appear here as ./s3:/...
    (tmp_path / "s.toml").write_text(STUDY)
    (tmp_path / "m.toml").write_text(MAP)
    names = {"study": str(tmp_path / "s.toml"), "map": str(tmp_path / "m.toml"),
             "tmp": str(tmp_path)}  # fmt: skip
    argv = [a.format(**names) for a in argv]
    code, out, err = run(capsys, command, *argv, option, url, "-q")
    assert code == 2, err  # main: exit 1 "internal error: ArrowInvalid" (study), or 0
    line = one_line(err)
    assert option in line and url in line and "is a URL" in line
    scheme = url.partition(":")[0]
    assert not (tmp_path / f"{scheme}:").exists()  # main: a local directory "s3:"
    assert out == ""  # refused before anything ran


def test_run_study_refuses_a_url_too(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = study.Study.from_dict(__import__("tomllib").loads(STUDY))
    with pytest.raises(ConfigError, match="out_dir 's3://bucket/x' is a URL") as info:
        study.run_study(spec, "s3://bucket/x", progress=False)
    assert info.value.field == "out_dir"
    assert list(tmp_path.iterdir()) == []


def test_a_local_path_with_a_colon_is_still_a_path(capsys, tmp_path):
    # only scheme:// (two letters or more before the colon) is a URL: these are local names
    for name in ("run:1", "C:/x"):
        code, _, err = run(capsys, "simulate", "paper", "--t-end", "0.05", "--out",
                           str(tmp_path / name / "r.parquet"), "-q")  # fmt: skip
        assert code == 0, err
        assert (tmp_path / name / "r.parquet").is_file()


# --- item 13: a full disk mid-study ---------------------------------------------------------------


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("command", ["study", "map"])
def test_a_full_disk_mid_study_is_one_line_naming_the_chunk(capsys, tmp_path, monkeypatch,
                                                            command):  # fmt: skip
    spec = tmp_path / "spec.toml"
    spec.write_text(STUDY if command == "study" else MAP)
    monkeypatch.setattr(study.pq, "write_table", _full_disk)
    code, _, err = run(capsys, command, str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 2, err  # main: exit 1, "internal error: OSError: [Errno 28] ..."
    line = one_line(err)
    assert "cannot write" in line and "chunk-000000.parquet" in line
    assert "No space left on device" in line
    assert not list((tmp_path / "out").rglob("*.tmp"))  # no temporary left behind


def test_a_full_disk_for_the_map_table_names_it(capsys, tmp_path, monkeypatch):
    import pandas as pd

    spec = tmp_path / "m.toml"
    spec.write_text(MAP)
    monkeypatch.setattr(pd.DataFrame, "to_csv", _full_disk)
    code, _, err = run(capsys, "map", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 2, err
    line = one_line(err)
    assert "probabilities.csv" in line and "No space left on device" in line


def test_a_full_disk_while_writing_the_study_file_names_it(tmp_path, monkeypatch):
    spec = study.Study.from_dict(__import__("tomllib").loads(STUDY))
    monkeypatch.setattr(Path, "write_text", _full_disk)
    with pytest.raises(study.StudyError, match=r"cannot write .*study\.toml: No space left"):
        study.run_study(spec, tmp_path / "out", progress=False)
    assert not list((tmp_path / "out").glob(".*.tmp"))


# --- item 13: --json is JSON --------------------------------------------------------------------


def _strict(text: str):
    """``json.loads`` that refuses NaN and Infinity, which RFC 8259 does not have."""

    def refuse(constant: str):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_json_has_no_nan_or_infinity(capsys, monkeypatch):
    real = ds.simulate

    def with_non_finite(cfg):  # a summary with both kinds of non-finite number
        res = real(cfg)
        res.summary = {**res.summary, "peak_bit_speed": math.inf, "min_bit_speed": -math.inf,
                       "rms_top_torque": math.nan}  # fmt: skip
        return res

    monkeypatch.setattr(ds, "simulate", with_non_finite)
    code, out, err = run(capsys, "simulate", "paper", "--t-end", "0.1", "--json")
    assert code == 0, err
    data = _strict(out)  # main: "Infinity" in the output, a ValueError here
    summary = data["summary"]
    assert summary["peak_bit_speed"] is None and summary["min_bit_speed"] is None
    assert summary["rms_top_torque"] is None
    assert isinstance(summary["peak_lateral"], float) and summary["peak_lateral"] > 0


def test_json_of_a_run_failing_before_its_first_sample(capsys, tmp_path):
    path = tmp_path / "subnormal.toml"
    path.write_text("[params]\nn = 1e-310\n[run]\nt_end = 1.0\n")
    code, out, _ = run(capsys, "simulate", str(path), "--json")
    assert code == 3
    data = _strict(out)
    assert data["ok"] is False and data["failure"]["kind"]
    assert data["summary"]["peak_bit_speed"] is None


# --- item 13: no case ran -----------------------------------------------------------------------

INVALID_STUDY = STUDY.replace(
    'k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.3 }',
    'f_0 = { kind = "uniform", low = 10.0, high = 20.0 }   # N: below the 1 kN minimum',
)
INVALID_MAP = MAP.replace("f_0 = [80e3, 100e3]", "f_0 = [80.0, 100.0]   # N, meant kN")


@pytest.mark.parametrize(("command", "text"), [("study", INVALID_STUDY), ("map", INVALID_MAP)])
def test_a_study_none_of_whose_cases_ran_is_an_error(capsys, tmp_path, command, text):
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    code, out, err = run(capsys, command, str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 2, (out, err)  # main: exit 0 (a map of NaN, "8 failed")
    line = one_line(err)
    assert "no case of" in line and "invalid configurations" in line
    assert "case 0: params.f_0 = " in line and "allowed >= 1000 N" in line


def test_some_invalid_cases_among_valid_ones_are_results(capsys, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(MAP.replace("f_0 = [80e3, 100e3]", "f_0 = [80.0, 100e3]"))
    code, out, err = run(capsys, "map", str(spec), "--out", str(tmp_path / "out"), "-q")
    assert code == 0, err
    assert "4 failed" in out  # 2 controllers x 2 speeds at 80 N
