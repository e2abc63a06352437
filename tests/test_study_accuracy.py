"""A study's accuracy setting (issue 16): ``[study] rtol`` reaches every case, its precedence
over the base's ``solver.rtol``, its validation, its record in ``study.toml`` and the
fingerprint (a changed rtol is not resumed), and the docs quote the tolerance benchmark's
output (``benches/bench_tolerance.py``)."""

from __future__ import annotations

import dataclasses
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from drillstring import _drillcore
from drillstring.config import Config, SolverConfig
from drillstring.errors import ConfigError, ConfigTypeError
from drillstring.formation import LogNormal
from drillstring.safemap import SafeMap, load_map_spec
from drillstring.study import (
    STUDY_RTOL,
    SUMMARY_METRICS,
    Study,
    StudyError,
    load_study,
    load_study_spec,
    run_study,
)
from drillstring.tomlio import read_toml
from repo_scripts import load_script

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def short() -> Config:
    cfg = Config.paper("lqr")
    return dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, t_end=2.0, dt=0.01))


def small(rtol: float = STUDY_RTOL, **kw) -> Study:
    return Study(
        base=short(),
        n_cases=4,
        seed=5,
        chunk_size=2,
        distributions={"k_c": LogNormal(median=2.5e7, sigma=0.5)},
        rtol=rtol,
        **kw,
    )


def spec_file(tmp_path: Path, study: str = "", base_solver: str = "", name="s.toml") -> Path:
    path = tmp_path / name
    path.write_text(
        textwrap.dedent(
            """
            [study]
            n_cases = 2
            seed = 1
            {study}
            [base]
            preset = "paper_closed_loop"
            [base.run]
            t_end = 2.0
            dt = 0.01
            {base_solver}
            [distributions]
            k_c = {{ kind = "lognormal", median = 2.5e7, sigma = 0.5 }}
            """
        ).format(study=study, base_solver=base_solver)
    )
    return path


def test_the_default_is_the_study_default_not_the_single_run_default():
    assert STUDY_RTOL != SolverConfig().rtol
    study = small()
    assert study.rtol == STUDY_RTOL
    assert study.base.solver.rtol == STUDY_RTOL
    assert study.base.to_core_dict()["solver.rtol"] == STUDY_RTOL
    assert load_study_spec(EXAMPLES / "study_formation.toml").rtol == STUDY_RTOL


def test_the_rtol_reaches_every_case_and_is_recorded(tmp_path):
    loose, tight = small(rtol=1e-4, engine="scalar"), small(rtol=1e-8, engine="scalar")
    run_study(loose, tmp_path / "loose", progress=False)
    run_study(tight, tmp_path / "tight", progress=False)
    a, b = load_study(tmp_path / "loose"), load_study(tmp_path / "tight")
    assert a["ok"].all() and b["ok"].all()
    assert (a["n_rhs"] < b["n_rhs"]).all()  # every case, not only on average
    # Each case is the single run at that rtol, with the case's inputs.
    inputs = loose.inputs(range(1))
    core = dict(loose.base.to_core_dict(), **{"params.k_c": float(inputs["params.k_c"][0])})
    assert core["solver.rtol"] == 1e-4
    single = _drillcore.simulate(core)
    assert a.loc[0, "n_rhs"] == single["stats"]["n_rhs"]
    for name in SUMMARY_METRICS:
        assert a.loc[0, name] == single["summary"][name], name
    for out, rtol in ((tmp_path / "loose", 1e-4), (tmp_path / "tight", 1e-8)):
        saved = read_toml(out / "study.toml", "study")
        assert saved["study"]["rtol"] == rtol
        assert saved["base"]["solver"]["rtol"] == rtol
        assert load_study_spec(out / "study.toml").rtol == rtol


