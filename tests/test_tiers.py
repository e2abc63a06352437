"""The core install (numpy, scipy, tomli-w) imports the package, simulates and designs
controllers; what needs an extra says which (docs/install.md)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

# Run in a fresh interpreter in which the optional dependencies cannot be imported.
_BLOCK = """\
import sys
for name in ("pandas", "pyarrow", "matplotlib", "dask", "distributed", "tqdm"):
    sys.modules[name] = None  # `import name` raises ImportError
"""


def _lean(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _BLOCK + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        check=False,
    )


def test_simulate_reprs_and_controller_design_work_without_the_extras():
    out = _lean(
        """
        import drillstring as ds
        from drillstring import lqr, observer

        res = ds.simulate(ds.Config.paper("lqr"))
        assert res.ok and res["bit_speed"].shape == res.t.shape
        assert "no stick-slip" in repr(res) and "<table" in res._repr_html_()
        assert res.units["wob"] == "N"
        gains = lqr.design(ds.Params.table1())
        print("ok", res.summary["n_lift_offs"], len(gains))
        """
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok 0 ")


def test_tables_figures_and_studies_name_the_extra_they_need():
    out = _lean(
        """
        import drillstring as ds

        res = ds.simulate(ds.Config.paper())
        for what in ("res.events", "res.timeseries", "res.save('x.parquet')"):
            try:
                eval(what)
            except ImportError as exc:
                print(what, "->", exc)
        for module in ("drillstring.plot", "drillstring.study", "drillstring.safemap"):
            try:
                __import__(module)
            except ImportError as exc:
                print(module, "->", exc)
        """
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == 6, out.stdout
    for line in lines[:3]:
        assert "needs pandas" in line or "needs pyarrow" in line, line
        assert "pip install 'drillstring[study]'" in line, line
    assert "needs matplotlib" in lines[3] and "drillstring[plot]" in lines[3]
    assert all("drillstring[study]" in line for line in lines[4:])


def test_the_design_commands_run_without_the_extras():
    out = _lean(
        """
        from drillstring.cli import main
        assert main(["lqr", "paper"]) == 0
        raise SystemExit(main(["info", "paper"]))
        """
    )
    assert out.returncode == 0, out.stderr
    assert "Table 1" in out.stdout and "axial with the bit in contact" in out.stdout


def test_the_command_line_names_the_missing_extra():
    out = _lean(
        """
        from drillstring.cli import main
        raise SystemExit(main(["paper", "--t-end", "0.1"]))
        """
    )
    assert out.returncode == 1
    assert "drillstring: error:" in out.stderr and "drillstring[plot]" in out.stderr
