"""The numba peer: the whole hybrid simulation inside ``@njit`` code -- the fastest thing a
speed-minded Python user would write instead of the project.

* Dormand-Prince 5(4) with FSAL and Hairer's step control as in ``dopri5.f``: PI ("Lund")
  control with beta = 0.04, safety 0.9, step ratio in [0.2, 10], no growth right after a
  rejection, Hairer's initial step (``HINIT``, one extra evaluation), the last step stretched
  to land on ``t_end`` (factor 1.01), RMS error norm with ``atol + rtol max(|y0|, |y1|)``;
* the 4th-order dense output of ``dopri5.f`` (``CONTD5``), used for the 1 ms output grid and the
  event roots;
* events: sign change (in the event's direction) between the ends of each accepted step,
  root refined by the Illinois variant of regula falsi on the interpolant to
  ``1e-12 + 4 eps |t|`` (the state taken just past the crossing); jumps applied there; the bit
  event keeps the step size (kink only, derivative refreshed), wall events re-choose it by
  ``HINIT`` (state jumped) -- the same policy as the project's integrator;
* the same model, modes and impact map as :mod:`model_numpy` (and the Rust model): parameters
  come from :class:`model_numpy.Model` as one float array.

The summary is computed inside compiled code too. :func:`warm_up` compiles everything; call it
before timing.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from numba import njit

# The peers are top-level modules of benches/peers (one import name, so numba's cache holds).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_numpy as mn  # noqa: E402

# Parameter array layout.
(P_E0, P_S0, P_NB, P_KC, P_ALPHA1, P_ALPHA2, P_LEVER, P_TOBCUT, P_K0, P_KTOB, P_KWOB, P_CH,
 P_MLAT, P_J, P_KT, P_CV, P_CRT, P_NKM, P_JDRIVE, P_RM, P_LM, P_CA, P_KA, P_MA, P_FBAR,
 P_OMEGA, P_CLEAR, P_RCOL, P_MUW, P_BETA, P_REST, P_STICKING, P_CHWIN, P_VSTICK,
 P_CHN, P_INVJ, P_INVMLAT, P_INVJDRIVE, P_INVLM, P_INVMA) = range(40)
N_PARAMS = 40

FREE, ROLLING, SLIDING = mn.FREE, mn.ROLLING, mn.SLIDING
X, XD, Y, YD, PHI, PHID, PHIRT, PHIRTD, CUR, AX, AXD = range(11)

# Dormand-Prince 5(4) tableau, error weights and dense-output weights (dopri5.f).
C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63, A64, A65 = (9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0,
                           -5103.0 / 18656.0)
A71, A73, A74, A75, A76 = (35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0,
                           11.0 / 84.0)
E1, E3, E4, E5, E6, E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0,
                          22.0 / 525.0, -1.0 / 40.0)
D1, D3, D4, D5, D6, D7 = (-12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0,
                          -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0,
                          -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0)

SAFETY = 0.9  # safety factor on the optimal step
FAC1 = 0.2  # smallest step ratio
FAC2 = 10.0  # largest step ratio
BETA = 0.04  # PI weight of the previous error (Lund stabilisation)
EXPO1 = 0.2 - BETA * 0.75
MIN_ERR_OLD = 1e-4
LN_MIN_ERR_OLD = math.log(MIN_ERR_OLD)
ERR_OLD_BETA0 = math.exp(BETA * LN_MIN_ERR_OLD)
UROUND = 2.3e-16
EVENT_TOL = 1e-12
EPS = 2.220446049250313e-16
MAX_ROOT_ITER = 200
INSIDE = mn.INSIDE  # restart this far (relative) inside the wall

#: Compiled with IEEE semantics for division (no Python ZeroDivisionError checks); the GIL is
#: released inside, so a thread pool runs cases in parallel (benches/bench_ensemble.py).
jit = njit(cache=True, error_model="numpy", nogil=True)


def params_array(m: mn.Model) -> np.ndarray:
    """The model's constants as the float array the compiled code reads."""
    p = np.zeros(N_PARAMS)
    p[P_E0], p[P_S0], p[P_NB], p[P_KC] = m.e_0, m.s_0, m.n_b, m.k_c
    p[P_ALPHA1], p[P_ALPHA2], p[P_LEVER], p[P_TOBCUT] = (m.alpha_1, m.alpha_2, m.friction_lever,
                                                        m.tob_cutting)
    p[P_K0], p[P_KTOB], p[P_KWOB], p[P_CH] = m.k_0, m.k_tob, m.k_wob, m.c_h
    p[P_MLAT], p[P_J], p[P_KT], p[P_CV], p[P_CRT] = m.m_lat, m.j, m.k_t, m.c_v, m.c_rt
    p[P_NKM], p[P_JDRIVE], p[P_RM], p[P_LM] = m.n_k_m, m.j_drive, m.r_m, m.l_m
    p[P_CA], p[P_KA], p[P_MA], p[P_FBAR] = m.c_a, m.k_a, m.m_a, m.f_bar
    p[P_OMEGA], p[P_CLEAR], p[P_RCOL], p[P_MUW] = m.omega_d, m.clearance, m.r_collar, m.mu_w
    p[P_BETA], p[P_REST], p[P_STICKING] = m.baumgarte, m.restitution, m.sticking_velocity
    p[P_CHWIN], p[P_VSTICK], p[P_CHN] = m.chatter_window, m.stick_velocity, m.chatter_impacts
    p[P_INVJ], p[P_INVMLAT], p[P_INVJDRIVE] = m.inv_j, m.inv_m_lat, m.inv_j_drive
    p[P_INVLM], p[P_INVMA] = m.inv_l_m, m.inv_m_a
    return p


