//! A run stops at its next step once its cancel flag is set, keeping its outputs so far.

use std::sync::atomic::{AtomicBool, Ordering};

use drillcore::integrate::Cancel;
use drillcore::model::{simulate, ModelOptions, Params};

static STOP: AtomicBool = AtomicBool::new(false);

#[test]
fn a_cancelled_run_stops_with_its_time_and_keeps_its_outputs() {
    let p = Params::table1();
    let free = ModelOptions {
        t_end: 2.0,
        cancel: Some(Cancel(&STOP)),
        ..ModelOptions::default()
    };
    let done = simulate(&p, &free).unwrap();
    assert!(done.failure.is_none(), "{:?}", done.failure);
    STOP.store(true, Ordering::Relaxed);
    let stopped = simulate(&p, &free).unwrap();
    STOP.store(false, Ordering::Relaxed);
    let failure = stopped.failure.expect("interrupted");
    assert_eq!(failure.kind(), "interrupted");
    assert_eq!(failure.time(), Some(0.0));
    assert!(stopped.t.len() <= 1);
}
