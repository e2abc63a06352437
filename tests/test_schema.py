"""One schema: every configuration key is defined once, in the core, and the Python side is
generated from it; swept values are checked by the same code as a single run."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import drillstring as ds
import numpy as np
import pytest
from drillstring import _drillcore, _schema
from drillstring.config import _SECTIONS
from drillstring.study import Study

ROOT = Path(__file__).resolve().parents[1]


def test_generated_module_matches_the_compiled_schema():
    check = [sys.executable, str(ROOT / "scripts" / "gen_schema.py"), "--check"]
    out = subprocess.run(check, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert list(_schema.FIELDS) == list(_drillcore.config_schema())


def test_every_field_has_the_same_name_unit_default_and_range_in_rust_and_python():
    rust = {(r["section"], r["name"]): r for r in _drillcore.config_schema()}
    python = {}
    for section, cls in _SECTIONS.items():
        default = cls()
        for f in dataclasses.fields(cls):
            python[(section, f.name)] = (f.metadata, getattr(default, f.name))
    assert set(rust) == set(python)
    for key, row in rust.items():
        meta, value = python[key]
        assert meta["unit"] == row["unit"], key
        assert meta["symbol"] == row["symbol"], key
        assert meta["allowed"] == row["allowed"], key
        want = row["default"]
        if row["used_by"] is not None:
            assert value is None, key  # unused by the default configuration: left None
            continue
        got = list(value) if isinstance(value, tuple) else value
        assert got == want and type(got) is type(want), (key, got, want)
    # The range each field states is the one the core enforces at its edges.
    for (section, name), row in rust.items():
        if row["kind"] != "real" or section != "params":
            continue
        lo, hi, lo_inc, hi_inc = row["range"]
        for edge, inclusive in ((lo, lo_inc), (hi, hi_inc)):
            if edge is None:
                continue
            entries = {name: edge}
            if inclusive:
                try:
                    _drillcore.check_section(section, entries)
                except ds.ConfigError as exc:  # a relation may still reject the edge
                    assert exc.allowed != row["allowed"], exc
            else:
                with pytest.raises(ds.ConfigError) as info:
                    _drillcore.check_section(section, entries)
                assert info.value.field == name


def test_rust_defaults_and_python_presets_give_bitwise_identical_summaries():
    # An empty dict is RunConfig::default() in the core (Table 1, open loop); kind = "lqr"
    # alone is RunConfig::paper(Lqr).
    for kind, core in (("open_loop", {}), ("lqr", {"controller.kind": "lqr"})):
        rust = _drillcore.simulate(core)["summary"]
        python = ds.simulate(ds.Config.paper(kind)).summary
        assert rust == python, kind


def test_a_swept_value_gets_the_message_of_a_single_run(tmp_path):
    # Per case, as invalid_config: the other sweep points still run (a study of random
    # draws keeps its good cases), and the message is the single run's, naming key and range.
    from drillstring.study import load_study, run_study

    base = ds.Config(run=ds.config.RunConfig(t_end=0.5))
    for key, values in (
        ("omega_d", [11.6, 110.0]),
        ("k_c", [2.5e7, 25.0]),
        ("solver.rtol", [1e-6, 2.0]),
    ):
        section, name = key.split(".") if "." in key else ("params", key)
        with pytest.raises(ds.ConfigError) as single:
            ds.Config.from_dict({section: {name: values[1]}})
        study = Study(base=base, n_cases=2, seed=0, sweep={key: values})
        out = tmp_path / name
        run_study(study, out, progress=False)
        df = load_study(out).set_index("case")
        assert df["ok"].tolist() == [True, False], key
        assert df.loc[1, "failure_kind"] == "invalid_config"
        assert df.loc[1, "failure_message"] == str(single.value), key
    got = _drillcore.simulate_batch(base.to_core_dict(), {"params.omega_d": np.array([110.0])}, 1)
    assert "omega_d is in rad/s, not rpm" in got["failure_message"][0]


def test_the_options_once_only_in_the_binding_are_configuration_keys():
    free = ds.Config.from_dict({"wall": {"model": "none"}, "model": {"bit_contact": False}})
    run = ds.config.RunConfig(t_end=2.0)
    res = ds.simulate(ds.Config(wall=free.wall, model=free.model, run=run))
    assert res.ok
    # off bottom throughout, and no wall: neither bounce nor impact is possible
    assert res.summary["off_bottom_fraction"] == 1.0 and res.summary["n_impacts"] == 0
    assert float(np.max(np.abs(res["wob"]))) == 0.0


def test_the_output_budget_is_checked_before_anything_is_allocated():
    with pytest.raises(ds.ConfigError, match=r"run.max_samples") as info:
        ds.Config.from_dict({"run": {"t_end": 1e300}})
    assert info.value.field == "run.dt"
    with pytest.raises(ds.ConfigError, match="output samples"):
        ds.Config.from_dict({"run": {"t_end": 30.0, "dt": 1e-12}})
    # Raising the budget is a setting.
    cfg = ds.Config.from_dict({"run": {"t_end": 10.0, "dt": 1e-6, "max_samples": 20_000_000}})
    assert cfg.run.max_samples == 20_000_000
