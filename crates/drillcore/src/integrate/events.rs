//! Event location on the dense output: sign changes at the step ends and at interior sample
//! points, roots refined by the Illinois variant of regula falsi.

use nalgebra::SVector;

use super::dense::Dense;
use super::system::System;

/// Bisection steps allowed in the root refinement before giving up on superlinear progress.
const MAX_ROOT_ITERATIONS: usize = 200;

/// Scratch space for event handling, allocated once per integration.
#[derive(Clone, Debug)]
pub struct EventScratch {
    /// `g` at the start of the current step (after any jump).
    pub g_prev: Vec<f64>,
    /// `g` at the end of the current step.
    pub g_end: Vec<f64>,
    /// `g` at the left end of the sub-interval being examined.
    g_left: Vec<f64>,
    /// `g` at the right end of the sub-interval being examined.
    g_right: Vec<f64>,
    /// Work vector for the root finder.
    g_work: Vec<f64>,
    /// Roots found in the current sub-interval: `(t, index)`.
    pub roots: Vec<(f64, usize)>,
}

impl EventScratch {
    /// Evaluates every event function at `(t, y)` into the work vector, for
    /// [`EventScratch::crossed_by`].
    pub fn evaluate_at<const N: usize, S: System<N>>(
        &mut self,
        sys: &S,
        t: f64,
        y: &SVector<f64, N>,
    ) {
        sys.events(t, y, &mut self.g_work);
    }

    /// Whether event `i`, whose refined root lies after the earliest one, has nevertheless
    /// crossed by then (simultaneous within the root tolerance), judged on the values of the
    /// last [`EventScratch::evaluate_at`].
    pub fn crossed_by<const N: usize, S: System<N>>(&self, sys: &S, i: usize) -> bool {
        sys.direction(i).admits(self.g_prev[i], self.g_work[i])
    }

    /// Scratch for `n` event functions.
    pub fn new(n: usize) -> Self {
        Self {
            g_prev: vec![0.0; n],
            g_end: vec![0.0; n],
            g_left: vec![0.0; n],
            g_right: vec![0.0; n],
            g_work: vec![0.0; n],
            roots: Vec::with_capacity(n),
        }
    }
}

/// Events that were just handled at `t`: roots of these at or before `until` are echoes of the
/// crossing just handled, not new crossings.
#[derive(Clone, Copy, Debug, Default)]
pub struct Guard {
    /// Bit set of guarded event indices (events beyond 64 are not guarded).
    pub mask: u64,
    /// End of the guard interval.
    pub until: f64,
}

impl Guard {
    #[inline]
    fn blocks(&self, i: usize, t: f64) -> bool {
        i < 64 && self.mask & (1 << i) != 0 && t <= self.until
    }
}

/// Finds the crossings of the first sub-interval of the step `dense` in which any event
/// crosses (in its direction), and writes them, refined and sorted by time, into
/// `scratch.roots`. Returns whether any was found. Expects `scratch.g_prev` (at the step start)
/// and `scratch.g_end` (at the step end) to be filled.
pub fn locate<const N: usize, S: System<N>>(
    sys: &S,
    dense: &Dense<N>,
    samples: usize,
    tol: f64,
    guard: &Guard,
    scratch: &mut EventScratch,
) -> bool {
    let n = scratch.g_prev.len();
    scratch.roots.clear();
    scratch.g_left.copy_from_slice(&scratch.g_prev);
    let (t0, t1) = (dense.t0, dense.t1());
    let mut left = t0;
    for j in 1..=samples + 1 {
        let right = if j == samples + 1 {
            scratch.g_right.copy_from_slice(&scratch.g_end);
            t1
        } else {
            let t = t0 + (t1 - t0) * j as f64 / (samples + 1) as f64;
            sys.events(t, &dense.eval(t), &mut scratch.g_right);
            t
        };
        for i in 0..n {
            let (a, b) = (scratch.g_left[i], scratch.g_right[i]);
            if sys.direction(i).admits(a, b) {
                let t = refine(sys, dense, i, left, right, a, tol, &mut scratch.g_work);
                if !guard.blocks(i, t) {
                    scratch.roots.push((t, i));
                }
            }
        }
        if !scratch.roots.is_empty() {
            scratch.roots.sort_by(|a, b| a.0.total_cmp(&b.0));
            return true;
        }
        std::mem::swap(&mut scratch.g_left, &mut scratch.g_right);
        left = right;
    }
    false
}

/// Refines the root of `g_i` in `[a, b]` (with `g_i(a) = ga` on the pre-crossing side) by the
/// Illinois method to within `tol + 4 ε |t|`. Returns the right end of the final bracket, so that
/// the state there is just past the crossing.
#[allow(clippy::too_many_arguments)]
fn refine<const N: usize, S: System<N>>(
    sys: &S,
    dense: &Dense<N>,
    i: usize,
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    tol: f64,
    g: &mut [f64],
) -> f64 {
    let mut eval = |t: f64| {
        sys.events(t, &dense.eval(t), g);
        g[i]
    };
    let mut gb = eval(b);
    let mut side = 0i8;
    for _ in 0..MAX_ROOT_ITERATIONS {
        let width_tol = tol + 4.0 * f64::EPSILON * a.abs().max(b.abs());
        if b - a <= width_tol || gb == 0.0 {
            break;
        }
        let mut t = (a * gb - b * ga) / (gb - ga);
        // Keep the secant point strictly inside, at least a tolerance away from either end.
        let margin = 0.5 * width_tol;
        if !(t > a + margin && t < b - margin) {
            t = 0.5 * (a + b);
        }
        let gt = eval(t);
        if gt == 0.0 || same_side(gt, gb) {
            b = t;
            gb = gt;
            if side == 1 {
                ga *= 0.5;
            }
            side = 1;
        } else {
            a = t;
            ga = gt;
            if side == -1 {
                gb *= 0.5;
            }
            side = -1;
        }
    }
    b
}

#[inline]
fn same_side(x: f64, y: f64) -> bool {
    (x > 0.0 && y > 0.0) || (x < 0.0 && y < 0.0)
}
