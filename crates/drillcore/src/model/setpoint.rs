//! Setpoint schedules: the desired rotary speed ω_d(t) and the applied WOB F_0(t) over a run
//! (start-up ramps, RPM steps, a WOB change). The paper holds both constant; the readings that
//! extend its equations to schedules are in docs/model.md ("Setpoint schedules").
//!
//! A schedule is constant or runs through points (t_i, v_i) with strictly increasing
//! t_i ≥ 0, held at v_0 before the first and at the last value after the last point, linear
//! or stepped in between. Its kinks (the t_i) are where the integration stops and restarts with
//! a fresh derivative, so no step straddles one.

use crate::input::text::g;
use crate::input::ConfigError;
use crate::integrate::lane::Lane;

use super::params::Params;

/// Longest schedule, in points (schedules are stored inline so that the run options stay
/// `Copy`; a manoeuvre of ramps and steps needs a handful).
pub const MAX_POINTS: usize = 16;

/// How a schedule goes from one point to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Linear between the points (ramps).
    #[default]
    Linear,
    /// v_i from t_i up to t_{i+1} (steps at the t_i).
    Step,
}

/// A setpoint over time: empty (the parameters' constant value) or through up to
/// [`MAX_POINTS`] points.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Schedule {
    n: usize,
    t: [f64; MAX_POINTS],
    v: [f64; MAX_POINTS],
    /// Between the points.
    pub interpolation: Interpolation,
}

impl Schedule {
    /// The empty schedule: the parameters' constant value.
    pub const CONSTANT: Schedule = Schedule {
        n: 0,
        t: [0.0; MAX_POINTS],
        v: [0.0; MAX_POINTS],
        interpolation: Interpolation::Linear,
    };

    /// A schedule through `points` (t_i, v_i). `key` names it in errors (`setpoint.omega_d`);
    /// every value must satisfy `allowed_value` (described by `allowed`).
    pub fn new(
        key: &str,
        points: &[(f64, f64)],
        interpolation: Interpolation,
        allowed_value: impl Fn(f64) -> bool,
        allowed: &str,
    ) -> Result<Self, ConfigError> {
        if points.len() > MAX_POINTS {
            return Err(ConfigError::value(
                key,
                format!(
                    "{key} has {} points: at most {MAX_POINTS} are allowed",
                    points.len()
                ),
                format!("at most {MAX_POINTS} points"),
            ));
        }
        let mut s = Schedule {
            interpolation,
            ..Self::CONSTANT
        };
        for (i, &(t, v)) in points.iter().enumerate() {
            if !(t.is_finite() && t >= 0.0) {
                return Err(point_error(key, format!("{key}[{i}] time"), t, ">= 0 s"));
            }
            if i > 0 && t <= points[i - 1].0 {
                return Err(ConfigError::value(
                    key,
                    format!(
                        "{key}: the times must increase strictly, but point {i} has t = {} \
                         after t = {}",
                        g(t),
                        g(points[i - 1].0)
                    ),
                    "strictly increasing times",
                ));
            }
            if !(v.is_finite() && allowed_value(v)) {
                return Err(point_error(key, format!("{key}[{i}] value"), v, allowed));
            }
            s.t[i] = t;
            s.v[i] = v;
        }
        s.n = points.len();
        Ok(s)
    }

    /// The points (t_i, v_i).
    pub fn points(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.t[..self.n]
            .iter()
            .copied()
            .zip(self.v[..self.n].iter().copied())
    }

    /// Whether the schedule is empty (the parameters' constant).
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The value at `t`, `constant` if the schedule is empty.
    #[inline]
    pub fn value(&self, t: f64, constant: f64) -> f64 {
        if self.n == 0 {
            return constant;
        }
        let (ts, v) = (&self.t[..self.n], &self.v[..self.n]);
        let k = ts.partition_point(|&ti| ti <= t);
        if k == 0 {
            return v[0];
        }
        if k == self.n {
            return v[k - 1];
        }
        match self.interpolation {
            Interpolation::Step => v[k - 1],
            Interpolation::Linear => {
                let s = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
                v[k - 1] + s * (v[k] - v[k - 1])
            }
        }
    }

