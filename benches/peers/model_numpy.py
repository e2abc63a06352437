"""The drillstring model in plain numpy/python: what a scipy user would write.

An independent implementation of the project's model (``crates/drillcore/src/model``), kept to
the Rust conventions so that summaries can be compared:

* internal state ``y = [X, Xd, Y, Yd, phi, phid, phi_rt, phid_rt, I, x, xd]`` (lateral motion of
  the collar centre in Cartesian coordinates, ``X = r cos(theta)``, ``Y = r sin(theta)``);
* Table 1 parameters with nu = 0.3, wall restitution e = 0.5 and wall friction mu_w = 0.3;
  Appendix A lumped values; TOB ``T = F [mu f(phid) r_h + zeta sqrt(r_h delta_c)]`` (the
  radius-scaled reading of docs/model.md); the elastic moment ``k e_0 (X sin phi - Y cos phi)``
  in Eq. 3 (the Rust default ``elastic_moment = true``);
* wall contact modes as in ``rhs.rs``/``wall.rs``/``simulate.rs``: free flight with impacts
  (Eqs. 15-17, restitution on the radial velocity, rolling if the tangential impulse lies in
  the friction cone, else sliding), and -- after chattering impacts (8 within 50 ms) or an
  approach slower than 1 mm/s -- sustained rolling or sliding contact held by constraint
  forces (Baumgarte rate 20 1/s) until the normal force vanishes.

Everything here is scalar python with :mod:`math`; the 3x3 contact systems use
:func:`numpy.linalg.solve`.
"""

from __future__ import annotations

import math

import numpy as np

# Internal state indices.
X, XD, Y, YD, PHI, PHID, PHIRT, PHIRTD, CUR, AX, AXD = range(11)

#: Wall contact modes (codes as in the Rust ``ContactMode``).
FREE, ROLLING, SLIDING = 0, 1, 2

#: Table 1 LQR gains K_1..K_5 of Eq. 21.
TABLE1_GAINS = (-20.0, 10.0, 1.6, 5.7, 0.013)

#: Bit speed below which the bit counts as stuck (Rust ``STICK_SPEED``), rad/s.
STICK_SPEED = 0.1

#: Relative distance inside the wall at which free flight restarts (simulate.rs ``INSIDE``).
INSIDE = 1e-9

#: Relative tolerances of the impact map (round-off), as in ``wall.rs``.
ENERGY_RTOL = 1e-12
CONE_RTOL = 1e-12

TABLE1 = {
    "young_modulus": 210e9,
    "poisson_ratio": 0.3,
    "rho": 7850.0,
    "d_o": 0.2286,
    "d_i": 0.0762,
    "e_0": 0.0127,
    "l_1": 19.81,
    "l_2": 200.0,
    "l_3": 2000.0,
    "dbar_o": 0.127,
    "dbar_i": 0.095,
    "c_a": 4000.0,
    "rho_f": 1500.0,
    "drag_coefficient": 1.0,
    "added_mass_coefficient": 1.7,
    "mu_f": 0.2,
    "d_h": 0.4286,
    "j_rt": 930.0,
    "j_m": 23.0,
    "c_rt": 0.0,
    "n": 7.2,
    "r_m": 0.01,
    "l_m": 0.005,
    "k_m": 6.0,
    "f_0": 1e5,
    "k_c": 2.5e7,
    "s_0": 0.001,
    "mu": 0.3,
    "zeta": 0.1,
    "alpha_1": 2.0,
    "alpha_2": 1.0,
    "c_1": 1.35e-8,
    "c_2": -1.9e-4,
    "n_b": 1.0,
    "omega_d": 11.6,
    "restitution": 0.5,
    "mu_w": 0.3,
}

#: Rigid-wall contact settings (Rust ``ContactOptions::default``).
CONTACT = {
    "sticking_velocity": 1e-3,
    "chatter_impacts": 8,
    "chatter_window": 0.05,
    "baumgarte": 20.0,
    "stick_velocity": 1e-6,
}


