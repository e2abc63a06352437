"""The scipy peer: :func:`scipy.integrate.solve_ivp` on the numpy model, with terminal events
and a restart at every event -- what a scipy user has to do, since ``solve_ivp`` cannot change
the state at an event.

Events per wall-contact mode (as ``simulate.rs``):

* always: bit/formation contact ``g = x - s(phi)``; its direction follows the bit state
  (falling while on bottom = lift-off, rising while off = touchdown), which keeps the restart
  on ``g ~ 0`` from re-firing at once. No jump: the restart is at the kink of the WOB;
* free flight: collar reaches the wall, ``g = (r^2 - c^2) / (2c)`` rising -> impact map (or
  sustained contact after chatter / a slow approach);
* sustained contact: normal force ``F_r`` falling (leave the wall); rolling: friction
  ``|F_theta| - mu_w F_r`` rising (start sliding); sliding: ``sigma v_s - v_stick`` falling
  (stop sliding).

Counters: ``n_rhs`` is the sum of ``nfev`` over the restarted segments (it includes scipy's
initial-step selection, 2 evaluations per segment, and for DOP853 the 3 extra stages of each
dense-output interpolant). ``n_accepted`` is the sum of ``len(sol.t) - 1`` over segments
(``solve_ivp`` keeps every accepted step when ``t_eval`` is not given). scipy does not expose
rejections; for RK45 and DOP853 they follow from ``nfev`` (RK45: 6 evaluations per attempt,
DOP853: 12 per attempt plus 3 per dense output), for LSODA they are not available (``None``).
Outputs are the dense output (``dense_output=True``) sampled on the 1 ms grid.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

# The peers are top-level modules of benches/peers (one import name, so numba's cache holds).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_numpy as mn  # noqa: E402

METHODS = ("RK45", "DOP853", "LSODA")


def _event(fun, direction):
    fun.terminal = True
    fun.direction = direction
    return fun


def _events(m, mode, direction, bit_on):
    """Event functions for the current mode; returns (functions, names)."""
    s0, nb, c = m.s_0, m.n_b, m.clearance

    def bit(t, y):
        return y[mn.AX] - s0 * math.sin(nb * y[mn.PHI])

    evs = [_event(bit, -1.0 if bit_on else 1.0)]
    names = ["bit"]
    if mode == mn.FREE:
        def wall(t, y):
            return (y[mn.X] * y[mn.X] + y[mn.Y] * y[mn.Y] - c * c) / (2.0 * c)

        evs.append(_event(wall, 1.0))
        names.append("wall")
        return evs, names

    def leave(t, y):
        return mn.rates(m, t, y, mode, direction)[3]

    evs.append(_event(leave, -1.0))
    names.append("leave")
    if mode == mn.ROLLING:
        def slip(t, y):
            _, _, _, f_r, f_t = mn.rates(m, t, y, mode, direction)
            return abs(f_t) - m.mu_w * f_r

        evs.append(_event(slip, 1.0))
        names.append("slip")
    else:
        def stick(t, y):
            return direction * mn.slip_velocity(m, y) - m.stick_velocity

        evs.append(_event(stick, -1.0))
        names.append("stick")
    return evs, names


class _Hybrid:
    """Mode, chatter memory and counters of the hybrid system (``Drillstring`` in Rust)."""

    def __init__(self, m):
        self.m = m
        self.mode = mn.FREE
        self.direction = 1.0
        self.recent = []
        self.n_impacts = 0

    def record_impact(self, t):
        k = self.m.chatter_impacts
        if len(self.recent) == k:
            self.recent.pop(0)
        self.recent.append(t)
        return len(self.recent) == k and t - self.recent[0] <= self.m.chatter_window

    def wall_hit(self, t, y):
        m = self.m
        mn.project_to_radius(y, m.clearance)
        approach = mn.radial_velocity(y)
        chatter = self.record_impact(t)
        if approach < m.sticking_velocity or chatter:
            z = mn.impact(m, y, 0.0)
            mn.remove_radial_velocity(z)
            choice = mn.choose_contact(m, t, z, m.stick_velocity)
            if choice is not None:
                self.n_impacts += 1
                self.recent.clear()
                self.mode, self.direction = choice
                return z
        self.n_impacts += 1
        z = mn.impact(m, y, m.restitution)
        # Restart just inside the wall (as simulate.rs), so the next crossing is seen.
        mn.project_to_radius(z, m.clearance * (1.0 - mn.INSIDE))
        return z

    def leave_wall(self, y):
        mn.project_to_radius(y, self.m.clearance * (1.0 - mn.INSIDE))
        if mn.radial_velocity(y) > 0.0:
            mn.remove_radial_velocity(y)
        self.mode, self.direction = mn.FREE, 1.0
        return y

    def slip(self, t, y):
        f_t = mn.rates(self.m, t, y, mn.ROLLING)[4]
        self.mode = mn.SLIDING
        self.direction = -math.copysign(1.0, f_t) if f_t != 0.0 else 1.0
        return y

    def stick(self, t, y):
        choice = mn.choose_contact(self.m, t, y, 2.0 * self.m.stick_velocity)
        if choice is None:
            return self.leave_wall(y)
        self.mode, self.direction = choice
        return y


def run_scipy(method: str, t_end: float = 30.0, rtol: float = 1e-6, atol: float = 1e-9,
              controller: str = "open_loop", max_step: float = 0.05, dt: float = 1e-3,
              **overrides: float) -> dict:
    """One run of the model with ``solve_ivp(method=...)``; returns timings, counters and the
    summary (see the module docstring). ``overrides`` change Table 1 / contact settings by
    name (as :class:`model_numpy.Model`)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, not {method!r}")
    m = mn.Model(controller, **overrides)
    grid = mn.output_times(t_end, dt)
    states = np.empty((len(grid), 11))
    modes = np.zeros(len(grid), dtype=np.int8)
    start = time.perf_counter()
    hyb = _Hybrid(m)
    t0, y = 0.0, m.initial_state()
    bit_on = y[mn.AX] - m.surface(y[mn.PHI]) > 0.0
    n_rhs = n_acc = n_jac = n_seg = n_events = n_lift_offs = 0
    n_outputs = 0
    log = []  # (t, event name)
    while True:
        evs, names = _events(m, hyb.mode, hyb.direction, bit_on)
        sol = solve_ivp(mn.make_rhs(m, hyb.mode, hyb.direction), (t0, t_end), y, method=method,
                        rtol=rtol, atol=atol, max_step=max_step, events=evs, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp({method}) failed at t = {sol.t[-1]}: {sol.message}")
        n_seg += 1
        n_rhs += sol.nfev
        n_jac += sol.njev
        n_acc += len(sol.t) - 1
        t1 = float(sol.t[-1])
        j = int(np.searchsorted(grid, t1, side="right"))
        if j > n_outputs:
            states[n_outputs:j] = sol.sol(grid[n_outputs:j]).T
            modes[n_outputs:j] = hyb.mode
            n_outputs = j
        if sol.status == 0:
            break
        fired = [i for i, te in enumerate(sol.t_events) if len(te) and te[-1] == t1]
        i = fired[-1]
        y = np.array(sol.y_events[i][-1], dtype=float)
        t0 = t1
        n_events += 1
        name = names[i]
        log.append((t0, name))
        if name == "bit":
            if bit_on:
                n_lift_offs += 1
            bit_on = not bit_on
        elif name == "wall":
            y = hyb.wall_hit(t0, y)
        elif name == "leave":
            y = hyb.leave_wall(y)
        elif name == "slip":
            y = hyb.slip(t0, y)
        else:
            y = hyb.stick(t0, y)
        if t_end - t0 <= 4.0 * np.finfo(float).eps * t_end:
            states[n_outputs:] = y
            modes[n_outputs:] = hyb.mode
            n_outputs = len(grid)
            break
    summary = mn.summarise(m, grid, states, modes, hyb.n_impacts, n_lift_offs)
    wall = time.perf_counter() - start

    if method == "RK45":
        attempts = (n_rhs - 2 * n_seg) / 6
    elif method == "DOP853":
        attempts = (n_rhs - 2 * n_seg - 3 * n_acc) / 12
    else:
        attempts = None
    n_rej = None if attempts is None else int(round(attempts)) - n_acc
    return {
        "impl": f"scipy {method}",
        "controller": controller,
        "wall_time": wall,
        "n_rhs": int(n_rhs),
        "n_accepted": int(n_acc),
        "n_rejected": n_rej,
        "n_jac": int(n_jac),
        "n_events": int(n_events),
        "n_segments": int(n_seg),
        "summary": summary,
        "event_log": log,
        "t": grid,
        "states": states,
    }


if __name__ == "__main__":

    meth = sys.argv[1] if len(sys.argv) > 1 else "RK45"
    ctrl = sys.argv[2] if len(sys.argv) > 2 else "open_loop"
    res = run_scipy(meth, controller=ctrl)
    for key, value in res.items():
        if key not in ("t", "states", "summary", "event_log"):
            print(f"{key:12s} {value}")
    for key, value in res["summary"].items():
        print(f"  {key:28s} {value:.6g}")
