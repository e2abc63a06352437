"""Steady-state Kalman filter (a Luenberger observer with optimal gain) that estimates the bit
speed from surface measurements only, on the reduced linear model of Eqs. 18-20.

The paper notes (Section 3) that the bit speed "is observable through the other states". This
module makes that concrete. The observer runs on the state of :mod:`drillstring.lqr`,
optionally augmented with the unknown load torque on the bit::

    z = (phi - phi_rt, phi_rt - omega_d t, dphi_rt - omega_d, dphi - omega_d, I [, tau])

and uses the measured deviations (all taken at the surface)::

    y = (phi_rt - omega_d t,          "table_angle"  rad   (table encoder)
         dphi_rt - omega_d,           "table_speed"  rad/s
         I,                           "current"      A
         k_T (phi_rt - phi))          "top_torque"   N m

Observer, with ``(A, B, C, L)`` from :func:`design_observer` and ``w`` from
:func:`observer_drift`::

    dzhat/dt = A zhat + B u + w + L (y - C zhat),     u = V_c - K_m n omega_d

and the controller of Eq. 21 then uses the estimate: ``u = -K zhat[:5]``.

Why the table angle: with table speed, current and top torque alone the integral state
``phi_rt - omega_d t`` is unobservable (nothing depends on it; the observability matrix has
rank 4). The bit speed itself stays observable, but a steady-state filter needs every mode
detectable, so the table angle - known at the surface, by an encoder or by integrating the
measured table speed - is a measurement by default.

Why the load torque: when drilling, the torque on bit (about 7.8 kN m at Table 1) acts on the
bit and is not in Eq. 18. Unmodelled, it biases the bit-speed estimate. With
``load_torque=True`` (the default) the filter carries it as a sixth, slowly varying state
``tau`` (random walk) entering ``d/dt (dphi - omega_d) = ... - tau / J``. It then absorbs the
viscous torque at the desired speed too, so that term is not in ``w``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .lqr import check_shape, check_weight, drift, finite_array, reduced_model
from .params import Params

__all__ = [
    "MEASUREMENTS",
    "DEFAULT_MEASUREMENTS",
    "design_observer",
    "measurement_matrix",
    "observability_matrix",
    "observability_rank",
    "observer_drift",
    "observer_model",
]

#: Measurements the observer can use, in the order of the rows of ``C``.
MEASUREMENTS = ("table_angle", "table_speed", "current", "top_torque")
DEFAULT_MEASUREMENTS = MEASUREMENTS

#: Default process-noise intensities: on the bit acceleration (the unknown bit torque makes it
#: the least certain) and, with ``load_torque``, on the load-torque random walk (N^2 m^2 / s).
_PROCESS_NOISE = {"bit_acceleration": 1.0, "load_torque": 1e6, "other": 1e-6}

#: Default measurement-noise intensities, in the units of each measurement squared times s.
_MEASUREMENT_NOISE = {"table_angle": 1e-6, "table_speed": 1e-4, "current": 1e-2, "top_torque": 1e2}


def observer_model(params: Params, load_torque: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the observer's model: the reduced model, optionally with the load torque state.

    Returns
    -------
    A : ndarray, shape (n, n), n = 6 with ``load_torque`` else 5
    B : ndarray, shape (n, 1)
    """
    a, b = reduced_model(params)
    if not load_torque:
        return a, b
    j = params.derived().j
    a6 = np.zeros((6, 6))
    a6[:5, :5] = a
    a6[3, 5] = -1.0 / j
    b6 = np.vstack([b, [[0.0]]])
    return a6, b6


def observer_drift(params: Params, load_torque: bool = True) -> np.ndarray:
    """Constant term ``w`` of the observer's model, shape (6,) or (5,).

    With ``load_torque`` the viscous torque of the bit at omega_d is part of ``tau`` and only
    the rotary-table damping term remains.
    """
    w = drift(params)
    if not load_torque:
        return w
    w6 = np.zeros(6)
    w6[2] = w[2]
    return w6


def measurement_matrix(
    params: Params,
    measurements: Sequence[str] = DEFAULT_MEASUREMENTS,
    load_torque: bool = True,
) -> np.ndarray:
    """Output matrix ``C`` (p, n) mapping the observer state to the measured deviations."""
    unknown = [m for m in measurements if m not in MEASUREMENTS]
    if unknown or not measurements:
        raise ValueError(
            f"measurements must be a non-empty subset of {MEASUREMENTS}, got {tuple(measurements)}"
        )
    n = 6 if load_torque else 5
    k_t = params.derived().k_t
    rows = {
        "table_angle": (1, 1.0),
        "table_speed": (2, 1.0),
        "current": (4, 1.0),
        "top_torque": (0, -k_t),  # k_T (phi_rt - phi) = -k_T z1
    }
    c = np.zeros((len(measurements), n))
    for i, name in enumerate(measurements):
        col, value = rows[name]
        c[i, col] = value
    return c