def test_precedence_study_over_base_solver_over_default(tmp_path):
    # Neither: the study default (the preset's 1e-6 is a single-run setting).
    assert load_study_spec(spec_file(tmp_path)).rtol == STUDY_RTOL
    # The study file's own [base.solver] rtol counts as the study's.
    only_base = spec_file(tmp_path, base_solver="[base.solver]\nrtol = 1e-7")
    assert load_study_spec(only_base).rtol == 1e-7
    # [study] rtol wins over it.
    both = spec_file(tmp_path, study="rtol = 1e-4", base_solver="[base.solver]\nrtol = 1e-7")
    study = load_study_spec(both)
    assert study.rtol == 1e-4 and study.base.solver.rtol == 1e-4
    # A base file's solver.rtol (a saved configuration lists every key) does not count.
    assert read_toml(EXAMPLES / "paper_closed_loop.toml", "c")["solver"]["rtol"] == 1e-6
    from_file = spec_file(tmp_path).read_text().replace(
        'preset = "paper_closed_loop"', f'file = "{EXAMPLES / "paper_closed_loop.toml"}"'
    )
    (tmp_path / "f.toml").write_text(from_file)
    assert load_study_spec(tmp_path / "f.toml").rtol == STUDY_RTOL
    # In Python the Study's rtol sets it, whatever the base Config holds.
    cfg = dataclasses.replace(short(), solver=SolverConfig(rtol=1e-8))
    assert Study(base=cfg, n_cases=1, seed=0).rtol == STUDY_RTOL
    assert Study(base=cfg, n_cases=1, seed=0, rtol=cfg.solver.rtol).base.solver.rtol == 1e-8
    # The saved specification reads back to the same study.
    assert Study.from_dict(study.to_dict()).fingerprint() == study.fingerprint()


@pytest.mark.parametrize("value", [0.0, 1.0, 2.0, -1e-6, float("nan"), float("inf")])
def test_an_out_of_range_rtol_names_the_key_and_the_range(tmp_path, value):
    with pytest.raises(ConfigError, match=r"^study\.rtol = .* allowed .*\(0, 1\)") as info:
        small(rtol=value)
    assert info.type is ConfigError and isinstance(info.value, ValueError)
    assert info.value.field == "study.rtol"
    path = spec_file(tmp_path, study=f"rtol = {value!r}")  # TOML spells nan, inf as Python
    with pytest.raises(ValueError, match=r"^study\.rtol = .*\(0, 1\)"):
        load_study_spec(path)


@pytest.mark.parametrize("value", ['"1e-5"', "true", "[1e-5]"])
def test_an_rtol_of_the_wrong_type_names_the_key(tmp_path, value):
    with pytest.raises(ConfigTypeError, match=r"^study\.rtol must be a real number"):
        load_study_spec(spec_file(tmp_path, study=f"rtol = {value}"))


def test_the_range_is_the_schemas():
    # One range: the schema's for solver.rtol (the core checks both).
    from drillstring._schema import FIELDS

    (row,) = [r for r in FIELDS if r["section"] == "solver" and r["name"] == "rtol"]
    with pytest.raises(ConfigError) as study_err:
        small(rtol=1.5)
    with pytest.raises(ConfigError) as solver_err:
        SolverConfig(rtol=1.5)
    assert study_err.value.allowed == solver_err.value.allowed == row["allowed"]


def test_a_bad_base_solver_rtol_is_named_as_the_base_key(tmp_path):
    with pytest.raises(ConfigError, match=r"^base\.solver\.rtol = 3\.0 is out of range"):
        load_study_spec(spec_file(tmp_path, base_solver="[base.solver]\nrtol = 3.0"))