@jit
def voltage(p, ctrl, gains, t, y):
    open_loop = p[P_NKM] * p[P_OMEGA]
    if ctrl == 0:
        return open_loop
    w = p[P_OMEGA]
    return (open_loop - gains[0] * (y[PHI] - y[PHIRT]) - gains[1] * (y[PHIRT] - w * t)
            - gains[2] * (y[PHIRTD] - w) - gains[3] * (y[PHID] - w) - gains[4] * y[CUR])


@jit
def solve3(a00, a01, a02, a10, a11, a12, a20, a21, a22, b0, b1, b2):
    """Cramer's rule for a 3x3 system."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    x0 = (b0 * c00 + a01 * (a12 * b2 - b1 * a22) + a02 * (b1 * a21 - a11 * b2)) / det
    x1 = (a00 * (b1 * a22 - a12 * b2) + b0 * c01 + a02 * (a10 * b2 - b1 * a20)) / det
    x2 = (a00 * (a11 * b2 - b1 * a21) + a01 * (b1 * a20 - a10 * b2) + b0 * c02) / det
    return x0, x1, x2


@jit
def rates(p, ctrl, gains, t, y, mode, direction, dy):
    """Eqs. 1-6 into ``dy``; returns (wob, tob, f_r, f_theta)."""
    x, xd, yy, yd = y[X], y[XD], y[Y], y[YD]
    phi, phid, phirt, phirtd = y[PHI], y[PHID], y[PHIRT], y[PHIRTD]
    cur, ax, axd = y[CUR], y[AX], y[AXD]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    e0 = p[P_E0]
    if p[P_NB] == 1.0:
        s = p[P_S0] * sphi
    else:
        s = p[P_S0] * math.sin(p[P_NB] * phi)
    pen = ax - s
    wob = 0.0
    tob = 0.0
    if pen > 0.0:
        wob = p[P_KC] * pen
        speed = math.tanh(phid) + p[P_ALPHA1] * phid / (1.0 + p[P_ALPHA2] * phid * phid)
        tob = wob * (p[P_LEVER] * speed + p[P_TOBCUT])
    k = p[P_K0] - tob * p[P_KTOB] - wob * p[P_KWOB]
    chv = p[P_CH] * math.sqrt(xd * xd + yd * yd)
    ml = p[P_MLAT]
    me0 = ml * e0
    w2 = phid * phid
    a_x = -k * x - chv * xd + me0 * w2 * cphi
    a_y = -k * yy - chv * yd + me0 * w2 * sphi
    a_phi = (-p[P_KT] * (phi - phirt) - p[P_CV] * phid - chv * e0 * (xd * sphi - yd * cphi)
             - tob - k * e0 * (x * sphi - yy * cphi))
    f_r = 0.0
    f_t = 0.0
    if mode == FREE:
        phidd = a_phi * p[P_INVJ]
        xdd = (a_x + me0 * sphi * phidd) * p[P_INVMLAT]
        ydd = (a_y - me0 * cphi * phidd) * p[P_INVMLAT]
    else:
        r = math.sqrt(x * x + yy * yy)
        ct = x / r
        st = yy / r
        rd = xd * ct + yd * st
        vt = -xd * st + yd * ct
        vs = vt + p[P_RCOL] * phid
        sn = sphi * ct - cphi * st
        co = cphi * ct + sphi * st
        a_r_known = a_x * ct + a_y * st
        a_t_known = -a_x * st + a_y * ct
        beta = p[P_BETA]
        rdd = -2.0 * beta * rd - beta * beta * (r - p[P_CLEAR])
        acc_r = rdd - vt * vt / r
        rd_thd = rd * vt / r
        lever = p[P_RCOL] - e0 * co
        if mode == SLIDING:
            mus = p[P_MUW] * direction
            phidd, acc_t, f_r = solve3(-me0 * sn, 0.0, 1.0, me0 * co, ml, mus,
                                       p[P_J], 0.0, e0 * sn + mus * lever,
                                       a_r_known - ml * acc_r, a_t_known, a_phi)
            f_t = -mus * f_r
        else:
            phidd, f_r, f_t = solve3(-me0 * sn, 1.0, 0.0, -ml * lever, 0.0, -1.0,
                                     p[P_J], e0 * sn, -lever,
                                     a_r_known - ml * acc_r,
                                     a_t_known - ml * (rd_thd - beta * vs), a_phi)
            acc_t = rd_thd - p[P_RCOL] * phidd - beta * vs
        xdd = acc_r * ct - acc_t * st
        ydd = acc_r * st + acc_t * ct
    v_c = voltage(p, ctrl, gains, t, y)
    dy[X] = xd
    dy[XD] = xdd
    dy[Y] = yd
    dy[YD] = ydd
    dy[PHI] = phid
    dy[PHID] = phidd
    dy[PHIRT] = phirtd
    dy[PHIRTD] = (-p[P_KT] * (phirt - phi) - p[P_CRT] * phirtd + p[P_NKM] * cur) * p[P_INVJDRIVE]
    dy[CUR] = (v_c - p[P_RM] * cur - p[P_NKM] * phirtd) * p[P_INVLM]
    dy[AX] = axd
    dy[AXD] = (-p[P_CA] * axd - p[P_KA] * ax - wob + p[P_FBAR]) * p[P_INVMA]
    return wob, tob, f_r, f_t


# --- wall geometry and impact map ----------------------------------------------------------


@jit
def polar(y):
    x, yy = y[X], y[Y]
    r = math.sqrt(x * x + yy * yy)
    if r > 0.0:
        ct, st = x / r, yy / r
    else:
        ct, st = 1.0, 0.0
    sphi, cphi = math.sin(y[PHI]), math.cos(y[PHI])
    return (r, ct, st, y[XD] * ct + y[YD] * st, -y[XD] * st + y[YD] * ct,
            sphi * ct - cphi * st, cphi * ct + sphi * st)


@jit
def kinetic(p, y):
    e0 = p[P_E0]
    w = y[PHID]
    gx = y[XD] - e0 * w * math.sin(y[PHI])
    gy = y[YD] + e0 * w * math.cos(y[PHI])
    return 0.5 * p[P_MLAT] * (gx * gx + gy * gy) + 0.5 * p[P_J] * w * w


@jit
def project_to_radius(y, radius):
    r = math.sqrt(y[X] * y[X] + y[Y] * y[Y])
    if r > 0.0:
        y[X] *= radius / r
        y[Y] *= radius / r
    else:
        y[X] = radius


@jit
def remove_radial_velocity(y):
    q = polar(y)
    y[XD] = -q[4] * q[2]
    y[YD] = q[4] * q[1]


@jit
def rolling_jumps(p, sn, co, rd, vs, e):
    e0, ml = p[P_E0], p[P_MLAT]
    lever = p[P_RCOL] - e0 * co
    drd = -(1.0 + e) * rd
    return solve3(-ml * e0 * sn, 1.0, 0.0, -ml * lever, 0.0, -1.0, p[P_J], e0 * sn, -lever,
                  -ml * drd, ml * vs, 0.0)


@jit
def sliding_jumps(p, sn, co, rd, e, mu_sigma):
    e0, ml = p[P_E0], p[P_MLAT]
    lever = p[P_RCOL] - e0 * co
    drd = -(1.0 + e) * rd
    return solve3(-ml * e0 * sn, 0.0, 1.0, ml * e0 * co, ml, mu_sigma,
                  p[P_J], 0.0, e0 * sn + mu_sigma * lever, -ml * drd, 0.0, 0.0)


@jit
def apply_jump(y0, ct, st, rd, vt, e, dphi, dvt, z):
    z[:] = y0
    rdn = -e * rd
    vtn = vt + dvt
    z[XD] = rdn * ct - vtn * st
    z[YD] = rdn * st + vtn * ct
    z[PHID] = y0[PHID] + dphi


@jit
def impact(p, y, e):
    """Impact map of Eqs. 15-17 (as wall.rs), in place."""
    _, ct, st, rd, vt, sn, co = polar(y)
    rc = p[P_RCOL]
    vs = vt + rc * y[PHID]
    ke0 = kinetic(p, y)
    tol = 1e-12 * max(ke0, 2.2250738585072014e-308)
    y0 = y.copy()
    z = np.empty(11)
    dphi, pr, pt = rolling_jumps(p, sn, co, rd, vs, e)
    apply_jump(y0, ct, st, rd, vt, e, dphi, -vs - rc * dphi, z)
    ke1 = kinetic(p, z)
    if ke1 > ke0 + tol:
        d0, _, _ = rolling_jumps(p, sn, co, rd, vs, 0.0)
        apply_jump(y0, ct, st, rd, vt, 0.0, d0, -vs - rc * d0, z)
        k0 = kinetic(p, z)
        d1, _, _ = rolling_jumps(p, sn, co, rd, vs, 1.0)
        apply_jump(y0, ct, st, rd, vt, 1.0, d1, -vs - rc * d1, z)
        k1 = kinetic(p, z)
        ratio = min(max((ke0 - k0) / (k1 - k0), 0.0), 1.0) if k1 > k0 else 0.0
        eu = min(math.sqrt(ratio), e) * (1.0 - 1e-12)
        dphi, pr, pt = rolling_jumps(p, sn, co, rd, vs, eu)
        apply_jump(y0, ct, st, rd, vt, eu, dphi, -vs - rc * dphi, z)
        ke1 = kinetic(p, z)
    if pr >= 0.0 and abs(pt) <= p[P_MUW] * pr * (1.0 + 1e-12) and ke1 <= ke0 + tol:
        y[:] = z
        return
    if vs != 0.0:
        sigma = math.copysign(1.0, vs)
    else:
        sigma = -math.copysign(1.0, pt)
    mu_sigma = p[P_MUW] * sigma
    for _ in range(2):
        dphi, dvt, pr = sliding_jumps(p, sn, co, rd, e, mu_sigma)
        apply_jump(y0, ct, st, rd, vt, e, dphi, dvt, z)
        if kinetic(p, z) <= ke0 + tol or mu_sigma == 0.0:
            y[:] = z
            return
        mu_sigma = 0.0
    apply_jump(y0, ct, st, rd, vt, e, 0.0, 0.0, z)
    y[:] = z


@jit
def choose_contact(p, ctrl, gains, t, y, v_stick, dy):
    """(mode, direction) of sustained contact, or mode -1 if the wall would have to pull."""
    q = polar(y)
    vs = q[4] + p[P_RCOL] * y[PHID]
    if abs(vs) > v_stick:
        d = math.copysign(1.0, vs)
        f_r = rates(p, ctrl, gains, t, y, SLIDING, d, dy)[2]
        if f_r > 0.0:
            return SLIDING, d
        return -1, 1.0
    _, _, f_r, f_t = rates(p, ctrl, gains, t, y, ROLLING, 1.0, dy)
    if f_r > 0.0 and abs(f_t) < p[P_MUW] * f_r:
        return ROLLING, 1.0
    if f_t != 0.0:
        d = -math.copysign(1.0, f_t)
    elif vs != 0.0:
        d = math.copysign(1.0, vs)
    else:
        d = 1.0
    if rates(p, ctrl, gains, t, y, SLIDING, d, dy)[2] > 0.0:
        return SLIDING, d
    if rates(p, ctrl, gains, t, y, SLIDING, -d, dy)[2] > 0.0:
        return SLIDING, -d
    return -1, 1.0


# --- events ---------------------------------------------------------------------------------


@jit
def event_values(p, ctrl, gains, t, y, mode, direction, g, dy):
    """g[0] bit contact, g[1] wall (free) / normal force (contact), g[2] slip or stick."""
    g[0] = y[AX] - p[P_S0] * math.sin(p[P_NB] * y[PHI])
    c = p[P_CLEAR]
    if mode == FREE:
        g[1] = (y[X] * y[X] + y[Y] * y[Y] - c * c) / (2.0 * c)
        g[2] = 0.0
    else:
        _, _, f_r, f_t = rates(p, ctrl, gains, t, y, mode, direction, dy)
        g[1] = f_r
        if mode == ROLLING:
            g[2] = abs(f_t) - p[P_MUW] * f_r
        else:
            q = polar(y)
            g[2] = direction * (q[4] + p[P_RCOL] * y[PHID]) - p[P_VSTICK]


@jit
def admits(d, a, b):
    """Crossing in direction d (+1 rising, -1 falling, 0 inactive) from a to b."""
    if d > 0.0:
        return a < 0.0 and b >= 0.0
    if d < 0.0:
        return a > 0.0 and b <= 0.0
    return False


@jit
def dense_eval(r, t0, h, t, out):
    s = (t - t0) / h if h != 0.0 else 0.0
    s1 = 1.0 - s
    for i in range(11):
        out[i] = r[0, i] + (r[1, i] + (r[2, i] + (r[3, i] + r[4, i] * s1) * s) * s1) * s


@jit
def dense_to_row(r, t0, h, t, out, j):
    """The interpolant at t into row j of out."""
    s = (t - t0) / h if h != 0.0 else 0.0
    s1 = 1.0 - s
    for i in range(11):
        out[j, i] = r[0, i] + (r[1, i] + (r[2, i] + (r[3, i] + r[4, i] * s1) * s) * s1) * s


@jit
def refine(p, ctrl, gains, r, t0, h, i, a, b, fa, fb, mode, direction, g, yw, dy):
    """Illinois on the interpolant for event i in [a, b], fa on the pre-crossing side;
    returns the right end of the final bracket."""
    sa = 1.0 if fa > 0.0 else -1.0
    side = 0
    for _ in range(MAX_ROOT_ITER):
        if b - a <= EVENT_TOL + 4.0 * EPS * abs(b):
            break
        c = (a * fb - b * fa) / (fb - fa)
        if not (c > a and c < b):
            c = 0.5 * (a + b)
        dense_eval(r, t0, h, c, yw)
        event_values(p, ctrl, gains, c, yw, mode, direction, g, dy)
        fc = g[i]
        if sa * fc <= 0.0:
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return b


# --- the integrator -------------------------------------------------------------------------


@jit
def hinit(p, ctrl, gains, t, y, f0, mode, direction, rtol, atol, hmax, f1, yw):
    dnf = 0.0
    dny = 0.0
    for i in range(11):
        sk = atol + rtol * abs(y[i])
        dnf += (f0[i] / sk) ** 2
        dny += (y[i] / sk) ** 2
    if dnf <= 1e-10 or dny <= 1e-10:
        h = 1e-6
    else:
        h = math.sqrt(dny / dnf) * 0.01
    h = min(h, hmax)
    for i in range(11):
        yw[i] = y[i] + h * f0[i]
    rates(p, ctrl, gains, t + h, yw, mode, direction, f1)
    der2 = 0.0
    for i in range(11):
        sk = atol + rtol * abs(y[i])
        der2 += ((f1[i] - f0[i]) / sk) ** 2
    der2 = math.sqrt(der2) / h
    der12 = max(abs(der2), math.sqrt(dnf))
    if der12 <= 1e-15:
        h1 = max(1e-6, abs(h) * 1e-3)
    else:
        h1 = (0.01 / der12) ** (1.0 / 5.0)
    return min(100.0 * h, h1, hmax)


@jit
def simulate(p, ctrl, gains, y0, t_end, rtol, atol, max_step, grid, out, out_mode, stats):
    """Integrates from (0, y0) to t_end; fills out/out_mode on grid; stats = [n_rhs, n_acc,
    n_rej, n_events, n_impacts, n_lift_offs, status]."""
    n = 11
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    k5 = np.empty(n)
    k6 = np.empty(n)
    k7 = np.empty(n)
    y = y0.copy()
    y1 = np.empty(n)
    yw = np.empty(n)
    ye = np.empty(n)
    dy = np.empty(n)
    r = np.zeros((5, n))
    g_prev = np.empty(3)
    g_end = np.empty(3)
    g_work = np.empty(3)
    dirs = np.zeros(3)
    recent = np.zeros(int(p[P_CHN]))
    n_recent = 0
    n_chat = int(p[P_CHN])
    mode = FREE
    direction = 1.0
    n_rhs = 0
    n_acc = 0
    n_rej = 0
    n_events = 0
    n_impacts = 0
    n_lift = 0
    n_out = 0
    n_grid = grid.shape[0]

    t = 0.0
    rates(p, ctrl, gains, t, y, mode, direction, k1)
    n_rhs += 1
    h = hinit(p, ctrl, gains, t, y, k1, mode, direction, rtol, atol, min(max_step, t_end - t),
              k2, yw)
    n_rhs += 1
    err_old_beta = ERR_OLD_BETA0
    reject = False
    event_values(p, ctrl, gains, t, y, mode, direction, g_prev, dy)
    bit_on = g_prev[0] > 0.0

    while t < t_end:
        if 0.1 * abs(h) <= abs(t) * UROUND:
            stats[6] = -1
            break
        last = t + 1.01 * h - t_end > 0.0
        if last:
            h = t_end - t
        for i in range(n):
            yw[i] = y[i] + h * A21 * k1[i]
        rates(p, ctrl, gains, t + C2 * h, yw, mode, direction, k2)
        for i in range(n):
            yw[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i])
        rates(p, ctrl, gains, t + C3 * h, yw, mode, direction, k3)
        for i in range(n):
            yw[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])
        rates(p, ctrl, gains, t + C4 * h, yw, mode, direction, k4)
        for i in range(n):
            yw[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
        rates(p, ctrl, gains, t + C5 * h, yw, mode, direction, k5)
        for i in range(n):
            yw[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i]
                                + A65 * k5[i])
        rates(p, ctrl, gains, t + h, yw, mode, direction, k6)
        for i in range(n):
            y1[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i]
                                + A76 * k6[i])
        rates(p, ctrl, gains, t + h, y1, mode, direction, k7)
        n_rhs += 6
        err = 0.0
        for i in range(n):
            sk = atol + rtol * max(abs(y[i]), abs(y1[i]))
            e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i]
                     + E7 * k7[i]) / sk
            err += e * e
        err = math.sqrt(err / n)
        if not math.isfinite(err):
            h *= FAC1
            reject = True
            n_rej += 1
            continue
        if err > 1.0:
            h = h / min(1.0 / FAC1, math.exp(EXPO1 * math.log(err)) / SAFETY)
            reject = True
            if n_acc >= 1:
                n_rej += 1
            continue

        # Accepted.
        # One log and two exps instead of two pows (as the project's PiController).
        ln_err = math.log(err)
        fac = math.exp(EXPO1 * ln_err) / err_old_beta
        fac = max(1.0 / FAC2, min(1.0 / FAC1, fac / SAFETY))
        err_old_beta = math.exp(BETA * max(ln_err, LN_MIN_ERR_OLD))
        h_new = min(h / fac, max_step)
        if reject:
            h_new = min(h_new, h)
        reject = False
        n_acc += 1
        for i in range(n):
            ydiff = y1[i] - y[i]
            bspl = h * k1[i] - ydiff
            r[0, i] = y[i]
            r[1, i] = ydiff
            r[2, i] = bspl
            r[3, i] = ydiff - h * k7[i] - bspl
            r[4, i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i]
                           + D7 * k7[i])
        t0 = t
        t_new = t_end if last else t + h
        event_values(p, ctrl, gains, t_new, y1, mode, direction, g_end, dy)
        dirs[0] = -1.0 if bit_on else 1.0
        if mode == FREE:
            dirs[1] = 1.0
            dirs[2] = 0.0
        elif mode == ROLLING:
            dirs[1] = -1.0
            dirs[2] = 1.0
        else:
            dirs[1] = -1.0
            dirs[2] = -1.0
        t_ev = np.inf
        i_ev = -1
        for i in range(3):
            if admits(dirs[i], g_prev[i], g_end[i]):
                te = refine(p, ctrl, gains, r, t0, h, i, t0, t_new, g_prev[i], g_end[i], mode,
                            direction, g_work, yw, dy)
                if te < t_ev:
                    t_ev = te
                    i_ev = i
        if i_ev < 0:
            while n_out < n_grid and grid[n_out] <= t_new:
                dense_to_row(r, t0, h, grid[n_out], out, n_out)
                out_mode[n_out] = mode
                n_out += 1
            t = t_new
            y[:] = y1
            k1[:] = k7
            g_prev[:] = g_end
            h = h_new
            continue

        # Event at t_ev: outputs up to it, then the jump.
        while n_out < n_grid and grid[n_out] <= t_ev:
            dense_to_row(r, t0, h, grid[n_out], out, n_out)
            out_mode[n_out] = mode
            n_out += 1
        dense_eval(r, t0, h, t_ev, y)
        t = t_ev
        n_events += 1
        reset = True
        if i_ev == 0:
            if bit_on:
                n_lift += 1
            bit_on = not bit_on
            reset = False
        elif mode == FREE:
            # Collar reaches the wall.
            c = p[P_CLEAR]
            project_to_radius(y, c)
            approach = polar(y)[3]
            if n_recent == n_chat:
                for j in range(n_chat - 1):
                    recent[j] = recent[j + 1]
                n_recent -= 1
            recent[n_recent] = t
            n_recent += 1
            chatter = n_recent == n_chat and t - recent[0] <= p[P_CHWIN]
            done = False
            if approach < p[P_STICKING] or chatter:
                ye[:] = y
                impact(p, ye, 0.0)
                remove_radial_velocity(ye)
                new_mode, new_dir = choose_contact(p, ctrl, gains, t, ye, p[P_VSTICK], dy)
                if new_mode >= 0:
                    y[:] = ye
                    n_recent = 0
                    mode = new_mode
                    direction = new_dir
                    done = True
            if not done:
                impact(p, y, p[P_REST])
                project_to_radius(y, c * (1.0 - INSIDE))
            n_impacts += 1
        elif i_ev == 1:
            # Normal force vanished: leave the wall.
            project_to_radius(y, p[P_CLEAR] * (1.0 - INSIDE))
            if polar(y)[3] > 0.0:
                remove_radial_velocity(y)
            mode = FREE
            direction = 1.0
        elif mode == ROLLING:
            f_t = rates(p, ctrl, gains, t, y, ROLLING, 1.0, dy)[3]
            mode = SLIDING
            direction = -math.copysign(1.0, f_t) if f_t != 0.0 else 1.0
            reset = False
        else:
            new_mode, new_dir = choose_contact(p, ctrl, gains, t, y, 2.0 * p[P_VSTICK], dy)
            if new_mode >= 0:
                mode = new_mode
                direction = new_dir
                reset = False
            else:
                project_to_radius(y, p[P_CLEAR] * (1.0 - INSIDE))
                if polar(y)[3] > 0.0:
                    remove_radial_velocity(y)
                mode = FREE
                direction = 1.0
        if t_end - t <= 4.0 * EPS * t_end:
            while n_out < n_grid:
                out[n_out, :] = y
                out_mode[n_out] = mode
                n_out += 1
            break
        rates(p, ctrl, gains, t, y, mode, direction, k1)
        n_rhs += 1
        hmax = min(max_step, t_end - t)
        if reset:
            err_old_beta = ERR_OLD_BETA0
            h = hinit(p, ctrl, gains, t, y, k1, mode, direction, rtol, atol, hmax, k2, yw)
            n_rhs += 1
        else:
            h = min(h_new, hmax)
        event_values(p, ctrl, gains, t, y, mode, direction, g_prev, dy)

    stats[0] = n_rhs
    stats[1] = n_acc
    stats[2] = n_rej
    stats[3] = n_events
    stats[4] = n_impacts
    stats[5] = n_lift
    return n_out


@jit
def summarise(p, out, out_mode, n, summ):
    """Summary metrics of the outputs (as model_numpy.summarise), into summ[0..13]."""
    peak = -np.inf
    low = np.inf
    stick = 0
    off = 0
    lat = 0.0
    tt2 = 0.0
    ttmax = 0.0
    wob_half = 0.0
    w_half = 0.0
    dev = 0.0
    contact = 0
    half = n // 2
    for j in range(n):
        w = out[j, PHID]
        peak = max(peak, w)
        low = min(low, w)
        if abs(w) < 0.1:
            stick += 1
        pen = out[j, AX] - p[P_S0] * math.sin(p[P_NB] * out[j, PHI])
        wob = p[P_KC] * pen if pen >= 0.0 else 0.0
        if wob == 0.0:
            off += 1
        lat = max(lat, math.sqrt(out[j, X] ** 2 + out[j, Y] ** 2))
        tt = p[P_KT] * (out[j, PHIRT] - out[j, PHI])
        tt2 += tt * tt
        ttmax = max(ttmax, abs(tt))
        if j >= half:
            wob_half += wob
            w_half += w
        dev = max(dev, abs(out[j, PHIRTD] - p[P_OMEGA]))
        if out_mode[j] != FREE:
            contact += 1
    summ[0] = peak
    summ[1] = low
    summ[2] = stick / n
    summ[3] = off / n
    summ[4] = lat
    summ[5] = math.sqrt(tt2 / n)
    summ[6] = ttmax
    summ[7] = wob_half / max(n - half, 1)
    summ[8] = w_half / max(n - half, 1)
    summ[9] = dev
    summ[10] = contact / n


@jit
def run_compiled(p, ctrl, gains, y0, t_end, rtol, atol, max_step, grid, out, out_mode, stats,
                 summ):
    n = simulate(p, ctrl, gains, y0, t_end, rtol, atol, max_step, grid, out, out_mode, stats)
    summarise(p, out, out_mode, n, summ)
    return n


@jit
def rhs_loop(p, ctrl, gains, y, n_calls, dy):
    """n_calls free-flight RHS evaluations at slightly varying states (for ns/RHS)."""
    acc = 0.0
    for _ in range(n_calls):
        y[PHI] += 1e-7
        rates(p, ctrl, gains, 0.0, y, FREE, 1.0, dy)
        acc += dy[PHID]
    return acc


SUMMARY_KEYS = ("peak_bit_speed", "min_bit_speed", "stick_fraction", "off_bottom_fraction",
                "peak_lateral", "rms_top_torque", "peak_top_torque", "mean_wob_last_half",
                "mean_bit_speed_last_half", "max_table_speed_deviation",
                "wall_contact_fraction")


def run_numba(t_end: float = 30.0, rtol: float = 1e-6, atol: float = 1e-9,
              controller: str = "open_loop", max_step: float = 0.05, dt: float = 1e-3,
              **overrides: float) -> dict:
    """One run of the compiled peer; returns the same fields as ``scipy_peer.run_scipy``.
    ``overrides`` change Table 1 / contact settings by name (as :class:`model_numpy.Model`).

    ``wall_time`` covers the setup of the arrays and the compiled run (integration, outputs on
    the grid, summary), not the compilation (see :func:`warm_up`).
    """
    start = time.perf_counter()
    m = mn.Model(controller, **overrides)
    p = params_array(m)
    ctrl = 0 if controller == "open_loop" else 1
    gains = np.array(m.gains)
    grid = mn.output_times(t_end, dt)
    out = np.empty((len(grid), 11))
    out_mode = np.zeros(len(grid), dtype=np.int8)
    stats = np.zeros(7, dtype=np.int64)
    summ = np.zeros(11)
    n = run_compiled(p, ctrl, gains, m.initial_state(), t_end, rtol, atol, max_step, grid, out,
                     out_mode, stats, summ)
    wall = time.perf_counter() - start
    if stats[6] != 0 or n != len(grid):
        raise RuntimeError(f"numba peer failed (status {stats[6]}, {n} of {len(grid)} outputs)")
    summary = dict(zip(SUMMARY_KEYS, (float(v) for v in summ), strict=True))
    summary["n_impacts"] = int(stats[4])
    summary["n_lift_offs"] = int(stats[5])
    return {
        "impl": "numba DP5",
        "controller": controller,
        "wall_time": wall,
        "n_rhs": int(stats[0]),
        "n_accepted": int(stats[1]),
        "n_rejected": int(stats[2]),
        "n_events": int(stats[3]),
        "summary": summary,
        "t": grid,
        "states": out,
    }


def rhs_ns(n_calls: int = 2_000_000) -> float:
    """Nanoseconds per free-flight RHS evaluation (bit on bottom), compiled loop."""
    m = mn.Model("lqr")
    p = params_array(m)
    y = m.initial_state()
    dy = np.empty(11)
    gains = np.array(m.gains)
    rhs_loop(p, 1, gains, y.copy(), 10, dy)
    start = time.perf_counter()
    rhs_loop(p, 1, gains, y.copy(), n_calls, dy)
    return (time.perf_counter() - start) / n_calls * 1e9


def warm_up() -> None:
    """Compiles (or loads from the cache) every function with a short run of both cases."""
    run_numba(t_end=0.5, controller="open_loop")
    run_numba(t_end=0.5, controller="lqr")


if __name__ == "__main__":

    ctrl_name = sys.argv[1] if len(sys.argv) > 1 else "open_loop"
    t_c = time.perf_counter()
    warm_up()
    print(f"compile/warm-up {time.perf_counter() - t_c:.1f} s")
    res = min((run_numba(controller=ctrl_name) for _ in range(5)), key=lambda d: d["wall_time"])
    for key, value in res.items():
        if key not in ("t", "states", "summary"):
            print(f"{key:12s} {value}")
    for key, value in res["summary"].items():
        print(f"  {key:28s} {value:.6g}")
    print(f"RHS {rhs_ns():.1f} ns")
