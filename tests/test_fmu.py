"""The plant as an FMI 2.0 Co-Simulation FMU (crates/drillcore-fmu, docs/fmu.md), driven by
FMPy: a valid FMU whose parameters are the schema's keys, the same plant as
``drillstring.simulate`` and ``drillstring.Simulator`` (driven by the input V_c or by the
built-in law), errors as FMI status codes with a logged message naming the key, and no crash
on wrong call orders or null pointers.

The library is built by .ci/run (``scripts/build-fmu``); a missing library fails these tests
with the command that builds it."""

from __future__ import annotations

import ctypes
import json
import math
import re
import zipfile
from pathlib import Path
from types import SimpleNamespace

import drillstring as ds
import numpy as np
import pytest
from drillstring import _schema
from drillstring.cli import main
from drillstring.config import loads
from drillstring.fmu import LIBRARY_ENV, build_fmu, default_library
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from repo_scripts import load_script

fmpy = pytest.importorskip("fmpy", reason="FMPy (the test extra) is not installed")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu  # noqa: E402

#: The one kind of schema key that is no FMU parameter: the setpoint schedules (a list of
#: [t, value] pairs is no FMI scalar; the inputs omega_d and f_0 set the setpoints instead).
NOT_SCALAR = "points"
#: The parameter that is no schema key: which drive sets V_c.
EXTERNAL_V_C = "external_v_c"
#: fmi2Status.
OK, ERROR, FATAL = 0, 3, 4


@pytest.fixture(scope="module")
def library() -> Path:
    lib = default_library()
    if not lib.is_file():
        pytest.fail(
            f"the FMU library {lib} is not built: run scripts/build-fmu (cargo build --release"
            " -p drillcore-fmu) first"
        )
    return lib


def _fmu(tmp_path: Path, library: Path, config: ds.Config, name: str = "plant.fmu") -> Path:
    return build_fmu(config, tmp_path / name, library)


@pytest.fixture(scope="module")
def paper_fmu(tmp_path_factory, library) -> Path:
    return _fmu(tmp_path_factory.mktemp("fmu"), library, ds.Config.paper("open_loop"))


def _key(r) -> str:
    return f"{r['section']}.{r['name']}"


def _parameter_rows():
    """(FMU parameter name, schema row, gain index) of every schema key but the schedules, the
    gains K_1..K_5 as ``controller.gains[1]``..``[5]``."""
    out = []
    for r in _schema.FIELDS:
        if r["kind"] == "gains":
            out += [(f"{_key(r)}[{i + 1}]", r, i) for i in range(5)]
        elif r["kind"] != NOT_SCALAR:
            out.append((_key(r), r, None))
    return out


# --- the FMU and its description ----------------------------------------------------------------


def test_fmpy_validates_the_fmu(paper_fmu):
    assert validate_fmu(str(paper_fmu)) == []
    with zipfile.ZipFile(paper_fmu) as z:
        assert sorted(z.namelist()) == [
            "binaries/linux64/drillcore_fmu.so",
            "modelDescription.xml",
            "resources/config.toml",
        ]


