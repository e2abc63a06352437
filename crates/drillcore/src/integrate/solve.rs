//! The driver: steps, emits outputs from the dense output, locates events, applies jumps and
//! restarts the stepper after them.

use nalgebra::SVector;

use super::dopri5::Dopri5;
use super::error::SolveError;
use super::events::{self, EventScratch, Guard};
use super::options::{Options, Stats};
use super::system::{Jump, System};

/// One handled event.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct EventHit {
    /// Time of the crossing.
    pub t: f64,
    /// Index of the event function.
    pub index: usize,
}

/// How an integration ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Termination {
    /// `t_end` was reached.
    Completed,
    /// The jump map of event `index` asked to stop at `t`.
    Stopped {
        /// Event time.
        t: f64,
        /// Event index.
        index: usize,
    },
}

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

/// Times of the most recent events, to detect accumulation (Zeno behaviour).
struct EventRate {
    times: Vec<f64>,
    next: usize,
    filled: bool,
    window: f64,
}

impl EventRate {
    fn new(capacity: usize, window: f64) -> Self {
        Self {
            times: vec![0.0; capacity],
            next: 0,
            filled: false,
            window,
        }
    }

    /// Records an event at `t`; fails if the window holds too many.
    fn record(&mut self, t: f64) -> Result<(), SolveError> {
        let oldest = self.times[self.next];
        self.times[self.next] = t;
        self.next = (self.next + 1) % self.times.len();
        self.filled |= self.next == 0;
        if self.filled && t - oldest < self.window {
            return Err(SolveError::EventAccumulation {
                t,
                events: self.times.len(),
                window: self.window,
            });
        }
        Ok(())
    }
}

/// Factor on the root tolerance that sets the re-fire guard after an event.
const GUARD_FACTOR: f64 = 10.0;

/// Integrates `sys` from `(t0, y0)` to `t_end`.
///
/// At each of the non-decreasing times `t_out` (inside `[t0, t_end]`) calls
/// `out(sys, t, y)` with the state from the dense output, so outputs cost no extra steps.
/// Outputs at times up to and including an event time are emitted before the jump.
///
/// Events: after each accepted step the event functions are compared at the step ends and at
/// `opts.event_samples` interior points; the earliest crossing is refined on the interpolant,
/// every event that has crossed by then fires (earliest root first) through
/// [`System::jump`], and the stepper restarts with a fresh derivative (and, after
/// [`Jump::Reset`], a fresh step size).
pub fn solve<const N: usize, S: System<N>>(
    sys: &mut S,
    t0: f64,
    y0: SVector<f64, N>,
    t_end: f64,
    t_out: &[f64],
    opts: &Options<N>,
    out: &mut dyn FnMut(&S, f64, &SVector<f64, N>),
) -> Result<Outcome<N>, SolveError> {
    opts.validate()?;
    if !(t0.is_finite() && t_end.is_finite() && t_end > t0) {
        return Err(SolveError::InvalidTimeSpan { t0, t_end });
    }
    let mut previous = t0;
    for (index, &t) in t_out.iter().enumerate() {
        if !(t >= previous && t <= t_end) {
            return Err(SolveError::InvalidOutputTime { index, t });
        }
        previous = t;
    }
    if let Some(index) = y0.iter().position(|v| !v.is_finite()) {
        return Err(SolveError::NonFiniteInitialState {
            index,
            value: y0[index],
        });
    }

    let mut stepper = Dopri5::new(sys, t0, y0, t_end, opts)?;
    let n_events = sys.n_events();
    let mut scratch = EventScratch::new(n_events);
    let mut rate = EventRate::new(opts.zeno_events, opts.zeno_window);
    let mut hits = Vec::new();
    let mut guard = Guard::default();
    let mut next_out = 0;
    sys.events(t0, &y0, &mut scratch.g_prev);

    while stepper.t < t_end {
        if opts.cancel.is_some_and(|c| c.requested()) {
            return Err(SolveError::Interrupted { t: stepper.t });
        }
        stepper.step(sys, t_end, opts)?;
        if n_events > 0 {
            sys.events(stepper.t, &stepper.y, &mut scratch.g_end);
        }
        let found = n_events > 0
            && !sys.events_cannot_cross(&stepper.dense, &scratch.g_end)
            && events::locate(
                sys,
                &stepper.dense,
                opts.event_samples,
                opts.event_tol,
                &guard,
                &mut scratch,
            );
        if !found {
            let dense = &stepper.dense;
            emit(sys, t_out, &mut next_out, stepper.t, |t| dense.eval(t), out);
            std::mem::swap(&mut scratch.g_prev, &mut scratch.g_end);
            guard.mask = 0;
            continue;
        }

        // The earliest crossing; every event that has crossed by then fires with it.
        let t_event = scratch.roots[0].0;
        let dense = &stepper.dense;
        emit(sys, t_out, &mut next_out, t_event, |t| dense.eval(t), out);
        let mut y = stepper.dense.eval(t_event);
        let mut reset = false;
        if scratch.roots.len() > 1 {
            scratch.evaluate_at(sys, t_event, &y);
        }
        guard = Guard {
            mask: 0,
            until: t_event + GUARD_FACTOR * (opts.event_tol + 4.0 * f64::EPSILON * t_event.abs()),
        };
        for k in 0..scratch.roots.len() {
            let (t_root, index) = scratch.roots[k];
            if t_root > t_event && !scratch.crossed_by(sys, index) {
                continue;
            }
            stepper.stats.n_events += 1;
            hits.push(EventHit { t: t_event, index });
            if index < 64 {
                guard.mask |= 1 << index;
            }
            match sys.jump(index, t_event, &mut y) {
                Jump::Continue => {}
                Jump::Reset => reset = true,
                Jump::Stop => {
                    return Ok(Outcome {
                        t: t_event,
                        y,
                        stats: stepper.stats,
                        events: hits,
                        termination: Termination::Stopped { t: t_event, index },
                    });
                }
            }
            rate.record(t_event)?;
        }
        if !y.iter().all(|v| v.is_finite()) {
            return Err(SolveError::NonFinite { t: t_event });
        }
        if t_end - t_event <= 4.0 * f64::EPSILON * t_end.abs() {
            // The event is at the end: nothing is left to integrate.
            stepper.t = t_end;
            stepper.y = y;
            emit(sys, t_out, &mut next_out, t_end, |_| y, out);
            break;
        }
        stepper.restart(sys, t_event, y, t_end, opts, reset)?;
        sys.events(t_event, &y, &mut scratch.g_prev);
    }
    Ok(Outcome {
        t: stepper.t,
        y: stepper.y,
        stats: stepper.stats,
        events: hits,
        termination: Termination::Completed,
    })
}

/// Emits the outputs at requested times up to and including `t_upto`, with the state at each
/// given by `state` (the last step's dense output, or a fixed state at the very end).
fn emit<const N: usize, S: System<N>>(
    sys: &S,
    t_out: &[f64],
    next: &mut usize,
    t_upto: f64,
    state: impl Fn(f64) -> SVector<f64, N>,
    out: &mut dyn FnMut(&S, f64, &SVector<f64, N>),
) {
    while *next < t_out.len() && t_out[*next] <= t_upto {
        let t = t_out[*next];
        out(sys, t, &state(t));
        *next += 1;
    }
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
