//! Many runs in parallel: summary-only simulations of independent cases on a rayon thread
//! pool, results in input order.
//!
//! * Each case is a `(Params, ModelOptions, Formation)`; it runs with
//!   [`simulate_summary`](crate::model::simulate_summary), so no time series or event log is kept (memory per case is O(1);
//!   the result vector is the only O(n) allocation).
//! * One case failing — an invalid configuration, an integration failure (step-size
//!   underflow, step budget, event storm, non-finite state) or even a panic — is recorded in
//!   its [`CaseResult::failure`] and does not affect the others.
//! * Results are in input order and each case is computed by one thread, so they are bitwise
//!   identical whatever the number of threads. By default ([`Engine`]) a thread runs several
//!   cases side by side in SIMD lanes ([`crate::model::ensemble`]); a case's result does not
//!   depend on which cases share its lanes, and agrees with the scalar engine to round-off.
//! * Optionally ([`run_batch_series`]) a decimated series of selected signals is kept per case
//!   (every k-th summary sample), memory O(signals × samples / k) per case.
//! * A local [`rayon::ThreadPool`] is built per call with the requested number of threads
//!   (`0`: rayon's default, the available parallelism or `RAYON_NUM_THREADS`), so a batch
//!   never competes with the global pool of the embedding program; one thread or a single
//!   case runs on the calling thread without a pool.

use std::panic::{catch_unwind, AssertUnwindSafe};

use rayon::prelude::*;
use thiserror::Error;

use crate::config::{schema, ConfigError, Kind, RunConfig, Value, FIELDS};
use crate::integrate::Cancel;
use crate::model::ensemble::{self, Ended, Width};
use crate::model::formation::{resolve, LayerTemplate, LAYER_FIELDS};
use crate::model::simulate::{simulate_summary_with, start_summary};
use crate::model::simulator::Drive;
use crate::model::summary::Sample;
use crate::model::{simulate_observed_summary, ObserverController};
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
    /// The observer of `lqr_observer` (its gains `k` those of the case); `None` for the other
    /// laws.
    pub observer: Option<ObserverController>,
}