def test_parameters_are_the_schema_keys_with_units_and_ranges(paper_fmu):
    """Must show 4: the FMU's parameters are the schema's keys, [controller] and [sensors]
    included, each with its unit, range, allowed values and start value; the only keys left
    out are the setpoint schedules (kind "points"), and the only parameter that is no key is
    external_v_c."""
    md = read_model_description(str(paper_fmu))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    rows = _parameter_rows()
    assert list(params) == [name for name, _, _ in rows] + [EXTERNAL_V_C]
    covered = {_key(r) for _, r, _ in rows}
    left_out = [_key(r) for r in _schema.FIELDS if _key(r) not in covered]
    assert left_out == [_key(r) for r in _schema.FIELDS if r["kind"] == NOT_SCALAR]
    assert left_out == ["setpoint.omega_d", "setpoint.f_0"]
    assert {r["section"] for _, r, _ in rows} >= {"controller", "sensors"}
    for name, r, i in rows:
        v = params[name]
        assert v.variability == "fixed" and v.initial == "exact", name
        if r["kind"] == "real":
            lo, hi = r["range"][:2]
            assert v.type == "Real" and (v.unit or "") == r["unit"], name
            assert (None if v.min is None else float(v.min)) == lo, name
            assert (None if v.max is None else float(v.max)) == hi, name
            assert float(v.start) == r["default"], name
            assert r["allowed"] in v.description, name
        elif r["kind"] == "integer":
            assert v.type == "Integer" and (v.unit or "") == r["unit"], name
            # fmi2Integer is 32-bit: a wider bound (sensors.seed < 2^32) stops at 2^31 - 1.
            lo, hi = r["bounds"]
            assert (int(v.min), int(v.max)) == (lo, min(hi, 2**31 - 1)), name
            assert int(v.start) == r["default"], name
        elif r["kind"] == "bool":
            assert v.type == "Boolean", name
            assert (v.start in ("true", True)) == r["default"], name
        elif r["kind"] == "choice":
            # An FMI enumeration: item k (1-based) is the k-th allowed name.
            assert v.type == "Enumeration", name
            items = v.declaredType.items
            assert [it.name for it in items] == r["choices"], name
            assert [int(it.value) for it in items] == list(range(1, len(r["choices"]) + 1))
            assert int(v.start) == r["choices"].index(r["default"]) + 1, name
            assert r["allowed"] in v.description, name
        else:
            assert r["kind"] == "gains"
            assert v.type == "Real" and v.unit == r["unit"].split(", ")[i], name
            assert float(v.start) == r["default"][i], name
            assert v.min is None and v.max is None, name  # any finite value
    ext = params[EXTERNAL_V_C]
    assert ext.type == "Boolean" and ext.start in ("true", True)
    inputs = {v.name: v for v in md.modelVariables if v.causality == "input"}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert [(k, v.unit) for k, v in inputs.items()] == [
        ("v_c", "V"),
        ("omega_d", "rad/s"),
        ("f_0", "N"),
    ]
    p = ds.Config.paper("open_loop").params
    assert float(inputs["omega_d"].start) == p.omega_d
    assert float(inputs["f_0"].start) == p.f_0
    assert outputs == [
        "table_angle",
        "table_speed",
        "current",
        "top_torque",
        "bit_speed",
        "wob",
        "r",
        "impacts",
        "lift_offs",
        "touch_downs",
    ]


def test_start_values_are_the_configuration(tmp_path, library):
    cfg = ds.Config.paper("open_loop").replace(
        {
            "params.f_0": 120e3,
            "params.omega_d": 9.5,
            "solver.max_steps": 123456,
            "model.elastic_moment": False,
        }
    )
    path = _fmu(tmp_path, library, cfg)
    md = read_model_description(str(path))
    start = {v.name: v.start for v in md.modelVariables}
    assert float(start["params.f_0"]) == 120e3
    assert float(start["params.omega_d"]) == 9.5
    assert int(start["solver.max_steps"]) == 123456
    assert start["model.elastic_moment"] in ("false", False)
    p = cfg.params
    assert float(start["v_c"]) == p.k_m * p.n * 9.5  # the open-loop voltage K_m n omega_d
    assert float(md.defaultExperiment.stopTime) == cfg.run.t_end
    with zipfile.ZipFile(path) as z:
        assert loads(z.read("resources/config.toml").decode()) == cfg


# --- the same plant -----------------------------------------------------------------------------


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| over the signal's scale max |b|."""
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _kind_item(kind: str) -> int:
    """The enumeration item of ``controller.kind = kind`` (1-based)."""
    row = next(r for r in _schema.FIELDS if _key(r) == "controller.kind")
    return row["choices"].index(kind) + 1


def _open_loop_differences(
    tmp_path, library, rtol: float, atol: float, t_end: float, built_in: str | None = None
):
    """The FMU of the open-loop paper case at 1 ms communication steps against ds.simulate:
    V_c held at K_m n omega_d (the open-loop law of ds.simulate), or (``built_in``) the
    built-in law of that kind, chosen by the master's start values (external_v_c = false,
    controller.kind), against ds.simulate of Config.paper(built_in)."""
    tolerances = {"run.t_end": t_end, "solver.rtol": rtol, "solver.atol": atol}
    cfg = ds.Config.paper("open_loop").replace(tolerances)
    path = _fmu(tmp_path, library, cfg, f"plant_{rtol:g}.fmu")
    if built_in is None:
        p = cfg.params
        v_c = p.k_m * p.n * p.omega_d
        signal = np.array([(0.0, v_c), (t_end, v_c)], dtype=[("time", float), ("v_c", float)])
        drive = {"input": signal}
    else:
        drive = {"start_values": {EXTERNAL_V_C: False, "controller.kind": _kind_item(built_in)}}
        cfg = ds.Config.paper(built_in).replace(tolerances)
    res = simulate_fmu(
        str(path),
        stop_time=t_end,
        step_size=1e-3,
        output_interval=1e-3,
        output=["bit_speed", "wob", "r", "impacts", "lift_offs"],
        **drive,
    )
    ref = ds.simulate(cfg)
    assert ref.ok
    np.testing.assert_allclose(res["time"], ref["t"], rtol=0, atol=1e-12)
    diffs = {k: _relative(res[k], ref[k]) for k in ("bit_speed", "wob", "r")}
    counts = (int(res["impacts"][-1]), int(res["lift_offs"][-1]))
    return diffs, counts, ref


