//! A persistent integration: the stepper, the event machinery and the counters kept between
//! calls, so a caller can advance a hybrid system to a time, change its inputs, and go on without
//! restarting the step-size selection. [`solve`](super::solve()) is one call of it.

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

/// How a call of [`Integrator::advance_to`] ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Termination {
    /// The requested time was reached.
    Completed,
    /// The jump map of event `index` asked to stop at `t`.
    Stopped {
        /// Event time.
        t: f64,
        /// Event index.
        index: usize,
    },
}

/// Times of the most recent events, to detect accumulation (Zeno behaviour).
#[derive(Clone, Debug)]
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

/// Non-decreasing output times read by index: a slice, or a grid computed on the fly (so a
/// long run stores none of them).
pub trait OutputTimes {
    /// How many times.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Time `i` (`i < len()`).
    fn at(&self, i: usize) -> f64;
}

impl OutputTimes for [f64] {
    fn len(&self) -> usize {
        <[f64]>::len(self)
    }
    fn at(&self, i: usize) -> f64 {
        self[i]
    }
}

/// Factor on the root tolerance that sets the re-fire guard after an event.
const GUARD_FACTOR: f64 = 10.0;

/// An integration in progress of a hybrid [`System`] with `N` states.
///
/// The system itself is not owned: every call takes it, so a caller may change the system's
/// inputs between calls and then call [`Integrator::refresh`] (one fresh derivative; the step
/// size and the error history are kept), or replace the state with
/// [`Integrator::set_state`] (a jump: the step size is chosen anew).
///
/// ```
/// use drillcore::integrate::{Integrator, Options, System};
/// use nalgebra::SVector;
///
/// /// x' = −x + u with an input u held between calls.
/// struct Lag { u: f64 }
/// impl System<1> for Lag {
///     fn rhs(&self, _t: f64, y: &SVector<f64, 1>, dy: &mut SVector<f64, 1>) {
///         dy[0] = -y[0] + self.u;
///     }
/// }
///
/// let mut sys = Lag { u: 1.0 };
/// let mut run = Integrator::new(&sys, 0.0, SVector::from([0.0]), Options::new(1e-10, 1e-12))?;
/// run.advance_to(&mut sys, 1.0, &[], &mut |_, _, _| {})?;
/// sys.u = 0.0; // the input changes at t = 1
/// run.refresh(&sys)?;
/// run.advance_to(&mut sys, 2.0, &[], &mut |_, _, _| {})?;
/// let want = (1.0 - (-1.0f64).exp()) * (-1.0f64).exp();
/// assert!((run.y()[0] - want).abs() < 1e-9);
/// # Ok::<(), drillcore::integrate::SolveError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Integrator<const N: usize> {
    opts: Options<N>,
    stepper: Dopri5<N>,
    /// Whether the stepper has chosen its first step (deferred to the first advance, so the
    /// first step is bounded by the first requested time).
    started: bool,
    scratch: EventScratch,
    rate: EventRate,
    guard: Guard,
    hits: Vec<EventHit>,
    /// The last advance stopped at a posted attempt.
    suspended: bool,
}

impl<const N: usize> Integrator<N> {
    /// Starts at `(t0, y0)`: checks the options, the time and the state, and evaluates the event
    /// functions. The derivative and the first step are computed by the first advance.
    pub fn new<S: System<N>>(
        sys: &S,
        t0: f64,
        y0: SVector<f64, N>,
        opts: Options<N>,
    ) -> Result<Self, SolveError> {
        opts.validate()?;
        if !t0.is_finite() {
            return Err(SolveError::InvalidTimeSpan { t0, t_end: t0 });
        }
        check_state(&y0)?;
        let n_events = sys.n_events();
        let mut scratch = EventScratch::new(n_events);
        sys.events(t0, &y0, &mut scratch.g_prev);
        Ok(Self {
            rate: EventRate::new(opts.zeno_events, opts.zeno_window),
            opts,
            stepper: Dopri5::at(t0, y0),
            started: false,
            scratch,
            guard: Guard::default(),
            hits: Vec::new(),
            suspended: false,
        })
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.stepper.t
    }

    /// Current state.
    pub fn y(&self) -> &SVector<f64, N> {
        &self.stepper.y
    }

    /// Proposed size of the next step (0 before the first advance).
    pub fn h(&self) -> f64 {
        self.stepper.h
    }