impl Case {
    /// A homogeneous-formation case.
    pub fn new(params: Params, options: ModelOptions) -> Self {
        Self {
            params,
            options,
            formation: Formation::Homogeneous,
            observer: None,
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
    /// Motor voltage V_c the right-hand side used, V.
    VC,
    /// Motor current I, A.
    Current,
}

impl Signal {
    /// Every signal.
    pub const ALL: [Signal; 9] = [
        Signal::BitSpeed,
        Signal::TableSpeed,
        Signal::Wob,
        Signal::TopTorque,
        Signal::LateralR,
        Signal::Axial,
        Signal::ContactMode,
        Signal::VC,
        Signal::Current,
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
            Signal::VC => "v_c",
            Signal::Current => "current",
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
            Signal::VC => s.v_c,
            Signal::Current => s.current,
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

impl SeriesSpec {
    /// A request laid out as `{signals = [names], every = k}` (every ≥ 1, default 1), for a
    /// batch with `overrides` (which must not change the time grid).
    pub fn from_table(
        entries: &[(String, Value)],
        overrides: &Overrides,
    ) -> Result<Self, ConfigError> {
        let allowed = Signal::ALL.map(Signal::name).join(", ");
        let mut spec = SeriesSpec {
            every: 1,
            signals: Vec::new(),
        };
        for (key, v) in entries {
            match (key.as_str(), v) {
                ("every", Value::Int(k)) if *k >= 1 => spec.every = *k as usize,
                ("every", v) => {
                    let message = format!("series.every = {} must be an integer >= 1", v.repr());
                    return Err(ConfigError::value("series.every", message, "integer >= 1"));
                }
                ("signals", Value::List(names)) => {
                    for name in names {
                        let found = match name {
                            Value::Text(s) => Signal::from_name(s),
                            _ => None,
                        };
                        let message =
                            format!("unknown series signal {}; allowed: {allowed}", name.repr());
                        let signal = found.ok_or_else(|| {
                            ConfigError::value("series.signals", message, &allowed)
                        })?;
                        spec.signals.push(signal);
                    }
                }
                ("signals", _) => {
                    let message = "series.signals must be a list of signal names".to_string();
                    return Err(ConfigError::value("series.signals", message, allowed));
                }
                (other, _) => {
                    let message = format!("unknown series key {other:?}; allowed: signals, every");
                    let key = format!("series.{other}");
                    return Err(ConfigError::value(&key, message, "signals, every"));
                }
            }
        }
        if overrides
            .keys()
            .iter()
            .any(|k| k == "run.t_end" || k == "run.dt")
        {
            let message = "series needs one time grid: run.t_end and run.dt cannot be \
                           overridden per case";
            let allowed = "no run.t_end / run.dt overrides";
            return Err(ConfigError::value("series", message.into(), allowed));
        }
        Ok(spec)
    }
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

/// Which engine runs a batch. A case's result depends only on the case and the engine (not on
/// the thread count, the chunks or its neighbours); the two engines agree to round-off (the
/// ensemble's vector sin/cos/exp, docs/performance.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// One case at a time per thread.
    Scalar,
    /// Several cases side by side in SIMD lanes per thread ([`crate::model::ensemble`]).
    Ensemble(Width),
}

impl Engine {
    /// The names [`Engine::from_name`] accepts.
    pub const NAMES: &'static str = "'auto', 'scalar', 'lanes4' or 'lanes8'";

    /// `auto` (the default), `scalar`, `lanes4` (4 lanes) or `lanes8` (8 lanes).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "auto" => Some(Engine::default()),
            "scalar" => Some(Engine::Scalar),
            "lanes4" => Some(Engine::Ensemble(Width::Four)),
            "lanes8" => Some(Engine::Ensemble(Width::Eight)),
            _ => None,
        }
    }
}

impl Default for Engine {
    /// The ensemble at the widest width the CPU runs ([`Width::detect`]).
    fn default() -> Self {
        Engine::Ensemble(Width::detect())
    }
}

/// Runs one case (summary only), turning every failure into data.
pub fn run_case(case: &Case) -> CaseResult {
    run_built(|| Ok(case.clone()), None)
}

/// Appends sample `i` to the kept series of `spec` if it is on the decimated grid.
fn keep_sample(spec: Option<&SeriesSpec>, kept: &mut [Vec<f64>], i: usize, x: &Sample) {
    if let Some(spec) = spec {
        if i.is_multiple_of(spec.every.max(1)) {
            for (v, sig) in kept.iter_mut().zip(&spec.signals) {
                v.push(sig.of(x));
            }
        }
    }
}

fn no_series(series: Option<&SeriesSpec>) -> Vec<Vec<f64>> {
    series.map_or_else(Vec::new, |s| vec![Vec::new(); s.signals.len()])
}

fn run_built(
    build: impl FnOnce() -> Result<Case, ModelError>,
    series: Option<&SeriesSpec>,
) -> CaseResult {
    let mut kept = no_series(series);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let case = build()?;
        let mut keep = |i: usize, x: &Sample| keep_sample(series, &mut kept, i, x);
        let (p, o, f) = (&case.params, &case.options, &case.formation);
        match &case.observer {
            None => simulate_summary_with(p, o, f, &mut keep),
            Some(obs) => simulate_observed_summary(p, o, f, obs, &mut keep),
        }
    }))
    .map_err(panic_message);
    case_result(outcome, kept)
}

/// The result of a case from how it ended: its summary, an invalid configuration, or a panic.
fn case_result(
    outcome: Result<Result<RunSummary, ModelError>, String>,
    series: Vec<Vec<f64>>,
) -> CaseResult {
    let (run, failure) = match outcome {
        Ok(Ok(run)) => {
            let failure = run.failure.clone().map(CaseFailure::Model);
            (run, failure)
        }
        Ok(Err(e)) => (RunSummary::default(), Some(CaseFailure::Model(e))),
        Err(message) => (RunSummary::default(), Some(CaseFailure::Panic(message))),
    };
    CaseResult {
        run,
        failure,
        series,
    }
}

fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// A case of an ensemble block in its lane: its index and kept series.
struct InLane {
    index: usize,
    kept: Vec<Vec<f64>>,
}