def test_open_loop_fmu_equals_simulate(tmp_path, library):
    """Must show 1: the Table 1 open loop, V_c held at K_m n omega_d, 1 ms communication
    steps, equals ds.simulate on its 1 ms grid to 1e-6 (relative to each signal's scale).
    The two integrations stop at different times (the FMU at every communication point), so
    they agree to the integrator's tolerance: with tight tolerances to 1e-6, and the
    difference shrinks with the tolerance (a model difference would not)."""
    tight, counts, ref = _open_loop_differences(tmp_path, library, 1e-10, 1e-13, 10.0)
    assert max(tight.values()) < 1e-6, tight
    assert counts == (ref.summary["n_impacts"], ref.summary["n_lift_offs"])
    assert counts[1] > 0  # the open loop bounces: events inside the steps
    loose, _, _ = _open_loop_differences(tmp_path, library, 1e-6, 1e-9, 10.0)
    for k in tight:
        assert tight[k] < loose[k] / 100, (k, tight[k], loose[k])


def test_built_in_lqr_fmu_equals_simulate(tmp_path, library):
    """external_v_c = false with controller.kind = 'lqr' set by the master: the built-in
    Eq. 21 (continuous, Table 1 gains) drives the plant, and FMPy at 1 ms communication steps
    equals ds.simulate(Config.paper("lqr")) as the open loop does: to 1e-6 at tight
    tolerances, the difference shrinking more than a hundredfold from the default ones (the
    two integrations stop at different times; a model difference would not shrink)."""
    tight, counts, ref = _open_loop_differences(tmp_path, library, 1e-10, 1e-13, 5.0, "lqr")
    assert max(tight.values()) < 1e-6, tight
    assert counts == (ref.summary["n_impacts"], ref.summary["n_lift_offs"])
    open_loop = ds.simulate(ds.Config.paper("open_loop").replace({"run.t_end": 5.0}))
    assert _relative(open_loop["bit_speed"], ref["bit_speed"]) > 1e-2  # the law acts
    loose, _, _ = _open_loop_differences(tmp_path, library, 1e-6, 1e-9, 5.0, "lqr")
    for k in tight:
        assert tight[k] < loose[k] / 100, (k, tight[k], loose[k])


def _built_in_in_fmpy(
    path: Path, t_end: float, step: float, omega_d_at, parameters: dict | None = None
) -> np.ndarray:
    """The FMU with external_v_c = false (and ``parameters``, by name) stepped by an FMPy
    FMU2Slave at the points k step (``h = (k + 1) step - k step``), the input omega_d set to
    ``omega_d_at(t)`` before each step; the table speed at every point."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="plant",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=t_end)
    fmu.setBoolean([vr[EXTERNAL_V_C]], [False])
    for name, value in (parameters or {}).items():
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Enumeration": fmu.setInteger}
        setter[types[name]]([vr[name]], [value])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    out = [fmu.getReal([vr["table_speed"]])[0]]
    for k in range(round(t_end / step)):
        t = k * step
        fmu.setReal([vr["omega_d"]], [omega_d_at(t)])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k + 1) * step - t)
        out.append(fmu.getReal([vr["table_speed"]])[0])
    fmu.terminate()
    fmu.freeInstance()
    return np.array(out)


def test_omega_d_input_step_in_built_in_mode_equals_the_simulator(tmp_path, library):
    """The input omega_d stepped at t = 1.5 s with the built-in LQR (external_v_c = false)
    equals ds.Simulator with set_omega_d at that time, bitwise: the FMU applies a changed
    input with Simulator::set_omega_d before the step and advances to the same points. The
    input v_c is not used by the built-in law (left at its start value here)."""
    t_end, t_step, step = 3.0, 1.5, 1e-3
    cfg = ds.Config.paper("lqr").replace({"run.t_end": t_end})
    w0, w1 = cfg.params.omega_d, 9.0
    path = _fmu(tmp_path, library, cfg)
    res = _built_in_in_fmpy(path, t_end, step, lambda t: w1 if t >= t_step else w0)
    sim = ds.Simulator(cfg, recording="summary")
    want = [sim.measurement().table_speed]
    for k in range(round(t_end / step)):
        if k == round(t_step / step):
            sim.set_omega_d(w1)
        sim.advance_to((k + 1) * step)
        want.append(sim.measurement().table_speed)
    assert np.array_equal(res, np.array(want)), np.abs(res - np.array(want)).max()
    # The step acts at t_step, not before: the run without it is the same up to t_step only.
    plain = _built_in_in_fmpy(path, t_end, step, lambda t: w0)
    n = round(t_step / step)
    assert np.array_equal(res[: n + 1], plain[: n + 1])
    assert np.abs(res - plain).max() > 0.1 * (w0 - w1)


def _simulator_table_speeds(cfg: ds.Config, t_end: float, step: float) -> np.ndarray:
    """ds.Simulator's table speed at 0, step, 2 step, ... t_end (the communication points)."""
    sim = ds.Simulator(cfg, recording="summary")
    want = [sim.measurement().table_speed]
    for k in range(round(t_end / step)):
        sim.advance_to((k + 1) * step)
        want.append(sim.measurement().table_speed)
    return np.array(want)