    /// Counters since the start.
    pub fn stats(&self) -> Stats {
        self.stepper.stats
    }

    /// The options of this integration.
    pub fn options(&self) -> &Options<N> {
        &self.opts
    }

    /// Sets the flag that stops the integration at its next step (`Options::cancel`).
    pub fn set_cancel(&mut self, cancel: Option<super::Cancel>) {
        self.opts.cancel = cancel;
    }

    /// From now on the stages of every attempt are evaluated by the caller, several
    /// integrations side by side: [`Integrator::advance_or_post`] returns when its next
    /// attempt is posted ([`Integrator::posted`]) and goes on after [`Integrator::fulfil`].
    pub(crate) fn await_stages(&mut self) {
        self.stepper.await_stages();
    }

    /// The posted attempt: time, step size, state and the derivative at it.
    pub(crate) fn posted(&self) -> Option<(f64, f64, &SVector<f64, N>, &SVector<f64, N>)> {
        self.stepper.posted()
    }

    /// Hands in the evaluated posted attempt (see `Dopri5::fulfil`).
    pub(crate) fn fulfil(
        &mut self,
        write: impl FnOnce(&mut super::dopri5::Stages<N>) -> (f64, Option<(f64, f64)>),
    ) {
        self.stepper.fulfil(write);
    }

    /// The events handled since the start (or since the last [`Integrator::clear_events`]), in
    /// time order.
    pub fn events(&self) -> &[EventHit] {
        &self.hits
    }

    /// Forgets the handled events (the counters in [`Integrator::stats`] keep counting).
    pub fn clear_events(&mut self) {
        self.hits.clear();
    }

    /// The system's inputs changed at the current time (a sampled controller's new output, a
    /// setpoint): re-evaluates the derivative and the event functions; the step size and the
    /// error history are kept. One evaluation of `f`.
    pub fn refresh<S: System<N>>(&mut self, sys: &S) -> Result<(), SolveError> {
        if self.started {
            let (t, y) = (self.stepper.t, self.stepper.y);
            self.stepper.restart(sys, t, y, t, &self.opts, false)?;
        }
        sys.events(self.stepper.t, &self.stepper.y, &mut self.scratch.g_prev);
        self.guard = Guard::default();
        Ok(())
    }

    /// Replaces the state at the current time (a jump): the derivative is re-evaluated and the
    /// step size chosen anew at the next advance. A non-finite component is an error.
    pub fn set_state<S: System<N>>(
        &mut self,
        sys: &S,
        y: SVector<f64, N>,
    ) -> Result<(), SolveError> {
        check_state(&y)?;
        self.stepper.y = y;
        self.started = false;
        sys.events(self.stepper.t, &y, &mut self.scratch.g_prev);
        self.guard = Guard::default();
        Ok(())
    }

    /// Integrates to `t_stop` (`> t()`), landing on it exactly.
    ///
    /// At each of the non-decreasing times `t_out` (inside `[t(), t_stop]`) calls
    /// `out(sys, t, y)` with the state from the dense output, so outputs cost no extra steps.
    /// Outputs at times up to and including an event time are emitted before the jump.
    ///
    /// Events: after each accepted step the event functions are compared at the step ends and at
    /// `event_samples` interior points; the earliest crossing is refined on the interpolant,
    /// every event that has crossed by then fires (earliest root first) through
    /// [`System::jump`], and the stepper restarts with a fresh derivative (and, after
    /// [`Jump::Reset`], a fresh step size). [`Jump::Stop`] ends the call at the event time
    /// ([`Termination::Stopped`]); a later call goes on from there.
    pub fn advance_to<S: System<N>>(
        &mut self,
        sys: &mut S,
        t_stop: f64,
        t_out: &[f64],
        out: &mut dyn FnMut(&S, f64, &SVector<f64, N>),
    ) -> Result<Termination, SolveError> {
        let done = self.advance_or_post(sys, t_stop, t_out, out)?;
        Ok(done.expect("the stepper evaluates its own stages unless they are awaited"))
    }

