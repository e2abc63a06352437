//! Many runs in parallel: summary-only simulations of independent cases on a rayon thread
//! pool, results in input order.
//!
//! * Each case is a `(Params, ModelOptions, Formation)`; it runs with
//!   [`simulate_summary`](crate::model::simulate_summary), so no time series or event log is kept (memory per case is O(1);
//!   the result vector is the only O(n) allocation).
//! * One case failing — an invalid configuration, an integration failure (step-size
//!   underflow, step budget, event storm, non-finite state) or even a panic — is recorded in
//!   its [`CaseResult::failure`] and does not affect the others.
//! * Results are in input order and each case is computed sequentially on one thread, so they
//!   are bitwise identical whatever the number of threads.
//! * Optionally ([`run_batch_series`]) a decimated series of selected signals is kept per case
//!   (every k-th summary sample), memory O(signals × samples / k) per case.
//! * A local [`rayon::ThreadPool`] is built per call with the requested number of threads
//!   (`0`: rayon's default, the available parallelism or `RAYON_NUM_THREADS`), so a batch
//!   never competes with the global pool of the embedding program; one thread or a single
//!   case runs on the calling thread without a pool.

use std::panic::{catch_unwind, AssertUnwindSafe};

use rayon::prelude::*;
use thiserror::Error;

use crate::model::simulate::{simulate_summary_with, Sample};
use crate::model::{Formation, ModelError, ModelOptions, Params, RunSummary};

/// One case of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Physical parameters (the formation properties are those of a homogeneous formation).
    pub params: Params,
    /// Run options.
    pub options: ModelOptions,
    /// The formation drilled.
    pub formation: Formation,
}

impl Case {
    /// A homogeneous-formation case.
    pub fn new(params: Params, options: ModelOptions) -> Self {
        Self {
            params,
            options,
            formation: Formation::Homogeneous,
        }
    }
}

/// Why a case has no complete result.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum CaseFailure {
    /// Invalid configuration or integration failure.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The case panicked (a bug); the panic message.
    #[error("panic: {0}")]
    Panic(String),
}

impl CaseFailure {
    /// Short machine-readable name: [`ModelError::kind`], or `panic`.
    pub fn kind(&self) -> &'static str {
        match self {
            CaseFailure::Model(e) => e.kind(),
            CaseFailure::Panic(_) => "panic",
        }
    }

    /// Time of an integration failure, if this is one.
    pub fn time(&self) -> Option<f64> {
        match self {
            CaseFailure::Model(e) => e.time(),
            CaseFailure::Panic(_) => None,
        }
    }
}

/// The result of one case.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CaseResult {
    /// Summary and counters. For an integration failure, those of the run up to the failure
    /// (integrator statistics zero); for an invalid configuration or a panic, the default
    /// (all zero).
    pub run: RunSummary,
    /// `None` when the case reached `t_end`.
    pub failure: Option<CaseFailure>,
    /// The decimated series, one vector per [`SeriesSpec::signals`] entry (empty without a
    /// series request), up to the last sample reached.
    pub series: Vec<Vec<f64>>,
}

/// A signal a batch can record as a decimated series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Bit speed φ̇, rad/s.
    BitSpeed,
    /// Rotary table speed φ̇_rt, rad/s.
    TableSpeed,
    /// WOB, N.
    Wob,
    /// Top torque k_T (φ_rt − φ), N m.
    TopTorque,
    /// Lateral displacement r, m.
    LateralR,
    /// Axial bit displacement x, m.
    Axial,
    /// Contact-mode code (0 free, 1 rolling, 2 sliding, 3 compliant).
    ContactMode,
}

impl Signal {
    /// Every signal.
    pub const ALL: [Signal; 7] = [
        Signal::BitSpeed,
        Signal::TableSpeed,
        Signal::Wob,
        Signal::TopTorque,
        Signal::LateralR,
        Signal::Axial,
        Signal::ContactMode,
    ];