def test_sampled_built_in_law_on_the_sensors_equals_the_simulator(tmp_path, library):
    """external_v_c = false with the [controller] and [sensors] parameters set by the master on
    the open-loop FMU (the PI law sampled every 10 ms on a noisy, quantized table speed)
    equals ds.Simulator of that configuration, bitwise; the sensor noise acts (another seed
    gives another run)."""
    t_end, step = 1.0, 1e-3
    changes = {
        "controller.period": 0.01,
        "sensors.table_speed_noise": 0.05,
        "sensors.table_speed_quantum": 0.01,
        "sensors.seed": 7,
    }
    cfg = ds.Config.paper("pi").replace({"run.t_end": t_end, **changes})
    path = _fmu(tmp_path, library, ds.Config.paper("open_loop").replace({"run.t_end": t_end}))
    w0 = cfg.params.omega_d
    res = _built_in_in_fmpy(
        path, t_end, step, lambda t: w0, {"controller.kind": _kind_item("pi"), **changes}
    )
    want = _simulator_table_speeds(cfg, t_end, step)
    assert np.array_equal(res, want), np.abs(res - want).max()
    other = _built_in_in_fmpy(
        path,
        t_end,
        step,
        lambda t: w0,
        {"controller.kind": _kind_item("pi"), **changes, "sensors.seed": 8},
    )
    assert not np.array_equal(res, other)


def test_the_sampled_observer_lqr_built_in_equals_the_simulator(tmp_path, library):
    """external_v_c = false with controller.kind = lqr_observer sampled at 100 Hz: the FMU runs
    the observer the core designs for that period, bitwise what ds.Simulator runs."""
    t_end, step = 1.0, 1e-3
    changes = {"controller.period": 0.01}
    cfg = ds.Config.paper("lqr_observer").replace({"run.t_end": t_end, **changes})
    path = _fmu(tmp_path, library, ds.Config.paper("open_loop").replace({"run.t_end": t_end}))
    w0 = cfg.params.omega_d
    res = _built_in_in_fmpy(
        path, t_end, step, lambda t: w0, {"controller.kind": _kind_item("lqr_observer"), **changes}
    )
    want = _simulator_table_speeds(cfg, t_end, step)
    assert np.array_equal(res, want), np.abs(res - want).max()


def test_a_parameter_set_by_the_master_is_the_plants(paper_fmu):
    """A start value set by the master (FMPy's start_values) is the plant's: the FMU of the
    paper case with params.f_0 = 120 kN and run.r0 = 2 mm equals
    ds.simulate of that configuration (to the integrator's tolerance), not the packaged
    case."""
    t_end = 0.5
    changes = {"params.f_0": 120e3, "run.r0": 2e-3}
    res = simulate_fmu(
        str(paper_fmu),
        stop_time=t_end,
        step_size=1e-3,
        output_interval=1e-3,
        start_values=changes,
        output=["wob", "r"],
    )
    want = ds.simulate(ds.Config.paper("open_loop").replace({**changes, "run.t_end": t_end}))
    base = ds.simulate(ds.Config.paper("open_loop").replace({"run.t_end": t_end}))
    for k in ("wob", "r"):
        assert _relative(res[k], want[k]) < 1e-5, k
        assert _relative(res[k], base[k]) > 1e-2, k


