"""Independent reference implementation of the model's right-hand side, Eqs. 1-14 of the paper,
in POLAR coordinates, for cross-checking the Rust core.

It is deliberately written straight from the paper (and the readings of docs/model.md) and
shares no code with the ``drillstring`` package: the lumped parameters of Appendix A are
derived here again from the raw Table 1 numbers. Only free flight is modelled (no wall
contact: F_r = F_theta = 0).

State order (public)::

    y = [r, dr, theta, dtheta, phi, dphi, phi_rt, dphi_rt, I, x, dx]

``y`` may be one state, shape (11,), or many states as columns, shape (11, N); the result has the
same shape. Polar coordinates are singular at r = 0 (Eq. 2 is divided by r): keep r > 0.

Conventions (the Rust model uses them):

- M = m + m_f; Eqs. 1 and 2 as printed, Eq. 2 divided by r for theta'';
- Eq. 3 with the drag moment read as c_h|v| dr e_0 sin(phi - theta) - c_h|v| r dtheta e_0
  cos(phi - theta), |v| = sqrt(dr^2 + r^2 dtheta^2), plus (``elastic_moment=True``) the moment of
  the elastic bending force about the mass centre, + k r e_0 sin(phi - theta) on the left-hand
  side; phi'' from Eq. 3 is then substituted into Eqs. 1-2;
- k = k(F, T) of (A.4) with the instantaneous WOB F and TOB T;
- WOB by Eq. 9 with s = s_0 sin(n_b phi) (Eq. 10);
- TOB T = F [mu f(dphi) r_h + zeta sqrt(r_h delta_c)] (``tob="radius_scaled"``) or
  T = F [mu f(dphi) + zeta sqrt(r_h delta_c)] (``tob="literal"``), f of Eq. 14, delta_c of
  Eq. 12 with the ROP of Eq. 13 (F_0 in N, ROP in m/s);
- Eqs. 4 and 5 with the given control voltage ``v_c``; Eq. 6 with Fbar = k_a x0 + F_0 (Eq. 8).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

#: Table 1 (SI units) plus the readings of docs/model.md (nu for G; restitution and wall friction
#: are not needed in free flight). Keys are the field names of the Rust/Python parameter structs.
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
    "f_0": 100e3,
    "k_c": 25000e3,
    "s_0": 0.001,
    "mu": 0.3,
    "zeta": 0.1,
    "alpha_1": 2.0,
    "alpha_2": 1.0,
    "c_1": 1.35e-8,
    "c_2": -1.9e-4,
    "n_b": 1.0,
    "omega_d": 11.6,
}

TOB_MODELS = ("radius_scaled", "literal")


def raw_parameters(params: object = None) -> dict[str, float]:
    """The raw Table 1 numbers as a dict: from a mapping, from any object with the same
    attribute names (such as ``drillstring.params.Params``), or Table 1 itself for ``None``."""
    if params is None:
        return dict(TABLE1)
    if isinstance(params, Mapping):
        raw = dict(TABLE1)
        raw.update({k: float(v) for k, v in params.items() if k in TABLE1})
        return raw
    return {k: float(getattr(params, k)) for k in TABLE1}


def lumped(params: object = None) -> dict[str, float]:
    """Appendix A from the raw numbers (written again here on purpose; see the module doc)."""
    p = raw_parameters(params)
    E, rho, rho_f = p["young_modulus"], p["rho"], p["rho_f"]
    d_o, d_i, l1, l2, l3 = p["d_o"], p["d_i"], p["l_1"], p["l_2"], p["l_3"]
    D_o, D_i = p["dbar_o"], p["dbar_i"]
    # section properties (docs/model.md): collar area moment, drill-pipe polar moment
    I_A = math.pi / 64.0 * (d_o**4 - d_i**4)
    I_p = math.pi / 32.0 * (D_o**4 - D_i**4)
    G = E / (2.0 * (1.0 + p["poisson_ratio"]))
    m = rho * math.pi * (d_o**2 - d_i**2) * l1 / 8.0  # (A.2)
    m_f = math.pi * rho_f * (d_i**2 + p["added_mass_coefficient"] * d_o**2) * l1 / 8.0  # (A.3)
    return {
        "J": 2.0 * rho * I_A * l2 + rho * I_p * l3 / 3.0,  # (A.1)
        "M": m + m_f,
        "EI_term": E * I_A * math.pi**4 / (2.0 * l1**3),  # first term of (A.4)
        "l_1": l1,
        "k_T": G * I_p / l3,  # (A.5)
        "c_h": 2.0 / (3.0 * math.pi) * rho_f * p["drag_coefficient"] * d_o * l1,  # (A.6)
        "c_v": math.pi * p["mu_f"] * d_o**3 * l2 / (2.0 * (p["d_h"] - d_o)),  # (A.7)
        "m_a": 2.0 * (m + m_f) + rho * math.pi * (D_o**2 - D_i**2) * l3 / 12.0,  # (A.8)
        "k_a": E * math.pi * (D_o**2 - D_i**2) / (4.0 * l3),  # (A.9)
        "J_d": p["j_rt"] + p["n"] ** 2 * p["j_m"],
        "r_h": p["d_h"] / 2.0,
        "ROP": p["c_1"] * p["f_0"] * math.sqrt(p["omega_d"]) + p["c_2"],  # Eq. 13
    }


def rhs(
    t: float,
    y: np.ndarray,
    params: object,
    v_c: float,
    x0: float,
    elastic_moment: bool = True,
    tob: str = "radius_scaled",
) -> np.ndarray:
    """dy/dt of the free-flight model (Eqs. 1-14), polar coordinates.

    Parameters
    ----------
    t : float
        Time, s (the model is autonomous; kept for the solve_ivp signature).
    y : ndarray, shape (11,) or (11, N)
        ``[r, dr, theta, dtheta, phi, dphi, phi_rt, dphi_rt, I, x, dx]``, r > 0.
    params : mapping, Params-like object or None
        Raw Table 1 numbers (``None``: Table 1).
    v_c : float
        Control voltage V_c, V (Eq. 5).
    x0 : float
        x(0) in Eq. 8, m: Fbar = k_a x0 + F_0.
    elastic_moment : bool
        Include + k r e_0 sin(phi - theta) on the left-hand side of Eq. 3.
    tob : {"radius_scaled", "literal"}
        Reading of Eq. 11.
    """
    if tob not in TOB_MODELS:
        raise ValueError(f"tob must be one of {TOB_MODELS}, got {tob!r}")
    p = raw_parameters(params)
    c = lumped(p)
    y = np.asarray(y, dtype=float)
    r, dr, th, dth, phi, dphi, phi_rt, dphi_rt, cur, x, dx = y
    e0, M, J = p["e_0"], c["M"], c["J"]

    # bit / formation, Eqs. 9-14
    s = p["s_0"] * np.sin(p["n_b"] * phi)  # Eq. 10
    F = np.where(x >= s, p["k_c"] * (x - s), 0.0)  # Eq. 9
    f = np.tanh(dphi) + p["alpha_1"] * dphi / (1.0 + p["alpha_2"] * dphi**2)  # Eq. 14
    delta_c = 2.0 * math.pi * c["ROP"] / p["omega_d"]  # Eq. 12
    friction = p["mu"] * f * (c["r_h"] if tob == "radius_scaled" else 1.0)
    T = F * (friction + p["zeta"] * math.sqrt(c["r_h"] * delta_c))  # Eq. 11

    # bending stiffness (A.4) at the instantaneous WOB and TOB
    l1 = c["l_1"]
    k = c["EI_term"] - T * math.pi**3 / (2.0 * l1**2) - F * math.pi**2 / (2.0 * l1)

    # hydrodynamic drag at the geometric centre
    v = np.sqrt(dr**2 + (r * dth) ** 2)
    ch_v = c["c_h"] * v
    sin_d, cos_d = np.sin(phi - th), np.cos(phi - th)

    # Eq. 3 (F_r = F_theta = 0), solved for phi''
    lhs = c["k_T"] * (phi - phi_rt) + c["c_v"] * dphi
    lhs = lhs + ch_v * dr * e0 * sin_d - ch_v * r * dth * e0 * cos_d
    if elastic_moment:
        lhs = lhs + k * r * e0 * sin_d
    ddphi = (-T - lhs) / J

    # Eq. 1: M (r'' - r theta'^2) + k r + c_h|v| r' = M e0 [phi'^2 cos + phi'' sin]
    ddr = r * dth**2 + e0 * (dphi**2 * cos_d + ddphi * sin_d) - (k * r + ch_v * dr) / M
    # Eq. 2: M (r theta'' + 2 r' theta') + c_h|v| r theta' = M e0 [phi'^2 sin - phi'' cos]
    ddth = (e0 * (dphi**2 * sin_d - ddphi * cos_d) - ch_v * r * dth / M - 2.0 * dr * dth) / r

    # Eq. 4 and Eq. 5
    table_torque = -c["k_T"] * (phi_rt - phi) - p["c_rt"] * dphi_rt + p["n"] * p["k_m"] * cur
    ddphi_rt = table_torque / c["J_d"]
    dcur = (v_c - p["r_m"] * cur - p["k_m"] * p["n"] * dphi_rt) / p["l_m"]

    # Eq. 6 with Eq. 8
    f_bar = c["k_a"] * x0 + p["f_0"]
    ddx = (-p["c_a"] * dx - c["k_a"] * x - F + f_bar) / c["m_a"]

    return np.array([dr, ddr, dth, ddth, dphi, ddphi, dphi_rt, ddphi_rt, dcur, dx, ddx])


def energy(y: np.ndarray, params: object, x0: float) -> np.ndarray:
    """Mechanical plus magnetic energy, J, for the conservative check.

    ``1/2 M |v_C|^2 + 1/2 J dphi^2 + 1/2 J_d dphi_rt^2 + 1/2 k_0 r^2 + 1/2 k_T (phi - phi_rt)^2
    + 1/2 L I^2 + 1/2 m_a dx^2 + 1/2 k_a x^2 - Fbar x``, where v_C is the velocity of the mass
    centre (geometric centre plus e_0 at angle phi). With no damping (c_h = c_v = c_rt = c_a =
    0, R_m = 0), no contact at the bit and V_c = 0 it is conserved by :func:`rhs` exactly when
    ``elastic_moment=True``.
    """
    p = raw_parameters(params)
    c = lumped(p)
    r, dr, th, dth, phi, dphi, phi_rt, dphi_rt, cur, x, dx = np.asarray(y, dtype=float)
    e0 = p["e_0"]
    vx = dr * np.cos(th) - r * dth * np.sin(th) - e0 * dphi * np.sin(phi)
    vy = dr * np.sin(th) + r * dth * np.cos(th) + e0 * dphi * np.cos(phi)
    f_bar = c["k_a"] * x0 + p["f_0"]
    return (
        0.5 * c["M"] * (vx**2 + vy**2)
        + 0.5 * c["J"] * dphi**2
        + 0.5 * c["J_d"] * dphi_rt**2
        + 0.5 * c["EI_term"] * r**2
        + 0.5 * c["k_T"] * (phi - phi_rt) ** 2
        + 0.5 * p["l_m"] * cur**2
        + 0.5 * c["m_a"] * dx**2
        + 0.5 * c["k_a"] * x**2
        - f_bar * x
    )


def conservation_residual(elastic_moment: bool = True, n: int = 2000, seed: int = 0) -> float:
    """Largest relative energy rate |dE/dt| / (|k_0 r dr| + |k_T (phi - phi_rt) dphi|) of the
    undamped, contact-free model over ``n`` random states (central difference along the flow).

    A self-check of the signs in :func:`rhs`: about 1e-7 (the difference error) with the elastic
    moment, of order 1 without it.
    """
    cons = dict(TABLE1, rho_f=0.0, mu_f=0.0, c_rt=0.0, c_a=0.0, r_m=0.0)
    rng = np.random.default_rng(seed)
    y = np.vstack(
        [
            rng.uniform(1e-3, 0.1, n),  # r
            rng.normal(0.0, 0.5, n),  # dr
            rng.uniform(-np.pi, np.pi, n),  # theta
            rng.normal(0.0, 5.0, n),  # dtheta
            rng.uniform(-10.0, 10.0, n),  # phi
            rng.normal(11.0, 5.0, n),  # dphi
            rng.uniform(-10.0, 10.0, n),  # phi_rt
            rng.normal(11.0, 2.0, n),  # dphi_rt
            rng.normal(0.0, 200.0, n),  # I
            rng.uniform(-0.1, -0.01, n),  # x below the formation: no bit contact
            rng.normal(0.0, 0.1, n),  # dx
        ]
    )
    f = rhs(0.0, y, cons, 0.0, 0.0, elastic_moment=elastic_moment)
    h = 1e-6
    de = (energy(y + h * f, cons, 0.0) - energy(y - h * f, cons, 0.0)) / (2.0 * h)
    c = lumped(cons)
    scale = np.abs(c["EI_term"] * y[0] * y[1]) + np.abs(c["k_T"] * (y[4] - y[6]) * y[5])
    return float(np.max(np.abs(de) / scale))
