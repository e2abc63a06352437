"""Type stubs of the Rust extension ``drillstring._drillcore`` (crate ``drillcore-py``).

Every function takes the flat configuration dict of ``Config.to_core_dict()``: the dotted keys
of the core's schema (``params.f_0``, ``controller.gains``, ...; ``docs/configuration.md``);
missing keys take their defaults (Rust ``RunConfig::default()``: Table 1, open loop). The core
checks every value (``drillcore::config``); bad keys or values raise
``drillstring.errors.ConfigError`` (a ``ValueError``) or ``ConfigTypeError`` (also a
``TypeError``) naming the key. Long work runs with the GIL released on a worker thread while the
calling thread polls for signals: Ctrl-C stops it at the next step (``KeyboardInterrupt``); a
panic in the core is a ``RuntimeError``.

Layered formation in the flat dict (optional; read by ``simulate`` and as the default formation
of ``simulate_batch``): ``formation.<field>`` for ``field`` in ``thickness, k_c, s_0, mu, zeta,
n_b, c_1, c_2``, each a ``list[float]`` with one entry per layer, top first.
``formation.thickness`` (m, > 0, ``inf`` allowed) defines the layers; a missing key or a NaN entry
takes the ``params.<field>`` value. The bit starts at the top of layer 0 at t = 0 and advances
at the ROP of its layer (Eq. 13 with the layer's c_1, c_2 and the applied F_0, omega_d), so
layer k is entered at t_k = t_{k-1} + thickness_{k-1} / ROP_{k-1}; the last layer extends to
infinite depth. At an interface k_c, s_0, mu, zeta, n_b, ROP and delta_c switch (the WOB jumps
with k_c; F-bar of Eq. 8 stays: the applied hook load is unchanged); the event log records
``"layer_change"`` with the layer index. Errors in a layer name it: ``ConfigError`` with
``field = "formation.k_c[1]"`` (``simulate``), ``failure_kind = "invalid_config"`` with the
message "invalid formation layer 1 `k_c` = ..." (``simulate_batch``).
"""

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

class Outputs:
    """The stored outputs of one run; states and signals are computed on each call."""

    def states(self) -> FloatArray:
        """The states (n, 11) in ``state_names`` order."""
    def signals(self) -> dict[str, npt.NDArray[Any]]:
        """The derived signals: dict of (n,) arrays (``contact_mode`` uint8; observer runs add
        ``bit_speed_estimate``)."""
    def __len__(self) -> int: ...

class Measurement:
    """What a controller sees at a sample, SI units; ``bit_speed`` and ``wob`` are downhole."""

    DOWNHOLE: tuple[str, str]
    t: float
    table_angle: float
    table_speed: float
    current: float
    top_torque: float
    bit_speed: float
    wob: float
    omega_d: float
    angle: float
    def to_dict(self) -> dict[str, float]: ...

class Simulator:
    """A run in progress (``drillstring.Simulator`` documents the operations)."""

    t: float
    t_end: float
    def __init__(
        self,
        config: dict[str, Any],
        recording: str = "events",
        observer: dict[str, Any] | None = None,
    ) -> None: ...
    def state(self) -> FloatArray: ...
    def set_state(self, state: FloatArray) -> None: ...
    def set_voltage(self, v: float) -> None: ...
    def set_omega_d(self, omega_d: float) -> None: ...
    def set_f_0(self, f_0: float) -> None: ...
    def measurement(self) -> Measurement: ...
    def sensed(self) -> Measurement | None: ...
    def take_events(self) -> dict[str, Any]: ...
    def summary(self) -> dict[str, Any]: ...
    def stats(self) -> dict[str, int]: ...
    def advance_to(self, t: float) -> None: ...
    def run(
        self, controller: Callable[[Measurement], float], period: float, until: float | None
    ) -> None: ...
    def finish(self) -> dict[str, Any]: ...

