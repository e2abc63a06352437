//! Long work off the interpreter: the GIL released, Ctrl-C seen within a poll interval, and a
//! panic turned into an ordinary exception instead of crossing into Python.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use drillcore::integrate::Cancel;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

/// Set when the interpreter reports a signal; every integration started by [`detached`] holds
/// it and stops at its next step.
static INTERRUPT: AtomicBool = AtomicBool::new(false);

/// How often the calling thread asks the interpreter for pending signals.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work` (handed the cancel flag for its integrations) on a worker thread with the GIL
/// released. Meanwhile this thread checks for signals every [`POLL`]: on Ctrl-C the flag is
/// set, the work stops at its next step and the signal's exception (`KeyboardInterrupt`) is
/// raised. A panic in `work` is a `RuntimeError` naming it.
pub fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(Option<Cancel>) -> T + Send,
) -> PyResult<T> {
    INTERRUPT.store(false, Ordering::Relaxed);
    let cancel = Some(Cancel(&INTERRUPT));
    let (outcome, signal) = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            scope.spawn(move || {
                let outcome = catch_unwind(AssertUnwindSafe(|| work(cancel)));
                let _ = done.send(outcome);
            });
            let mut signal = None;
            loop {
                match finished.recv_timeout(POLL) {
                    Ok(outcome) => return (outcome, signal),
                    Err(mpsc::RecvTimeoutError::Timeout) if signal.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            INTERRUPT.store(true, Ordering::Relaxed);
                            signal = Some(e);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        unreachable!("the worker sends before it ends")
                    }
                }
            }
        })
    });
    INTERRUPT.store(false, Ordering::Relaxed);
    if let Some(e) = signal {
        return Err(e);
    }
    outcome.map_err(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        PyRuntimeError::new_err(format!("internal error in the core (a bug): {message}"))
    })
}
