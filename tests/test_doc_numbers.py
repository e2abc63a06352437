"""Numbers quoted in the README and docs are the ones the code computes today
(scripts/doc_numbers.py renders them; `python scripts/doc_numbers.py` rewrites the docs)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from repo_scripts import load_script

ROOT = Path(__file__).resolve().parent.parent

pytest.importorskip("matplotlib")
pytest.importorskip("pandas")


doc_numbers = load_script("scripts/doc_numbers.py")


@pytest.fixture(scope="module")
def runs():
    return doc_numbers.Runs.compute()


def test_every_quoting_file_has_known_blocks():
    for name in doc_numbers.FILES:
        blocks = doc_numbers.block_names((ROOT / name).read_text())
        assert blocks, f"{name} quotes no generated numbers"
        assert set(blocks) <= set(doc_numbers.BLOCKS), blocks


def test_quoted_numbers_are_what_the_code_computes(runs):
    diffs = doc_numbers.stale(ROOT, runs)
    assert not diffs, "stale numbers; run `python scripts/doc_numbers.py`:\n" + "".join(
        diffs.values()
    )


def test_a_hand_edited_number_is_caught(runs, tmp_path):
    for name in doc_numbers.FILES:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    lift_offs = runs.open_loop.summary["n_lift_offs"]
    readme = tmp_path / "README.md"
    text = readme.read_text()
    assert f"{lift_offs} lift-offs" in text
    readme.write_text(text.replace(f"{lift_offs} lift-offs", f"{lift_offs - 2} lift-offs", 1))
    diffs = doc_numbers.stale(tmp_path, runs)
    assert list(diffs) == ["README.md"]
    assert f"-| bit bounce | {lift_offs - 2} lift-offs" in diffs["README.md"]


def test_the_python_blocks_of_the_readme_run(capsys, tmp_path, monkeypatch):
    """Run in a scratch directory (the blocks write files) that sees the examples."""
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert blocks, "the README shows Python"
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})
    assert "stick_slip" in capsys.readouterr().out
    assert (tmp_path / "run.parquet").exists()