/// Runs the cases `range` on the calling thread in the lanes of `width`; a case the lanes do
/// not take (the continuous observer, a configuration that fails, a run that cannot start)
/// runs alone. Results in index order.
fn ensemble_block<F>(
    range: std::ops::Range<usize>,
    width: Width,
    series: Option<&SeriesSpec>,
    case: &F,
) -> Vec<CaseResult>
where
    F: Fn(usize) -> Result<Case, ModelError> + Sync,
{
    let first = range.start;
    let results = std::cell::RefCell::new(vec![CaseResult::default(); range.len()]);
    let mut queue = range;
    let mut next = || {
        for i in queue.by_ref() {
            let started = catch_unwind(AssertUnwindSafe(|| {
                let case = case(i)?;
                if case.observer.is_some() {
                    return Ok(None);
                }
                let (p, o, f) = (&case.params, &case.options, &case.formation);
                Ok(Some(start_summary(p, o, f, Drive::Options)?))
            }));
            let outcome = match started {
                Ok(Ok(Some(Ok(sim)))) => {
                    let kept = no_series(series);
                    return Some((sim, InLane { index: i, kept }));
                }
                Ok(Ok(None)) => {
                    results.borrow_mut()[i - first] = run_built(|| case(i), series);
                    continue;
                }
                Ok(Ok(Some(Err(failed)))) => Ok(Ok(failed)),
                Ok(Err(e)) => Ok(Err(e)),
                Err(payload) => Err(panic_message(payload)),
            };
            results.borrow_mut()[i - first] = case_result(outcome, no_series(series));
        }
        None
    };
    let mut on_sample =
        |lane: &mut InLane, i: usize, x: &Sample| keep_sample(series, &mut lane.kept, i, x);
    let mut done = |lane: InLane, ended: Ended| {
        let result = match ended {
            Ended::Finished(run) => case_result(Ok(Ok(*run)), lane.kept),
            Ended::Panicked(message) => case_result(Err(message), lane.kept),
            Ended::Redo => run_built(|| case(lane.index), series),
        };
        results.borrow_mut()[lane.index - first] = result;
    };
    ensemble::run(width, &mut next, &mut on_sample, &mut done);
    results.into_inner()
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
    run_batch_engine(n, threads, series, Engine::default(), case)
}

/// [`run_batch_series`] on the engine `engine` (see [`Engine`]).
pub fn run_batch_engine<F>(
    n: usize,
    threads: usize,
    series: Option<&SeriesSpec>,
    engine: Engine,
    case: F,
) -> Result<Vec<CaseResult>, BatchError>
where
    F: Fn(usize) -> Result<Case, ModelError> + Sync,
{
    let lanes = match engine {
        Engine::Scalar => None,
        Engine::Ensemble(width) => Some(width),
    };
    // Blocks of cases share lanes; a few blocks per thread balance the load.
    let block = match lanes {
        None => 1,
        Some(w) => (n / (4 * threads.max(2))).clamp(4 * w.lanes(), 256),
    };
    let run_block = |b: usize| -> Vec<CaseResult> {
        let range = b * block..((b + 1) * block).min(n);
        match lanes {
            None => range.map(|i| run_built(|| case(i), series)).collect(),
            Some(width) => ensemble_block(range, width, series, &case),
        }
    };
    let blocks = n.div_ceil(block);
    if threads == 1 || blocks <= 1 {
        // Nothing to share out: run on the calling thread, without the cost of a pool.
        return Ok((0..blocks).flat_map(run_block).collect());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BatchError::ThreadPool {
            threads,
            message: e.to_string(),
        })?;
    Ok(pool.install(|| {
        (0..blocks)
            .into_par_iter()
            .with_min_len(1)
            .flat_map_iter(run_block)
            .collect()
    }))
}

/// Per-case values of numeric configuration keys: a study's sweep or Monte Carlo draws. Each
/// case is the base configuration with its row of values written through the schema
/// ([`RunConfig::set`]) and then validated ([`RunConfig::validate`]), so a swept value gets
/// exactly the error a single run with that value gets.
#[derive(Clone, Debug, PartialEq)]
pub struct Overrides {
    keys: Vec<String>,
    /// What each key sets, resolved once.
    targets: Vec<Target>,
    columns: Vec<Vec<f64>>,
    n_cases: usize,
}