class Model:
    """Table 1 parameters, Appendix A lumped values and the controller, as attributes."""

    def __init__(self, controller: str = "open_loop", gains=TABLE1_GAINS, r0: float = 1e-3,
                 **overrides: float) -> None:
        if controller not in ("open_loop", "lqr"):
            raise ValueError(f"controller must be 'open_loop' or 'lqr', not {controller!r}")
        p = dict(TABLE1)
        c = dict(CONTACT)
        for key, value in overrides.items():
            if key in p:
                p[key] = float(value)
            elif key in c:
                c[key] = value
            else:
                raise KeyError(f"unknown parameter {key!r}")
        self.__dict__.update(p)
        self.__dict__.update(c)
        self.controller = controller
        self.gains = tuple(float(k) for k in gains)
        self.r0 = float(r0)
        pi = math.pi
        self.i_a = pi * (self.d_o**4 - self.d_i**4) / 64.0
        self.i_p = pi * (self.dbar_o**4 - self.dbar_i**4) / 32.0
        self.shear_modulus = self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))
        self.j = 2.0 * self.rho * self.i_a * self.l_2 + self.rho * self.i_p * self.l_3 / 3.0
        self.m = self.rho * pi * (self.d_o**2 - self.d_i**2) * self.l_1 / 8.0
        self.m_f = (pi * self.rho_f * (self.d_i**2 + self.added_mass_coefficient * self.d_o**2)
                    * self.l_1 / 8.0)
        self.m_lat = self.m + self.m_f
        self.k_0 = self.young_modulus * self.i_a * pi**4 / (2.0 * self.l_1**3)
        self.k_tob = pi**3 / (2.0 * self.l_1**2)
        self.k_wob = pi**2 / (2.0 * self.l_1)
        self.k_t = self.shear_modulus * self.i_p / self.l_3
        self.c_h = 2.0 / (3.0 * pi) * self.rho_f * self.drag_coefficient * self.d_o * self.l_1
        self.c_v = pi * self.mu_f * self.d_o**3 * self.l_2 / (2.0 * (self.d_h - self.d_o))
        pipe_area = pi * (self.dbar_o**2 - self.dbar_i**2)
        self.m_a = 2.0 * (self.m + self.m_f) + self.rho * pipe_area * self.l_3 / 12.0
        self.k_a = self.young_modulus * pipe_area / (4.0 * self.l_3)
        self.clearance = 0.5 * (self.d_h - self.d_o)
        self.r_collar = 0.5 * self.d_o
        self.r_h = 0.5 * self.d_h
        self.rop = self.c_1 * self.f_0 * math.sqrt(self.omega_d) + self.c_2
        self.delta_c = 2.0 * pi * self.rop / self.omega_d
        self.tob_cutting = self.zeta * math.sqrt(max(self.r_h * self.delta_c, 0.0))
        self.friction_lever = self.mu * self.r_h
        self.j_drive = self.j_rt + self.n**2 * self.j_m
        # Reciprocals the right-hand side multiplies by (as the project's `model::Reciprocals`).
        self.inv_j, self.inv_m_lat = 1.0 / self.j, 1.0 / self.m_lat
        self.inv_j_drive, self.inv_l_m = 1.0 / self.j_drive, 1.0 / self.l_m
        self.inv_m_a = 1.0 / self.m_a
        self.n_k_m = self.n * self.k_m
        self.x0 = self.surface(0.0) + self.f_0 / self.k_c
        self.f_bar = self.k_a * self.x0 + self.f_0

    def surface(self, phi: float) -> float:
        """Formation surface s = s_0 sin(n_b phi), Eq. 10."""
        return self.s_0 * math.sin(self.n_b * phi)

    def initial_state(self) -> np.ndarray:
        """Rotating at omega_d in steady state off bottom, bit placed on bottom (WOB = F_0)."""
        y = np.zeros(11)
        y[X] = self.r0
        y[PHID] = self.omega_d
        y[PHIRT] = self.c_v * self.omega_d / self.k_t
        y[PHIRTD] = self.omega_d
        y[CUR] = (self.c_v + self.c_rt) * self.omega_d / self.n_k_m
        y[AX] = self.x0
        return y

    def voltage(self, t: float, y) -> float:
        """Motor voltage V_c, Eq. 21 (open loop: its first term only)."""
        open_loop = self.n_k_m * self.omega_d
        if self.controller == "open_loop":
            return open_loop
        k1, k2, k3, k4, k5 = self.gains
        w = self.omega_d
        return (open_loop - k1 * (y[PHI] - y[PHIRT]) - k2 * (y[PHIRT] - w * t)
                - k3 * (y[PHIRTD] - w) - k4 * (y[PHID] - w) - k5 * y[CUR])


