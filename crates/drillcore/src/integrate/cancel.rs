//! Stopping an integration from another thread (a Ctrl-C handler, a time budget, a GUI).

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};

/// A flag that, once set, stops every integration holding it at its next step with
/// [`SolveError::Interrupted`](super::SolveError::Interrupted). The flag lives as long as the
/// program (a `static`), so options holding it stay `Copy`; reading it costs one relaxed atomic
/// load per step.
///
/// ```
/// use std::sync::atomic::{AtomicBool, Ordering};
/// use drillcore::integrate::Cancel;
///
/// static STOP: AtomicBool = AtomicBool::new(false);
/// let cancel = Cancel(&STOP);
/// assert!(!cancel.requested());
/// STOP.store(true, Ordering::Relaxed);
/// assert!(cancel.requested());
/// ```
#[derive(Clone, Copy)]
pub struct Cancel(pub &'static AtomicBool);

impl Cancel {
    /// Whether a stop has been requested.
    #[inline]
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl PartialEq for Cancel {
    /// The same flag.
    fn eq(&self, other: &Self) -> bool {
        std::ptr::eq(self.0, other.0)
    }
}

impl fmt::Debug for Cancel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Cancel({})", self.requested())
    }
}