impl Overrides {
    /// Columns `(key, one value per case)`; a key is any real or integer key of the schema
    /// (`params.k_c`, `solver.rtol`) or one gain (`controller.gains[2]`). Unknown keys, keys
    /// the base configuration does not use, and columns of different lengths are errors.
    pub fn new(base: &RunConfig, columns: Vec<(String, Vec<f64>)>) -> Result<Self, ConfigError> {
        let mut n_cases = None;
        let mut keys = Vec::with_capacity(columns.len());
        let mut values = Vec::with_capacity(columns.len());
        let mut targets = Vec::with_capacity(columns.len());
        for (key, column) in columns {
            let target = override_target(&key)?;
            match target {
                Target::Field(index) => {
                    let f = &FIELDS[index];
                    if !matches!(f.kind, Kind::Real { .. } | Kind::Count { .. }) {
                        return Err(ConfigError::value(
                            &key,
                            format!("{key} cannot be overridden per case: only numeric keys can"),
                            "a numeric key",
                        ));
                    }
                    // The key must be used by the base configuration and have an effect in
                    // it (the values are checked per case).
                    if let Some(e) = f.unused_error(f.name, base) {
                        return Err(e.with_prefix(f.section));
                    }
                    if let Some(u) = f.effective.filter(|u| !(u.test)(base)) {
                        let why = u.explain(&key, base);
                        let message =
                            format!("{why}: it cannot be overridden per case in this study");
                        return Err(ConfigError::value(&key, message, u.text));
                    }
                }
                Target::Gain(_) => {
                    let gains = schema::field("controller", "gains").expect("gains field");
                    if let Some(e) = gains.unused_error(&key, base) {
                        return Err(e);
                    }
                }
            }
            match n_cases {
                None => n_cases = Some((column.len(), key.clone())),
                Some((n, ref first_key)) if n != column.len() => {
                    return Err(ConfigError::value(
                        &key,
                        format!(
                            "{key}: expected {n} cases (as {first_key}) but found {}",
                            column.len()
                        ),
                        format!("{n} values"),
                    ))
                }
                _ => {}
            }
            keys.push(key);
            targets.push(target);
            values.push(column);
        }
        Ok(Self {
            keys,
            targets,
            columns: values,
            n_cases: n_cases.map_or(1, |(n, _)| n),
        })
    }

    /// No overrides: `n_cases` cases of the base configuration (which may differ in their
    /// formations).
    pub fn repeat(n_cases: usize) -> Self {
        Self {
            keys: Vec::new(),
            targets: Vec::new(),
            columns: Vec::new(),
            n_cases,
        }
    }

    /// Number of cases (1 without columns).
    pub fn n_cases(&self) -> usize {
        self.n_cases
    }

