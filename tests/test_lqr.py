"""LQR on the reduced model (Eqs. 18-21): Table 1 gains, stability, closed forms."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from drillstring.config import PI_DEFAULTS, TORQUE_FEEDBACK_DEFAULTS, ControllerConfig
from drillstring.lqr import (
    TABLE1_GAINS,
    TABLE1_Q,
    closed_loop_eigenvalues,
    design,
    design_table1,
    drift,
    lqr,
    reduced_model,
)
from drillstring.params import Params
from hypothesis import given, settings
from hypothesis import strategies as st


def test_table1_gains_reproduced_within_2_percent():
    K = design_table1()
    assert K.shape == (5,)
    np.testing.assert_allclose(K, TABLE1_GAINS, rtol=0.02)
    # the signs carry the physics: K1 < 0 is torque feedback that lowers V_c under wind-up
    assert np.all(np.sign(K) == np.sign(TABLE1_GAINS))


def test_other_weights_do_not_reproduce_table1():
    # the comparison above is not trivially satisfied: scaling Q changes the gains
    K = design(Params.table1(), tuple(2 * q for q in TABLE1_Q), 1.0)
    assert np.max(np.abs(K / np.array(TABLE1_GAINS) - 1)) > 0.1


@pytest.mark.parametrize("gains", ["designed", "table1"])
def test_closed_loop_eigenvalues_in_left_half_plane(gains):
    K = design_table1() if gains == "designed" else TABLE1_GAINS
    eig = closed_loop_eigenvalues(Params.table1(), K)
    assert eig.shape == (5,)
    assert np.all(eig.real < -0.1), eig


def test_open_loop_has_the_integrator_pole_at_zero():
    # without feedback the table-angle error phi_rt - omega_d t is a pure integrator
    eig = closed_loop_eigenvalues(Params.table1(), np.zeros(5))
    assert np.min(np.abs(eig)) < 1e-12
    # and the drillstring's torsional mode is nearly undamped (c_v is small)
    torsional = eig[np.argmin(np.abs(np.abs(eig.imag) - 1.2))]
    assert -0.05 < torsional.real < 0


def test_riccati_residual_and_outputs():
    A, B = reduced_model(Params.table1())
    Q = np.diag(TABLE1_Q)
    R = np.array([[1.0]])
    K, S, E = lqr(A, B, Q, R)
    residual = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T) @ S + Q
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(S))
    np.testing.assert_allclose(S, S.T, rtol=1e-10, atol=1e-12 * np.max(np.abs(S)))
    assert np.all(np.linalg.eigvalsh(S) > 0)
    np.testing.assert_allclose(K, R @ B.T @ S / 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(np.linalg.eigvals(A - B @ K)))


def _physical_rhs(p: Params, y: np.ndarray, v_c: float) -> np.ndarray:
    """Eqs. 18-20 in the paper's own variables y = (phi, dphi, phi_rt, dphi_rt, I)."""
    d = p.derived()
    phi, dphi, phi_rt, dphi_rt, cur = y
    return np.array(
        [
            dphi,
            (-d.k_t * (phi - phi_rt) - d.c_v * dphi) / d.j,  # Eq. 18
            dphi_rt,
            (-d.k_t * (phi_rt - phi) - p.c_rt * dphi_rt + p.n * p.k_m * cur) / d.j_drive,  # 19
            (v_c - p.r_m * cur - p.k_m * p.n * dphi_rt) / p.l_m,  # Eq. 20
        ]
    )


@pytest.mark.parametrize("c_rt", [0.0, 50.0])
def test_reduced_model_matches_eqs_18_to_20(c_rt):
    p = dataclasses.replace(Params.table1(), c_rt=c_rt)
    A, B = reduced_model(p)
    w = drift(p)
    rng = np.random.default_rng(1)
    wd = p.omega_d
    for _ in range(20):
        t = rng.uniform(0, 10)
        y = rng.normal(size=5) * [1, 3, 1, 3, 100] + [wd * t, wd, wd * t, wd, 0]
        v_c = rng.uniform(0, 1000)
        z = np.array([y[0] - y[2], y[2] - wd * t, y[3] - wd, y[1] - wd, y[4]])
        dy = _physical_rhs(p, y, v_c)
        # d/dt of each z component, from the chain rule
        dz = np.array([dy[0] - dy[2], dy[2] - wd, dy[3], dy[1], dy[4]])
        u = v_c - p.k_m * p.n * wd
        np.testing.assert_allclose(A @ z + B[:, 0] * u + w, dz, rtol=1e-12, atol=1e-9)


def test_gain_design_uses_eq21_sign_convention():
    # Eq. 21: V_c = K_m n omega_d - K z, so u = -K z; a positive bit-speed error (z4 > 0)
    # must lower the voltage, hence K4 > 0
    assert design_table1()[3] > 0


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(-10, 10),
    b=st.floats(0.1, 10) | st.floats(-10, -0.1),
    q=st.floats(0.01, 100),
    r=st.floats(0.01, 100),
)
def test_scalar_lqr_closed_form(a, b, q, r):
    K, S, E = lqr([[a]], [[b]], [[q]], [[r]])
    # P = r (a + sqrt(a² + b² q / r)) / b², written without the cancellation of
    # a + sqrt(a² + ...) for a < 0 (the same number, computed stably).
    p_exact = q / (math.sqrt(a * a + b * b * q / r) - a)
    k_exact = b * p_exact / r
    assert S[0, 0] == pytest.approx(p_exact, rel=1e-8)
    assert K[0, 0] == pytest.approx(k_exact, rel=1e-8)
    assert E[0].real == pytest.approx(-math.sqrt(a * a + b * b * q / r), rel=1e-8)


