"""Run configuration: presets, TOML round trip, error messages, the flat dict for the core."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from drillstring._schema import FIELDS
from drillstring.config import (
    CONTROLLER_KINDS,
    Config,
    ControllerConfig,
    ModelConfig,
    RunConfig,
    SolverConfig,
    WallConfig,
    load,
    loads,
    preset,
)
from drillstring.errors import ConfigError, ConfigTypeError
from drillstring.lqr import TABLE1_GAINS
from drillstring.params import Params
from hypothesis import given, settings
from hypothesis import strategies as st

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_paper_preset_is_table1():
    cfg = preset("paper")
    assert cfg.params == Params.table1()
    assert cfg.controller.kind == "open_loop"
    assert cfg.model.tob_model == "radius_scaled" and cfg.model.elastic_moment is True
    assert cfg.run == RunConfig(t_end=30.0, dt=1e-3, r0=1e-3)
    assert cfg.solver == SolverConfig(rtol=1e-6, atol=1e-9)
    closed = preset("paper_closed_loop")
    assert closed.controller.gains == (-20.0, 10.0, 1.6, 5.7, 0.013) == TABLE1_GAINS
    assert closed.params == cfg.params


def test_examples_are_the_paper_cases():
    assert load(EXAMPLES / "paper_open_loop.toml") == preset("paper_open_loop")
    assert load(EXAMPLES / "paper_closed_loop.toml") == preset("paper_closed_loop")


@pytest.mark.parametrize("kind", CONTROLLER_KINDS)
def test_round_trip_save_load_is_identical(tmp_path, kind):
    cfg = Config(
        params=dataclasses.replace(Params.table1(), f_0=123456.789, mu=0.1 + 0.2),
        controller=ControllerConfig(kind=kind),
        wall=WallConfig(model="compliant", k_w=3.3e8),
        solver=SolverConfig(rtol=1e-8, event_samples=7),
        run=RunConfig(t_end=1.5, dt=1e-4, r0=0.0),
        model=ModelConfig(tob_model="literal", elastic_moment=False),
    )
    path = tmp_path / "cfg.toml"
    cfg.save(path)
    back = load(path)
    assert back == cfg
    assert back.params.mu == 0.1 + 0.2  # bit-exact, not approximately
    assert back.dumps() == cfg.dumps()


def test_missing_keys_take_defaults():
    cfg = loads('[params]\nf_0 = 120e3\n[controller]\nkind = "lqr"\n')
    assert cfg.params == dataclasses.replace(Params.table1(), f_0=120e3)
    assert cfg.controller.gains == TABLE1_GAINS
    assert loads("") == Config()


def test_unknown_key_names_it_and_lists_the_allowed():
    with pytest.raises(ConfigError) as info:
        loads("[params]\nf0 = 1e5\n")
    msg = str(info.value)
    assert "'params.f0'" in msg and "Did you mean 'f_0'?" in msg
    assert "young_modulus" in msg and "mu_w" in msg
    assert info.value.field == "params.f0"
    with pytest.raises(ConfigError, match="unknown key 'controler'.*Allowed keys: params"):
        loads("[controler]\n")
    with pytest.raises(ConfigError, match="unknown key 'solver.rel_tol'"):
        loads("[solver]\nrel_tol = 1e-3\n")


@pytest.mark.parametrize(
    ("text", "field", "fragment"),
    [
        ('[params]\nf_0 = "100e3"', "params.f_0", "must be a real number in N, got str"),
        ("[params]\nmu = true", "params.mu", "must be a real number"),
        ("[controller]\nkind = 3", "controller.kind", "must be a string"),
        ('[controller]\nkind = "lqr"\ngains = "K"', "controller.gains", "list of 5 numbers"),
        ('[controller]\nkind = "lqr"\ngains = [1, 2, 3, 4, "x"]', "controller.gains[4]", "V/A"),
        ("[solver]\nevent_samples = 2.5", "solver.event_samples", "must be an integer"),
        ("[model]\nelastic_moment = 1", "model.elastic_moment", "true or false"),
        ("params = 3", "params", "must be a table"),
    ],
)
def test_wrong_types_are_config_type_errors(text, field, fragment):
    with pytest.raises(ConfigTypeError) as info:
        loads(text)
    assert isinstance(info.value, TypeError)
    assert info.value.field == field
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("text", "field", "fragments"),
    [
        ("[params]\nf_0 = 100", "params.f_0", ["params.f_0 = 100.0", "did you mean 100e3"]),
        ("[params]\nk_c = 2500", "params.k_c", ["N/m", "2500e3"]),
        ("[params]\nomega_d = 110", "params.omega_d", ["rad/s, not rpm"]),
        ("[params]\nd_h = 0.2", "params.d_h", ["> d_o = 0.2286 m"]),
        ("[params]\nc_2 = -1", "params.c_2", ["ROP", "Eq. 13"]),
        ('[controller]\nkind = "LQR"', "controller.kind", ["did you mean 'lqr'?"]),
        ('[controller]\nkind = "pi"\ngains = [1, 2, 3, 4, 5]', "controller.gains", ["not used"]),
        ('[controller]\nkind = "lqr"\nkp = 1.0', "controller.kp", ["not used by", "'lqr'"]),
        ('[controller]\nkind = "lqr"\ngains = [1, 2]', "controller.gains", ["5 entries"]),
        ('[controller]\nkind = "pi"\nkp = -1', "controller.kp", ["kp = -1.0", ">= 0 V s/rad"]),
        ('[wall]\nmodel = "soft"', "wall.model", ["'impact', 'compliant'"]),
        ("[wall]\nk_w = 0", "wall.k_w", ["> 0 N/m"]),
        ("[solver]\nrtol = 1.0", "solver.rtol", ["(0, 1)"]),
        ("[solver]\nevent_samples = 0", "solver.event_samples", [">= 1"]),
        ("[run]\ndt = 40.0", "run.dt", ["(0, 30] s"]),
        ("[run]\nr0 = 0.1", "run.r0", ["[0, 0.1) m", "clearance"]),
        ("[run]\nt_end = nan", "run.t_end", ["finite"]),
        ('[model]\ntob_model = "linear"', "model.tob_model", ["radius_scaled"]),
    ],
)
def test_out_of_range_values_name_field_value_and_range(text, field, fragments):
    with pytest.raises(ConfigError) as info:
        loads(text)
    assert info.value.field == field
    for fragment in fragments:
        assert fragment in str(info.value), str(info.value)


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read configuration"):
        load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[params]\nf_0 = 100\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: params\.f_0 = 100\.0"):
        load(bad)
    with pytest.raises(ConfigError, match="not valid TOML"):
        loads("[params\n")


def test_unknown_preset():
    with pytest.raises(ConfigError, match="paper_closed_loop"):
        preset("papr")


# --- the flat dict for the Rust binding -------------------------------------------------------


def test_core_dict_keys_are_the_schema_keys():
    core = preset("paper_closed_loop").to_core_dict()
    params_keys = {k.split(".", 1)[1] for k in core if k.startswith("params.")}
    assert params_keys == {f.name for f in dataclasses.fields(Params)}
    schema_keys = {f"{r['section']}.{r['name']}" for r in FIELDS}
    # lqr: every key but the gains of the other kinds
    unused = {"controller.kp", "controller.ki", "controller.kt", "model.friction_arm"}
    assert set(core) == schema_keys - unused
    assert core["params.f_0"] == 1e5 and core["params.omega_d"] == 11.6
    assert core["controller.kind"] == "lqr"
    assert core["controller.gains"] == list(TABLE1_GAINS)
    assert core["model.elastic_moment"] is True and core["solver.event_samples"] == 4


@pytest.mark.parametrize(
    ("kind", "native"),
    [
        ("open_loop", set()),
        ("lqr", set()),
        ("pi", {"kp", "ki"}),
        ("torque_feedback", {"kp", "ki", "kt"}),
    ],
)
def test_core_dict_native_gains_only_where_used(kind, native):
    cfg = Config.paper(kind)
    core = cfg.to_core_dict()
    present = {
        k.split(".")[1] for k in core if k in ("controller.kp", "controller.ki", "controller.kt")
    }
    assert present == native
    for name in native:
        assert core[f"controller.{name}"] == getattr(cfg.controller, name)


def _law(kind: str, cfg: ControllerConfig, p: Params, z: np.ndarray) -> float:
    """The controller laws of the config docstring, written out per kind (u = V_c - K_m n w_d)."""
    d = p.derived()
    top_torque = -d.k_t * z[0]
    if kind == "open_loop":
        return 0.0
    if kind == "pi":
        return -cfg.kp * z[2] - cfg.ki * z[1]
    if kind == "torque_feedback":
        return -cfg.kp * z[2] - cfg.ki * z[1] - cfg.kt * top_torque
    return -float(np.dot(cfg.gains, z))


@pytest.mark.parametrize("kind", ["open_loop", "pi", "torque_feedback", "lqr"])
def test_equivalent_gains_reproduce_each_controller_law(kind):
    cfg = Config.paper(kind)
    k = np.array(cfg.controller.equivalent_gains(cfg.params))
    rng = np.random.default_rng(2)
    for z in rng.normal(size=(10, 5)) * [0.5, 1.0, 1.0, 3.0, 100.0]:
        assert -k @ z == pytest.approx(_law(kind, cfg.controller, cfg.params, z), rel=1e-12)


def test_observer_arrays_only_for_lqr_observer():
    assert preset("paper_closed_loop").observer_arrays() == {}
    arrays = Config.paper("lqr_observer").observer_arrays()
    assert {k: v.shape for k, v in arrays.items()} == {
        "A": (6, 6),
        "B": (6, 1),
        "C": (4, 6),
        "L": (6, 4),
        "w": (6,),
    }
    assert np.all(np.linalg.eigvals(arrays["A"] - arrays["L"] @ arrays["C"]).real < 0)


def test_configs_are_frozen():
    cfg = Config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.run = RunConfig()  # type: ignore[misc]


# --- property: arbitrary TOML-shaped input either loads or raises ConfigError ----------------

_PARAM_NAMES = [f.name for f in dataclasses.fields(Params)]
_KEYS = {
    "params": _PARAM_NAMES,
    "controller": ["kind", "gains", "kp", "ki", "kt"],
    "wall": ["model", "k_w", "c_w", "v_eps", "rest_threshold"],
    "solver": ["rtol", "atol", "max_step", "event_samples", "max_steps"],
    "run": ["t_end", "dt", "r0", "theta0", "phi0"],
    "model": ["tob_model", "elastic_moment", "friction_arm", "drag_length"],
}
_STRINGS = [
    "open_loop",
    "lqr",
    "lqr_observer",
    "pi",
    "torque_feedback",
    "impact",
    "compliant",
    "radius_scaled",
    "literal",
    "flat_bit",
    "arm",
    "diameter",
    "radius",
    "",
    "x",
]
_scalar = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e9, max_value=1e9),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.booleans(),
    st.sampled_from(_STRINGS),
)
_value = st.one_of(_scalar, st.lists(_scalar, max_size=6))


@st.composite
def _toml_like(draw):
    data = {}
    for section in draw(st.lists(st.sampled_from(list(_KEYS) + ["bogus"]), unique=True)):
        keys = _KEYS.get(section, ["k"]) + ["unknown_key"]
        names = draw(st.lists(st.sampled_from(keys), unique=True, max_size=5))
        data[section] = {name: draw(_value) for name in names}
    return data


@settings(max_examples=500, deadline=None)
@given(_toml_like())
def test_property_load_or_config_error(data):
    try:
        cfg = Config.from_dict(data)
    except ConfigError as exc:
        assert str(exc)
        return
    # loaded: it survives the TOML round trip bit-exactly and flattens to floats and strings
    assert loads(cfg.dumps()) == cfg
    core = cfg.to_core_dict()
    for key, v in core.items():
        if isinstance(v, list):  # a schedule: [t, value] pairs of finite floats
            assert key.startswith("setpoint.")
            assert all(len(p) == 2 and all(math.isfinite(x) for x in p) for p in v), (key, v)
        else:
            assert isinstance(v, str) or math.isfinite(v), (key, v)


@settings(max_examples=200, deadline=None)
@given(
    f_0=st.floats(min_value=1e3, max_value=1e7),
    omega_d=st.floats(min_value=0.5, max_value=100.0),
    r0=st.floats(min_value=0.0, max_value=0.0999),
    kind=st.sampled_from(CONTROLLER_KINDS),
)
def test_property_valid_configs_construct_and_round_trip(f_0, omega_d, r0, kind):
    # ROP > 0 needs c_1 F_0 sqrt(omega_d) > -c_2; choose c_2 to keep it positive
    params = dataclasses.replace(Params.table1(), f_0=f_0, omega_d=omega_d, c_2=0.0)
    cfg = Config(params=params, controller=ControllerConfig(kind=kind), run=RunConfig(r0=r0))
    assert loads(cfg.dumps()) == cfg


def test_replace_takes_dotted_keys_and_checks_them_in_the_core():
    cfg = Config.paper("lqr")
    heavy = cfg.replace({"params.f_0": 150e3, "run.t_end": 5.0, "mu": 0.25})
    assert heavy.params.f_0 == 150e3 and heavy.params.mu == 0.25 and heavy.run.t_end == 5.0
    assert heavy.controller == cfg.controller and cfg.params.f_0 == 1e5  # a copy
    pi = cfg.replace({"controller.kind": "pi", "controller.kp": 80.0})
    assert pi.controller.gains is None and pi.controller.kp == 80.0 and pi.controller.ki == 20.0
    with pytest.raises(ConfigError, match="did you mean 100e3") as info:
        cfg.replace({"f_0": 100.0})
    assert info.value.field == "params.f_0"
    with pytest.raises(ConfigError, match="unknown key 'run.tend'"):
        cfg.replace({"run.tend": 5.0})


# --- changing the controller kind (issue 21, item 3) ------------------------------------------

#: A sampled LQR on real sensors, with every gain it uses set away from its default.
SAMPLED = {
    "controller.kind": "lqr",
    "controller.gains": [-25.0, 12.0, 2.0, 6.0, 0.02],
    "controller.period": 0.01,
    "sensors.table_speed_noise": 0.05,
    "sensors.current_delay": 0.02,
    "sensors.seed": 3,
}


def _used_by(name: str) -> tuple[str, ...]:
    row = next(r for r in FIELDS if r["section"] == "controller" and r["name"] == name)
    return CONTROLLER_KINDS if row["used_by"] is None else ast.literal_eval(row["used_by"])


@pytest.mark.parametrize("old", CONTROLLER_KINDS)
@pytest.mark.parametrize("new", CONTROLLER_KINDS)
def test_changing_the_kind_keeps_the_period_the_sensors_and_the_gains_it_uses(old, new):
    gains = {"gains": [-25.0, 12.0, 2.0, 6.0, 0.02], "kp": 71.0, "ki": 23.0, "kt": 0.07}
    start = Config.paper().replace(
        {"controller.kind": old, "controller.period": 0.01, "sensors.table_speed_noise": 0.05,
         "sensors.current_delay": 0.02, "sensors.seed": 3}
        | {f"controller.{k}": v for k, v in gains.items() if old in _used_by(k)}
    )  # fmt: skip
    changed = start.replace({"controller.kind": new})
    assert changed.controller.kind == new
    assert changed.controller.period == 0.01  # main: reset to 0 (a continuous law)
    assert changed.sensors == start.sensors and changed.params == start.params
    defaults = ControllerConfig(kind=new)
    for name, value in gains.items():
        got = getattr(changed.controller, name)
        if new not in _used_by(name):
            assert got is None, name  # dropped: the new kind does not use it
        elif old in _used_by(name):
            assert got == (tuple(value) if isinstance(value, list) else value), name  # kept
        else:
            assert got == getattr(defaults, name), name  # the new kind's default


def test_changing_the_kind_of_a_sampled_loop_does_not_blame_the_sensors():
    # main: "sensors.table_speed_noise ... controller.period = 0" after the period was reset
    cfg = Config.paper().replace(SAMPLED)
    pi = cfg.replace({"controller.kind": "pi", "controller.kp": 80.0})
    assert (pi.controller.period, pi.controller.kp, pi.controller.ki) == (0.01, 80.0, 20.0)
    assert pi.controller.gains is None
    with pytest.raises(ConfigError) as info:  # a gain given explicitly is set, and checked
        cfg.replace({"controller.kind": "pi", "controller.kt": 0.1})
    assert info.value.field == "controller.kt"


def test_the_documented_table_of_kept_and_dropped_keys_is_the_schemas():
    from drillstring.config import kind_keys

    text = (Path(__file__).resolve().parent.parent / "docs" / "configuration.md").read_text()
    table = text.split("<!-- kind-keys:begin -->")[1].split("<!-- kind-keys:end -->")[0]
    rows = [line.split("|")[1:4] for line in table.strip().splitlines()[2:]]
    documented = {
        kind.strip(" `"): ({k.strip(" `") for k in keeps.split(",")},
                           {k.strip(" `") for k in drops.split(",")})
        for kind, keeps, drops in rows
    }  # fmt: skip
    assert set(documented) == set(CONTROLLER_KINDS)
    for kind, (keeps, drops) in documented.items():
        used, unused = kind_keys(kind)
        assert keeps == set(used) - {"kind"} and drops == set(unused), kind
        assert all(kind in _used_by(k) for k in keeps)
        assert not any(kind in _used_by(k) for k in drops)
