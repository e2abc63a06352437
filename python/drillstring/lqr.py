"""Optimal state feedback (LQR) on the reduced linear model of the paper, Eqs. 18-20.

State and input (docs/model.md)::

    z = (phi - phi_rt, phi_rt - omega_d t, dphi_rt/dt - omega_d, dphi/dt - omega_d, I)
    u = V_c - K_m n omega_d

so that the law ``u = -K z`` is exactly the paper's Eq. 21 with ``K = [K1, ..., K5]``. The
design uses :func:`scipy.linalg.solve_continuous_are`; nothing here solves a Riccati equation by
hand.

    >>> K = design_table1()
    >>> [round(float(k), 2) for k in K]
    [-19.87, 10.0, 1.57, 5.65, 0.01]
"""

from __future__ import annotations

import numpy as np

from .params import Params

__all__ = [
    "STATE_NAMES",
    "TABLE1_GAINS",
    "TABLE1_Q",
    "TABLE1_R",
    "check_shape",
    "check_weight",
    "closed_loop_eigenvalues",
    "design",
    "design_table1",
    "drift",
    "finite_array",
    "lqr",
    "reduced_model",
]

#: Names of the reduced-model state components, in order.
STATE_NAMES = ("phi - phi_rt", "phi_rt - omega_d t", "dphi_rt - omega_d", "dphi - omega_d", "I")

#: Controller gains K1..K5 of Table 1 (V/rad, V/rad, V s/rad, V s/rad, V/A).
TABLE1_GAINS = (-20.0, 10.0, 1.6, 5.7, 0.013)

#: LQR weights that reproduce the Table 1 gains (docs/model.md).
TABLE1_Q = (50.0, 100.0, 75.0, 300.0, 1e-4)
TABLE1_R = 1.0


def check_shape(name: str, a: np.ndarray, shape: tuple[int, ...]) -> None:
    """Raise ``ValueError`` unless ``a.shape == shape``.

    The message reads ``"Q: expected (5, 5) but found (4, 4)"``.
    """
    if a.shape != shape:
        raise ValueError(f"{name}: expected {shape} but found {a.shape}")


def finite_array(name: str, value: object) -> np.ndarray:
    """``value`` as a float array of finite real numbers (``TypeError`` for text, complex
    numbers, ...: :func:`drillstring.simulation.real_array`; ``ValueError`` for NaN, inf)."""
    from .simulation import real_array

    a = real_array(name, value)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {np.array2string(a.ravel(), threshold=10)}")
    return a


def check_weight(name: str, w: np.ndarray, definite: bool) -> None:
    """Raise ``ValueError`` unless the weight ``w`` is symmetric and positive semi-definite
    (``definite``: positive definite), as the quadratic cost of the LQR needs: an indefinite
    weight rewards a deviation, and the Riccati solver would still return a "gain"."""
    if not np.allclose(w, w.T, rtol=1e-12, atol=0.0):
        asym = float(np.max(np.abs(w - w.T)))
        raise ValueError(f"{name} must be symmetric: the largest |{name} - {name}^T| is {asym:.6g}")
    lowest = float(np.min(np.linalg.eigvalsh(w)))
    tol = 1e-12 * max(1.0, float(np.max(np.abs(w))))
    if lowest <= 0.0 if definite else lowest < -tol:
        kind = "positive definite" if definite else "positive semi-definite"
        kind += " (diagonal: every entry > 0)" if definite else " (diagonal: every entry >= 0)"
        raise ValueError(f"{name} must be {kind}: its smallest eigenvalue is {lowest:.6g}")


