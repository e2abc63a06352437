"""Type checkers see the real signatures of the public API (``mypy --strict`` on user code)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import drillstring as ds
import pytest

pytest.importorskip("mypy")

GOOD = """\
import numpy as np

import drillstring as ds

cfg = ds.Config.paper("lqr")
res = ds.simulate(cfg)
speed: np.ndarray = res["bit_speed"]
lift_offs: int = res.summary["n_lift_offs"]
y0, f_bar = ds.initial_state(cfg)
k_a: float = ds.derived(cfg)["k_a"]
print(ds.__version__, res.t[-1], speed.max(), lift_offs, f_bar, k_a, res.ok)
"""

BAD = """\
import drillstring as ds

res = ds.simulate("paper")
x: str = res.t
"""


def _mypy(tmp_path: Path, source: str) -> subprocess.CompletedProcess[str]:
    script = tmp_path / "user.py"
    script.write_text(source)
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(script)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )


def test_correct_user_code_passes_mypy_strict(tmp_path):
    out = _mypy(tmp_path, GOOD)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Success: no issues found" in out.stdout


def test_a_preset_name_for_a_config_and_a_wrong_attribute_type_are_errors(tmp_path):
    out = _mypy(tmp_path, BAD)
    assert out.returncode == 1, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert any(
        line.startswith("user.py:3:") and "[arg-type]" in line and '"Config"' in line
        for line in lines
    ), out.stdout
    assert any(line.startswith("user.py:4:") and "[assignment]" in line for line in lines), (
        out.stdout
    )


def test_every_public_name_has_a_real_type(tmp_path):
    source = "import drillstring as ds\n\n" + "".join(
        f"reveal_type(ds.{name})\n" for name in ds.__all__
    )
    out = _mypy(tmp_path, source)
    revealed = [line for line in out.stdout.splitlines() if "Revealed type is" in line]
    assert len(revealed) == len(ds.__all__), out.stdout
    untyped = [line for line in revealed if line.endswith('Revealed type is "Any"')]
    assert not untyped, textwrap.indent("\n".join(untyped), "  ")
