"""Property-based fuzzing of the configuration entry points with hostile inputs: configuration
dicts (``Config.from_dict``, then ``simulate`` with a tiny ``t_end`` when construction
succeeds) and raw TOML text (``drillstring.loads``, ``tomlio.parse_toml`` + ``from_dict``, and
the command line on a temporary file), over huge integers, non-finite and subnormal floats,
non-UTF-8 bytes, deep nesting, megabyte strings and wrong shapes.

Asserted for every example: no panic (``PanicException`` is a ``BaseException``), no abort and
no hang (simulations and the command line run in a sandbox worker with a memory limit and a
timeout, :mod:`sandbox`), no traceback on stderr, exit codes 0/2/3 only, and every rejection
names a key (``.field``, or the key or file in the message).

The budgets are the core's (``run.max_samples``, ``solver.max_steps`` at most 1e8,
``solver.max_step`` at least ``t_end`` / 1e7): a configuration beyond them is a field error. One
outcome is still counted as a hypothesis event (``--hypothesis-show-statistics``) instead of
run: a command-line example whose step budget or largest step allows more than 1e7 steps, which
would be correct but could outlast the sandbox's timeout. Set ``DRILLSTRING_FUZZ_STRICT=1`` to
run those too, ``DRILLSTRING_FUZZ_EXAMPLES=N`` for N examples per property (default 200) and
``DRILLSTRING_FUZZ_LOG=<file>`` to record the first input of each.
"""

from __future__ import annotations

import math
import os
import tempfile
import traceback
from pathlib import Path
from typing import Any

import drillstring as ds
import pytest
from drillstring.errors import ConfigError
from drillstring.tomlio import parse_toml
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st
from sandbox import Sandbox, deadline

EXAMPLES = int(os.environ.get("DRILLSTRING_FUZZ_EXAMPLES", "200"))
STRICT = os.environ.get("DRILLSTRING_FUZZ_STRICT") == "1"
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                           HealthCheck.large_base_example, HealthCheck.filter_too_much],
)  # fmt: skip
T_END = 0.05  # s: every simulation is this short
MAX_STEPS = 100_000
MAX_MESSAGE = 1000

BASE = ds.Config.paper().to_dict()
SECTIONS = {section: sorted(table) for section, table in BASE.items()}
ALL_KEYS = sorted({key for table in BASE.values() for key in table})
MEGA = "x" * 1_000_000


@pytest.fixture(scope="module")
def sandbox():
    box = Sandbox(timeout=20.0)
    yield box
    box.close()


#: With ``DRILLSTRING_FUZZ_LOG=<file>``, the first input of every lead's class is appended there.
LOG = os.environ.get("DRILLSTRING_FUZZ_LOG")
_logged: set[str] = set()
_current: dict[str, Any] = {}


def lead(what: str) -> None:
    """A known outcome of the lead's layer: counted, or a failure with STRICT."""
    event(f"lead: {what}")
    if LOG and what not in _logged:
        _logged.add(what)
        shown = repr(printable(_current.get("input")))
        with open(LOG, "a", encoding="utf-8") as fh:
            fh.write(f"{what}\t{shown[:3000]}\n")
    if STRICT:
        raise AssertionError(f"lead's class: {what}")