def test_scalar_lqr_known_numbers():
    # x' = x + u, q = r = 1: P = 1 + sqrt(2), K = 1 + sqrt(2), closed loop -sqrt(2)
    K, S, E = lqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    assert K[0, 0] == pytest.approx(1 + math.sqrt(2), rel=1e-12)
    assert E[0].real == pytest.approx(-math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((np.eye(5), np.ones((5, 1)), np.eye(4), np.eye(1)), "Q: expected (5, 5) but found (4, 4)"),
        ((np.eye(5), np.ones((4, 1)), np.eye(5), np.eye(1)), "B: expected (5, 1) but found (4, 1)"),
        ((np.eye(5), np.ones((5, 2)), np.eye(5), np.eye(1)), "R: expected (2, 2) but found (1, 1)"),
        ((np.ones((5, 4)), np.ones((5, 1)), np.eye(5), np.eye(1)), "A: expected (5, 5)"),
    ],
)
def test_shape_errors(args, message):
    with pytest.raises(ValueError) as info:
        lqr(*args)
    assert message in str(info.value)


def test_unstabilisable_system_is_a_value_error():
    # an unstable mode that the input cannot reach
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(ValueError, match="LQR design failed"):
        lqr(A, B, np.eye(2), np.eye(1))


def test_design_accepts_full_weight_matrix():
    K_diag = design(Params.table1(), TABLE1_Q)
    K_full = design(Params.table1(), np.diag(TABLE1_Q))
    np.testing.assert_allclose(K_diag, K_full, rtol=1e-14)
    with pytest.raises(ValueError, match=r"expected \(5, 5\) but found \(4, 4\)"):
        design(Params.table1(), np.eye(4))


@pytest.mark.parametrize("kind", ["pi", "torque_feedback"])
def test_baseline_default_gains_are_stable_on_the_reduced_model(kind):
    p = Params.table1()
    K = ControllerConfig(kind=kind).equivalent_gains(p)
    eig = closed_loop_eigenvalues(p, K)
    assert np.all(eig.real < 0), eig


def test_torque_feedback_damps_the_drillstring_mode_more_than_pi():
    # the point of "soft torque": the PI speed loop leaves the torsional mode nearly undamped
    p = Params.table1()
    pi_k = ControllerConfig(kind="pi", **PI_DEFAULTS).equivalent_gains(p)
    tf_k = ControllerConfig(kind="torque_feedback", **TORQUE_FEEDBACK_DEFAULTS).equivalent_gains(p)

    def torsional_damping(gains):
        eig = closed_loop_eigenvalues(p, gains)
        mode = eig[np.argmin(np.abs(np.abs(eig.imag) - 1.2))]
        return -mode.real / abs(mode)

    assert torsional_damping(pi_k) < 0.01
    assert torsional_damping(tf_k) > 3 * torsional_damping(pi_k)


@settings(max_examples=50, deadline=None)
@given(
    q=st.tuples(*(st.floats(1e-3, 1e3) for _ in range(5))),
    r=st.floats(1e-2, 1e2),
)
def test_integral_gain_is_sqrt_q22_over_r(q, r):
    # Nothing in the reduced model depends on z2 = phi_rt - omega_d t (column 2 of A is zero),
    # so the (2, 2) entry of the Riccati equation reads (B^T S)_2^2 / r = q_2: K2 = sqrt(q2/r).
    # Hence Table 1's K2 = 10 pins the weights of docs/model.md q2 = 100, r = 1.
    K = design(Params.table1(), q, r)
    assert K[1] == pytest.approx(math.sqrt(q[1] / r), rel=1e-6)


# --- issue 21: a weight that is not a quadratic cost is an error, not a "gain" ------------------


@pytest.mark.parametrize(
    ("q", "r", "error", "match"),
    [
        ((-1.0, 1.0, 1.0, 1.0, 1.0), 1.0, ValueError,
         r"^Q must be positive semi-definite \(diagonal: every entry >= 0\): its smallest"
         r" eigenvalue is -1$"),
        (np.triu(np.ones((5, 5))), 1.0, ValueError, r"^Q must be symmetric: the largest"),
        ((50.0, 100.0, 75.0, 300.0, math.nan), 1.0, ValueError, r"^q must be finite"),
        ((50.0, 100.0, 75.0, 300.0, 1e-4), 0.0, ValueError, r"^R must be positive definite"),
        ((50.0, 100.0, 75.0, 300.0, 1e-4), -1.0, ValueError, r"^R must be positive definite"),
        ((50.0, 100.0, 75.0, 300.0, 1e-4), "1", TypeError, r"^r must be a number"),
        ((50.0, 100.0, 75.0, 300.0, 1e-4), 1 + 1j, TypeError, r"^r must be a number"),
        (("50", 100.0, 75.0, 300.0, 1e-4), 1.0, TypeError, r"^q must be real numbers"),
    ],
)
def test_a_weight_that_is_not_a_cost_is_refused(q, r, error, match):
    # main: Q with a negative weight and r = "1" returned gains; the others were messages of
    # the Riccati solver that did not name the weight
    with pytest.raises(error, match=match) as info:
        design(Params.table1(), q, r)
    assert "\n" not in str(info.value)


def test_a_zero_weight_is_still_a_cost():
    # positive semi-definite is enough for Q (the check is not stricter than the theory)
    k = design(Params.table1(), (50.0, 100.0, 75.0, 300.0, 0.0))
    assert np.all(closed_loop_eigenvalues(Params.table1(), k).real < 0)
    assert not np.allclose(k, design_table1())  # the weight on I is part of the design