def rates(m: Model, t: float, y, mode: int = FREE, direction: float = 1.0):
    """Right-hand side of Eqs. 1-6 in wall contact ``mode``.

    Returns ``(dy, wob, tob, f_r, f_theta)``; ``dy`` is a list of 11 floats.
    """
    x, xd, yy, yd = y[X], y[XD], y[Y], y[YD]
    phi, phid, phirt, phirtd = y[PHI], y[PHID], y[PHIRT], y[PHIRTD]
    cur, ax, axd = y[CUR], y[AX], y[AXD]
    sphi = math.sin(phi)
    cphi = math.cos(phi)

    # Bit (Eqs. 9-14).
    s = m.s_0 * (sphi if m.n_b == 1.0 else math.sin(m.n_b * phi))
    pen = ax - s
    if pen > 0.0:
        wob = m.k_c * pen
        speed = math.tanh(phid) + m.alpha_1 * phid / (1.0 + m.alpha_2 * phid * phid)
        tob = wob * (m.friction_lever * speed + m.tob_cutting)
    else:
        wob = 0.0
        tob = 0.0
    k = m.k_0 - tob * m.k_tob - wob * m.k_wob

    # Known generalised forces of Eqs. 1-3 (elastic moment included).
    chv = m.c_h * math.sqrt(xd * xd + yd * yd)
    me0 = m.m_lat * m.e_0
    w2 = phid * phid
    a_x = -k * x - chv * xd + me0 * w2 * cphi
    a_y = -k * yy - chv * yd + me0 * w2 * sphi
    a_phi = (-m.k_t * (phi - phirt) - m.c_v * phid - chv * m.e_0 * (xd * sphi - yd * cphi)
             - tob - k * m.e_0 * (x * sphi - yy * cphi))

    f_r = 0.0
    f_theta = 0.0
    if mode == FREE:
        phidd = a_phi * m.inv_j
        xdd = (a_x + me0 * sphi * phidd) * m.inv_m_lat
        ydd = (a_y - me0 * cphi * phidd) * m.inv_m_lat
    else:
        r = math.hypot(x, yy)
        ct, st = x / r, yy / r
        rd = xd * ct + yd * st
        vt = -xd * st + yd * ct
        vs = vt + m.r_collar * phid
        sn = sphi * ct - cphi * st
        co = cphi * ct + sphi * st
        a_r_known = a_x * ct + a_y * st
        a_t_known = -a_x * st + a_y * ct
        beta = m.baumgarte
        rdd = -2.0 * beta * rd - beta * beta * (r - m.clearance)
        acc_r = rdd - vt * vt / r
        rd_thd = rd * vt / r
        lever = m.r_collar - m.e_0 * co
        if mode == SLIDING:
            mus = m.mu_w * direction
            a = np.array([[-me0 * sn, 0.0, 1.0],
                          [me0 * co, m.m_lat, mus],
                          [m.j, 0.0, m.e_0 * sn + mus * lever]])
            b = np.array([a_r_known - m.m_lat * acc_r, a_t_known, a_phi])
            phidd, acc_t, f_r = np.linalg.solve(a, b)
            f_theta = -mus * f_r
        else:
            gamma = beta
            a = np.array([[-me0 * sn, 1.0, 0.0],
                          [-m.m_lat * lever, 0.0, -1.0],
                          [m.j, m.e_0 * sn, -lever]])
            b = np.array([a_r_known - m.m_lat * acc_r,
                          a_t_known - m.m_lat * (rd_thd - gamma * vs), a_phi])
            phidd, f_r, f_theta = np.linalg.solve(a, b)
            acc_t = rd_thd - m.r_collar * phidd - gamma * vs
        xdd = acc_r * ct - acc_t * st
        ydd = acc_r * st + acc_t * ct

    v_c = m.voltage(t, y)
    dy = [
        xd, xdd, yd, ydd, phid, phidd, phirtd,
        (-m.k_t * (phirt - phi) - m.c_rt * phirtd + m.n_k_m * cur) * m.inv_j_drive,
        (v_c - m.r_m * cur - m.n_k_m * phirtd) * m.inv_l_m,
        axd,
        (-m.c_a * axd - m.k_a * ax - wob + m.f_bar) * m.inv_m_a,
    ]
    return dy, wob, tob, float(f_r), float(f_theta)