def simulate(
    config: dict[str, Any], observer: dict[str, npt.ArrayLike] | None = None
) -> dict[str, Any]:
    """One run. ``observer`` (``Config.observer_arrays()``: ``A`` (6, 6), ``B`` (6,) or (6, 1),
    ``C`` (4, 6), ``L`` (6, 4), ``w`` (6,), optional ``z0`` (6,), the observer's start; default
    the off-bottom steady state) gives ``controller.kind = "lqr_observer"`` its observer;
    without it the core designs it (``observer_design``, ``RunConfig::simulate``). It is
    rejected for the other kinds; an empty dict counts as none. Bad shapes or entries raise
    ``ConfigError`` (a ``ValueError``) such as "observer.A: expected (6, 6) but found (5, 5)".
    Observer runs add ``signals()["bit_speed_estimate"]`` (rad/s).

    Returns ``t`` (n,), ``state_names``, ``outputs`` (an :class:`Outputs`: ``states()``
    (n, 11) and ``signals()``, computed when called), ``events`` (columnar dict: ``kind`` in
    ``"impact", "lift_off", "touch_down", "contact_mode", "layer_change", "setpoint"``, ``t``,
    ``approach_velocity``, ``p_r``, ``p_theta``, ``rolling``, ``from``, ``to``, ``layer``;
    entries that do not apply are
    NaN / None), ``stats``, ``summary``, ``f_bar`` and ``failure`` (None or a dict ``kind``,
    ``t``, ``message``). Honors the ``formation.*`` keys."""

def derivative(config: dict[str, Any], t: float, state: FloatArray) -> FloatArray: ...
def derivatives(config: dict[str, Any], t: FloatArray, states: FloatArray) -> FloatArray: ...
def initial_state(config: dict[str, Any]) -> tuple[FloatArray, float]: ...
def derived(config: dict[str, Any]) -> dict[str, float]:
    """Appendix A quantities and critical frequencies by the names of
    ``drillstring._schema.DERIVED_NAMES`` (c_h under the configuration's drag reading)."""

def config_schema() -> list[dict[str, Any]]:
    """Every key of the schema: ``section``, ``name``, ``symbol``, ``unit``, ``doc``, ``kind``
    (``real``, ``integer``, ``bool``, ``choice``, ``gains``), ``default``, ``allowed``,
    ``hint``, ``used_by`` and ``range`` / ``bounds`` / ``choices``."""

def check_section(section: str, entries: dict[str, Any]) -> dict[str, Any]:
    """One section's values as the configuration uses them; errors name the key relative to
    the section."""