    /// ∫_0^t of the schedule (exact: linear or constant pieces), `constant t` if it is empty.
    pub fn integral(&self, t: f64, constant: f64) -> f64 {
        if self.n == 0 {
            return constant * t;
        }
        let (ts, v) = (&self.t[..self.n], &self.v[..self.n]);
        // Before the first point the value is v_0.
        let mut total = v[0] * t.min(ts[0]);
        for k in 1..self.n {
            if t <= ts[k - 1] {
                return total;
            }
            let w = t.min(ts[k]) - ts[k - 1];
            total += match self.interpolation {
                Interpolation::Step => v[k - 1] * w,
                Interpolation::Linear => {
                    let slope = (v[k] - v[k - 1]) / (ts[k] - ts[k - 1]);
                    v[k - 1] * w + 0.5 * slope * w * w
                }
            };
        }
        let last = ts[self.n - 1];
        if t > last {
            total += v[self.n - 1] * (t - last);
        }
        total
    }

    /// The rate dv/dt at `t` (right derivative at a point; 0 when empty, outside the points
    /// and between the steps of a stepped schedule, whose jumps have no finite rate).
    pub fn rate(&self, t: f64) -> f64 {
        let (ts, v) = (&self.t[..self.n], &self.v[..self.n]);
        let k = ts.partition_point(|&ti| ti <= t);
        if k == 0 || k == self.n || self.interpolation == Interpolation::Step {
            return 0.0;
        }
        (v[k] - v[k - 1]) / (ts[k] - ts[k - 1])
    }

    /// The kink times t_i (empty for the constant).
    pub fn kinks(&self) -> &[f64] {
        &self.t[..self.n]
    }
}

fn point_error(key: &str, what: String, value: f64, allowed: &str) -> ConfigError {
    let mut e = ConfigError::out_of_range(&what, value, allowed.to_string(), None);
    e.key = key.to_string();
    e
}

/// The setpoint schedules of a run; empty ones hold the parameters' ω_d and F_0.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Setpoints {
    /// Desired rotary speed ω_d(t), rad/s.
    pub omega_d: Schedule,
    /// Applied WOB F_0(t), N.
    pub f_0: Schedule,
    /// Added to ∫ω_d dt, rad: a speed set while a run is under way
    /// ([`Simulator::set_omega_d`](super::Simulator::set_omega_d)) keeps the reference angle
    /// of Eq. 21 continuous. Default 0.
    pub angle_offset: f64,
}

/// The setpoints at t = 0, from which a run starts in steady rotation on bottom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// ω_d(0), rad/s.
    pub omega_d: f64,
    /// F_0(0), N.
    pub f_0: f64,
}

/// The setpoints at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// ω_d(t), rad/s.
    pub omega_d: f64,
    /// ∫_0^t ω_d dt, rad (Eq. 21's reference angle; ω_d t for a constant ω_d).
    pub angle: f64,
    /// F_0(t) − F_0(0), N: the change of the applied WOB since the start, which adds to the
    /// hook load F̄ of Eq. 8.
    pub df_0: f64,
}

/// Eq. 21's reference angle ∫ω_d dt = ω_d t + `offset` at a constant ω_d, in any lane type.
#[inline(always)]
pub fn constant_angle<L: Lane>(omega_d: L, t: L, offset: L) -> L {
    omega_d * t + offset
}

impl Setpoints {
    /// Both constant (the paper).
    pub const CONSTANT: Setpoints = Setpoints {
        omega_d: Schedule::CONSTANT,
        f_0: Schedule::CONSTANT,
        angle_offset: 0.0,
    };

    /// Whether both are the parameters' constants (the paper's case).
    #[inline]
    pub fn is_constant(&self) -> bool {
        self.omega_d.is_empty() && self.f_0.is_empty()
    }

    /// The setpoints at `t` for the parameters `p`.
    #[inline]
    pub fn at(&self, p: &Params, t: f64) -> Setpoint {
        if self.is_constant() {
            return Setpoint {
                omega_d: p.omega_d,
                angle: constant_angle(p.omega_d, t, self.angle_offset),
                df_0: 0.0,
            };
        }
        self.scheduled(p, t)
    }

    /// [`Setpoints::at`] with a schedule (kept out of line: the constant case is inlined into
    /// every right-hand side).
    #[inline(never)]
    fn scheduled(&self, p: &Params, t: f64) -> Setpoint {
        Setpoint {
            omega_d: self.omega_d.value(t, p.omega_d),
            angle: self.omega_d.integral(t, p.omega_d) + self.angle_offset,
            df_0: self.f_0.value(t, p.f_0) - self.f_0.value(0.0, p.f_0),
        }
    }

