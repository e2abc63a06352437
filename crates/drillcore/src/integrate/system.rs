//! The interface between a model and the integrator.

use nalgebra::SVector;

use super::dense::Dense;

/// Which sign changes of an event function count as a crossing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// From negative to positive.
    Rising,
    /// From positive to negative.
    Falling,
    /// Either way.
    Either,
}

impl Direction {
    /// Whether a change from `before` to `after` is a crossing in this direction.
    #[inline]
    pub fn admits(self, before: f64, after: f64) -> bool {
        match self {
            Direction::Rising => before < 0.0 && after >= 0.0,
            Direction::Falling => before > 0.0 && after <= 0.0,
            Direction::Either => (before < 0.0 && after >= 0.0) || (before > 0.0 && after <= 0.0),
        }
    }
}

/// What the integrator does after an event has been handled by [`System::jump`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Jump {
    /// The state is unchanged (e.g. a kink in the right-hand side): the derivative is
    /// re-evaluated at the event and the step size carried over.
    Continue,
    /// The state was changed: the derivative is re-evaluated and the step size re-chosen.
    Reset,
    /// End the integration at the event time.
    Stop,
}

/// A hybrid dynamical system `y' = f(t, y)` with event functions `g_i(t, y)` and a jump map.
///
/// `N` is the state dimension; states live on the stack so that stepping allocates nothing.
pub trait System<const N: usize> {
    /// Writes `f(t, y)` into `dy`. Non-finite values are detected by the integrator and
    /// reported as [`crate::integrate::SolveError::NonFinite`].
    fn rhs(&self, t: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>);

    /// Number of event functions. Must not change during an integration.
    fn n_events(&self) -> usize {
        0
    }

    /// Writes `g_i(t, y)` for every event into `g` (length [`System::n_events`]).
    fn events(&self, _t: f64, _y: &SVector<f64, N>, _g: &mut [f64]) {}

    /// Optional shortcut for event location: may return `true` only if no event function can
    /// be admitted as crossing (in its [`System::direction`]) anywhere inside the step of
    /// `dense`, for every state within the enclosure [`Dense::bounds`] of the step's dense
    /// output, given `g_end`, the event functions at the step end. Then the integrator skips
    /// sampling the step's interior points: the outcome is the same as sampling them and
    /// finding nothing. The default, `false`, always samples.
    fn events_cannot_cross(&self, _dense: &Dense<N>, _g_end: &[f64]) -> bool {
        false
    }

    /// Direction in which event `i` fires.
    fn direction(&self, _i: usize) -> Direction {
        Direction::Either
    }

    /// Called when event `i` fires at time `t` with the state `y` (located on the dense
    /// output, just past the crossing). May change `y` and the system's own mode.
    fn jump(&mut self, _i: usize, _t: f64, _y: &mut SVector<f64, N>) -> Jump {
        Jump::Continue
    }
}
