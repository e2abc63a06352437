"""A Gymnasium environment: the rotary table's motor voltage as the action, the measurements as
the observation, a penalty on stick–slip, bit bounce, wall impacts and speed tracking as the
reward, and a random formation per episode (``docs/gym.md``). SI units throughout.

Needs the ``gym`` extra (``pip install 'drillstring[gym]'``); ``import drillstring`` does not.

>>> from drillstring.gym import DrillstringEnv        # doctest: +SKIP
>>> env = DrillstringEnv(t_end=10.0)                  # doctest: +SKIP
>>> obs, info = env.reset(seed=1)                     # doctest: +SKIP
>>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())  # doctest: +SKIP

Importing this module registers the environment as :data:`ENV_ID`, so
``gymnasium.make("drillstring/Drillstring-v0", t_end=5.0)`` works after ``import
drillstring.gym``.

Episodes and formations
    ``reset(seed=s)`` seeds :attr:`np_random` (``super().reset(seed=s)``, Gymnasium's
    seeding); every reset then draws a *formation seed* from it (``info["formation_seed"]``),
    and the episode's formation is case 0 of a :class:`~drillstring.study.Study` with that
    seed and the environment's ``distributions`` and ``layers``: the same streams
    (:func:`drillstring.streams.case_rng`, :meth:`drillstring.formation.RandomLayers.draw`),
    so ``Study(seed=info["formation_seed"], ...).inputs([0])`` holds the same values. The same
    seed and the same actions give the same episode, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, SupportsFloat

import numpy as np

from ._extras import missing_extra
from ._schema import FIELDS

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:
    raise missing_extra(exc, "gym", "drillstring.gym") from exc

from .config import Config
from .errors import ConfigError, ConfigTypeError
from .formation import Distribution, RandomLayers, distribution_from_dict
from .result import STICK_SPEED
from .simulator import Measurement, Simulator, _number
from .streams import case_rng

__all__ = [
    "DEFAULT_DISTRIBUTIONS",
    "ENV_ID",
    "ACTIONS",
    "OBSERVATION_HIGH",
    "OBSERVATION_LOW",
    "OBSERVATION_NAMES",
    "OBSERVATION_UNITS",
    "DrillstringEnv",
    "MIN_PERIOD",
]

#: The id under which importing this module registers :class:`DrillstringEnv`.
ENV_ID = "drillstring/Drillstring-v0"

#: The observation vector, in order: table speed dφ_rt/dt, the table angle's error against the
#: reference angle of Eq. 21 (φ_rt − ∫ω_d dt), motor current, top torque, bit speed dφ/dt,
#: WOB and the desired speed ω_d.
OBSERVATION_NAMES = (
    "table_speed",
    "angle_error",
    "current",
    "top_torque",
    "bit_speed",
    "wob",
    "omega_d",
)
#: Units of :data:`OBSERVATION_NAMES`.
OBSERVATION_UNITS = ("rad/s", "rad", "A", "N m", "rad/s", "N", "rad/s")
#: Bounds of the observation space, wide on purpose: an observation outside is clipped to them
#: (``info["measurement"]`` has the values as measured).
#: What the agent sets: the motor voltage, or the speed command of the base's controller.
ACTIONS = ("voltage", "speed")
#: Largest speed command, rad/s (the upper end of the schema's range of ``params.omega_d``).
OMEGA_LIMIT: float = next(
    r["range"][1] for r in FIELDS if r["section"] == "params" and r["name"] == "omega_d"
)
#: Shortest control period, s: an episode is ``t_end / period`` steps of Python and
#: integration each, and below a microsecond the steps are only round-off apart.
MIN_PERIOD = 1e-6
OBSERVATION_LOW = np.array([-1e3, -1e4, -1e5, -1e6, -1e3, 0.0, 0.0])
OBSERVATION_HIGH = np.array([1e3, 1e4, 1e5, 1e6, 1e3, 1e7, 1e3])

#: The default random formation: the ``[distributions]`` of the repository's formation study,
#: ``examples/study_formation.toml`` (a homogeneous formation per episode: the bit/formation
#: contact stiffness k_c, N/m, log-normal from soft to hard rock; the amplitude s_0 of the
#: formation surface profile, m, uniform; the bit friction and cutting factors mu and zeta,
#: truncated normal).
DEFAULT_DISTRIBUTIONS: Mapping[str, Mapping[str, Any]] = {
    "params.k_c": {"kind": "lognormal", "median": 2.5e7, "sigma": 0.5},
    "params.s_0": {"kind": "uniform", "low": 0.0005, "high": 0.002},
    "params.mu": {"kind": "truncnormal", "mean": 0.3, "std": 0.06, "low": 0.15, "high": 0.45},
    "params.zeta": {"kind": "truncnormal", "mean": 0.1, "std": 0.02, "low": 0.05, "high": 0.15},
}

#: The study case an episode's formation is (see the module docstring).
_CASE = 0
#: Formation seeds are drawn in [0, 2**63), the range of a study seed.
_SEED_END = 2**63


class DrillstringEnv(gymnasium.Env[np.ndarray, np.ndarray]):
    """The drillstring of a :class:`~drillstring.config.Config` driven by an agent that sets
    the motor voltage V_c every control period (zero-order hold), on a random formation per
    episode. See ``docs/gym.md`` for the definitions and the module docstring for seeding.

    Parameters
    ----------
    base : Config, optional
        The configuration every episode starts from (with ``controller.period`` T > 0 the
        agent observes what its ``[sensors]`` report at the last sample, and ``period`` must
        be a whole multiple of T); default ``Config.paper("open_loop")``
        (Table 1), ``Config.paper("lqr")`` with ``action="speed"``. With ``action="voltage"``
        the agent is the controller: ``controller.kind`` becomes ``open_loop`` (its ``period``
        and the ``[sensors]`` stay). ``run.t_end`` becomes ``t_end`` (and ``run.dt`` at most
        ``t_end``).
    action : {"voltage", "speed"}
        What the agent sets every period: the motor voltage V_c (V, default), or the speed
        command ω_d (rad/s) that the base's own controller (any kind but ``open_loop``) then
        tracks — a driller choosing the rotary speed. The reward's tracking term always
        measures the bit speed against the base's setpoint ω_d(t) (``params.omega_d`` or its
        ``[setpoint]`` schedule), not against the command.
    period : float
        Control period, s (at least :data:`MIN_PERIOD` = 1e-6 s, at most ``t_end``); one step
        is one period. Default 0.01 s.
    t_end : float
        Length of an episode, s; it ends truncated there. Default 10 s. The last step is
        shorter when ``t_end`` is not a multiple of ``period``.
    v_min, v_max : float
        Action range of ``action="voltage"``, V (``v_min < v_max``); default 0 to 1000 V,
        around the Table 1 operating voltage n K_m ω_d = 501.12 V. An action outside is
        clipped.
    omega_min, omega_max : float
        Action range of ``action="speed"``, rad/s (``0 < omega_min < omega_max``, at most the
        100 rad/s of ``params.omega_d``); default 1 to 25 rad/s.
    distributions : mapping, optional
        Random inputs per episode as in a study: flat configuration key (``"params.k_c"``; a
        bare parameter name means ``params.<name>``) to a
        :class:`~drillstring.formation.Distribution` or its TOML table
        (``{"kind": "lognormal", "median": 2.5e7, "sigma": 0.5}``). Default
        :data:`DEFAULT_DISTRIBUTIONS`; ``{}`` runs the base formation every episode. Keys of
        the ``run`` and ``controller`` sections are not allowed (the environment owns them).
    layers : RandomLayers or mapping, optional
        A random layered formation (a study's ``[layers]``); default none (homogeneous).
    w_tracking : float
        Weight of the tracking error |dφ/dt − ω_d| (at the step's end) times the step's
        duration, per rad.
    w_stick : float
        Weight of the time the bit is stuck (|dφ/dt| < ``stick_speed`` at the step's end counts
        the whole step as stuck), per s.
    w_bounce : float
        Penalty per bit lift-off (event ``lift_off``) in the step.
    w_impact : float
        Penalty per collar/wall impact (event ``impact``) in the step.
    w_failure : float
        Penalty when the integration fails (the episode then ends, terminated).
    stick_speed : float
        Bit speed below which the bit counts as stuck, rad/s; default the summary's
        ``STICK_SPEED`` (0.1 rad/s).

    Raises
    ------
    ValueError
        A bad argument, named in the message (weights must be finite and >= 0); a
        :class:`~drillstring.errors.ConfigError` for bad distributions or layers.
    TypeError
        An argument of the wrong type.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        base: Config | None = None,
        *,
        action: str = "voltage",
        period: float = 0.01,
        t_end: float = 10.0,
        v_min: float = 0.0,
        v_max: float = 1000.0,
        omega_min: float = 1.0,
        omega_max: float = 25.0,
        distributions: Mapping[str, Distribution | Mapping[str, Any]] | None = None,
        layers: RandomLayers | Mapping[str, Any] | None = None,
        w_tracking: float = 0.1,
        w_stick: float = 10.0,
        w_bounce: float = 1.0,
        w_impact: float = 1.0,
        w_failure: float = 100.0,
        stick_speed: float = STICK_SPEED,
    ) -> None:
        super().__init__()
        if action not in ACTIONS:
            raise ValueError(f"action = {action!r}: allowed {', '.join(map(repr, ACTIONS))}")
        self.action = action
        if base is None:
            base = Config.paper("open_loop" if action == "voltage" else "lqr")
        if not isinstance(base, Config):
            raise TypeError(f"base must be a drillstring.Config, got {type(base).__name__}")
        if action == "speed" and base.controller.kind == "open_loop":
            raise ValueError(
                "action = 'speed' needs a base controller that tracks the command:"
                " controller.kind = 'open_loop' does not; use lqr, pi, torque_feedback or"
                " lqr_observer (with controller.period > 0)"
            )
        self.period = _positive("period", period)
        if self.period < MIN_PERIOD:
            raise ValueError(
                f"period = {self.period!r} s is out of range: allowed {MIN_PERIOD:g} s to"
                " t_end (the control period)"
            )
        self.t_end = _positive("t_end", t_end)
        if self.period > self.t_end:
            raise ValueError(f"period = {self.period!r} s must be at most t_end = {self.t_end!r} s")
        self.v_min = _finite("v_min", v_min)
        self.v_max = _finite("v_max", v_max)
        if not self.v_min < self.v_max:
            raise ValueError(f"v_max = {self.v_max!r} V must be > v_min = {self.v_min!r} V")
        self.omega_min = _positive("omega_min", omega_min)
        self.omega_max = _positive("omega_max", omega_max)
        if not self.omega_min < self.omega_max <= OMEGA_LIMIT:
            raise ValueError(
                f"omega_max = {self.omega_max!r} rad/s must be > omega_min ="
                f" {self.omega_min!r} rad/s and at most {OMEGA_LIMIT:g} rad/s"
            )
        self.w_tracking = _weight("w_tracking", w_tracking)
        self.w_stick = _weight("w_stick", w_stick)
        self.w_bounce = _weight("w_bounce", w_bounce)
        self.w_impact = _weight("w_impact", w_impact)
        self.w_failure = _weight("w_failure", w_failure)
        self.stick_speed = _positive("stick_speed", stick_speed)
        kind = "open_loop" if action == "voltage" else base.controller.kind
        # run.dt at most t_end (as --t-end of the command line), not an error naming run.dt
        self.base = base.replace(
            {"controller.kind": kind, "run.t_end": self.t_end,
             "run.dt": min(base.run.dt, self.t_end)}
        )  # fmt: skip
        #: The sample period of the base's sensors, s (0: the agent sees exact measurements).
        self.sample_period = self.base.controller.period
        if self.sample_period > 0:
            ratio = self.period / self.sample_period
            if abs(ratio - round(ratio)) > 1e-9 * ratio:
                raise ValueError(
                    f"period = {self.period!r} s must be a whole multiple of the base's"
                    f" controller.period = {self.sample_period!r} s (its sensors sample at that"
                    " rate)"
                )
        self.distributions = _distributions(
            DEFAULT_DISTRIBUTIONS if distributions is None else distributions, self.base
        )
        self.layers = _layers(layers, self.distributions)
        #: Number of steps of an episode.
        self.n_steps = max(1, math.ceil(self.t_end / self.period * (1.0 - 1e-12)))
        # The base must start as a Simulator does (checked now, not at the first reset).
        _start(self.base, {})

        low, high = (
            (self.v_min, self.v_max) if action == "voltage" else (self.omega_min, self.omega_max)
        )
        self.action_space = spaces.Box(low, high, shape=(1,), dtype=np.float64)
        self.observation_space = spaces.Box(
            OBSERVATION_LOW.copy(), OBSERVATION_HIGH.copy(), dtype=np.float64
        )
        self._sim: Simulator | None = None
        self._step = 0
        self._done = True
        self._t = 0.0

    # --- the Gymnasium API ----------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode on a new formation (drawn from :attr:`np_random`); ``options``
        is not used (``None`` or ``{}``). ``info``: ``formation_seed``, ``formation`` (the
        drawn values by configuration key, layer sequences as lists), ``t`` and
        ``measurement``."""
        super().reset(seed=seed)
        if options:
            raise ValueError(f"options = {options!r}: DrillstringEnv takes no reset options")
        formation_seed = int(self.np_random.integers(0, _SEED_END))
        drawn = {
            key: dist.draw(case_rng(formation_seed, _CASE, key))
            for key, dist in self.distributions.items()
        }
        layers = {} if self.layers is None else self.layers.draw(formation_seed, _CASE)
        config = self.base.replace(drawn) if drawn else self.base
        self._sim = _start(config, layers)
        self._step = 0
        self._done = False
        self._t = 0.0
        m = self._sim.measurement()
        seen = self._seen(self._sim, m)
        formation: dict[str, Any] = dict(drawn)
        for name, values in layers.items():
            formation[f"formation.{name}"] = [float(v) for v in values]
        info = {
            "formation_seed": formation_seed,
            "formation": formation,
            "t": m.t,
            "measurement": m.to_dict(),
        }
        if seen is not m:
            info["sensed"] = seen.to_dict()
        return self._observe(seen), info

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Holds V_c = ``action`` (V; with ``action="speed"`` the command ω_d = ``action``,
        rad/s), clipped to the action range, for one period. ``info``: ``t``, ``voltage`` (or
        ``speed``: the action as applied), ``events`` (the number of events of each kind in the
        step: ``lift_off``, ``touch_down``, ``impact``, ``contact_mode``, ``layer_change``,
        ...), ``stuck``, ``reward_terms`` (the reward's terms, which sum to it),
        ``measurement``; at the episode's end ``summary`` (the run summary, ``docs/model.md``);
        on an integration failure ``failure`` (``kind``, ``t``, ``message``)."""
        if self._sim is None or self._done:
            raise RuntimeError("the episode has ended (or not begun): call reset() first")
        value = self._action(action)
        sim = self._sim
        self._step += 1
        target = self.t_end if self._step >= self.n_steps else self._step * self.period
        error: RuntimeError | None = None
        try:
            if self.action == "speed":
                sim.set_omega_d(value)
                sim.advance_to(target)
            elif self.sample_period > 0:  # a hold read by the sensors, which go on
                sim.run(lambda _m, v=value: v, period=self.sample_period, until=target)
            else:
                sim.set_voltage(value)
                sim.advance_to(target)
        except RuntimeError as exc:  # an integration failure: the run stops at its time
            error = exc
        failed = error is not None
        m = sim.measurement()
        seen = self._seen(sim, m)
        events: dict[str, int] = {}
        for kind in sim.take_events()["kind"]:
            events[kind] = events.get(kind, 0) + 1
        lift_offs = events.get("lift_off", 0)
        impacts = events.get("impact", 0)
        duration = m.t - self._t
        self._t = m.t
        stuck = abs(m.bit_speed) < self.stick_speed
        omega_d = float(sim.config.setpoint.at("omega_d", m.t, sim.config.params.omega_d))
        terms = {
            "tracking": -self.w_tracking * abs(m.bit_speed - omega_d) * duration,
            "stick": -self.w_stick * duration if stuck else 0.0,
            "bounce": -self.w_bounce * lift_offs if lift_offs else 0.0,
            "impact": -self.w_impact * impacts if impacts else 0.0,
            "failure": -self.w_failure if failed else 0.0,
        }
        reward = float(sum(terms.values()))
        terminated = failed
        truncated = not failed and self._step >= self.n_steps
        info: dict[str, Any] = {
            "t": m.t,
            self.action: value,
            "events": events,
            "stuck": stuck,
            "reward_terms": terms,
            "measurement": m.to_dict(),
        }
        if seen is not m:
            info["sensed"] = seen.to_dict()
        if terminated or truncated:
            self._done = True
            info["summary"] = sim.summary()
        if error is not None:
            failure = sim.finish().failure
            if failure is None:  # not an integration failure: not the agent's doing
                raise error
            info["failure"] = dict(failure)
            self._sim = None
        return self._observe(seen), reward, terminated, truncated, info

    def close(self) -> None:
        """Drops the episode's simulation (``reset`` starts a new one)."""
        self._sim = None
        self._done = True

    # --- helpers --------------------------------------------------------------------------

    def _action(self, action: Any) -> float:
        """The action as a float: one real number (a Python or numpy number, or an array of
        one); text, complex numbers, booleans and masked arrays are refused (``TypeError``),
        not converted (a masked value has no meaning as a voltage)."""
        unit = "V" if self.action == "voltage" else "rad/s"
        allowed = f"one real number ({'V_c' if self.action == 'voltage' else 'omega_d'}, {unit})"
        if isinstance(action, np.ma.MaskedArray):
            raise TypeError(f"action must be {allowed}, got a masked array")
        if isinstance(action, (str, bytes)):
            raise TypeError(f"action must be {allowed}, got {type(action).__name__} {action!r:.40}")
        a = np.asarray(action)
        if a.dtype.kind not in "iuf":
            raise TypeError(
                f"action must be {allowed}, got {type(action).__name__} of {a.dtype}"
                f" {np.array2string(a, threshold=4)}"
            )
        a = a.astype(float)
        if a.size != 1:
            raise ValueError(f"action must be one {self.action} (shape (1,)), got shape {a.shape}")
        v = float(a.reshape(()))
        if not math.isfinite(v):
            raise ValueError(f"action = {v!r} {unit} is not finite")
        low, high = float(self.action_space.low[0]), float(self.action_space.high[0])
        return min(max(v, low), high)

    def _seen(self, sim: Simulator, exact: Measurement) -> Measurement:
        """What the agent observes: the sensors' reading of the last sample with a base
        ``controller.period > 0``, else the exact measurement."""
        if self.sample_period > 0:
            sensed = sim.sensed()
            if sensed is not None:
                return sensed
        return exact

    @staticmethod
    def _observe(m: Measurement) -> np.ndarray:
        obs = np.array(
            [
                m.table_speed,
                m.table_angle - m.angle,
                m.current,
                m.top_torque,
                m.bit_speed,
                m.wob,
                m.omega_d,
            ],
            dtype=np.float64,
        )
        return np.clip(obs, OBSERVATION_LOW, OBSERVATION_HIGH)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="drillstring.gym:DrillstringEnv")