def make_rhs(m: Model, mode: int = FREE, direction: float = 1.0):
    """``fun(t, y)`` for :func:`scipy.integrate.solve_ivp` in contact ``mode``."""

    def fun(t, y):
        return rates(m, t, y, mode, direction)[0]

    return fun


# --- collar/wall geometry and the impact map (wall.rs) -------------------------------------


def polar(y):
    """(r, cos theta, sin theta, r_dot, r theta_dot, sin(phi - theta), cos(phi - theta))."""
    x, yy = y[X], y[Y]
    r = math.hypot(x, yy)
    ct, st = (x / r, yy / r) if r > 0.0 else (1.0, 0.0)
    xd, yd = y[XD], y[YD]
    sphi, cphi = math.sin(y[PHI]), math.cos(y[PHI])
    return (r, ct, st, xd * ct + yd * st, -xd * st + yd * ct,
            sphi * ct - cphi * st, cphi * ct + sphi * st)


def collar_kinetic_energy(m: Model, y) -> float:
    e0 = m.e_0
    s, c = math.sin(y[PHI]), math.cos(y[PHI])
    w = y[PHID]
    gx = y[XD] - e0 * w * s
    gy = y[YD] + e0 * w * c
    return 0.5 * m.m_lat * (gx * gx + gy * gy) + 0.5 * m.j * w * w


def slip_velocity(m: Model, y) -> float:
    return polar(y)[4] + m.r_collar * y[PHID]


def radial_velocity(y) -> float:
    return polar(y)[3]


def project_to_radius(y, radius: float) -> None:
    r = math.hypot(y[X], y[Y])
    if r > 0.0:
        y[X] *= radius / r
        y[Y] *= radius / r
    else:
        y[X] = radius


def remove_radial_velocity(y) -> None:
    _, ct, st, _, vt, _, _ = polar(y)
    y[XD] = -vt * st
    y[YD] = vt * ct


def _rolling_jumps(m: Model, q, vs: float, e: float):
    _, _, _, rd, _, sn, co = q
    e0, ml = m.e_0, m.m_lat
    lever = m.r_collar - e0 * co
    drd = -(1.0 + e) * rd
    a = np.array([[-ml * e0 * sn, 1.0, 0.0], [-ml * lever, 0.0, -1.0], [m.j, e0 * sn, -lever]])
    return np.linalg.solve(a, np.array([-ml * drd, ml * vs, 0.0]))


def _sliding_jumps(m: Model, q, e: float, mu_sigma: float):
    _, _, _, rd, _, sn, co = q
    e0, ml = m.e_0, m.m_lat
    lever = m.r_collar - e0 * co
    drd = -(1.0 + e) * rd
    a = np.array([[-ml * e0 * sn, 0.0, 1.0], [ml * e0 * co, ml, mu_sigma],
                  [m.j, 0.0, e0 * sn + mu_sigma * lever]])
    return np.linalg.solve(a, np.array([-ml * drd, 0.0, 0.0]))


def impact(m: Model, y, e: float) -> np.ndarray:
    """The impact map of Eqs. 15-17 on ``y`` (on the wall, approaching); returns the new state.

    Rolling ansatz first (accepted inside the friction cone, restitution lowered if it would
    gain energy), else sliding against the slip (frictionless if that would gain energy).
    """
    q = polar(y)
    _, ct, st, rd, vt, _, _ = q
    phid = y[PHID]
    vs = vt + m.r_collar * phid
    ke0 = collar_kinetic_energy(m, y)
    tol = ENERGY_RTOL * max(ke0, 2.2250738585072014e-308)

    def apply(ee, dphi, dvt):
        z = np.array(y, dtype=float)
        rdn, vtn = -ee * rd, vt + dvt
        z[XD] = rdn * ct - vtn * st
        z[YD] = rdn * st + vtn * ct
        z[PHID] = phid + dphi
        return z

    sol = _rolling_jumps(m, q, vs, e)
    dphi, pr, pt = sol
    cand = apply(e, dphi, -vs - m.r_collar * dphi)
    ke1 = collar_kinetic_energy(m, cand)
    if ke1 > ke0 + tol:
        def at(ee):
            z = _rolling_jumps(m, q, vs, ee)
            c = apply(ee, z[0], -vs - m.r_collar * z[0])
            return collar_kinetic_energy(m, c), z, c

        k0, _, _ = at(0.0)
        k1, _, _ = at(1.0)
        ratio = min(max((ke0 - k0) / (k1 - k0), 0.0), 1.0) if k1 > k0 else 0.0
        e_used = min(math.sqrt(ratio), e) * (1.0 - 1e-12)
        ke1, z, cand = at(e_used)
        pr, pt = z[1], z[2]
    rolling_ptheta = pt
    if pr >= 0.0 and abs(pt) <= m.mu_w * pr * (1.0 + CONE_RTOL) and ke1 <= ke0 + tol:
        return cand

    sigma = math.copysign(1.0, vs) if vs != 0.0 else -math.copysign(1.0, rolling_ptheta)
    mu_sigma = m.mu_w * sigma
    for _ in range(2):
        z = _sliding_jumps(m, q, e, mu_sigma)
        cand = apply(e, z[0], z[1])
        if collar_kinetic_energy(m, cand) <= ke0 + tol or mu_sigma == 0.0:
            return cand
        mu_sigma = 0.0
    return apply(e, 0.0, 0.0)


