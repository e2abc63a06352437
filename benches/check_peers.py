"""Cross-check of the peers' free-flight right-hand side against the project's
(``drillstring._drillcore.derivatives``) at random states, both controllers.

The test suite's ``tests/reference_model.py`` is polar and free-flight only, so the scipy peer
has its own Cartesian model (``peers/model_numpy.py``, with the wall modes the benchmark
needs); this script shows that it and the numba peer's RHS are the project's to round-off.

    python benches/check_peers.py [--n 2000]
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "peers"))

import model_numpy as mn  # noqa: E402
import numba_peer  # noqa: E402


def random_states(m: mn.Model, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """Public (polar) states [r, dr, theta, dtheta, phi, dphi, phi_rt, dphi_rt, I, x, dx] and
    times, spread over the ranges of the Table 1 runs (bit on and off bottom)."""
    s = np.empty((n, 11))
    s[:, 0] = rng.uniform(1e-3, 0.95 * m.clearance, n)
    s[:, 1] = rng.uniform(-0.5, 0.5, n)
    s[:, 2] = rng.uniform(-math.pi, math.pi, n)
    s[:, 3] = rng.uniform(-20.0, 20.0, n)
    s[:, 4] = rng.uniform(-10.0, 400.0, n)
    s[:, 5] = rng.uniform(-1.0, 30.0, n)
    s[:, 6] = s[:, 4] + rng.uniform(-30.0, 30.0, n)
    s[:, 7] = rng.uniform(10.0, 13.0, n)
    s[:, 8] = rng.uniform(-100.0, 400.0, n)
    s[:, 9] = m.x0 + rng.uniform(-6e-3, 4e-3, n)
    s[:, 10] = rng.uniform(-0.2, 0.2, n)
    t = rng.uniform(0.0, 30.0, n)
    return s, t


def to_internal(s):
    r, rd, th, thd = s[0], s[1], s[2], s[3]
    c, sn = math.cos(th), math.sin(th)
    y = np.array(s, dtype=float)
    y[mn.X], y[mn.XD] = r * c, rd * c - r * thd * sn
    y[mn.Y], y[mn.YD] = r * sn, rd * sn + r * thd * c
    return y


def to_public_rate(s, dy):
    """Polar derivative from the Cartesian one (as simulate.rs ``derivative_with``)."""
    r, rd, th, thd = s[0], s[1], s[2], s[3]
    c, sn = math.cos(th), math.sin(th)
    a_r = dy[mn.XD] * c + dy[mn.YD] * sn
    a_t = -dy[mn.XD] * sn + dy[mn.YD] * c
    out = np.array(dy, dtype=float)
    out[0], out[1] = rd, a_r + r * thd * thd
    out[2], out[3] = thd, (a_t - 2.0 * rd * thd) / r
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000)
    args = ap.parse_args(argv)
    from drillstring import _drillcore
    from drillstring import config as cfg

    rng = np.random.default_rng(6)
    worst_all = 0.0
    for controller in ("open_loop", "lqr"):
        m = mn.Model(controller)
        p = numba_peer.params_array(m)
        gains = np.array(m.gains)
        ctrl = 0 if controller == "open_loop" else 1
        states, times = random_states(m, args.n, rng)
        core = cfg.Config.paper(controller).to_core_dict()
        ref = _drillcore.derivatives(core, times, states)
        dy_nb = np.empty(11)
        worst = {"numpy": 0.0, "numba": 0.0}
        for k in range(args.n):
            y = to_internal(states[k])
            got_np = to_public_rate(states[k], mn.rates(m, times[k], y)[0])
            numba_peer.rates(p, ctrl, gains, times[k], y, numba_peer.FREE, 1.0, dy_nb)
            got_nb = to_public_rate(states[k], dy_nb)
            scale = np.abs(ref[k]) + 1e-12 * np.max(np.abs(ref[k]))
            worst["numpy"] = max(worst["numpy"], float(np.max(np.abs(got_np - ref[k]) / scale)))
            worst["numba"] = max(worst["numba"], float(np.max(np.abs(got_nb - ref[k]) / scale)))
        print(f"{controller:9s} {args.n} states: max relative difference to the project's "
              f"derivative: numpy {worst['numpy']:.2e}, numba {worst['numba']:.2e}")
        worst_all = max(worst_all, *worst.values())
    return 0 if worst_all < 1e-8 else 1


if __name__ == "__main__":
    sys.exit(main())
