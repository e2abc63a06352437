//! Whole integrations in one call: [`solve`] (outputs through a callback) and [`solve_dense`]
//! (outputs collected), both one [`Integrator::advance_to`] of a fresh [`Integrator`].

use nalgebra::SVector;

use super::error::SolveError;
use super::integrator::{EventHit, Integrator, Termination};
use super::options::{Options, Stats};
use super::system::System;

/// The result of [`solve`].
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Outcome<const N: usize> {
    /// Final time.
    pub t: f64,
    /// Final state.
    pub y: SVector<f64, N>,
    /// Counters.
    pub stats: Stats,
    /// Every handled event, in time order.
    pub events: Vec<EventHit>,
    /// How it ended.
    pub termination: Termination,
}

/// Outputs at requested times collected by [`solve_dense`].
#[derive(Clone, Debug)]
#[non_exhaustive]
pub struct Solution<const N: usize> {
    /// Output times (those reached).
    pub t: Vec<f64>,
    /// States at the output times.
    pub y: Vec<SVector<f64, N>>,
    /// Final state, statistics and events.
    pub outcome: Outcome<N>,
}

/// Integrates `sys` from `(t0, y0)` to `t_end`: [`Integrator::new`] and one
/// [`Integrator::advance_to`] (see there for outputs, events and jumps).
pub fn solve<const N: usize, S: System<N>>(
    sys: &mut S,
    t0: f64,
    y0: SVector<f64, N>,
    t_end: f64,
    t_out: &[f64],
    opts: &Options<N>,
    out: &mut dyn FnMut(&S, f64, &SVector<f64, N>),
) -> Result<Outcome<N>, SolveError> {
    if !(t0.is_finite() && t_end.is_finite() && t_end > t0) {
        opts.validate()?;
        return Err(SolveError::InvalidTimeSpan { t0, t_end });
    }
    let mut run = Integrator::new(sys, t0, y0, opts.clone())?;
    let termination = run.advance_to(sys, t_end, t_out, out)?;
    Ok(Outcome {
        t: run.t(),
        y: *run.y(),
        stats: run.stats(),
        events: run.events().to_vec(),
        termination,
    })
}

/// [`solve`] collecting the states at `t_out`.
pub fn solve_dense<const N: usize, S: System<N>>(
    sys: &mut S,
    t0: f64,
    y0: SVector<f64, N>,
    t_end: f64,
    t_out: &[f64],
    opts: &Options<N>,
) -> Result<Solution<N>, SolveError> {
    let mut ts = Vec::with_capacity(t_out.len());
    let mut ys = Vec::with_capacity(t_out.len());
    let outcome = solve(sys, t0, y0, t_end, t_out, opts, &mut |_, t, y| {
        ts.push(t);
        ys.push(*y);
    })?;
    Ok(Solution {
        t: ts,
        y: ys,
        outcome,
    })
}