def _eq21(cfg: ds.Config):
    """Eq. 21 with the Table 1 gains on the measurements: the twist phi - phi_rt from the top
    torque, the reference angle omega_d t; every call logged."""
    k1, k2, k3, k4, k5 = ds.Config.paper("lqr").controller.gains
    p = cfg.params
    k_t = p.derived().k_t
    w = p.omega_d
    log: list[tuple[float, ...]] = []

    def law(m) -> float:
        twist = -m.top_torque / k_t
        v = (
            p.k_m * p.n * w
            - k1 * twist
            - k2 * (m.table_angle - w * m.t)
            - k3 * (m.table_speed - w)
            - k4 * (m.bit_speed - w)
            - k5 * m.current
        )
        log.append((m.t, m.table_angle, m.table_speed, m.current, m.top_torque, m.bit_speed, v))
        return v

    return law, log


OUTPUTS = ("table_angle", "table_speed", "current", "top_torque", "bit_speed")


def _closed_loop_in_fmpy(path: Path, law, period: float, t_end: float, exact: bool) -> None:
    """Closes the loop around the FMU with ``law`` every ``period`` s: communication points
    k T exactly (``exact``) or a fixed step h = T added up, as a fixed-step master does."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="plant",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=t_end)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    n = round(t_end / period)
    t = 0.0
    for k in range(n + 1):
        m = SimpleNamespace(
            t=k * period, **dict(zip(OUTPUTS, fmu.getReal([vr[o] for o in OUTPUTS]), strict=True))
        )
        fmu.setReal([vr["v_c"]], [law(m)])
        if k < n:
            h = (k + 1) * period - t if exact else period
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t = (k + 1) * period if exact else t + h
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("exact", [True, False], ids=["points_kT", "fixed_step"])
def test_lqr_in_fmpy_equals_the_simulator(tmp_path, library, exact):
    """Must show 2: the Eq. 21 LQR as a Python function closing the loop around the FMU at
    100 Hz equals ds.Simulator.run with the same function at 100 Hz. Both hold the voltage
    (Simulator::set_voltage; the sampled drive's zero-order hold) and see the exact
    measurements at the sample instants, so with the communication points at the sampled
    drive's instants k T the runs are bitwise equal; a master adding up a fixed step h = T
    stops an ulp away from k T, and the runs agree to rounding (1e-9 asserted)."""
    period, t_end = 0.01, 3.0
    cfg = ds.Config.paper("open_loop").replace({"run.t_end": t_end})
    law, ref_log = _eq21(cfg)
    sim = ds.Simulator(cfg, recording="summary")
    sim.run(law, period=period)
    law, fmu_log = _eq21(cfg)
    _closed_loop_in_fmpy(_fmu(tmp_path, library, cfg), law, period, t_end, exact)
    n = round(t_end / period)
    assert len(fmu_log) == len(ref_log) == n + 1
    assert len({row[-1] for row in ref_log}) > n // 2  # the law acts (the voltage varies)
    if exact:
        assert fmu_log == ref_log  # bitwise: float equality of every input and voltage
    else:
        a, b = np.array(fmu_log), np.array(ref_log)
        assert (np.abs(a - b).max(axis=0) <= 1e-9 * np.abs(b).max(axis=0)).all()


# --- errors -------------------------------------------------------------------------------------


class _Logged:
    """Callbacks collecting the FMU's log messages."""

    def __init__(self) -> None:
        self.messages: list[tuple[int, str]] = []
        self.callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.logger = self._logger

    def _log(self, env, name, status, category, message) -> None:
        self.messages.append((status, message.decode()))


def _instance(path: Path, logged: _Logged) -> tuple[FMU2Slave, dict[str, int]]:
    md = read_model_description(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="plant",
    )
    fmu.instantiate(callbacks=logged.callbacks)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("params.k_c", math.nan, "params.k_c"),
        ("params.omega_d", 110.0, "rpm"),  # a unit slip: rpm for rad/s
        ("params.f_0", 100.0, "kN"),  # kN for N
        ("params.d_o", 0.5, "d_o = 0.5"),  # wider than the borehole: a relation
        ("solver.event_samples", 0, "solver.event_samples"),
        ("run.r0", 1.0, "run.r0"),
    ],
)
def test_bad_parameters_are_an_error_status_with_a_logged_message(paper_fmu, key, value, words):
    """Must show 3: rejected at fmi2ExitInitializationMode with fmi2Error, the logged message
    names the key."""
    logged = _Logged()
    fmu, vr = _instance(paper_fmu, logged)
    fmu.setupExperiment(startTime=0.0, stopTime=1.0)
    if isinstance(value, int):
        fmu.setInteger([vr[key]], [value])
    else:
        fmu.setReal([vr[key]], [value])
    fmu.enterInitializationMode()
    with pytest.raises(Exception, match="fmi2ExitInitializationMode") as err:
        fmu.exitInitializationMode()
    assert getattr(err.value, "status", ERROR) == ERROR
    errors = [m for s, m in logged.messages if s == ERROR]
    assert len(errors) == 1 and key.split(".")[1] in errors[0] and words in errors[0], errors
    fmu.freeInstance()