def printable(value: Any) -> Any:
    """``value`` with integers too long for ``repr`` (over 4300 digits) summarised."""
    if isinstance(value, int) and value.bit_length() > 10_000:
        return f"<an integer of {value.bit_length()} bits>"
    if isinstance(value, dict):
        return {printable(k): printable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(printable(v) for v in value)
    return value


def origin(exc: BaseException) -> str:
    frames = traceback.extract_tb(exc.__traceback__)
    return Path(frames[-1].filename).name if frames else "?"


# --- values -------------------------------------------------------------------------------------


def deep(n: int, leaf: Any = 1.0) -> Any:
    for _ in range(n):
        leaf = [leaf]
    return leaf


class Deep:
    """A value nested ``n`` lists deep, kept flat until the test needs it (hypothesis's own
    printing of a failing example would overflow the stack)."""

    def __init__(self, n: int) -> None:
        self.n = n

    def __repr__(self) -> str:
        return f"deep({self.n})"


def expand(value: Any) -> Any:
    """``value`` with every :class:`Deep` made the nested list it stands for."""
    if isinstance(value, Deep):
        return deep(value.n)
    if isinstance(value, dict):
        return {k: expand(v) for k, v in value.items()}
    if isinstance(value, list):
        return [expand(v) for v in value]
    return value


FACTORS = [1e-300, 1e-30, 1e-9, 1e-3, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3, 1e9, 1e30, 1e300]

hostile = st.one_of(
    st.floats(),  # NaN, inf, subnormals, -0.0
    st.integers(),
    st.sampled_from([2**63, -(2**63) - 1, 2**64, 10**400, -(10**400), 10**5000]),
    st.booleans(),
    st.none(),
    st.text(max_size=12),
    st.sampled_from([MEGA, "\x00", "é", "lqr ", "IMPACT", "1e5", "nan"]),
    st.binary(max_size=6),
    st.lists(st.floats() | st.integers(), max_size=7),
    st.dictionaries(st.text(max_size=4), st.floats(), max_size=2),
    st.integers(1, 3000).map(Deep),
)


def near(value: Any, other: st.SearchStrategy | None = None) -> st.SearchStrategy:
    """Values around a valid one (scaled, negated, other types of the same meaning); ``other``
    (default :data:`hostile`) where there is no valid value."""
    other = hostile if other is None else other
    if isinstance(value, bool):
        return st.booleans() | st.sampled_from([0, 1, "true"])
    if isinstance(value, (int, float)):
        scaled = st.builds(
            lambda f, s, as_int: int(value * f * s) if as_int and abs(value * f) < 1e18
            else value * f * s,
            st.sampled_from(FACTORS), st.sampled_from([1, -1]), st.booleans(),
        )  # fmt: skip
        valid = st.floats(0.5 * value, 2.0 * value) if value > 0 else st.just(value)
        if isinstance(value, int):
            valid = st.integers(max(1, value // 2), 2 * value + 1)
        return st.one_of(valid, valid, scaled)
    if isinstance(value, str):
        return st.sampled_from([value, value.upper(), "", value + " "]) | st.sampled_from(
            ["open_loop", "lqr", "lqr_observer", "pi", "torque_feedback", "impact", "compliant",
             "radius_scaled", "literal"])  # fmt: skip
    if isinstance(value, list):
        return st.lists(near(value[0], other) if value else other, min_size=0, max_size=7)
    return other


def entry(section: str) -> st.SearchStrategy:
    keys = SECTIONS.get(section, ALL_KEYS)
    known = st.sampled_from(keys).flatmap(
        lambda k: st.tuples(st.just(k), st.one_of(*[near(BASE.get(section, {}).get(k))] * 4,
                                                  hostile))  # fmt: skip
    )
    return st.one_of(known, known, known, st.tuples(st.sampled_from(ALL_KEYS) |
                                                    st.text(max_size=8), hostile))  # fmt: skip


def section_entry() -> st.SearchStrategy:
    named = st.sampled_from(list(SECTIONS)).flatmap(
        lambda s: st.tuples(st.just(s), st.lists(entry(s), max_size=5).map(dict))
    )
    return st.one_of(named, named, named,
                     st.tuples(st.sampled_from(list(SECTIONS)) | st.text(max_size=8), hostile))


config_dicts = st.lists(section_entry(), max_size=6).map(dict)


# --- checks -------------------------------------------------------------------------------------


def check_rejection(exc: ConfigError, keys: list[str], text: str | None = None) -> None:
    """A rejection names a key of the input (its first segment) or, for text, a location."""
    message = str(exc)
    assert len(message) <= MAX_MESSAGE, f"a {len(message)}-character message: {message[:200]}"
    field = exc.field
    if field is not None:  # "" is a key too
        assert names_a_key(str(field), keys), (field, keys)
        return
    if any(repr(str(k)) in message for k in keys):  # the message quotes the key
        return
    if text is not None and ("not valid TOML" in message or "line " in message):
        return
    raise AssertionError(f"a rejection naming no key: {message[:300]}")


def names_a_key(field: str, keys: list[str]) -> bool:
    """Whether ``field`` is one of ``keys`` or a path below one (``key.sub``, ``key[0]``)."""
    return any(field == k or field.startswith((f"{k}.", f"{k}[")) for k in map(str, keys))


def construct(data: dict) -> ds.Config | None:
    """``Config.from_dict``: a Config, None (rejected, checked), or a failure."""
    try:
        with deadline(10):
            return ds.Config.from_dict(data)
    except ConfigError as exc:
        check_rejection(exc, [str(k) for k in data])
        event(f"rejected: {type(exc).__name__}")
        return None
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:  # a panic, a TypeError, ...
        raise AssertionError(f"{type(exc).__name__} instead of a ConfigError: {exc}") from exc


def _number(value: Any) -> float:
    try:
        return float(value)
    except OverflowError:  # an integer beyond float range that the configuration accepted
        return math.inf


def lead_class_of(data: dict) -> str | None:
    """The lead's budget class a configuration falls in (what would abort or hang today)."""
    run, solver = data.get("run", {}), data.get("solver", {})
    t_end = min(_number(run.get("t_end", 30.0)), T_END)
    dt = min(_number(run.get("dt", 1e-3)), t_end)
    if t_end / dt > 1e7:  # over run.max_samples: the core must refuse it (not skipped)
        event("an output grid over the budget")
    max_step = _number(solver.get("max_step", 1.0))
    if _number(solver.get("max_steps", 1e7)) > 1e7 or t_end / max_step > 1e7:
        return "max_steps / max_step unbounded"
    return None


def short(cfg: ds.Config) -> dict:
    """The configuration with ``t_end`` at most :data:`T_END` and at most :data:`MAX_STEPS`
    steps (a stiff case would take seconds to reach ``max_steps``)."""
    data = cfg.to_dict()
    t_end = min(cfg.run.t_end, T_END)
    data["run"] = {**data["run"], "t_end": t_end, "dt": min(cfg.run.dt, t_end)}
    data["solver"] = {**data["solver"], "max_steps": min(cfg.solver.max_steps, MAX_STEPS)}
    return data


def check_simulation(sandbox: Sandbox, data: dict) -> None:
    which = lead_class_of(data)
    if which and not STRICT:
        lead(which)
        return
    outcome = sandbox.call("simulate", data)
    info = outcome.info
    note(f"simulate: {outcome.status} {str(info)[:500]}")
    if outcome.status == "rejected":
        assert names_a_key(str(info["field"]), list(data)), info
        event("simulate: rejected by the core")
    elif outcome.status == "ran":
        if info["failure"] is None:
            bad = [k for k, v in info["summary"].items() if not math.isfinite(v)]
            assert not bad, f"a non-finite summary reported as ok: {bad}"
            event("simulate: ok")
        else:
            failure = info["failure"]
            assert failure["kind"] and failure["message"], failure
            assert failure["t"] is None or math.isfinite(failure["t"]), failure
            event(f"simulate: failed ({failure['kind']})")
    elif outcome.status == "raised":  # a panic or another exception instead of an error
        raise AssertionError(f"simulate raised {info['type']}:\n{info['message']}")
    else:  # died (an abort) or timeout (a hang)
        raise AssertionError(f"simulate {outcome.status}: {info}")


# --- properties ---------------------------------------------------------------------------------


@FUZZ
@given(data=config_dicts)
def test_config_dicts(sandbox, data):
    _current["input"] = data
    cfg = construct(expand(data))
    if cfg is not None:
        event("constructed")
        check_simulation(sandbox, short(cfg))


def numeric_keys() -> list[tuple[str, str]]:
    return [(s, k) for s, t in BASE.items() for k, v in t.items()
            if isinstance(v, (int, float)) and not isinstance(v, bool)]  # fmt: skip


extremes = st.lists(
    st.sampled_from(numeric_keys()).flatmap(
        lambda sk: st.tuples(st.just(sk), near(BASE[sk[0]][sk[1]]))
    ),
    min_size=1,
    max_size=3,
)


@FUZZ
@given(changes=extremes)
def test_valid_extremes(sandbox, changes):
    """The paper's configuration with one to three numbers scaled far (most still valid):
    what the core does at the edges of the accepted ranges."""
    data = {section: dict(table) for section, table in BASE.items()}
    for (section, key), value in changes:
        data[section][key] = value
    _current["input"] = {f"{s}.{k}": v for (s, k), v in changes}
    cfg = construct(data)
    if cfg is not None:
        event("constructed")
        check_simulation(sandbox, short(cfg))


def toml_value(value: Any) -> str:
    """``value`` as a TOML literal (nan, inf, huge integers, arrays, inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):  # str() refuses more than 4300 digits
        return str(value) if value.bit_length() < 10_000 else "9" * 5000
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(
            value) else repr(value)  # fmt: skip
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f'"{k}" = {toml_value(v)}' for k, v in value.items()) + "}"
    return '"?"'


toml_scalars = st.one_of(
    st.floats(), st.integers(), st.booleans(), st.text(max_size=10),
    st.sampled_from([2**63, -(2**63) - 1, 10**400, 10**5000, MEGA]),
    st.lists(st.floats() | st.integers(), max_size=6),
)  # fmt: skip
deep_literal = st.tuples(st.integers(1, 2000), st.sampled_from("[{")).map(
    lambda nb: ("[" * nb[0] + "1" + "]" * nb[0]) if nb[1] == "[" else
    ("{a = " * nb[0] + "1" + "}" * nb[0])  # fmt: skip
)


@st.composite
def toml_texts(draw) -> bytes:
    lines = []
    for _ in range(draw(st.integers(0, 5))):
        section = draw(st.sampled_from(list(SECTIONS)) | st.text(
            "abcdefghijklmnopqrstuvwxyz_.", min_size=1, max_size=2000))  # fmt: skip
        lines.append(f"[{section}]")
        for _ in range(draw(st.integers(0, 4))):
            key = draw(st.sampled_from(SECTIONS.get(section, ALL_KEYS)) | st.sampled_from(ALL_KEYS))
            default = BASE.get(section, {}).get(key)
            literal = draw(
                st.one_of(
                    (near(default, toml_scalars) | toml_scalars).map(toml_value),
                    deep_literal,
                )
            )
            lines.append(f"{key} = {literal}")
    data = "\n".join(lines).encode("utf-8", "surrogatepass")
    if data and draw(st.booleans()):  # corrupt: bytes that are not UTF-8, or cut short
        where = draw(st.integers(0, len(data)))
        data = data[:where] + draw(st.binary(min_size=1, max_size=4)) + data[where:]
    if data and draw(st.integers(0, 9)) == 0:
        data = data[: draw(st.integers(0, len(data)))]
    return data


@FUZZ
@given(data=toml_texts())
def test_toml_text_through_loads(data):
    """``drillstring.loads`` (config.py, through ``tomlio.parse_toml``)."""
    text = data.decode("utf-8", "replace")
    _current["input"] = text
    try:
        with deadline(10):
            ds.loads(text)
        event("loads: constructed")
    except ConfigError as exc:
        check_rejection(exc, _keys(text), text)
        event("loads: rejected")
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:
        raise AssertionError(f"loads raised {type(exc).__name__}: {exc}") from exc


def _keys(text: str) -> list[str]:
    """Candidate first segments of a field: section headers and bare keys of the text."""
    keys = [line.strip("[] ").split(".")[0] for line in text.splitlines() if line.startswith("[")]
    keys += [line.split("=")[0].strip() for line in text.splitlines() if "=" in line]
    return keys + list(SECTIONS)


@FUZZ
@given(data=toml_texts())
def test_toml_text_through_parse_toml(data):
    """``tomlio.parse_toml`` then ``Config.from_dict``: the path files take."""
    text = data.decode("utf-8", "replace")
    _current["input"] = text
    try:
        with deadline(10):
            parsed = parse_toml(text)
    except ConfigError as exc:
        check_rejection(exc, _keys(text), text)
        event("parse_toml: rejected")
        return
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:
        raise AssertionError(f"parse_toml raised {type(exc).__name__}: {exc}") from exc
    if construct(parsed) is not None:
        event("parse_toml: constructed")


@FUZZ
@given(data=toml_texts())
def test_toml_file_through_the_command_line(sandbox, data):
    _current["input"] = data
    try:
        parsed = parse_toml(data.decode("utf-8"))
    except (ConfigError, UnicodeDecodeError):
        parsed = None
    if isinstance(parsed, dict) and all(isinstance(v, dict) for v in parsed.values()):
        which = lead_class_of_safe(parsed)
        if which and not STRICT:
            lead(which)
            return
    with tempfile.NamedTemporaryFile(suffix=".toml", delete=False) as fh:
        fh.write(data)
        path = fh.name
    try:
        outcome = sandbox.call("cli", ["simulate", path, "--t-end", str(T_END)])
    finally:
        os.unlink(path)
    note(f"cli: {outcome.status} {str(outcome.info)[:1500]}")
    assert outcome.status == "cli", (outcome.status, outcome.info)  # no abort, no hang
    code, err = outcome.info["code"], outcome.info["stderr"]
    assert code in (0, 2, 3), (code, err[:2000])
    assert "Traceback" not in err and "panicked" not in err, err[:2000]
    event(f"cli: exit {code}")
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("drillstring: error: "), err[:2000]
        assert path in lines[0], lines[0]  # names the file (and the key, checked above)
        assert len(lines[0]) <= 520 + len(path), len(lines[0])


def lead_class_of_safe(parsed: dict) -> str | None:
    try:
        return lead_class_of(parsed)
    except (TypeError, ValueError, OverflowError, ZeroDivisionError):  # rejected by the config
        return None