def observability_matrix(a: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The observability matrix ``[C; C A; ...; C A^(n-1)]``, shape (n p, n)."""
    blocks = [c]
    for _ in range(a.shape[0] - 1):
        blocks.append(blocks[-1] @ a)
    return np.vstack(blocks)


def observability_rank(a: np.ndarray, c: np.ndarray) -> int:
    """Rank of :func:`observability_matrix`, with its columns scaled to unit size."""
    obs = observability_matrix(a, c)
    # Scale the columns: the states differ by orders of magnitude in size (rad against A).
    obs = obs / np.maximum(np.abs(obs).max(axis=0), 1e-300)
    return int(np.linalg.matrix_rank(obs))


def design_observer(
    params: Params,
    measurements: Sequence[str] = DEFAULT_MEASUREMENTS,
    load_torque: bool = True,
    process_noise: np.ndarray | Sequence[float] | None = None,
    measurement_noise: np.ndarray | Sequence[float] | None = None,
    period: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Steady-state Kalman gain for the bit-speed observer, continuous or for a sample period.

    The gain minimises the steady-state error covariance of the estimate for the model

    .. math::

        \dot z = A z + B u + w + v, \qquad y = C z + \eta,

    with white process noise :math:`v` of intensity ``W`` and measurement noise :math:`\eta`
    of intensity ``V``: :math:`L = P C^T V^{-1}`, where :math:`P` solves the dual Riccati
    equation :math:`A P + P A^T - P C^T V^{-1} C P + W = 0`
    (:func:`scipy.linalg.solve_continuous_are` on :math:`(A^T, C^T, W, V)`).

    With ``period`` T > 0 the gain is that of the discrete prediction estimator of the
    zero-order-hold model (the law and the observer sampled every T, ``controller.period``):

    .. math::

        \hat z_{k+1} = \Phi \hat z_k + \Gamma (B u_k + w) + L (y_k - C \hat z_k), \qquad
        \Phi = e^{A T}, \quad \Gamma = \int_0^T e^{A s} ds,

    :math:`L = \Phi P C^T (C P C^T + V_d)^{-1}` with :math:`P` from the discrete Riccati
    equation (:func:`scipy.linalg.solve_discrete_are` on :math:`(\Phi^T, C^T, W_d, V_d)`),
    :math:`W_d = \int_0^T e^{A s} W e^{A^T s} ds` (Van Loan) and :math:`V_d = V / T` (the
    measurement noise averaged over a sample). A gain designed for the continuous loop and
    discretized (``period=None`` run sampled) waits one sample for every measurement while
    acting with the continuous loop's speed; at 100 Hz on the Table 1 case its estimate drifts
    away (``docs/manoeuvres.md``), the discrete gain does not.

    Parameters
    ----------
    params : Params
    measurements : sequence of str
        Rows of ``C``, a subset of :data:`MEASUREMENTS`.
    load_torque : bool
        Augment the state with the unknown load torque on the bit (see the module docstring).
    process_noise : array_like, shape (n,) or (n, n), optional
        ``W``; default: mostly on the bit acceleration and the load torque.
    measurement_noise : array_like, shape (p,) or (p, p), optional
        ``V``; default: small angle and speed noise, larger torque noise.

    Returns
    -------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, 1)
    C : ndarray, shape (p, n)
    L : ndarray, shape (n, p)
        Observer gain; the error ``zhat - z`` obeys ``d/dt e = (A - L C) e``, whose eigenvalues
        (the observer poles) are all in the left half-plane; with ``period``,
        ``e_{k+1} = (Phi - L C) e_k``, whose eigenvalues are inside the unit circle.

    Raises
    ------
    ValueError
        On a wrong shape, an unknown measurement, a noise intensity that is not a covariance
        (``process_noise`` symmetric positive semi-definite, ``measurement_noise`` positive
        definite, finite), or when the state is not detectable from the chosen measurements
        (for example without ``"table_angle"``).
    """
    a, b = observer_model(params, load_torque)
    c = measurement_matrix(params, measurements, load_torque)
    n, p = a.shape[0], c.shape[0]
    if process_noise is None:
        w = np.full(n, _PROCESS_NOISE["other"])
        w[3] = _PROCESS_NOISE["bit_acceleration"]
        if load_torque:
            w[5] = _PROCESS_NOISE["load_torque"]
    else:
        w = finite_array("process_noise", process_noise)
    big_w = np.diag(w) if w.ndim == 1 else w
    check_shape("process_noise", big_w, (n, n))
    check_weight("process_noise", big_w, definite=False)  # a covariance
    if measurement_noise is None:
        v = np.array([_MEASUREMENT_NOISE[m] for m in measurements])
    else:
        v = finite_array("measurement_noise", measurement_noise)
    big_v = np.diag(v) if v.ndim == 1 else v
    check_shape("measurement_noise", big_v, (p, p))
    check_weight("measurement_noise", big_v, definite=True)  # inverted in the gain
    rank = observability_rank(a, c)
    if rank < n:
        raise ValueError(
            f"the observer state is not observable from {tuple(measurements)}: observability"
            f" rank {rank} < {n}; add 'table_angle' (the integral state phi_rt - omega_d t is"
            " seen by nothing else)"
        )
    import scipy.linalg  # here, not at the top: `import drillstring` stays light

    if period is None:
        try:
            pmat = scipy.linalg.solve_continuous_are(a.T, c.T, big_w, big_v)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ValueError(f"observer design failed: {exc}") from exc
        return a, b, c, pmat @ c.T @ np.linalg.inv(big_v)
    if isinstance(period, bool) or not isinstance(period, (int, float, np.floating)):
        raise TypeError(f"period must be a number (s), got {type(period).__name__}")
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period = {period!r}: the sample period must be > 0 and finite (s)")
    phi, w_d = _van_loan(a, big_w, float(period))
    v_d = big_v / period
    try:
        pmat = scipy.linalg.solve_discrete_are(phi.T, c.T, w_d, v_d)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"observer design failed: {exc}") from exc
    gain = phi @ pmat @ c.T @ np.linalg.inv(c @ pmat @ c.T + v_d)
    return a, b, c, gain


def _van_loan(a: np.ndarray, w: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A T}, int_0^T e^{A s} W e^{A^T s} ds)`` by Van Loan's block exponential."""
    import scipy.linalg

    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = w
    block[n:, n:] = a.T
    e = scipy.linalg.expm(block * period)
    phi = e[n:, n:].T
    w_d = phi @ e[:n, n:]
    return phi, 0.5 * (w_d + w_d.T)