def reduced_model(params: Params) -> tuple[np.ndarray, np.ndarray]:
    """State matrices (A, B) of the reduced linear model, Eqs. 18-20.

    Parameters
    ----------
    params : Params
        Physical parameters; the lumped J, k_T and c_v come from Appendix A.

    Returns
    -------
    A : ndarray, shape (5, 5)
    B : ndarray, shape (5, 1)
        ``dz/dt = A z + B u + w`` where ``w`` (see :func:`drift`) is the constant term left by
        the damping torques at the desired speed.

    Notes
    -----
    With J_d = J_rt + n^2 J_m::

        d/dt (phi - phi_rt)         = z4 - z3
        d/dt (phi_rt - omega_d t)   = z3
        d/dt (dphi_rt - omega_d)    = ( k_T z1 - c_rt z3 + n K_m z5) / J_d   - c_rt omega_d / J_d
        d/dt (dphi - omega_d)       = (-k_T z1 - c_v  z4)            / J     - c_v  omega_d / J
        d/dt I                      = (u - n K_m z3 - R_m z5)        / L

    The back-EMF at the desired speed, K_m n omega_d, cancels against the open-loop voltage in
    ``u``, so the current equation has no constant term.
    """
    d = params.derived()
    p = params
    jd, j, kt = d.j_drive, d.j, d.k_t
    a = np.array(
        [
            [0.0, 0.0, -1.0, 1.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [kt / jd, 0.0, -p.c_rt / jd, 0.0, p.n * p.k_m / jd],
            [-kt / j, 0.0, 0.0, -d.c_v / j, 0.0],
            [0.0, 0.0, -p.n * p.k_m / p.l_m, 0.0, -p.r_m / p.l_m],
        ]
    )
    b = np.array([[0.0], [0.0], [0.0], [0.0], [1.0 / p.l_m]])
    return a, b


def drift(params: Params) -> np.ndarray:
    """Constant term ``w`` of the reduced model, shape (5,): the damping torques at omega_d."""
    d = params.derived()
    return np.array(
        [0.0, 0.0, -params.c_rt * params.omega_d / d.j_drive, -d.c_v * params.omega_d / d.j, 0.0]
    )


def lqr(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Continuous-time linear quadratic regulator.

    Finds the state feedback ``u = -K x`` that minimises

    .. math::

        J = \int_0^\infty \left( x^T Q x + u^T R u \right) \, dt

    subject to :math:`\dot x = A x + B u`.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    Q : array_like, shape (n, n)
        Symmetric positive semi-definite state weight.
    R : array_like, shape (m, m)
        Symmetric positive definite input weight.

    Returns
    -------
    K : ndarray, shape (m, n)
        Optimal gain, ``K = R^{-1} B^T S``.
    S : ndarray, shape (n, n)
        Stabilising solution of the algebraic Riccati equation
        :math:`A^T S + S A - S B R^{-1} B^T S + Q = 0`.
    E : ndarray, shape (n,)
        Closed-loop eigenvalues, eigenvalues of ``A - B K``.

    Raises
    ------
    ValueError
        If a shape is wrong ("expected (n, m) but found (...)"), a value is not finite, ``Q``
        is not symmetric positive semi-definite or ``R`` not symmetric positive definite
        (:func:`check_weight`), or the Riccati solver fails (for example (A, B) not
        stabilisable).
    TypeError
        If an argument is not real numbers.
    """
    A = np.atleast_2d(finite_array("A", A))
    B = finite_array("B", B)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    n = A.shape[0]
    check_shape("A", A, (n, n))
    m = B.shape[1]
    check_shape("B", B, (n, m))
    Q = np.atleast_2d(finite_array("Q", Q))
    check_shape("Q", Q, (n, n))
    check_weight("Q", Q, definite=False)
    R = np.atleast_2d(finite_array("R", R))
    check_shape("R", R, (m, m))
    check_weight("R", R, definite=True)
    import scipy.linalg  # here, not at the top: `import drillstring` stays light

    try:
        S = scipy.linalg.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"LQR design failed: {exc}") from exc
    K = np.linalg.solve(R, B.T @ S)
    E = np.linalg.eigvals(A - B @ K)
    return K, S, E


def design(
    params: Params,
    q: tuple[float, ...] | np.ndarray = TABLE1_Q,
    r: float = TABLE1_R,
) -> np.ndarray:
    """LQR gains ``[K1, ..., K5]`` of Eq. 21 for ``params``.

    Parameters
    ----------
    params : Params
    q : sequence of 5 floats or array, shape (5, 5)
        State weight: the diagonal, or the full matrix.
    r : float
        Input weight (V^-2).

    Returns
    -------
    ndarray, shape (5,)
        Gains such that ``V_c = K_m n omega_d - K . z`` (Eq. 21).
    """
    q = finite_array("q", q)
    Q = np.diag(q) if q.ndim == 1 else q
    check_shape("Q", Q, (5, 5))
    if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, float, np.integer, np.floating)):
        raise TypeError(f"r must be a number (V^-2), got {type(r).__name__} {r!r:.40}")
    A, B = reduced_model(params)
    K, _, _ = lqr(A, B, Q, [[r]])
    return K[0]


def design_table1() -> np.ndarray:
    """Gains for Table 1 with the weights of docs/model.md; reproduces Table 1 within 2%."""
    return design(Params.table1(), TABLE1_Q, TABLE1_R)


def closed_loop_eigenvalues(params: Params, gains: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """Eigenvalues of ``A - B K`` of the reduced model for gains ``[K1, ..., K5]``."""
    K = finite_array("gains", gains).reshape(1, -1)
    check_shape("gains", K, (1, 5))
    A, B = reduced_model(params)
    return np.linalg.eigvals(A - B @ K)