def test_resuming_with_another_rtol_is_refused(tmp_path):
    run_study(small(rtol=1e-5), tmp_path, progress=False)
    assert run_study(small(rtol=1e-5), tmp_path, progress=False).skipped == [0, 1]
    with pytest.raises(StudyError, match="holds a different study"):
        run_study(small(rtol=1e-6), tmp_path, progress=False)
    # Nor through the study file: a spec whose default rtol resolves differently.
    path = spec_file(tmp_path, study="rtol = 1e-4", name="t.toml")
    run_study(load_study_spec(path), tmp_path / "t", progress=False)
    path.write_text(path.read_text().replace("rtol = 1e-4", ""))
    with pytest.raises(StudyError, match="holds a different study"):
        run_study(load_study_spec(path), tmp_path / "t", progress=False)


def test_a_map_passes_its_rtol_to_every_controller(tmp_path):
    spec = load_map_spec(EXAMPLES / "study_safe_map.toml")
    assert spec.rtol == 1e-6  # pinned: the accuracy of the map docs/studies.md shows
    assert {spec.study(k).rtol for k in spec.controllers} == {1e-6}
    text = (EXAMPLES / "study_safe_map.toml").read_text()
    (tmp_path / "d.toml").write_text(text.replace("\nrtol = 1e-6", "\n# rtol = 1e-6"))
    assert load_map_spec(tmp_path / "d.toml").rtol == STUDY_RTOL
    tight = dataclasses.replace(spec, rtol=1e-7)
    assert {tight.study(k).base.solver.rtol for k in spec.controllers} == {1e-7}
    with pytest.raises(ConfigError, match=r"^map\.rtol = 2\.0 is out of range") as info:
        SafeMap(base=spec.base, omega_d=[10.0], f_0=[1e5], cases_per_point=1, seed=0, rtol=2.0)
    assert info.value.field == "map.rtol"
    (tmp_path / "m.toml").write_text(text.replace("\nrtol = 1e-6", "\nrtol = 1e-4"))
    assert load_map_spec(tmp_path / "m.toml").rtol == 1e-4


# --- the docs quote the benchmark ------------------------------------------------------------


def _bench():
    return load_script("benches/bench_tolerance.py")


def test_the_docs_quote_the_tolerance_benchmark_output():
    pytest.importorskip("matplotlib")
    bench = _bench()
    data = json.loads((ROOT / "docs" / "figures" / "tolerance.json").read_text())
    text = (ROOT / "docs" / "studies.md").read_text()
    rerun = (
        "docs/studies.md does not quote docs/figures/tolerance.json; rerun"
        " `python benches/bench_tolerance.py --from-json docs/figures/tolerance.json"
        " --write-docs` (or the benchmark)"
    )
    (block,) = bench._BLOCK.findall(text)
    assert block[1] == bench.render_docs(data), rerun
    (verdict,) = bench._VERDICT.findall(text)  # the paragraph on the default, numbers included
    assert verdict[1] == bench.render_verdict(data), rerun
    assert data["study_rtol"] == STUDY_RTOL  # the default the benchmark measured is the code's
    assert bench.justified_rtol(data) == STUDY_RTOL  # ... and the one its data justify
    assert "TOLERANCE_VERDICT" not in text
    # the ratios quoted in the prose around the tables
    plain = {r["rtol"]: r for r in data["runs"] if r["atol"] is None}
    scaled = {r["rtol"]: r for r in data["runs"] if r["atol"] is not None}

    def ratio(a, b):
        return f"{a['mean_n_rhs'] / b['mean_n_rhs']:.2f} ×"

    prose = " ".join(text.split())
    assert f"1e-5 a case costs {ratio(plain[1e-5], plain[1e-6])} the RHS evaluations" in prose
    assert (f"({ratio(scaled[1e-4], plain[1e-4])[:-2]} and {ratio(scaled[1e-5], plain[1e-5])})"
            in prose)  # fmt: skip
    assert f"1e-8 costs {ratio(scaled[1e-8], plain[1e-8])} the evaluations" in prose
    assert (ROOT / "docs" / "figures" / "tolerance.png").is_file()
    for run in data["runs"]:  # the JSON is the benchmark's: a comparison for every rtol
        assert run["reference"] or np.isfinite(run["summary"]["max_abs_z"])