    /// The overridden keys.
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// The configuration of case `i`: `base` with the case's values, validated.
    pub fn case(&self, base: &RunConfig, i: usize) -> Result<RunConfig, ConfigError> {
        let mut cfg = *base;
        for ((key, target), column) in self.keys.iter().zip(&self.targets).zip(&self.columns) {
            let v = column[i];
            match *target {
                Target::Field(index) => {
                    let f = &FIELDS[index];
                    f.assign(&mut cfg, &Value::Real(v))
                        .map_err(|e| e.with_prefix(f.section))?;
                }
                Target::Gain(k) => {
                    if !v.is_finite() {
                        let allowed = "a finite number".to_string();
                        return Err(ConfigError::out_of_range(key, v, allowed, None));
                    }
                    cfg.controller.gains[k] = v;
                }
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every case without running any: the first invalid case and its error, if any.
    pub fn first_invalid(&self, base: &RunConfig) -> Option<(usize, ConfigError)> {
        (0..self.n_cases).find_map(|i| self.case(base, i).err().map(|e| (i, e)))
    }
}

/// What an override key sets: a field of the schema (its index in [`FIELDS`]) or one gain.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Target {
    Field(usize),
    Gain(usize),
}

fn override_target(key: &str) -> Result<Target, ConfigError> {
    if let Some(rest) = key.strip_prefix("controller.gains[") {
        if let Some(k) = rest
            .strip_suffix(']')
            .and_then(|d| d.parse::<usize>().ok())
            .filter(|k| *k < 5)
        {
            return Ok(Target::Gain(k));
        }
    }
    FIELDS
        .iter()
        .position(|f| key.split_once('.') == Some((f.section, f.name)))
        .map(Target::Field)
        .ok_or_else(|| crate::config::unknown_key(key))
}

/// The formations of a batch: one template for every case, or one per case.
#[derive(Clone, Debug, PartialEq)]
pub enum CaseFormations {
    /// The same layers for every case (no layers: homogeneous).
    Same(Vec<LayerTemplate>),
    /// Per-case layers.
    PerCase(Vec<Vec<LayerTemplate>>),
}

impl CaseFormations {
    /// Per-case layers from columns of shape `(n_cases, n_layers)` (row-major), one per
    /// [`LAYER_FIELDS`] entry (`None`: the case's parameter value; a NaN entry likewise). A
    /// NaN thickness is padding: a case's layers end at its first NaN thickness, so cases
    /// with fewer layers share one array.
    pub fn from_columns(
        columns: &[Option<Vec<f64>>; 8],
        n_cases: usize,
        n_layers: usize,
    ) -> Result<Self, ConfigError> {
        for (name, c) in LAYER_FIELDS.iter().zip(columns) {
            if let Some(c) = c {
                if c.len() != n_cases * n_layers {
                    return Err(ConfigError::value(
                        &format!("formation.{name}"),
                        format!(
                            "formation.{name}: expected ({n_cases}, {n_layers}) (as \
                             formation.thickness) but found {} values",
                            c.len()
                        ),
                        "one value per case and layer",
                    ));
                }
            }
        }
        let Some(thickness) = &columns[0] else {
            return Err(ConfigError::value(
                "formation.thickness",
                "formation: \"thickness\" is required (it defines the layers)".into(),
                "an array of shape (n_cases, n_layers) or (n_layers,)",
            ));
        };
        let per_case = (0..n_cases)
            .map(|r| {
                (0..n_layers)
                    .map(|l| r * n_layers + l)
                    .take_while(|&at| !thickness[at].is_nan())
                    .map(|at| {
                        std::array::from_fn(|i| {
                            columns[i].as_ref().map(|c| c[at]).filter(|v| !v.is_nan())
                        })
                    })
                    .collect()
            })
            .collect();
        Ok(CaseFormations::PerCase(per_case))
    }

    /// The template of case `i`.
    pub fn template(&self, i: usize) -> &[LayerTemplate] {
        match self {
            CaseFormations::Same(t) => t,
            CaseFormations::PerCase(ts) => &ts[i],
        }
    }
}

/// Runs the cases of `overrides` on `base` (summary only, in parallel), each with its
/// formation from `formations`; a case whose configuration is invalid is recorded as
/// `invalid_config` naming the key and its range. `lqr_observer` runs with `observer` (designed
/// on the base parameters; each case's own Eq. 21 gains act on its estimate), which it needs.
/// With `cancel` set, the cases still running stop at their next step (`interrupted`).
#[allow(clippy::too_many_arguments)]
pub fn run_overrides(
    base: &RunConfig,
    overrides: &Overrides,
    formations: &CaseFormations,
    threads: usize,
    series: Option<&SeriesSpec>,
    observer: Option<&ObserverController>,
    cancel: Option<Cancel>,
    engine: Engine,
) -> Result<Vec<CaseResult>, BatchError> {
    run_batch_engine(overrides.n_cases(), threads, series, engine, |i| {
        let cfg = overrides.case(base, i)?;
        let observer = match (cfg.observer_gains(), observer) {
            (None, _) => None,
            (Some(k), Some(obs)) => Some(ObserverController { k, ..*obs }),
            (Some(_), None) => {
                return Err(ModelError::InvalidConfig(ConfigError::value(
                    "controller.kind",
                    "controller.kind = 'lqr_observer' needs the observer matrices \
                     (Config.observer_arrays() of the base configuration)"
                        .into(),
                    "lqr_observer with an observer, or another kind",
                )));
            }
        };
        Ok(Case {
            formation: resolve(formations.template(i), &cfg.params),
            params: cfg.params,
            options: ModelOptions {
                cancel,
                ..cfg.model_options()
            },
            observer,
        })
    })
}

/// The times of a batch series: the output grid of `cfg` decimated by `every`.
pub fn series_times(cfg: &RunConfig, every: usize) -> Vec<f64> {
    crate::model::outputs::output_times(cfg.run.t_end, cfg.run.dt)
        .into_iter()
        .step_by(every.max(1))
        .collect()
}