    /// The setpoints a run starts from: ω_d(0) and F_0(0).
    pub fn initial(&self, p: &Params) -> Start {
        Start {
            omega_d: self.omega_d.value(0.0, p.omega_d),
            f_0: self.f_0.value(0.0, p.f_0),
        }
    }

    /// The first kink of either schedule after `t`, if any.
    pub fn next_kink(&self, t: f64) -> Option<f64> {
        let after = |s: &Schedule| s.kinks().iter().copied().find(|&k| k > t);
        match (after(&self.omega_d), after(&self.f_0)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> Schedule {
        Schedule::new(
            "setpoint.omega_d",
            &[(1.0, 2.0), (3.0, 6.0)],
            Interpolation::Linear,
            |v| v > 0.0,
            "> 0",
        )
        .unwrap()
    }

    #[test]
    fn values_hold_outside_and_interpolate_inside() {
        let s = ramp();
        assert_eq!(s.value(0.0, 9.0), 2.0);
        assert_eq!(s.value(2.0, 9.0), 4.0);
        assert_eq!(s.value(5.0, 9.0), 6.0);
        assert_eq!(Schedule::CONSTANT.value(5.0, 9.0), 9.0);
    }

    /// The rate is the slope of the value: a central difference inside each piece.
    #[test]
    fn the_rate_is_the_derivative_of_the_value() {
        let s = ramp();
        for t in [0.5, 1.5, 2.9, 3.5] {
            let h = 1e-6;
            let slope = (s.value(t + h, 0.0) - s.value(t - h, 0.0)) / (2.0 * h);
            assert!((s.rate(t) - slope).abs() < 1e-6, "t = {t}");
        }
        assert_eq!(s.rate(1.0), 2.0);
        let stepped = Schedule {
            interpolation: Interpolation::Step,
            ..s
        };
        assert_eq!(stepped.rate(2.0), 0.0);
        assert_eq!(Schedule::CONSTANT.rate(2.0), 0.0);
    }

    #[test]
    fn the_integral_is_the_area_under_the_schedule() {
        let s = ramp();
        // 2 for 1 s, the trapezoid (2+6)/2 · 2 = 8, then 6 for 1 s.
        assert!((s.integral(4.0, 0.0) - (2.0 + 8.0 + 6.0)).abs() < 1e-12);
        // Midpoint rule on a fine grid.
        let n = 40_000;
        let h = 4.0 / n as f64;
        let mid: f64 = (0..n).map(|i| s.value((i as f64 + 0.5) * h, 0.0) * h).sum();
        assert!((s.integral(4.0, 0.0) - mid).abs() < 1e-6);
        let step = Schedule::new(
            "k",
            &[(1.0, 2.0), (3.0, 6.0)],
            Interpolation::Step,
            |_| true,
            "",
        )
        .unwrap();
        assert!((step.integral(4.0, 0.0) - (2.0 + 4.0 + 6.0)).abs() < 1e-12);
        assert_eq!(step.value(2.9, 0.0), 2.0);
    }

    #[test]
    fn bad_schedules_name_the_key_and_the_point() {
        let e = Schedule::new(
            "setpoint.omega_d",
            &[(1.0, 2.0), (1.0, 3.0)],
            Interpolation::Linear,
            |_| true,
            "",
        )
        .unwrap_err();
        assert!(
            e.message.contains("times must increase strictly"),
            "{}",
            e.message
        );
        assert_eq!(e.key, "setpoint.omega_d");
        let e = Schedule::new(
            "setpoint.omega_d",
            &[(0.0, -1.0)],
            Interpolation::Linear,
            |v| v > 0.0,
            "> 0 rad/s",
        )
        .unwrap_err();
        assert!(
            e.message.contains("setpoint.omega_d[0] value"),
            "{}",
            e.message
        );
        assert!(e.message.contains("> 0 rad/s"), "{}", e.message);
    }

    #[test]
    fn a_constant_setpoint_is_the_paper_formula() {
        let s = Setpoints::CONSTANT;
        let p = Params::table1();
        let sp = s.at(&p, 2.5);
        assert_eq!(sp.angle, 11.6 * 2.5);
        assert_eq!(sp.df_0, 0.0);
        assert!(s.is_constant());
        assert_eq!(s.next_kink(0.0), None);
        let ramp = Setpoints {
            omega_d: ramp(),
            ..Setpoints::CONSTANT
        };
        assert_eq!(ramp.next_kink(0.0), Some(1.0));
        assert_eq!(ramp.next_kink(1.0), Some(3.0));
        assert_eq!(ramp.next_kink(3.0), None);
    }
}