def check_table(data: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """A whole configuration in the TOML layout, checked (unknown keys, types, ranges,
    relations); every section's values."""

def check_config(config: dict[str, Any]) -> None:
    """Checks a flat configuration, relations between sections included."""

def equivalent_gains(config: dict[str, Any]) -> list[float]:
    """K1..K5 for which Eq. 21 is the configured controller's law."""

def summary_names() -> tuple[list[str], list[str], list[tuple[str, str]]]:
    """Summary metrics: float names, count names, (name, unit) pairs."""

def batch_names() -> tuple[list[str], list[str], list[str]]:
    """Batch result columns (floats, counts) and the signals a batch series can keep."""

def observer_design(config: dict[str, Any]) -> dict[str, Any]:
    """The core's observer of an ``lqr_observer`` configuration (``RunConfig::observer``):
    ``A`` (6, 6), ``B`` (6, 1), ``C`` (4, 6), ``L`` (6, 4), ``w`` (6,) and, for
    ``controller.period`` T > 0, ``period`` (T, the discrete gain's); empty for other kinds.
    A design that fails raises ``ConfigError`` naming ``controller.kind``."""
    ...

def simulate_batch(
    base: dict[str, Any],
    overrides: dict[str, npt.ArrayLike],
    threads: int = 0,
    formation: dict[str, npt.ArrayLike] | None = None,
    series: dict[str, Any] | None = None,
    observer: dict[str, npt.ArrayLike] | None = None,
    engine: str = "auto",
) -> dict[str, Any]:
    """Run many summary-only cases in parallel (rayon, GIL released). ``observer``: the
    matrices of ``Config.observer_arrays()`` of the base, required for ``lqr_observer``.

    Parameters
    ----------
    base : dict
        The flat core dict shared by all cases (may contain ``formation.*`` keys, the default
        formation of every case).
    overrides : dict[str, array_like]
        Dotted key -> float array of shape ``(n_cases,)``, the per-case value of that key: any
        real or integer key of the schema (``"params.k_c"``, ``"solver.rtol"``,
        ``"run.theta0"``, ...) or one gain ``"controller.gains[i]"``. Each case is the base with
        its values written and validated as a single run would be: an invalid value makes that
        case ``invalid_config`` with the single run's message. A key the base does not use
        (``controller.kp`` with ``lqr``) or that has no effect in it (``wall.k_w`` with the
        impact wall) raises ``ConfigError``; arrays of different lengths raise ``ValueError``.
    threads : int
        Worker threads (a thread pool built for this call). 0: rayon's default (available
        parallelism, or ``RAYON_NUM_THREADS``). Results do not depend on it (bitwise).
    engine : str
        ``"auto"`` (the ensemble at the widest width the CPU runs), ``"scalar"`` (one case at a
        time per thread), ``"lanes4"`` or ``"lanes8"`` (4 or 8 cases side by side in SIMD
        lanes). A case's result depends only on the case and on scalar vs ensemble (not on the
        width, the threads, the chunks or the other cases); the two agree to round-off (the
        ensemble's vector sin/cos/exp). docs/performance.md has the speeds and the differences.
        Another name raises ``ValueError``.
    formation : None or dict of arrays
        Per-case layered formation; None: the base dict's (homogeneous unless it has
        ``formation.*`` keys).

        * ``dict[str, array]``: keys among ``"thickness", "k_c", "s_0", "mu", "zeta", "n_b",
          "c_1", "c_2"``, each of shape ``(n_cases, n_layers)`` (or ``(n_layers,)``: the same
          for every case), all of one shape. Row i gives case i's layers: they are the leading
          entries with non-NaN thickness (NaN thickness is padding: the layers end at the first
          NaN; a row of NaN is the homogeneous formation of the case's params). A NaN property
          takes the case's ``params.<field>``. ``"thickness"`` is required.

        The number of cases is the common length of the override arrays and of the first axis
        of a 2-D formation; with neither, one case (the base).
    series : dict, optional
        Decimated time series to keep: ``{"signals": [names], "every": k}`` (``every`` an
        int >= 1, default 1) keeps the named signals at every k-th sample of the ``run.dt``
        output grid (the same samples the summary uses; equal to ``simulate(...)`` outputs at
        those times). Names: ``"bit_speed", "table_speed", "wob", "top_torque", "lateral_r",
        "x"`` (axial bit displacement), ``"contact_mode"`` (as float). Needs a single time grid:
        ``run.t_end`` and ``run.dt`` must not be overridden. Memory: n_cases x n_points floats
        per signal.

    Returns
    -------
    dict[str, ndarray | list[str]]
        Columns of length ``n_cases``, in input order:

        * float64, the run summary (as ``simulate(...)["summary"]``, sampled on the ``run.dt``
          grid): ``peak_bit_speed``, ``min_bit_speed``, ``stick_fraction``,
          ``off_bottom_fraction``, ``peak_lateral``, ``rms_top_torque``, ``peak_top_torque``,
          ``mean_wob_last_half``, ``mean_bit_speed_last_half``,
          ``max_table_speed_deviation``, ``wall_contact_fraction``; plus ``f_bar`` (N) and
          ``t_reached`` (last output time reached, s);
        * int64: ``n_impacts``, ``n_lift_offs``, ``n_touch_downs``,
          ``n_contact_mode_changes``, ``final_layer`` (layer index at the end, 0 if
          homogeneous), ``n_rhs``, ``n_accepted``, ``n_rejected``, ``n_events``,
          ``frictionless_fallbacks``;
        * bool: ``ok`` (ran to ``t_end``), ``stiff``;
        * ``failure_kind`` (list[str]): ``""`` when ok, else ``"invalid_config"``,
          ``"step_size_too_small"``, ``"too_many_steps"``, ``"event_accumulation"``,
          ``"non_finite"`` (also a non-finite summary metric), ``"interrupted"``,
          ``"invalid_input"`` or ``"panic"``;
        * ``failure_t`` (float64): failure time, NaN when ok or not an integration failure;
        * ``failure_message`` (list[str]): ``""`` when ok;
        * with ``series``: ``"series.t"`` float64 ``(n_points,)`` (the base grid, every k-th
          time) and ``"series.<name>"`` float64 ``(n_cases, n_points)``, NaN after the last
          sample a case reached (and for cases that did not run).

        A case with an invalid configuration (e.g. ``params.k_c`` <= 0, a bad layer) did not
        run: its float metrics are NaN, its counters 0. A case whose integration failed has the
        summary of the run up to the failure (``t_reached``) and zero integrator counters
        (``n_rhs``, ``n_accepted``, ``n_rejected``, ``n_events``); mask with ``ok``.
        "Second half" means t >= t_end / 2 on the output grid (NaN if never reached).
    """
