//! Many runs in parallel: summary-only simulations of independent cases on a rayon thread
//! pool, results in input order.
//!
//! * Each case is a `(Params, ModelOptions, Formation)`; it runs with
//!   [`simulate_summary`], so no time series or event log is kept (memory per case is O(1);
//!   the result vector is the only O(n) allocation).
//! * One case failing — an invalid configuration, an integration failure (step-size
//!   underflow, step budget, event storm, non-finite state) or even a panic — is recorded in
//!   its [`CaseResult::failure`] and does not affect the others.
//! * Results are in input order and each case is computed sequentially on one thread, so they
//!   are bitwise identical whatever the number of threads.
//! * A local [`rayon::ThreadPool`] is built per call with the requested number of threads
//!   (`0`: rayon's default, the available parallelism or `RAYON_NUM_THREADS`), so a batch
//!   never competes with the global pool of the embedding program.

use std::panic::{catch_unwind, AssertUnwindSafe};

use rayon::prelude::*;
use thiserror::Error;

use crate::model::{simulate_summary, Formation, ModelError, ModelOptions, Params, RunSummary};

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
    run_built(|| Ok(case.clone()))
}

fn run_built(build: impl FnOnce() -> Result<Case, ModelError>) -> CaseResult {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let case = build()?;
        simulate_summary(&case.params, &case.options, &case.formation)
    }));
    match outcome {
        Ok(Ok(run)) => {
            let failure = run.failure.clone().map(CaseFailure::Model);
            CaseResult { run, failure }
        }
        Ok(Err(e)) => CaseResult {
            run: RunSummary::default(),
            failure: Some(CaseFailure::Model(e)),
        },
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            CaseResult {
                run: RunSummary::default(),
                failure: Some(CaseFailure::Panic(message)),
            }
        }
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
            .map(|i| run_built(|| case(i)))
            .collect()
    }))
}
