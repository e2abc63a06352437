"""Hostile but realistic input through the command line and the file readers: every bad file,
value, shape, option or environment ends as exit code 2 with one line naming the file, key or
argument (long values shortened), a failed integration as exit 3 with its time (when it has
one) and cause, an internal error as exit 1 -- never a traceback, a hang or an abort.

The case marked ``xfail(strict=True)`` is a class owned by the configuration layer (a minimum
of ``solver.max_step``); it passes once that layer handles it, and then the mark must go."""

from __future__ import annotations

import os
import resource
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from drillstring import cli, study
from drillstring.errors import ConfigError, shorten
from drillstring.safemap import load_map_spec
from drillstring.study import load_study_spec
from drillstring.tomlio import MAX_DEPTH, MAX_TOML_BYTES, parse_toml, read_toml
from sandbox import deadline

ERROR = "drillstring: error: "
MEGA = "x" * 1_000_000


def run(capsys, *argv: str, seconds: int = 60) -> tuple[int, str, str]:
    with deadline(seconds):
        try:
            code = cli.main(list(argv))
        except SystemExit as exc:  # argparse
            code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    """The single stderr line of a rejection: no traceback, at most ~500 characters."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err[:2000]
    assert "Traceback" not in err and "panicked" not in err
    assert len(lines[0]) <= 520, len(lines[0])
    return lines[0]


def limit_memory() -> None:  # for subprocesses that might try a huge allocation
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))


def console(*argv: str, timeout: float = 60, cwd: Path | None = None):
    """The command line in a subprocess (an abort or a hang cannot take the tests down)."""
    return subprocess.run(
        [sys.executable, "-m", "drillstring.cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limit_memory,
        cwd=cwd,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


# --- file input ---------------------------------------------------------------------------------


def write(path: Path, data: str | bytes) -> Path:
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


BAD_FILES = {
    # name: (bytes, what the one line must contain besides the file name)
    "latin1.toml": (b"[params]\nf_0 = 1e5 # \xe9\n", "not UTF-8 text (byte 0xe9 at line 2"),
    "utf16.toml": ("[params]\nf_0 = 1e5\n".encode("utf-16"), "not UTF-8 text"),
    "ff.toml": (b"\xff\xfe = 1\n", "not UTF-8 text (byte 0xff at line 1, column 1)"),
    "bigint.toml": (f"[params]\nf_0 = {10**400}\n".encode(), "f_0 = an integer of 401 digits"),
    "int64.toml": (f"[solver]\nmax_steps = {2**63}\n".encode(), "solver.max_steps = an integer"),
    "digits.toml": (f"[params]\nf_0 = {'9' * 5000}\n".encode(), "key params.f_0: an integer of"),
    "deep_array.toml": (("[params]\nf_0 = " + "[" * 1000 + "]" * 1000).encode(),
                        "key params.f_0: arrays or inline tables nested deeper"),
    "deep_inline.toml": (("[params]\nf_0 = " + "{a = " * 500 + "1" + "}" * 500).encode(),
                         "key params.f_0: arrays or inline tables nested deeper"),
    "deep_tables.toml": (("[" + ".".join(["a"] * 1000) + "]\nx = 1\n").encode(),
                         f"tables or arrays nested deeper than {MAX_DEPTH} levels"),
    "syntax.toml": (b"[params\nf_0 = 1\n", "not valid TOML"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_a_bad_file_is_one_line_naming_the_file(capsys, tmp_path, name):
    data, expected = BAD_FILES[name]
    path = write(tmp_path / name, data)
    code, out, err = run(capsys, "simulate", str(path), "--t-end", "0.05")
    assert code == 2 and out == ""
    line = one_line(err)
    assert line.startswith(ERROR + str(path)) and expected in line, line


@pytest.mark.parametrize("reader", ["simulate", "study", "map"])
def test_a_fifo_device_or_directory_is_refused_without_blocking(capsys, tmp_path, reader):
    fifo = tmp_path / "config.toml"
    os.mkfifo(fifo)  # opening it for reading would block until a writer comes
    for path, kind in ((fifo, "a FIFO (named pipe)"), ("/dev/zero", "a character device"),
                       (tmp_path, "a directory")):  # fmt: skip
        code, out, err = run(capsys, reader, str(path), seconds=20)
        assert code == 2, err
        line = one_line(err)
        assert str(path) in line and f"is {kind}, not a file" in line


def test_the_fifo_in_a_subprocess_exits_within_seconds(tmp_path):
    fifo = tmp_path / "config.toml"
    os.mkfifo(fifo)
    start = time.monotonic()
    proc = console("simulate", str(fifo), timeout=60)
    assert proc.returncode == 2 and time.monotonic() - start < 30
    assert "is a FIFO (named pipe), not a file" in one_line(proc.stderr)


def test_a_huge_file_is_refused_without_reading_it(capsys, tmp_path):
    path = tmp_path / "huge.toml"
    with open(path, "wb") as fh:  # sparse: 8 GiB that take no disk
        fh.truncate(8 * 2**30)
    code, _, err = run(capsys, "simulate", str(path), seconds=20)
    assert code == 2
    assert f"is larger than {MAX_TOML_BYTES // 2**20} MiB" in one_line(err)


def test_a_symlink_loop_and_an_unreadable_path(capsys, tmp_path):
    loop = tmp_path / "loop.toml"
    loop.symlink_to(loop)
    code, _, err = run(capsys, "simulate", str(loop))
    assert code == 2 and "cannot read configuration" in one_line(err)
    assert "symbolic links" in err
    code, _, err = run(capsys, "simulate", str(tmp_path / ("n" * 5000)))
    assert code == 2 and "File name too long" in one_line(err)
    code, _, err = run(capsys, "simulate", "paper", "--out", str(tmp_path / ("n" * 5000)))
    assert code == 2 and "--out" in one_line(err)


def test_read_toml_errors_name_file_and_key(tmp_path):
    path = write(tmp_path / "c.toml", f"[solver]\nmax_steps = {-(2**63) - 1}\n")
    with pytest.raises(ConfigError) as exc:
        read_toml(path, "configuration")
    assert exc.value.field == "solver.max_steps" and str(path) in str(exc.value)
    assert parse_toml(f"x = {2**63 - 1}\ny = {-(2**63)}") == {"x": 2**63 - 1, "y": -(2**63)}
    nested = "a = " + "[" * MAX_DEPTH + "]" * MAX_DEPTH  # the limit itself is accepted
    assert parse_toml(nested)["a"] is not None
    with pytest.raises(ConfigError) as exc:
        parse_toml("a = " + "[" * (MAX_DEPTH + 1) + "1" + "]" * (MAX_DEPTH + 1))
    assert exc.value.field.startswith("a[0][0]") and "nested deeper than" in str(exc.value)


# --- long values --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, key",
    [
        (f'[params]\nf_0 = "{MEGA}"\n', "params.f_0"),
        (f'[params]\n"{MEGA}" = 1.0\n', "unknown key"),
        (f'[controller]\nkind = "{MEGA}"\n', "controller.kind"),
    ],
)
def test_a_megabyte_value_is_not_echoed(capsys, tmp_path, text, key):
    path = write(tmp_path / "long.toml", text)
    code, _, err = run(capsys, "simulate", str(path))
    assert code == 2
    line = one_line(err)  # at most ~500 characters
    assert key in line and "xxxxxxxxxx..." in line


def test_shorten_keeps_both_ends():
    assert shorten("abc") == "abc"
    text = shorten("a" * 100 + "MIDDLE" + "z" * 100, 40)
    assert text.startswith("a" * 26) and text.endswith("z" * 9) and "(171 characters)" in text
    assert shorten("two\nlines") == "two\\nlines"


def test_a_megabyte_argument_is_not_echoed(capsys):
    for argv in (["study", "x.toml", "--threads", MEGA], ["simulate", "paper", "--dpi", MEGA],
                 ["simulate", MEGA]):  # fmt: skip
        code, _, err = run(capsys, *argv)
        assert code == 2
        assert "characters)..." in one_line(err)


# --- options ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["simulate", "paper", "--dpi", "0"], "argument --dpi: '0' is out of range: allowed 10 to"
         " 600 dots per inch"),
        (["simulate", "paper", "--dpi", "1e9"], "argument --dpi: '1e9' is out of range"),
        (["simulate", "paper", "--dpi", "nan"], "argument --dpi: 'nan' is out of range"),
        (["paper", "--dpi", "-3"], "argument --dpi"),
        (["simulate", "paper", "--t-end", "0"], "argument --t-end: must be a positive number of"
         " seconds"),
        (["study", "x.toml", "--threads", "-1"], "argument --threads: -1 is out of range: allowed"
         " 0 to 1024"),
        (["map", "x.toml", "--threads", "100000"], "argument --threads: 100000 is out of range"),
        (["study", "x.toml", "--threads", "two"], "argument --threads: not an integer: 'two'"),
    ],
)  # fmt: skip
def test_bad_option_values_name_the_option_and_range(capsys, argv, expected):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    line = one_line(err)
    assert expected in line and line.endswith("--help)")


def test_threads_are_checked_in_the_api_too(tmp_path):
    spec = study.Study(base=study.preset("paper"), n_cases=1, seed=0)
    with pytest.raises(ConfigError, match=r"threads = -1 is out of range"):
        study.run_study(spec, tmp_path, threads=-1, progress=False)
    with pytest.raises(ConfigError, match=r"threads"):
        study.run_study(spec, tmp_path, threads=10**6, progress=False)
    assert not list(tmp_path.iterdir())  # refused before the directory is touched


@pytest.mark.parametrize(
    "command, option, target, expected",
    [
        ("simulate", "--out", "dir", "is a directory, not a file name"),
        ("simulate", "--out", "file/run.parquet", "is a file, not a directory"),
        ("simulate", "--plot", "file", "is a file, not a directory"),
        ("simulate", "--plot", "/proc/drillstring/figs", "cannot write there"),
        ("paper", "--out", "file", "is a file, not a directory"),
        ("compare", "--out", "file/sub", "is a file, not a directory"),
    ],
)
def test_an_unwritable_output_is_refused_before_computing(capsys, tmp_path, command, option,
                                                          target, expected):  # fmt: skip
    (tmp_path / "dir").mkdir()
    (tmp_path / "file").write_text("")
    path = target if target.startswith("/") else str(tmp_path / target)
    argv = [command, "paper"] if command != "paper" else [command]
    if command == "compare":
        argv = [command, "paper_open_loop"]
    start = time.monotonic()
    code, out, err = run(capsys, *argv, "--t-end", "30", option, path)
    assert code == 2 and out == ""  # nothing was computed (30 s runs would print a summary)
    line = one_line(err)
    assert option in line and expected in line
    assert time.monotonic() - start < 5


STUDY_OK = """
[study]
n_cases = 2
seed = 1
[base]
preset = "paper"
[base.run]
t_end = 0.2
"""


def test_study_and_map_outputs_are_checked_before_computing(capsys, tmp_path):
    spec = write(tmp_path / "s.toml", STUDY_OK)
    blocker = write(tmp_path / "file", "")
    code, _, err = run(capsys, "study", str(spec), "--out", str(blocker))
    assert code == 2 and "--out" in one_line(err) and "is a file" in err
    code, _, err = run(capsys, "study", str(spec), "--out", str(blocker / "sub"))
    assert code == 2 and "is a file, not a directory" in one_line(err)


MAP_OK = """
[map]
omega_d = [10.0]
f_0 = [1e5]
cases_per_point = 1
seed = 1
controllers = ["lqr"]
[base]
preset = "paper"
[base.run]
t_end = 0.2
"""


@pytest.mark.parametrize(
    "figure, expected",
    [
        ("map.jpg2", "unsupported figure format 'jpg2'"),
        ("map", "unsupported figure format '(none)'"),
        ("file/map.png", "is a file, not a directory"),
    ],
)
def test_a_map_figure_that_cannot_be_written_is_refused_up_front(capsys, tmp_path, figure,
                                                                 expected):  # fmt: skip
    spec = write(tmp_path / "m.toml", MAP_OK)
    write(tmp_path / "file", "")
    out = tmp_path / "runs"
    code, _, err = run(capsys, "map", str(spec), "--out", str(out), "--figure",
                       str(tmp_path / figure))  # fmt: skip
    assert code == 2
    line = one_line(err)
    assert "--figure" in line and expected in line
    assert not out.exists()  # refused before any study ran


def test_a_map_figure_in_another_format_is_written(capsys, tmp_path):
    spec = write(tmp_path / "m.toml", MAP_OK)
    figure = tmp_path / "figs" / "map.svg"
    code, _, err = run(capsys, "map", str(spec), "--out", str(tmp_path / "runs"), "--figure",
                       str(figure), "-q")  # fmt: skip
    assert code == 0, err
    assert figure.read_bytes().lstrip().startswith(b"<?xml")


# --- the scheduler ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "address, expected",
    [
        ("nonsense", "is not a scheduler address (missing port number"),
        ("foo://host:1", "is not a scheduler address (unknown address scheme 'foo'"),
        ("", "is not a scheduler address"),
    ],
)
def test_a_malformed_scheduler_address(capsys, tmp_path, address, expected):
    spec = write(tmp_path / "s.toml", STUDY_OK)
    code, _, err = run(capsys, "study", str(spec), "--out", str(tmp_path / "o"), "--scheduler",
                       address)  # fmt: skip
    assert code == 2
    line = one_line(err)
    assert "--scheduler" in line and expected in line


def test_an_unreachable_scheduler_gives_up_after_the_timeout(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(study, "SCHEDULER_TIMEOUT", 1.0)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    spec = write(tmp_path / "s.toml", STUDY_OK)
    start = time.monotonic()
    code, _, err = run(capsys, "study", str(spec), "--out", str(tmp_path / "o"), "--scheduler",
                       f"tcp://127.0.0.1:{port}", seconds=30)  # fmt: skip
    assert code == 2 and time.monotonic() - start < 15
    line = one_line(err)
    assert f"--scheduler 'tcp://127.0.0.1:{port}': cannot connect within 1 s" in line


def test_a_peer_that_is_not_a_scheduler(tmp_path):
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]

    def garbage():  # answers every connection with bytes that are not Dask's protocol
        server.settimeout(60)
        for _ in range(20):
            try:
                conn, _ = server.accept()
            except OSError:
                return
            conn.sendall(b"\xff" * 64)

    threading.Thread(target=garbage, daemon=True).start()
    spec = write(tmp_path / "s.toml", STUDY_OK)
    try:
        proc = console("study", str(spec), "--out", str(tmp_path / "o"), "--scheduler",
                       f"tcp://127.0.0.1:{port}", timeout=90)  # fmt: skip
    finally:
        server.close()
    assert proc.returncode == 2, proc.stderr
    line = one_line(proc.stderr)
    assert "--scheduler" in line and "cannot connect" in line


# --- shapes in study and map files --------------------------------------------------------------

STUDY_HEAD = '[study]\nn_cases = 4\nseed = 1\n[base]\npreset = "paper"\n'
MAP_HEAD = '[base]\npreset = "paper"\n'
MAP_AXES = "omega_d = [10.0]\nf_0 = [1e5]\ncases_per_point = 1\nseed = 1\n"


@pytest.mark.parametrize(
    "text, field",
    [
        ('[study]\nn_cases = 4\nseed = 1\nsweep = "abc"\n[base]\npreset = "paper"\n',
         "study.sweep"),
        (STUDY_HEAD + '[sweep]\n"params.f_0" = "abc"\n', "sweep.params.f_0"),
        (STUDY_HEAD + '[sweep]\n"params.f_0" = []\n', "sweep.params.f_0"),
        (STUDY_HEAD + '[sweep]\n"params.f_0" = [[1e5], [2e5]]\n', "sweep.params.f_0"),
        (STUDY_HEAD + '[sweep]\n"params.f_0" = [true, false]\n', "sweep.params.f_0"),
        (STUDY_HEAD + '[sweep]\n"params.f_0" = [1e5, inf]\n', "sweep.params.f_0"),
        (STUDY_HEAD + '[sweep]\n"params.f_0" = ["1e5"]\n', "sweep.params.f_0"),
        ('sweep = 3\n' + STUDY_HEAD, "sweep"),
        ('distributions = "k_c"\n' + STUDY_HEAD, "distributions"),
        (STUDY_HEAD + '[distributions]\nk_c = "lognormal"\n', "distributions.params.k_c"),
        (STUDY_HEAD + '[distributions]\nk_c = {kind = ["lognormal"]}\n',
         "distributions.params.k_c.kind"),
        (STUDY_HEAD + '[distributions]\nk_c = {kind = "lognormal", median = "x", sigma = 1}\n',
         "distributions.params.k_c.median"),
        (STUDY_HEAD + '[distributions]\nk_c = {kind = "uniform", low = nan, high = 1}\n',
         "distributions.params.k_c.low"),
        ('layers = "x"\n' + STUDY_HEAD, "layers"),
        (STUDY_HEAD + '[layers]\nthickness = {kind = "uniform", low = 1, high = 2}\n'
         'properties = "k_c"\n', "layers.properties"),
        (STUDY_HEAD + "[layers]\nn_layers = 2.5\nthickness = {kind = \"uniform\", low = 1,"
         " high = 2}\n", "layers.n_layers"),
        ('base = "paper"\n[study]\nn_cases = 4\nseed = 1\n', "base"),
        ("[study]\nn_cases = 4\nseed = 1\n[base]\npreset = 3\n", "base.preset"),
        ("[study]\nn_cases = 4\nseed = 1\n[base]\nfile = 3\n", "base.file"),
        ("[study]\nn_cases = 4\nseed = 1\n[base]\nrun = 3\n", "base.run"),
        ("[study]\nn_cases = 4000000000000\nseed = 1\n", "study.n_cases"),
        ("[study]\nn_cases = 4\nseed = -1\n", "study.seed"),
        ("[study]\nn_cases = 4\nseed = 1\nchunk_size = 0\n", "study.chunk_size"),
        ('[study]\nn_cases = "4"\nseed = 1\n', "study.n_cases"),
        ('study = [1, 2]\n', "study"),
        (STUDY_HEAD + '[series]\nsignals = "x"\n', "series.signals"),
        (STUDY_HEAD + '[series]\nsignals = [["x"]]\n', "series.signals"),
        ('[study]\nn_cases = 4\nseed = 1\nchunk_size = 1000000\n[base]\npreset = "paper"\n'
         '[series]\nsignals = ["x", "wob"]\nevery = 1\n', "series.every"),
    ],
)  # fmt: skip
def test_study_shapes_name_the_key(capsys, tmp_path, text, field):
    path = write(tmp_path / "study.toml", text)
    with pytest.raises(ConfigError) as exc:
        load_study_spec(path)
    assert exc.value.field == field, (exc.value.field, str(exc.value))
    assert field in str(exc.value)
    code, _, err = run(capsys, "study", str(path), "--out", str(tmp_path / "o"))
    assert code == 2 and field in one_line(err)


@pytest.mark.parametrize(
    "text, field",
    [
        ("[map]\n" + MAP_AXES + "controllers = []\n" + MAP_HEAD, "map.controllers"),
        ("[map]\n" + MAP_AXES + 'controllers = "lqr"\n' + MAP_HEAD, "map.controllers"),
        ("[map]\n" + MAP_AXES + 'controllers = ["lqr", "lqr"]\n' + MAP_HEAD, "map.controllers"),
        ("[map]\n" + MAP_AXES + "controllers = [1]\n" + MAP_HEAD, "map.controllers"),
        ("[map]\n" + MAP_AXES + 'controllers = ["lqrr"]\n' + MAP_HEAD, "map.controllers"),
        ('[map]\nomega_d = "10"\nf_0 = [1e5]\ncases_per_point = 1\nseed = 1\n' + MAP_HEAD,
         "map.omega_d"),
        ("[map]\nomega_d = [10.0]\nf_0 = 1e5\ncases_per_point = 1\nseed = 1\n" + MAP_HEAD,
         "map.f_0"),
        ('[map]\nomega_d = [10.0]\nf_0 = [1e5]\ncases_per_point = "3"\nseed = 1\n' + MAP_HEAD,
         "map.cases_per_point"),
        ("[map]\nomega_d = [10.0]\nf_0 = [1e5]\ncases_per_point = 1\nseed = -2\n" + MAP_HEAD,
         "map.seed"),
        ("[map]\n" + MAP_AXES + "chunk_size = 0\n" + MAP_HEAD, "map.chunk_size"),
        ('map = "x"\n' + MAP_HEAD, "map"),
        ('distributions = 3\n[map]\n' + MAP_AXES + MAP_HEAD, "distributions"),
    ],
)  # fmt: skip
def test_map_shapes_name_the_key(capsys, tmp_path, text, field):
    path = write(tmp_path / "map.toml", text)
    with pytest.raises(ConfigError) as exc:
        load_map_spec(path)
    assert exc.value.field == field, (exc.value.field, str(exc.value))
    code, _, err = run(capsys, "map", str(path), "--out", str(tmp_path / "o"))
    assert code == 2 and field in one_line(err)
    assert not (tmp_path / "o").exists()


# --- failures and internal errors ---------------------------------------------------------------


def test_a_failure_without_a_time_exits_3(capsys, tmp_path):
    # A subnormal gear ratio: the initial state is not finite, the run fails before any step.
    path = write(tmp_path / "subnormal.toml", "[params]\nn = 1e-310\n[run]\nt_end = 1.0\n")
    code, out, err = run(capsys, "simulate", str(path), "--plot", str(tmp_path / "figs"))
    assert code == 3
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f"drillstring: {path}: integration failed at an unknown time (")
    assert "not finite" in last
    assert "status: failed at an unknown time" in out
    code, out, err = run(capsys, "compare", str(path), "paper_open_loop", "--t-end", "0.2")
    assert code == 3 and "integration failed at an unknown time" in err


def test_a_panic_escaping_is_an_internal_error_on_one_line(capsys, monkeypatch):
    import drillstring as ds

    class FakePanic(BaseException):  # pyo3's PanicException derives from BaseException
        pass

    def boom(cfg):
        raise FakePanic("capacity overflow")

    monkeypatch.setattr(ds, "simulate", boom)
    code, _, err = run(capsys, "simulate", "paper")
    assert code == 1
    assert err.strip() == (
        "drillstring: internal error: FakePanic: capacity overflow (rerun with --debug for the"
        " traceback)"
    )


# --- budgets of the configuration layer ----------------------------------------------------------

LEAD = "configuration/binding layer (issue 13, lead's part): "


def test_t_end_1e300_is_a_field_error():  # was a capacity-overflow panic, exit 1
    proc = console("simulate", "paper", "--t-end", "1e300")
    assert proc.returncode == 2 and "t_end" in one_line(proc.stderr)


def test_a_tiny_dt_is_a_field_error(tmp_path):  # was a 240 TB allocation: SIGABRT
    path = write(tmp_path / "dense.toml", "[run]\nt_end = 30.0\ndt = 1e-12\n")
    proc = console("simulate", str(path))
    assert proc.returncode == 2 and "dt" in one_line(proc.stderr)


def test_a_tiny_max_step_is_refused(tmp_path):  # was minutes of work for 1 s simulated
    path = write(tmp_path / "slow.toml", "[run]\nt_end = 1.0\n[solver]\nmax_step = 1e-8\n"
                 "max_steps = 100000000\n")  # fmt: skip
    try:
        proc = console("simulate", str(path), timeout=8)
    except subprocess.TimeoutExpired:
        pytest.fail("still running after 8 s")
    assert proc.returncode == 2 and "max_step" in one_line(proc.stderr)