    /// [`Integrator::advance_to`] that, once the stages are evaluated outside
    /// ([`Integrator::await_stages`]), returns `Ok(None)` when the next attempt is posted; the
    /// same call again (with the rest of `t_out`) goes on after [`Integrator::fulfil`].
    pub(crate) fn advance_or_post<S: System<N>, T: OutputTimes + ?Sized>(
        &mut self,
        sys: &mut S,
        t_stop: f64,
        t_out: &T,
        out: &mut dyn FnMut(&S, f64, &SVector<f64, N>),
    ) -> Result<Option<Termination>, SolveError> {
        let t0 = self.stepper.t;
        if !(t_stop.is_finite() && t_stop > t0) {
            return Err(SolveError::InvalidTimeSpan { t0, t_end: t_stop });
        }
        if !std::mem::take(&mut self.suspended) {
            // (A call going on after a suspension has the rest of the checked times.)
            let mut previous = t0;
            for index in 0..t_out.len() {
                let t = t_out.at(index);
                if !(t >= previous && t <= t_stop) {
                    return Err(SolveError::InvalidOutputTime { index, t });
                }
                previous = t;
            }
        }
        if !self.started {
            self.stepper.start(sys, t_stop, &self.opts)?;
            self.started = true;
        }
        let opts = &self.opts;
        let stepper = &mut self.stepper;
        let scratch = &mut self.scratch;
        let n_events = scratch.g_prev.len();
        let mut next_out = 0;

        while stepper.t < t_stop {
            if opts.cancel.is_some_and(|c| c.requested()) {
                return Err(SolveError::Interrupted { t: stepper.t });
            }
            if !stepper.step(sys, t_stop, opts)? {
                self.suspended = true;
                return Ok(None);
            }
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
                    &self.guard,
                    scratch,
                );
            if !found {
                let dense = &stepper.dense;
                emit(sys, t_out, &mut next_out, stepper.t, |t| dense.eval(t), out);
                std::mem::swap(&mut scratch.g_prev, &mut scratch.g_end);
                self.guard.mask = 0;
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
            self.guard = Guard {
                mask: 0,
                until: t_event
                    + GUARD_FACTOR * (opts.event_tol + 4.0 * f64::EPSILON * t_event.abs()),
            };
            for k in 0..scratch.roots.len() {
                let (t_root, index) = scratch.roots[k];
                if t_root > t_event && !scratch.crossed_by(sys, index) {
                    continue;
                }
                stepper.stats.n_events += 1;
                self.hits.push(EventHit { t: t_event, index });
                if index < 64 {
                    self.guard.mask |= 1 << index;
                }
                match sys.jump(index, t_event, &mut y) {
                    Jump::Continue => {}
                    Jump::Reset => reset = true,
                    Jump::Stop => {
                        stepper.t = t_event;
                        stepper.y = y;
                        self.started = false;
                        sys.events(t_event, &y, &mut scratch.g_prev);
                        return Ok(Some(Termination::Stopped { t: t_event, index }));
                    }
                }
                self.rate.record(t_event)?;
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(SolveError::NonFinite { t: t_event });
            }
            if t_stop - t_event <= 4.0 * f64::EPSILON * t_stop.abs() {
                // The event is at the stop: nothing is left to integrate before it.
                stepper.t = t_stop;
                stepper.y = y;
                emit(sys, t_out, &mut next_out, t_stop, |_| y, out);
                stepper.restart(sys, t_stop, y, t_stop, opts, reset)?;
                sys.events(t_stop, &y, &mut scratch.g_prev);
                break;
            }
            stepper.restart(sys, t_event, y, t_stop, opts, reset)?;
            sys.events(t_event, &y, &mut scratch.g_prev);
        }
        Ok(Some(Termination::Completed))
    }
}

fn check_state<const N: usize>(y: &SVector<f64, N>) -> Result<(), SolveError> {
    match y.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SolveError::NonFiniteInitialState {
            index,
            value: y[index],
        }),
        None => Ok(()),
    }
}

/// Emits the outputs at requested times up to and including `t_upto`, with the state at each
/// given by `state` (the last step's dense output, or a fixed state at the very end).
fn emit<const N: usize, S: System<N>, T: OutputTimes + ?Sized>(
    sys: &S,
    t_out: &T,
    next: &mut usize,
    t_upto: f64,
    state: impl Fn(f64) -> SVector<f64, N>,
    out: &mut dyn FnMut(&S, f64, &SVector<f64, N>),
) {
    while *next < t_out.len() && t_out.at(*next) <= t_upto {
        let t = t_out.at(*next);
        out(sys, t, &state(t));
        *next += 1;
    }
}
