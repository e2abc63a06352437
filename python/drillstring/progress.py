"""Progress of long work (studies, safe maps) that reads well wherever stderr goes.

* a terminal (stderr is a TTY): a bar (tqdm, the ``progress`` extra) or, without tqdm, a
  counter rewritten in place with ``\\r``;
* Jupyter: tqdm's notebook bar (``tqdm.auto``) or the ``\\r`` counter, which the notebook
  renders in place too;
* anything else — a log file, a pipe, CI: one complete line per update (``study: 100/400
  cases (25 %), 3.1 s``), never ``\\r``, whether tqdm is installed or not.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["Progress", "in_jupyter"]


def in_jupyter() -> bool:
    """Whether this runs in a Jupyter (IPython) kernel."""
    ipython = sys.modules.get("IPython")  # imported only if the session already has it
    shell = ipython.get_ipython() if ipython is not None else None
    return getattr(shell, "kernel", None) is not None


class Progress:
    """Counts ``total`` items (``unit``) done under the label ``desc``; see the module
    docstring for what it prints where. ``enabled=False`` prints nothing."""

    def __init__(
        self,
        total: int,
        desc: str,
        unit: str = "case",
        enabled: bool = True,
        stream: TextIO | None = None,
    ) -> None:
        self.total, self.desc, self.unit, self.done = total, desc, unit, 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.start = time.perf_counter()
        self.in_place = enabled and (_isatty(self.stream) or in_jupyter())
        self.bar: Any = None
        if self.in_place:
            try:
                from tqdm.auto import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, desc=desc, unit=unit, file=self.stream)

    def _line(self) -> str:
        pct = f" ({100 * self.done / self.total:.0f} %)" if self.total else ""
        elapsed = time.perf_counter() - self.start
        return f"{self.desc}: {self.done}/{self.total} {self.unit}s{pct}, {elapsed:.1f} s"

    def update(self, n: int) -> None:
        """``n`` more items are done."""
        self.done += n
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n)
        elif self.in_place:
            print(f"\r{self._line()}", end="", file=self.stream, flush=True)
        else:
            print(self._line(), file=self.stream, flush=True)

    def close(self) -> None:
        """Ends the bar or the in-place counter's line."""
        if self.bar is not None:
            self.bar.close()
        elif self.in_place:
            print(file=self.stream, flush=True)


def _isatty(stream: TextIO) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty()) if isatty is not None else False