    /// The name used by the bindings (as in `Signals`; `x` as in `PUBLIC_NAMES`).
    pub fn name(self) -> &'static str {
        match self {
            Signal::BitSpeed => "bit_speed",
            Signal::TableSpeed => "table_speed",
            Signal::Wob => "wob",
            Signal::TopTorque => "top_torque",
            Signal::LateralR => "lateral_r",
            Signal::Axial => "x",
            Signal::ContactMode => "contact_mode",
        }
    }

    /// The signal of a name, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    fn of(self, s: &Sample) -> f64 {
        match self {
            Signal::BitSpeed => s.bit_speed,
            Signal::TableSpeed => s.table_speed,
            Signal::Wob => s.wob,
            Signal::TopTorque => s.top_torque,
            Signal::LateralR => s.lateral_r,
            Signal::Axial => s.axial,
            Signal::ContactMode => f64::from(s.contact_mode),
        }
    }
}

/// Which decimated series to keep: `signals` at every `every`-th summary sample (indices 0,
/// every, 2 every, … of the `output_dt` grid).
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesSpec {
    /// Decimation (≥ 1; 0 is taken as 1).
    pub every: usize,
    /// Signals to keep.
    pub signals: Vec<Signal>,
}

impl CaseResult {
    /// Whether the case ran to `t_end`.
    pub fn ok(&self) -> bool {
        self.failure.is_none()
    }
}

/// A batch could not be started.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum BatchError {
    /// The thread pool could not be built.
    #[error("cannot build a thread pool of {threads} threads: {message}")]
    ThreadPool {
        /// Requested number of threads.
        threads: usize,
        /// rayon's message.
        message: String,
    },
}

/// Runs one case (summary only), turning every failure into data.
pub fn run_case(case: &Case) -> CaseResult {
    run_built(|| Ok(case.clone()), None)
}

fn run_built(
    build: impl FnOnce() -> Result<Case, ModelError>,
    series: Option<&SeriesSpec>,
) -> CaseResult {
    let mut kept: Vec<Vec<f64>> =
        series.map_or_else(Vec::new, |s| vec![Vec::new(); s.signals.len()]);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let case = build()?;
        let mut keep = |i: usize, x: &Sample| {
            if let Some(spec) = series {
                if i.is_multiple_of(spec.every.max(1)) {
                    for (v, sig) in kept.iter_mut().zip(&spec.signals) {
                        v.push(sig.of(x));
                    }
                }
            }
        };
        simulate_summary_with(&case.params, &case.options, &case.formation, &mut keep)
    }));
    let (run, failure) = match outcome {
        Ok(Ok(run)) => {
            let failure = run.failure.clone().map(CaseFailure::Model);
            (run, failure)
        }
        Ok(Err(e)) => (RunSummary::default(), Some(CaseFailure::Model(e))),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            (RunSummary::default(), Some(CaseFailure::Panic(message)))
        }
    };
    CaseResult {
        run,
        failure,
        series: kept,
    }
}

/// Runs `cases` in parallel on `threads` threads (0: rayon's default); results in input
/// order.
pub fn run_batch(cases: &[Case], threads: usize) -> Result<Vec<CaseResult>, BatchError> {
    run_batch_with(cases.len(), threads, |i| Ok(cases[i].clone()))
}

/// Runs `n` cases built on the worker threads by `case(i)` (so that no `Vec<Case>` is
/// needed): a case whose builder fails is recorded as that failure. Results in index order.
pub fn run_batch_with<F>(n: usize, threads: usize, case: F) -> Result<Vec<CaseResult>, BatchError>
where
    F: Fn(usize) -> Result<Case, ModelError> + Sync,
{
    run_batch_series(n, threads, None, case)
}

/// [`run_batch_with`] that also keeps the decimated series of `series` (if given) in
/// [`CaseResult::series`].
pub fn run_batch_series<F>(
    n: usize,
    threads: usize,
    series: Option<&SeriesSpec>,
    case: F,
) -> Result<Vec<CaseResult>, BatchError>
where
    F: Fn(usize) -> Result<Case, ModelError> + Sync,
{
    if threads == 1 || n <= 1 {
        // Nothing to share out: run on the calling thread, without the cost of a pool.
        return Ok((0..n).map(|i| run_built(|| case(i), series)).collect());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BatchError::ThreadPool {
            threads,
            message: e.to_string(),
        })?;
    Ok(pool.install(|| {
        (0..n)
            .into_par_iter()
            .with_min_len(1)
            .map(|i| run_built(|| case(i), series))
            .collect()
    }))
}
