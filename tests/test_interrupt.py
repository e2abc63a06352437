"""Ctrl-C stops a long run within about a second: the core polls for the signal while it
integrates (the GIL released) and stops at its next step."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

LONG_RUN = """
import sys, time
import drillstring as ds
from drillstring.config import RunConfig
cfg = ds.Config(run=RunConfig(t_end=1e6, dt=100.0))  # about a minute of work
print("started", flush=True)
try:
    ds.simulate(cfg)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(0)
print("finished", flush=True)
"""


def test_sigint_stops_a_long_single_run_within_a_second():
    p = subprocess.Popen(
        [sys.executable, "-c", LONG_RUN], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "started"
    time.sleep(0.5)  # inside the integration
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    elapsed = time.monotonic() - t0
    assert out.strip() == "interrupted", (out, err)
    assert elapsed < 1.5, elapsed