# --- argument checks ------------------------------------------------------------------------


def _finite(name: str, value: object) -> float:
    v = _number(name, value)
    if not math.isfinite(v):
        raise ValueError(f"{name} = {v!r} must be finite")
    return v


def _positive(name: str, value: object) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} = {v!r} must be > 0")
    return v


def _weight(name: str, value: object) -> float:
    v = _finite(name, value)
    if v < 0.0:
        raise ValueError(f"{name} = {v!r} must be >= 0 (a penalty weight)")
    return v


def _distributions(table: object, base: Config) -> dict[str, Distribution]:
    """The per-episode random inputs, checked as a study checks its ``[distributions]``."""
    if not isinstance(table, Mapping):
        raise ConfigTypeError(
            f"distributions must be a mapping of configuration keys to distributions, got"
            f" {type(table).__name__}",
            field="distributions",
            value=table,
        )
    core = base.to_core_dict()
    out: dict[str, Distribution] = {}
    for key, dist in table.items():
        if not isinstance(key, str):
            raise ConfigTypeError(
                f"distributions: key {key!r} must be a string", field="distributions", value=key
            )
        flat = key if "." in key else f"params.{key}"
        value = core.get(flat)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(
                f"distributions.{key}: {flat!r} is not a numeric configuration key",
                field=f"distributions.{key}",
                value=key,
                allowed="a numeric key of Config.to_core_dict()",
            )
        if flat.partition(".")[0] in ("run", "controller"):
            raise ConfigError(
                f"distributions.{key}: {flat!r} is set by the environment (t_end, the agent's"
                " voltage), not drawn",
                field=f"distributions.{key}",
                value=key,
                allowed="a key outside the run and controller sections",
            )
        out[flat] = distribution_from_dict(f"distributions.{flat}", dist)
    return out


def _layers(
    layers: RandomLayers | Mapping[str, Any] | None, dists: Mapping[str, Distribution]
) -> RandomLayers | None:
    if layers is None:
        return None
    if isinstance(layers, Mapping):
        layers = RandomLayers.from_dict(layers)
    if not isinstance(layers, RandomLayers):
        raise ConfigTypeError(
            f"layers must be a RandomLayers or its table, got {type(layers).__name__}",
            field="layers",
            value=layers,
        )
    for prop in layers.properties:
        if f"params.{prop}" in dists:
            raise ConfigError(
                f"params.{prop} is varied both per layer and per episode; vary it in one place",
                field=f"layers.properties.{prop}",
            )
    return layers


def _start(config: Config, layers: Mapping[str, np.ndarray]) -> Simulator:
    """A :class:`Simulator` of ``config`` on the layered formation ``layers`` (the core's
    ``formation.<field>`` sequences; empty: homogeneous), recording the event log."""
    return Simulator(config, recording="events", layers=layers)
