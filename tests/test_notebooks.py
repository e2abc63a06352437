"""The tutorial notebooks (docs/notebooks) run headless in a fresh kernel and show their
figures and a Result without any %matplotlib magic."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")
pytest.importorskip("pandas")

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "docs" / "notebooks").glob("*.ipynb"))


_EXECUTED: dict[Path, object] = {}


def _execute(path: Path, tmp_path: Path):
    """The notebook executed in a fresh kernel (once per test session)."""
    if path in _EXECUTED:
        return _EXECUTED[path]
    book = nbformat.read(path, as_version=4)
    env_backend = os.environ.pop("MPLBACKEND", None)  # as a fresh Jupyter kernel would see it
    try:
        nbclient.NotebookClient(
            book, timeout=300, kernel_name="python3", resources={"metadata": {"path": tmp_path}}
        ).execute()
    finally:
        if env_backend is not None:
            os.environ["MPLBACKEND"] = env_backend
    _EXECUTED[path] = book
    return book


def _outputs(cell) -> list[dict]:
    shown = ("execute_result", "display_data")
    return [o for o in cell.get("outputs", []) if o["output_type"] in shown]


def test_there_are_the_six_tutorials():
    assert [p.stem for p in NOTEBOOKS] == [
        "01_paper_case",
        "02_change_a_parameter",
        "03_controller_comparison",
        "04_monte_carlo",
        "05_safe_map",
        "06_your_controller",
    ]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_and_shows_figures_without_magic(path, tmp_path):
    book = _execute(path, tmp_path)
    code = [c for c in book.cells if c.cell_type == "code"]
    assert not any(line.lstrip().startswith("%") for c in code for line in c.source.splitlines())
    errors = [o for c in code for o in c.get("outputs", []) if o["output_type"] == "error"]
    assert not errors, errors
    draws = ("plot.", "plot_map(", "cmp.figure", "fig")
    figure_cells = [
        c for c in code if c.source.splitlines()[-1].startswith(draws) and c.source[-4:] != "figs"
    ]  # a figure set (several figures) is checked below
    assert figure_cells, "a tutorial draws a figure"
    for cell in figure_cells:
        pngs = [o for o in _outputs(cell) if "image/png" in o["data"]]
        assert len(pngs) == 1, (cell.source, _outputs(cell))
        assert pngs[0]["data"]["image/png"].startswith("iVBORw0KGgo")  # base64 of the PNG magic


def test_the_paper_notebook_shows_a_result_as_html(tmp_path):
    book = _execute(NOTEBOOKS[0], tmp_path)
    first = next(c for c in book.cells if c.cell_type == "code")
    (html,) = [o["data"]["text/html"] for o in _outputs(first) if "text/html" in o["data"]]
    assert "drillstring Result" in html and "stick-slip" in html and "bit bounce" in html
    assert "<td>yes</td>" in html  # the open loop sticks and slips


def test_a_figure_set_shows_every_figure_and_show_displays_one(tmp_path):
    from drillstring.plot import FIGURE_NAMES

    book = _execute(NOTEBOOKS[0], tmp_path)
    code = [c for c in book.cells if c.cell_type == "code"]
    (figure_set,) = [c for c in code if c.source.endswith("figs")]
    pngs = [o for o in _outputs(figure_set) if "image/png" in o["data"]]
    assert len(pngs) == len(FIGURE_NAMES)
    (show,) = [c for c in code if ".show()" in c.source]
    assert [o["output_type"] for o in show.outputs] == ["display_data", "stream"]
    assert "image/png" in show.outputs[0]["data"]
