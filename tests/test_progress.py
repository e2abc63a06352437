"""Progress reads well in a log file (one line per update) and in a terminal (in place)."""

from __future__ import annotations

import io
import sys

from drillstring.progress import Progress
from drillstring.study import run_study


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_file_gets_one_complete_line_per_update():
    log = io.StringIO()
    bar = Progress(400, desc="f", stream=log)
    for _ in range(4):
        bar.update(100)
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert [line.split(",")[0] for line in lines] == [
        "f: 100/400 cases (25 %)",
        "f: 200/400 cases (50 %)",
        "f: 300/400 cases (75 %)",
        "f: 400/400 cases (100 %)",
    ]


def test_a_terminal_without_tqdm_gets_a_counter_rewritten_in_place(monkeypatch):
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)  # import fails as if not installed
    tty = _Terminal()
    bar = Progress(2, desc="f", stream=tty)
    bar.update(1)
    bar.update(1)
    bar.close()
    text = tty.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert text.split("\r")[-1].startswith("f: 2/2 cases (100 %)")


def test_disabled_prints_nothing():
    log = io.StringIO()
    bar = Progress(3, desc="f", enabled=False, stream=log)
    bar.update(3)
    bar.close()
    assert log.getvalue() == ""


def test_a_study_logs_one_line_per_chunk_to_a_non_terminal_stderr(tmp_path, capsys):
    from test_study import formation_study

    run_study(formation_study(n_cases=8, chunk_size=4), tmp_path / "s", threads=1)
    err = capsys.readouterr().err
    assert "\r" not in err
    assert [line.split(" (")[0] for line in err.splitlines()] == ["s: 4/8 cases", "s: 8/8 cases"]
