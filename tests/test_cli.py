"""The ``drillstring`` command line: exit codes scripts can trust, one-line messages naming the
field for bad input (no traceback), and the outputs of every command."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import drillstring as ds
import pandas as pd
import pytest
from drillstring import cli

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def console_script() -> list[str]:
    """The installed entry point, or ``python -m drillstring.cli`` next to this interpreter."""
    script = shutil.which("drillstring", path=str(Path(sys.executable).parent))
    return [script] if script else [sys.executable, "-m", "drillstring.cli"]


def assert_one_clean_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("drillstring: error: ")
    return lines[0]


# --- help and usage -----------------------------------------------------------------------------


def test_help_lists_commands_examples_and_exit_codes(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for command in ("simulate", "lqr", "info", "paper", "compare"):
        assert command in out
    assert "drillstring paper --out out/paper" in out
    assert "exit codes: 0 ok, 2 bad usage or configuration, 3 integration failure" in out


@pytest.mark.parametrize("command", ["simulate", "lqr", "info", "paper", "compare"])
def test_every_command_has_help_with_an_example(capsys, command):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert f"usage: drillstring {command}" in out and "example" in out


@pytest.mark.parametrize(
    "argv",
    [[], ["frobnicate"], ["simulate"], ["simulate", "paper", "--t-end", "-1"],
     ["simulate", "paper", "--format", "jpg"], ["lqr", "paper", "--q", "1", "2"]],
)  # fmt: skip
def test_bad_usage_exits_2(capsys, argv):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    line = assert_one_clean_line(err.replace("drillstring simulate:", "drillstring:")
                                 .replace("drillstring lqr:", "drillstring:"))  # fmt: skip
    assert line.endswith("--help)")  # the usage is one --help away


def test_the_console_script_runs(tmp_path):
    proc = subprocess.run([*console_script(), "info", "paper"], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "critical frequencies" in proc.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text("[params]\nf_0 = 100\n")
    proc = subprocess.run([*console_script(), "simulate", str(bad)], capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2
    assert_one_clean_line(proc.stderr)
    assert proc.stdout == ""


# --- bad configurations: exit 2, one line naming the field ----------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[params]\nf_0 = 100\n", "params.f_0 = 100.0 is out of range"),
        ("[params]\nf0 = 1e5\n", "unknown key 'params.f0'. Did you mean 'f_0'?"),
        ("[controler]\nkind = 'lqr'\n", "unknown key 'controler'"),
        ("[controller]\nkind = 'mpc'\n", "controller.kind = 'mpc' is not allowed"),
        ("[params]\nd_o = 'wide'\n", "params.d_o must be a real number"),
        ("[params\nf_0 = 1", "not valid TOML"),
        ("[run]\nr0 = 0.5\n", "run.r0 = 0.5 is out of range"),
    ],
)
@pytest.mark.parametrize("command", ["simulate", "info", "lqr"])
def test_bad_config_exits_2_naming_the_field(capsys, tmp_path, text, expected, command):
    path = tmp_path / "cfg.toml"
    path.write_text(text)
    code, out, err = run(capsys, command, str(path))
    assert code == 2
    line = assert_one_clean_line(err)
    assert str(path) in line and expected in line
    assert out == ""


def test_the_newton_hint_is_shown(capsys, tmp_path):
    path = tmp_path / "cfg.toml"
    path.write_text("[params]\nf_0 = 100\n")
    _, _, err = run(capsys, "simulate", str(path))
    assert "did you mean 100e3 (100 kN)?" in err


@pytest.mark.parametrize("arg", ["missing.toml", "paper_closed", "."])
def test_missing_file_or_unknown_preset_exits_2(capsys, tmp_path, monkeypatch, arg):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "simulate", arg)
    assert code == 2
    line = assert_one_clean_line(err)
    if arg == ".":
        assert "is a directory" in line
    else:
        assert f"no configuration file {arg!r}" in line
        assert "paper, paper_open_loop, paper_closed_loop" in line


def test_unwritable_output_exits_2(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, out, err = run(capsys, "simulate", "paper", "--t-end", "0.5", "--out",
                         str(blocker / "run.parquet"), "-q")  # fmt: skip
    assert code == 2
    line = assert_one_clean_line(err)
    assert "--out" in line and "is a file, not a directory" in line
    assert out == ""  # refused before the run, not after it


# --- simulate -----------------------------------------------------------------------------------


def test_simulate_prints_the_summary(capsys):
    code, out, err = run(capsys, "simulate", "paper_open_loop")
    assert code == 0, err
    assert out.startswith("paper_open_loop: Table 1, open loop")
    table = dict(line.split()[:2] for line in out.splitlines() if line[:1].islower() and
                 len(line.split()) >= 2)  # fmt: skip
    assert table["stick_slip"] == "yes" and table["bit_bounce"] == "yes"
    assert int(table["n_lift_offs"]) > 10
    assert "status: ok" in out


def test_simulate_writes_figures_and_a_result_that_loads(capsys, tmp_path):
    out_file = tmp_path / "run.parquet"
    code, out, err = run(capsys, "simulate", str(EXAMPLES / "paper_closed_loop.toml"),
                         "--t-end", "3", "--plot", str(tmp_path / "figs"),
                         "--format", "png,pdf", "--out", str(out_file), "--dpi", "40")  # fmt: skip
    assert code == 0, err
    for name in ("speeds", "wob", "torque", "axial", "lateral", "overview"):
        for ext, magic in (("png", PNG_MAGIC), ("pdf", b"%PDF-")):
            path = tmp_path / "figs" / f"{name}.{ext}"
            assert path.read_bytes()[: len(magic)] == magic
    res = ds.Result.load(out_file)
    assert res.config.controller.kind == "lqr" and res.config.run.t_end == 3.0
    assert res.summary == ds.simulate(res.config).summary
    assert "wrote figures to" in err and "wrote result" in err  # progress on stderr
    code, _, err = run(capsys, "simulate", "paper", "--t-end", "1", "--out",
                       str(tmp_path / "q.parquet"), "--quiet")  # fmt: skip
    assert code == 0 and err == ""


def test_simulate_json(capsys):
    code, out, _ = run(capsys, "simulate", "paper_closed_loop", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["ok"] is True and data["failure"] is None
    assert data["summary"]["n_lift_offs"] == 0 and data["summary"]["stick_slip"] is False
    assert data["stats"]["n_accepted"] > 0


def test_integration_failure_exits_3_with_time_and_cause(capsys, tmp_path):
    path = tmp_path / "tight.toml"
    path.write_text("[run]\nt_end = 1.0\n[solver]\nmax_steps = 20\n")
    code, out, err = run(capsys, "simulate", str(path), "--plot", str(tmp_path / "figs"))
    assert code == 3
    lines = err.strip().splitlines()
    assert "Traceback" not in err
    assert lines[-1].startswith(f"drillstring: {path}: integration failed at t = ")
    assert "(too_many_steps)" in lines[-1]
    assert "status: failed at t = " in out  # the partial summary is still printed
    assert (tmp_path / "figs" / "overview.png").exists()  # and the figures written


def test_an_internal_error_exits_1_without_traceback_unless_debug(capsys, monkeypatch):
    def boom(cfg):
        raise RuntimeError("something broke\nsecond line")

    monkeypatch.setattr(ds, "simulate", boom)
    code, _, err = run(capsys, "simulate", "paper")
    assert code == 1
    assert err.strip() == (
        "drillstring: internal error: RuntimeError: something broke"
        " (rerun with --debug for the traceback)"
    )
    code, _, err = run(capsys, "simulate", "paper", "--debug")
    assert code == 1 and "Traceback" in err


# --- lqr, info ----------------------------------------------------------------------------------


def test_lqr_reproduces_table1_and_is_stable(capsys):
    code, out, _ = run(capsys, "lqr", "paper", "--toml")
    assert code == 0
    assert "Q = diag(50, 100, 75, 300, 0.0001), R = 1  (docs/model.md)" in out
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line[:2] in
            ("K1", "K2", "K3", "K4", "K5")}  # fmt: skip
    assert list(rows) == ["K1", "K2", "K3", "K4", "K5"]
    for name, table1 in zip(rows, (-20.0, 10.0, 1.6, 5.7, 0.013), strict=True):
        designed = float(rows[name][1])
        assert float(rows[name][2]) == table1
        assert abs(designed - table1) <= 0.02 * abs(table1)
    assert "largest difference from Table 1: 1.7 %" in out
    assert out.count("(all in the left half-plane)") == 2
    snippet = out[out.index("[controller]") :]
    cfg = ds.loads(snippet)
    assert cfg.controller.kind == "lqr"
    assert cfg.controller.gains[1] == pytest.approx(10.0, rel=0.02)


def test_lqr_with_other_weights_and_configured_gains(capsys, tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[controller]\nkind = 'lqr'\ngains = [-10.0, 5.0, 1.0, 3.0, 0.01]\n")
    code, out, _ = run(capsys, "lqr", str(path), "--q", "1", "1", "1", "1", "1", "--r", "2")
    assert code == 0
    assert "Q = diag(1, 1, 1, 1, 1), R = 2\n" in out
    assert "configured" in out and out.count("(all in the left half-plane)") == 3


def test_lqr_rejects_bad_weights(capsys):
    code, _, err = run(capsys, "lqr", "paper", "--r", "0")
    assert code == 2 and "--r" in assert_one_clean_line(err)


def test_info_prints_appendix_a_and_the_critical_frequencies(capsys):
    code, out, _ = run(capsys, "info", str(EXAMPLES / "paper_open_loop.toml"))
    assert code == 0
    assert "k_T" in out and "N m/rad" in out and "708.48" in out
    freq = {}
    for line in out.splitlines():
        for label in ("axial with the bit in contact", "torsional", "whirl (bending)"):
            if line.startswith(label):
                freq[label] = [float(v) for v in line[len(label) :].split()]
    assert freq["torsional"][0] == pytest.approx(1.3, rel=0.015)
    assert freq["whirl (bending)"][0] == pytest.approx(6.65, rel=0.015)
    assert freq["axial with the bit in contact"][0] == pytest.approx(26.3, rel=0.015)
    assert freq["axial with the bit in contact"][-1] == 26.3  # the paper's value column


# --- paper, compare -----------------------------------------------------------------------------


def test_paper_writes_both_figure_sets_and_the_comparison(capsys, tmp_path):
    code, out, err = run(capsys, "paper", "--out", str(tmp_path), "--t-end", "8", "--dpi", "40")
    assert code == 0, err
    for sub in ("open_loop", "closed_loop"):
        for name in ("speeds", "wob", "torque", "axial", "lateral", "overview"):
            assert (tmp_path / sub / f"{name}.png").read_bytes()[:8] == PNG_MAGIC
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert "[1/2] open loop: ok" in err and "[2/2] LQR (Table 1 gains): ok" in err
    assert "open loop: stick-slip" in out and "bit bounce (" in out
    assert "LQR (Table 1 gains): no stick-slip" in out and "no bit bounce" in out


def test_compare_paper_table_and_csv(capsys, tmp_path):
    code, out, err = run(capsys, "compare", "--paper", "--out", str(tmp_path), "--dpi", "40")
    assert code == 0, err
    df = pd.read_csv(tmp_path / "compare.csv", index_col=0)
    assert list(df.index) == [
        "open loop", "PI speed loop", "torque feedback", "LQR", "LQR + observer",
    ]  # fmt: skip
    assert df.loc["open loop", "stick_fraction"] > 0 and df.loc["LQR", "stick_fraction"] == 0
    assert df.loc["LQR", "n_lift_offs"] == 0 and df.loc["open loop", "n_lift_offs"] > 10
    assert (tmp_path / "compare.png").read_bytes()[:8] == PNG_MAGIC
    header = next(line for line in out.splitlines() if line.startswith("metric"))
    assert header.split()[1:3] == ["open", "loop"]
    assert err.count("[") >= 5  # one progress line per controller


def test_compare_configs_side_by_side(capsys, tmp_path):
    other = tmp_path / "slow.toml"
    other.write_text("[params]\nomega_d = 6.5\n")
    code, out, _ = run(capsys, "compare", "paper", str(other), "--t-end", "2", "-q")
    assert code == 0
    header = next(line for line in out.splitlines() if line.startswith("metric"))
    assert header.split() == ["metric", "paper", "slow", "unit"]


def test_compare_needs_configs_or_paper(capsys):
    code, _, err = run(capsys, "compare")
    assert code == 2 and "--paper" in assert_one_clean_line(err)
    code, _, err = run(capsys, "compare", "paper", "--paper")
    assert code == 2 and "not both" in assert_one_clean_line(err)


# --- study, map (implemented in drillstring.study / drillstring.safemap) -------------------------


@pytest.mark.parametrize(("command", "module"), [("study", "study"), ("map", "safemap")])
def test_study_and_map_are_wired(capsys, command, module):
    with pytest.raises(SystemExit) as exc:
        cli.main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert f"usage: drillstring {command}" in out and "--threads" in out and "--scheduler" in out
    code, _, err = run(capsys, command, "missing-spec.toml")
    assert code == 2
    assert "missing-spec.toml" in assert_one_clean_line(err)


def test_external_commands_are_listed_but_imported_only_when_chosen(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    assert "study" in out and "map" in out
    parser = cli.build_parser(["info", "paper"])
    args = parser.parse_args(["info", "paper"])
    assert args.func is cli._cmd_info


def test_an_external_command_that_cannot_be_imported_exits_2(capsys, monkeypatch):
    monkeypatch.setitem(cli._EXTERNAL, "study", ("drillstring.no_such_module",
                                                  *cli._EXTERNAL["study"][1:]))  # fmt: skip
    code, _, err = run(capsys, "study", "spec.toml")
    assert code == 2
    assert "drillstring study is not available" in assert_one_clean_line(err)