def choose_contact(m: Model, t: float, y, v_stick: float):
    """Sustained-contact mode ``(mode, direction)`` for a collar on the wall, or ``None`` if
    the wall would have to pull (``choose_contact`` of wall.rs)."""
    mu = m.mu_w
    vs = slip_velocity(m, y)
    if abs(vs) > v_stick:
        direction = math.copysign(1.0, vs)
        f_r = rates(m, t, y, SLIDING, direction)[3]
        return (SLIDING, direction) if f_r > 0.0 else None
    _, _, _, f_r, f_theta = rates(m, t, y, ROLLING)
    if f_r > 0.0 and abs(f_theta) < mu * f_r:
        return (ROLLING, 1.0)
    if f_theta != 0.0:
        d = -math.copysign(1.0, f_theta)
    elif vs != 0.0:
        d = math.copysign(1.0, vs)
    else:
        d = 1.0
    for direction in (d, -d):
        if rates(m, t, y, SLIDING, direction)[3] > 0.0:
            return (SLIDING, direction)
    return None


# --- summary on the output grid (simulate.rs ``summarise``) --------------------------------


def summarise(m: Model, t, states, contact_mode, n_impacts: int, n_lift_offs: int) -> dict:
    """Summary metrics from the internal states (rows) on the output grid ``t``."""
    states = np.asarray(states)
    bit_speed = states[:, PHID]
    pen = states[:, AX] - m.s_0 * np.sin(m.n_b * states[:, PHI])
    wob = np.where(pen >= 0.0, m.k_c * pen, 0.0)
    top_torque = m.k_t * (states[:, PHIRT] - states[:, PHI])
    lateral = np.hypot(states[:, X], states[:, Y])
    n = len(t)
    half = n // 2
    return {
        "peak_bit_speed": float(bit_speed.max()),
        "min_bit_speed": float(bit_speed.min()),
        "stick_fraction": float(np.mean(np.abs(bit_speed) < STICK_SPEED)),
        "off_bottom_fraction": float(np.mean(wob == 0.0)),
        "n_impacts": int(n_impacts),
        "n_lift_offs": int(n_lift_offs),
        "peak_lateral": float(lateral.max()),
        "rms_top_torque": float(np.sqrt(np.mean(top_torque**2))),
        "peak_top_torque": float(np.abs(top_torque).max()),
        "mean_wob_last_half": float(wob[half:].mean()),
        "mean_bit_speed_last_half": float(bit_speed[half:].mean()),
        "max_table_speed_deviation": float(np.abs(states[:, PHIRTD] - m.omega_d).max()),
        "wall_contact_fraction": float(np.mean(np.asarray(contact_mode) != FREE)),
    }


def output_times(t_end: float, dt: float) -> np.ndarray:
    """0, dt, 2 dt, ... <= t_end (with t_end appended if off the grid), as in simulate.rs."""
    n = int(math.floor(t_end / dt + 1e-9))
    t = np.minimum(np.arange(n + 1) * dt, t_end)
    if t_end - t[-1] > 1e-9 * dt:
        t = np.append(t, t_end)
    return t
