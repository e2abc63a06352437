//! The 4th-order continuous extension of Dormand–Prince 5(4) (Hairer's `CONTD5`).
//!
//! On an accepted step `[t, t + h]` the interpolant is
//! `y(t + θh) = r1 + θ (r2 + (1 − θ) (r3 + θ (r4 + (1 − θ) r5)))`, built from the stages
//! without extra function evaluations. It matches `y(t)`, `y(t+h)`, `f(t)`, `f(t+h)` exactly.

use nalgebra::SVector;

use super::tableau::D;

/// Dense output of one accepted step.
#[derive(Clone, Debug)]
pub struct Dense<const N: usize> {
    /// Start of the step.
    pub t0: f64,
    /// Step size.
    pub h: f64,
    r: [SVector<f64, N>; 5],
}

impl<const N: usize> Dense<N> {
    /// An empty interpolant (step of size zero at `t0`), overwritten by [`Dense::build`].
    pub fn new(t0: f64, y0: &SVector<f64, N>) -> Self {
        let z = SVector::zeros();
        Self {
            t0,
            h: 0.0,
            r: [*y0, z, z, z, z],
        }
    }

    /// Builds the interpolant of the step from `y0` to `y1` with stages `k[0..7]`
    /// (`k[6] = f(t0 + h, y1)`, the FSAL stage).
    pub fn build(
        &mut self,
        t0: f64,
        h: f64,
        y0: &SVector<f64, N>,
        y1: &SVector<f64, N>,
        k: &[SVector<f64, N>; 7],
    ) {
        self.t0 = t0;
        self.h = h;
        let ydiff = y1 - y0;
        let bspl = k[0] * h - ydiff;
        self.r[0] = *y0;
        self.r[1] = ydiff;
        self.r[4] =
            (k[0] * D[0] + k[2] * D[2] + k[3] * D[3] + k[4] * D[4] + k[5] * D[5] + k[6] * D[6]) * h;
        self.r[3] = ydiff - k[6] * h - bspl;
        self.r[2] = bspl;
    }

    /// End of the step.
    #[inline]
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// An enclosure `(lo, hi)` of component `i` of the interpolant over the step,
    /// `θ ∈ [0, 1]`: `y(t0 + θh) − r1 − θ r2 = θ(1 − θ)(r3 + θ(r4 + (1 − θ) r5))` with
    /// `θ(1 − θ) ≤ 1/4`, so every value lies within `(|r3| + |r4| + |r5|)/4` of the hull of
    /// `y0 = r1` and `y1 = r1 + r2`; widened by a relative `1e-12` of the coefficients for the
    /// rounding of [`Dense::eval`]. NaN coefficients give NaN bounds.
    #[inline]
    pub fn bounds(&self, i: usize) -> (f64, f64) {
        let [r1, r2, r3, r4, r5] = &self.r;
        let (a, b) = (r1[i], r1[i] + r2[i]);
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        let bend = 0.25 * (r3[i].abs() + r4[i].abs() + r5[i].abs());
        let slack = 1e-12 * (r1[i].abs() + r2[i].abs() + 4.0 * bend);
        (a - bend - slack, b + bend + slack)
    }

    /// The interpolated state at `t` (meant for `t` inside the step).
    #[inline]
    pub fn eval(&self, t: f64) -> SVector<f64, N> {
        let s = if self.h == 0.0 {
            0.0
        } else {
            (t - self.t0) / self.h
        };
        let s1 = 1.0 - s;
        let [r1, r2, r3, r4, r5] = &self.r;
        r1 + (r2 + (r3 + (r4 + r5 * s1) * s) * s1) * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn bounds_enclose_the_interpolant() {
        // Arbitrary stages: the enclosure must hold whatever they are.
        let k: [Vector2<f64>; 7] = std::array::from_fn(|i| {
            let x = i as f64;
            Vector2::new((1.3 * x).sin() * 40.0, (0.7 * x + 0.2).cos() * -25.0)
        });
        let mut d = Dense::new(0.0, &Vector2::zeros());
        d.build(
            2.0,
            0.3,
            &Vector2::new(1.0, -2.0),
            &Vector2::new(1.5, 4.0),
            &k,
        );
        for j in 0..=1000 {
            let t = d.t0 + d.h * f64::from(j) / 1000.0;
            let y = d.eval(t);
            for i in 0..2 {
                let (lo, hi) = d.bounds(i);
                assert!(lo <= y[i] && y[i] <= hi, "{t} {i}: {lo} {} {hi}", y[i]);
            }
        }
    }
}
