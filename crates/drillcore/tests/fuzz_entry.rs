//! Fuzzing the Rust entry points (issue 21, must show 5): `ModelOptions` fields, the
//! `Simulator` setters and `advance_to`, sampled laws and `run_batch` get seeded random
//! finite, non-finite, tiny and huge values. Nothing panics or aborts, no single allocation
//! exceeds what the schema's budgets allow (a counting global allocator of this binary sees
//! every allocation), and every rejection is a typed error naming the field or argument.

#![allow(unsafe_code)] // a counting global allocator needs `unsafe impl GlobalAlloc`

use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};

use drillcore::batch::{run_batch_engine, Case, Engine};
use drillcore::model::ensemble::Width;
use drillcore::model::{
    simulate, simulate_summary, Controller, Drive, Formation, ModelError, ModelOptions, Params,
    Recording, Sensors, Simulator, PUBLIC_NAMES,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Counts the largest allocation of the calling thread (other tests of this binary run in
/// parallel on their own threads).
struct Largest;
thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: delegates every call to the system allocator unchanged; it only records sizes.
unsafe impl GlobalAlloc for Largest {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(layout.size())));
        unsafe { Heap.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(layout.size())));
        unsafe { Heap.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(new_size)));
        unsafe { Heap.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { Heap.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static A: Largest = Largest;

/// The largest single allocation of the calling thread while `f` runs.
fn largest_allocation<T>(f: impl FnOnce() -> T) -> (T, usize) {
    LARGEST.with(|c| c.set(0));
    let out = f();
    (out, LARGEST.with(Cell::get))
}

const MIB: usize = 1 << 20;
/// The sensor history budget (1e6 samples of 6 signals, 48 MB) and some room: no single
/// allocation of any run below may exceed it.
const ANY_RUN: usize = 64 * MIB;
/// A summary-only run with ideal sensors sizes nothing from its length.
const SUMMARY_RUN: usize = MIB;

/// A hostile value: special, tiny, huge, non-finite, or a plausible multiple of `typical`.
fn value(rng: &mut ChaCha8Rng, typical: f64) -> f64 {
    const SPECIAL: [f64; 16] = [
        0.0,
        -0.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MIN_POSITIVE,
        5e-324,
        1e-300,
        -1e-300,
        1e300,
        -1e300,
        f64::MAX,
        -1.0,
        1e-15,
        1e7,
        1e12,
    ];
    match rng.random_range(0..4) {
        0 => SPECIAL[rng.random_range(0..SPECIAL.len())],
        1 => {
            let sign = if rng.random_bool(0.2) { -1.0 } else { 1.0 };
            sign * 10f64.powf(rng.random_range(-30.0..30.0))
        }
        _ => typical * rng.random_range(0.0..4.0),
    }
}

/// A count: 0, small, huge or `usize::MAX`.
fn count(rng: &mut ChaCha8Rng, typical: usize) -> usize {
    match rng.random_range(0..5) {
        0 => 0,
        1 => usize::MAX,
        2 => rng.random_range(0..=1_000_000_000),
        _ => (typical as f64 * rng.random_range(0.0..3.0)) as usize,
    }
}

/// A short run whose budgets keep any accepted case cheap (at most 3000 steps).
fn baseline() -> ModelOptions {
    ModelOptions {
        t_end: 0.5,
        output_dt: 0.01,
        max_steps: 3000,
        max_samples: 100_000,
        ..ModelOptions::default()
    }
}

/// `baseline` with one to three fields hostile; the names of the fields changed.
fn hostile_options(rng: &mut ChaCha8Rng) -> (ModelOptions, Vec<&'static str>) {
    let mut o = baseline();
    let mut changed = Vec::new();
    for _ in 0..rng.random_range(1..=3) {
        let field = rng.random_range(0..17);
        changed.push(match field {
            0 => {
                o.t_end = value(rng, 0.5);
                "t_end"
            }
            1 => {
                o.output_dt = value(rng, 0.01);
                "output_dt"
            }
            2 => {
                o.controller = Controller::table1_state_feedback();
                o.controller_period = value(rng, 0.01);
                "controller_period"
            }
            3 => {
                o.max_step = value(rng, 0.05);
                "max_step"
            }
            4 => {
                o.rtol = value(rng, 1e-6);
                "rtol"
            }
            5 => {
                o.atol = value(rng, 1e-9);
                "atol"
            }
            6 => {
                o.initial.r = value(rng, 1e-3);
                "initial.r"
            }
            7 => {
                o.initial.phi = value(rng, 1.0);
                "initial.phi"
            }
            8 => {
                o.max_steps = count(rng, 3000).min(20_000);
                "max_steps"
            }
            9 => {
                // Any budget up to 1e5 samples (a larger one is a longer run, not a hazard).
                o.max_samples = count(rng, 1000).min(100_000);
                "max_samples"
            }
            10 => {
                o.event_samples = count(rng, 4).min(64);
                "event_samples"
            }
            11 | 12 => {
                o.controller = Controller::table1_state_feedback();
                o.controller_period = 0.01;
                let s = &mut o.sensors.signals[rng.random_range(0..6)];
                match rng.random_range(0..4) {
                    0 => s.delay = value(rng, 0.02),
                    1 => s.period = value(rng, 0.02),
                    2 => s.noise = value(rng, 1.0),
                    _ => s.quantum = value(rng, 0.1),
                }
                "sensors"
            }
            13 => {
                o.contact.baumgarte = value(rng, 20.0);
                "contact.baumgarte"
            }
            14 => {
                o.contact.chatter_window = value(rng, 0.05);
                "contact.chatter_window"
            }
            15 => {
                o.controller = Controller::Voltage(value(rng, 500.0));
                "controller"
            }
            _ => {
                let mut k = drillcore::model::TABLE1_GAINS;
                k[rng.random_range(0..5)] = value(rng, 100.0);
                o.controller = Controller::StateFeedback { k };
                "controller"
            }
        });
    }
    (o, changed)
}

/// Whether `e` is typed and names what was wrong: a configuration error with a key, an
/// argument error with a name, or an integration failure of an accepted run.
fn named(e: &ModelError) -> bool {
    match e.kind() {
        "invalid_config" => e.config_error().is_some_and(|c| !c.key.is_empty()),
        "invalid_argument" => e.to_string().contains(" = "),
        "step_size_too_small"
        | "too_many_steps"
        | "event_accumulation"
        | "non_finite"
        | "controller_error" => e.time().is_some(),
        _ => false,
    }
}

#[test]
fn hostile_model_options_are_typed_errors_within_the_budgets() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let p = Params::table1();
    let (mut refused, mut ran) = (0, 0);
    for case in 0..300 {
        let (o, changed) = hostile_options(&mut rng);
        let full = case % 5 == 0;
        let run = || {
            catch_unwind(AssertUnwindSafe(|| {
                if full {
                    simulate(&p, &o).map(|s| s.failure)
                } else {
                    simulate_summary(&p, &o, &Formation::Homogeneous).map(|s| s.failure)
                }
            }))
        };
        let (outcome, largest) = largest_allocation(run);
        let outcome = outcome.unwrap_or_else(|_| panic!("case {case} panicked: {changed:?}"));
        match &outcome {
            Err(e) => {
                assert!(named(e), "case {case} {changed:?}: untyped {e:?}");
                refused += 1;
            }
            Ok(failure) => {
                if let Some(e) = failure {
                    assert!(named(e), "case {case} {changed:?}: {e:?}");
                }
                ran += 1;
            }
        }
        let bound = if full || o.controller_period > 0.0 {
            ANY_RUN
        } else {
            SUMMARY_RUN
        };
        assert!(
            largest <= bound,
            "case {case} {changed:?}: an allocation of {largest} bytes"
        );
    }
    // The generator reaches both sides.
    assert!(refused > 50 && ran > 50, "{refused} refused, {ran} ran");
}

#[test]
fn hostile_setter_arguments_are_typed_errors_naming_the_argument() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let p = Params::table1();
    let o = baseline();
    for round in 0..60 {
        let mut sim = Simulator::new(
            &p,
            &o,
            &Formation::Homogeneous,
            Drive::Options,
            Recording::Summary,
        )
        .unwrap();
        let ((), largest) = largest_allocation(|| {
            for step in 0..12 {
                let op = rng.random_range(0..6);
                let result = catch_unwind(AssertUnwindSafe(|| match op {
                    0 => ("omega_d", sim.set_omega_d(value(&mut rng, 10.0))),
                    1 => ("f_0", sim.set_f_0(value(&mut rng, 1e5))),
                    2 => ("voltage", sim.set_voltage(value(&mut rng, 500.0))),
                    3 => {
                        let mut y = sim.state();
                        let i = rng.random_range(0..11);
                        y[i] = value(&mut rng, y[i].abs().max(1e-3));
                        (PUBLIC_NAMES[i], sim.set_state(y))
                    }
                    4 => {
                        let t = match rng.random_range(0..3) {
                            0 => value(&mut rng, 0.5),
                            _ => sim.t() + rng.random_range(0.0..0.1),
                        };
                        ("t", sim.advance_to(t))
                    }
                    _ => {
                        let period = value(&mut rng, 0.01);
                        let mut sensors = Sensors::default();
                        sensors.signals[rng.random_range(0..6)].delay = value(&mut rng, 0.02);
                        let drive = Drive::sampled(
                            Controller::table1_state_feedback(),
                            period,
                            &p,
                            sensors,
                        );
                        let Drive::Sampled { law, sensors } = drive else {
                            unreachable!()
                        };
                        ("controller.period", sim.set_sampled(law, sensors))
                    }
                }));
                let (name, result) = result
                    .unwrap_or_else(|_| panic!("round {round} step {step}: op {op} panicked"));
                if let Err(e) = result {
                    assert!(named(&e), "round {round} step {step}: untyped {e:?}");
                    if e.kind() == "invalid_argument" {
                        // A state is refused for the component changed or, once a hostile
                        // input has driven the run out of the borehole, for r.
                        let text = e.to_string();
                        let names_it = |n: &str| text.starts_with(&format!("{n} = "));
                        assert!(names_it(name) || (op == 3 && names_it("r")), "{e}");
                    }
                }
            }
        });
        // The histories of the sampled laws installed are within their budget.
        assert!(
            largest <= ANY_RUN,
            "round {round}: an allocation of {largest} bytes"
        );
    }
}