@pytest.mark.parametrize(
    ("external", "item", "words"),
    [
        (False, _kind_item("lqr_observer"), "controller.kind = 'lqr_observer'"),
        (True, 6, "controller.kind = 6 is not an item"),  # not an enumeration item
    ],
)
def test_a_choice_the_fmu_cannot_run_is_an_error_naming_controller_kind(
    paper_fmu, external, item, words
):
    """The built-in lqr_observer runs only sampled (the paper FMU has controller.period = 0:
    the continuous observer is no steppable plant); an enumeration value that is no item is
    rejected the same way, at
    fmi2ExitInitializationMode with the key in the logged message."""
    logged = _Logged()
    fmu, vr = _instance(paper_fmu, logged)
    fmu.setBoolean([vr[EXTERNAL_V_C]], [external])
    fmu.setInteger([vr["controller.kind"]], [item])
    fmu.enterInitializationMode()
    with pytest.raises(Exception, match="fmi2ExitInitializationMode"):
        fmu.exitInitializationMode()
    errors = [m for s, m in logged.messages if s == ERROR]
    assert len(errors) == 1 and words in errors[0], errors
    fmu.freeInstance()


# --- the C entry points: wrong call order, null pointers ----------------------------------------


@pytest.fixture(scope="module")
def raw(paper_fmu, tmp_path_factory):
    """The FMU's library through ctypes (every function returning fmi2Status as an int), its
    description and its resource URI."""
    return _raw(paper_fmu, tmp_path_factory.mktemp("raw"))


def _raw(path: Path, tmp: Path):
    unzipped = extract(str(path), str(tmp / "unzipped"))
    lib = ctypes.CDLL(str(Path(unzipped) / "binaries" / "linux64" / "drillcore_fmu.so"))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_int,
    ]
    c = ctypes.c_void_p
    vrp, dp, ip = ctypes.POINTER(ctypes.c_uint), ctypes.POINTER(ctypes.c_double), ctypes.c_void_p
    for name, args in {
        "fmi2SetupExperiment": [
            c,
            ctypes.c_int,
            ctypes.c_double,
            ctypes.c_double,
            ctypes.c_int,
            ctypes.c_double,
        ],
        "fmi2EnterInitializationMode": [c],
        "fmi2ExitInitializationMode": [c],
        "fmi2Terminate": [c],
        "fmi2Reset": [c],
        "fmi2DoStep": [c, ctypes.c_double, ctypes.c_double, ctypes.c_int],
        "fmi2GetReal": [c, vrp, ctypes.c_size_t, dp],
        "fmi2SetReal": [c, vrp, ctypes.c_size_t, dp],
        "fmi2GetInteger": [c, vrp, ctypes.c_size_t, ip],
        "fmi2GetBoolean": [c, vrp, ctypes.c_size_t, ip],
        "fmi2GetString": [c, vrp, ctypes.c_size_t, ip],
        "fmi2GetFMUstate": [c, ip],
        "fmi2GetRealStatus": [c, ctypes.c_int, dp],
        "fmi2SetDebugLogging": [c, ctypes.c_int, ctypes.c_size_t, ip],
        "fmi2FreeInstance": [c],
    }.items():
        getattr(lib, name).argtypes = args
        getattr(lib, name).restype = None if name == "fmi2FreeInstance" else ctypes.c_int
    md = read_model_description(str(path))
    uri = (Path(unzipped) / "resources").as_uri().encode()
    return lib, md, uri


