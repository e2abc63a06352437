"""The documented ``--scheduler`` route against a live service: ``drillstring study`` and
``drillstring map`` as subprocesses on a ``distributed.LocalCluster`` that this module starts on
127.0.0.1 (two worker processes, one thread each), their results ``check_exact``-identical to
``--threads 1``. The specifications are small (short runs, few cases) and every subprocess has
a timeout, so the module takes a few tens of seconds."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pandas as pd
import pytest
from drillstring.safemap import load_map
from drillstring.study import load_study

distributed = pytest.importorskip("distributed")

#: Seconds any one command may take (each runs a few seconds of simulated time per case).
TIMEOUT = 300

STUDY = """
[study]
n_cases = 12
seed = 11
chunk_size = 3          # 4 chunks: more tasks than the 2 workers
[base]
preset = "paper_closed_loop"
[base.run]
t_end = 1.0
dt = 0.01
[distributions]
k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.5 }
mu = { kind = "truncnormal", mean = 0.3, std = 0.06, low = 0.15, high = 0.45 }
"""

MAP = """
[map]
omega_d = [8.0, 11.6]
f_0 = [80e3, 100e3]
cases_per_point = 2
seed = 5
chunk_size = 4
controllers = ["open_loop", "lqr"]
[base]
preset = "paper_open_loop"
[base.run]
t_end = 1.0
dt = 0.01
[distributions]
k_c = { kind = "lognormal", median = 2.5e7, sigma = 0.3 }
"""


def console(*argv: str) -> subprocess.CompletedProcess:
    script = shutil.which("drillstring", path=str(Path(sys.executable).parent))
    command = [script] if script else [sys.executable, "-m", "drillstring.cli"]
    return subprocess.run(
        [*command, *argv], capture_output=True, text=True, timeout=TIMEOUT, check=False
    )


@pytest.fixture(scope="module")
def scheduler():
    """The address of a LocalCluster on 127.0.0.1: 2 worker processes, 1 thread each."""
    with distributed.LocalCluster(
        n_workers=2,
        processes=True,
        threads_per_worker=1,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        yield cluster.scheduler_address


def test_study_on_a_live_cluster_matches_one_thread(tmp_path, scheduler):
    spec = tmp_path / "study.toml"
    spec.write_text(textwrap.dedent(STUDY))
    local = console("study", str(spec), "--out", str(tmp_path / "local"), "--threads", "1", "-q")
    assert local.returncode == 0, local.stderr
    dask = console("study", str(spec), "--out", str(tmp_path / "dask"), "--scheduler",
                   scheduler, "-q")  # fmt: skip
    # main: exit 1, "internal error: ValueError: No clients found"
    assert dask.returncode == 0, dask.stderr
    assert "12 cases in" in dask.stdout and "(4 chunks computed" in dask.stdout
    pd.testing.assert_frame_equal(
        load_study(tmp_path / "local"), load_study(tmp_path / "dask"), check_exact=True
    )


def test_map_on_a_live_cluster_matches_one_thread(tmp_path, scheduler):
    spec = tmp_path / "map.toml"
    spec.write_text(textwrap.dedent(MAP))
    local = console("map", str(spec), "--out", str(tmp_path / "local"), "--threads", "1", "-q")
    assert local.returncode == 0, local.stderr
    dask = console("map", str(spec), "--out", str(tmp_path / "dask"), "--scheduler",
                   scheduler, "-q")  # fmt: skip
    assert dask.returncode == 0, dask.stderr  # main: exit 1, "No clients found"
    for kind in ("open_loop", "lqr"):
        pd.testing.assert_frame_equal(
            load_study(tmp_path / "local" / kind), load_study(tmp_path / "dask" / kind),
            check_exact=True,
        )  # fmt: skip
    pd.testing.assert_frame_equal(
        load_map(tmp_path / "local", ("open_loop", "lqr")),
        load_map(tmp_path / "dask", ("open_loop", "lqr")),
        check_exact=True,
    )
    local_csv = (tmp_path / "local" / "probabilities.csv").read_text()
    assert local_csv == (tmp_path / "dask" / "probabilities.csv").read_text()