#[test]
fn a_batch_of_hostile_cases_records_each_failure_in_place() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let p = Params::table1();
    let cases: Vec<Case> = (0..40)
        .map(|i| {
            let o = if i % 4 == 0 {
                baseline()
            } else {
                hostile_options(&mut rng).0
            };
            Case::new(p, o)
        })
        .collect();
    for engine in [Engine::Scalar, Engine::Ensemble(Width::Four)] {
        let got = run_batch_engine(cases.len(), 2, None, engine, |i| Ok(cases[i].clone())).unwrap();
        for (i, r) in got.iter().enumerate() {
            if let Some(f) = &r.failure {
                assert_ne!(f.kind(), "panic", "case {i}: {f}");
            }
            if i % 4 == 0 {
                assert!(r.ok(), "the plain case {i} runs: {:?}", r.failure);
            }
        }
    }
}

#[test]
fn a_summary_only_run_stores_no_output_grid() {
    // 4e6 output samples, within the default budget: nothing is sized from them.
    let o = ModelOptions {
        t_end: 4000.0,
        output_dt: 1e-3,
        ..ModelOptions::default()
    };
    let p = Params::table1();
    let (sim, largest) = largest_allocation(|| {
        Simulator::new(
            &p,
            &o,
            &Formation::Homogeneous,
            Drive::Options,
            Recording::Summary,
        )
    });
    let mut sim = sim.unwrap();
    assert!(largest <= SUMMARY_RUN, "{largest} bytes");
    // And it runs on that grid: the samples of the first second are the grid's.
    let mut seen = Vec::new();
    sim.advance_with(0.01, &mut |k, x| seen.push((k, x.t)))
        .unwrap();
    let want: Vec<(usize, f64)> = (0..=10)
        .map(|k| (k, (k as f64 * 1e-3).min(4000.0)))
        .collect();
    assert_eq!(seen, want);
}