def test_wrong_call_order_and_null_pointers_are_errors_not_crashes(raw):
    lib, md, uri = raw
    logged = _Logged()
    cb = ctypes.byref(logged.callbacks)
    guid = md.guid.encode()
    # fmi2Instantiate refuses, with a logged reason: another FMU type, a wrong GUID, no
    # resources, null strings; a null callback struct is refused silently.
    assert lib.fmi2Instantiate(b"x", 0, guid, uri, cb, 0, 0) is None
    assert lib.fmi2Instantiate(b"x", 1, b"{wrong}", uri, cb, 0, 0) is None
    assert lib.fmi2Instantiate(b"x", 1, guid, b"file:///nonexistent", cb, 0, 0) is None
    assert lib.fmi2Instantiate(None, 1, guid, uri, cb, 0, 0) is None
    assert lib.fmi2Instantiate(b"x", 1, None, uri, cb, 0, 0) is None
    assert lib.fmi2Instantiate(b"x", 1, guid, uri, None, 0, 0) is None
    reasons = [m for _, m in logged.messages]
    assert any("Co-Simulation only" in m for m in reasons)
    assert any("fmuGUID {wrong}" in m for m in reasons)
    assert any("cannot read the packaged configuration" in m for m in reasons)
    assert len(reasons) == 5

    # Null and unknown components.
    for bad in (None, ctypes.c_void_p(12345)):
        assert lib.fmi2DoStep(bad, 0.0, 1e-3, 0) == ERROR
        assert lib.fmi2EnterInitializationMode(bad) == ERROR
        assert lib.fmi2GetReal(bad, None, 1, None) == ERROR
        lib.fmi2FreeInstance(bad)

    comp = lib.fmi2Instantiate(b"plant", 1, guid, uri, cb, 0, 0)
    assert comp is not None
    vr = {v.name: v.valueReference for v in md.modelVariables}
    one = (ctypes.c_uint * 1)(vr["bit_speed"])
    val = (ctypes.c_double * 1)()
    logged.messages.clear()
    # Wrong order: a step before initialisation; then only a reset helps.
    assert lib.fmi2DoStep(comp, 0.0, 1e-3, 0) == ERROR
    assert lib.fmi2EnterInitializationMode(comp) == ERROR  # failed state
    assert lib.fmi2Reset(comp) == OK
    # Null arrays with elements, and with none (allowed).
    assert lib.fmi2SetupExperiment(comp, 0, 0.0, 0.0, 1, 0.1) == OK
    assert lib.fmi2EnterInitializationMode(comp) == OK
    assert lib.fmi2GetReal(comp, one, 0, None) == OK
    assert lib.fmi2GetReal(comp, None, 1, val) == ERROR
    assert lib.fmi2Reset(comp) == OK
    assert lib.fmi2SetupExperiment(comp, 0, 0.0, 0.0, 1, 0.1) == OK
    assert lib.fmi2EnterInitializationMode(comp) == OK
    assert lib.fmi2GetReal(comp, one, 1, None) == ERROR
    assert lib.fmi2Reset(comp) == OK
    # Unsupported capabilities are errors with their reason.
    assert lib.fmi2GetFMUstate(comp, None) == ERROR
    assert lib.fmi2Reset(comp) == OK
    # The right order works, and the step lands on the FMU's time.
    assert lib.fmi2SetupExperiment(comp, 0, 0.0, 0.0, 1, 0.1) == OK
    assert lib.fmi2EnterInitializationMode(comp) == OK
    assert lib.fmi2ExitInitializationMode(comp) == OK
    assert lib.fmi2DoStep(comp, 0.0, 0.05, 0) == OK
    assert lib.fmi2GetRealStatus(comp, 2, val) == OK and val[0] == pytest.approx(0.05)
    assert lib.fmi2GetReal(comp, one, 1, val) == OK and val[0] > 0
    assert lib.fmi2DoStep(comp, 0.0, 0.05, 0) == ERROR  # not the current point
    reasons = [m for _, m in logged.messages]
    assert any("fmi2DoStep is not allowed in the state 'instantiated'" in m for m in reasons)
    assert any("null pointer" in m for m in reasons)
    assert any("canGetAndSetFMUstate" in m for m in reasons)
    assert any("currentCommunicationPoint" in m for m in reasons)
    lib.fmi2FreeInstance(comp)
    # A freed instance is unknown: an error, not a use after free; a second free is ignored.
    assert lib.fmi2DoStep(comp, 0.05, 0.05, 0) == ERROR
    lib.fmi2FreeInstance(comp)


_CALLS = st.lists(
    st.one_of(
        st.tuples(st.sampled_from(["enter", "exit", "terminate", "reset", "get", "state"])),
        st.tuples(
            st.just("setup"),
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(allow_nan=True, allow_infinity=True),
        ),
        # Steps of at most 0.1 s (the stop time may be far), or not numbers at all.
        st.tuples(
            st.just("step"),
            st.floats(-1, 1),
            st.one_of(st.floats(-0.1, 0.1), st.sampled_from([math.nan, math.inf, 1e300])),
        ),
        # Every value reference (parameters, inputs, outputs) and beyond.
        st.tuples(st.just("set"), st.integers(-1, 120), st.floats(allow_nan=True)),
    ),
    max_size=14,
)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(calls=_CALLS)
def test_random_call_sequences_never_crash(raw, calls):
    """Must show 3 (fuzz): any sequence of calls, in any state, with any values, returns an
    FMI status (fmi2OK or fmi2Error; never fmi2Fatal, a panic caught at the boundary)."""
    lib, md, uri = raw
    logged = _Logged()
    comp = lib.fmi2Instantiate(
        b"fuzz", 1, md.guid.encode(), uri, ctypes.byref(logged.callbacks), 0, 0
    )
    assert comp is not None
    n_vars = len(md.modelVariables)
    val = (ctypes.c_double * 1)()
    for call in calls:
        kind = call[0]
        if kind == "enter":
            status = lib.fmi2EnterInitializationMode(comp)
        elif kind == "exit":
            status = lib.fmi2ExitInitializationMode(comp)
        elif kind == "terminate":
            status = lib.fmi2Terminate(comp)
        elif kind == "reset":
            status = lib.fmi2Reset(comp)
        elif kind == "state":
            status = lib.fmi2GetRealStatus(comp, 2, val)
        elif kind == "get":
            status = lib.fmi2GetReal(
                comp, (ctypes.c_uint * n_vars)(*range(n_vars)), n_vars, (ctypes.c_double * n_vars)()
            )
        elif kind == "setup":
            status = lib.fmi2SetupExperiment(comp, 0, 0.0, call[1], 1, call[2])
        elif kind == "step":
            status = lib.fmi2DoStep(comp, call[1], call[2], 0)
        else:
            status = lib.fmi2SetReal(
                comp, (ctypes.c_uint * 1)(call[1] % 2**32), 1, (ctypes.c_double * 1)(call[2])
            )
        assert status in (OK, ERROR), (call, status, logged.messages)
        if status == ERROR:
            assert logged.messages and logged.messages[-1][0] == ERROR, call
    lib.fmi2FreeInstance(comp)
    assert not any(s == FATAL for s, _ in logged.messages)


# --- the docs ---------------------------------------------------------------------------------


def test_docs_snippet_runs(tmp_path, library, monkeypatch):
    """docs/fmu.md's FMPy snippet (the paper case driven by an external LQR) runs as printed,
    and shows the paper's point: the open loop bounces (WOB reaches 0, lift-off) and the LQR
    around the FMU keeps the bit on the formation with a narrower bit-speed range."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "fmu.md").read_text()
    block = re.search(r"<!-- tested: [^>]*-->\n```python\n(.*?)```", text, re.S)
    assert block, "docs/fmu.md lost its tested snippet"
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(LIBRARY_ENV, str(library))
    ns: dict = {}
    exec(compile(block.group(1), "docs/fmu.md", "exec"), ns)
    open_loop, closed_loop = ns["open_loop"], ns["closed_loop"]
    assert open_loop["wob"].min() == 0.0
    assert closed_loop[:, 2].min() > 0.0
    late = closed_loop[:, 0] > 2.0
    open_late = open_loop["bit_speed"][open_loop["time"] > 2.0]
    assert np.ptp(closed_loop[late, 1]) < np.ptp(open_late)


def test_the_docs_quote_the_fmu_benchmark():
    bench = load_script("benches/bench_fmu.py")
    root = Path(__file__).resolve().parents[1]
    blocks = bench._BLOCK.findall((root / "docs" / "fmu.md").read_text())
    assert len(blocks) == 1
    data = json.loads((root / "docs" / "figures" / "fmu.json").read_text())
    assert blocks[0][1] == bench.render(data), (
        "docs/fmu.md does not quote docs/figures/fmu.json; rerun `python benches/bench_fmu.py"
        " --from-json docs/figures/fmu.json --write-docs`"
    )


# --- the command --------------------------------------------------------------------------------


def test_cli_writes_a_valid_fmu(tmp_path, library, capsys):
    out = tmp_path / "sub" / "plant.fmu"
    assert main(["fmu", "paper_open_loop", "--out", str(out), "--library", str(library)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert validate_fmu(str(out)) == []


def test_cli_says_how_to_build_a_missing_library(tmp_path, capsys):
    missing = tmp_path / "libdrillcore_fmu.so"
    code = main(["fmu", "paper", "--out", str(tmp_path / "p.fmu"), "--library", str(missing)])
    assert code == 2
    err = capsys.readouterr().err
    assert str(missing) in err and "cargo build --release -p drillcore-fmu" in err
    assert not (tmp_path / "p.fmu").exists()
