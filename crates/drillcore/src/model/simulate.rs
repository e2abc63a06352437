//! Running the model: whole runs with stored outputs, summary-only runs, and the right-hand
//! side in the public state order.

use crate::integrate::{self, Stats};

use super::contact::WallContact;
use super::formation::Formation;
use super::hybrid::Drillstring;
use super::outputs::{output_times, Simulation};
use super::rhs::accelerations;
use super::state::{idx, to_internal, State};
use super::summary::{sample, RunSummary, Sample, SummaryAccumulator};
use super::{Model, ModelError, ModelOptions, Params};

/// Runs the model: validates `params` and `opts` (an invalid configuration is an `Err`),
/// integrates from the initial state of [`Model::initial_state`] to `opts.t_end` and returns
/// the outputs. An integration failure is not an `Err`: the outputs up to the failure are
/// returned with [`Simulation::failure`] set. The formation is homogeneous (the paper); see
/// [`simulate_formation`].
pub fn simulate(params: &Params, opts: &ModelOptions) -> Result<Simulation, ModelError> {
    simulate_formation(params, opts, &Formation::Homogeneous)
}

/// [`simulate`] drilling `formation` (layer changes are logged as
/// [`ModelEvent::LayerChange`](super::ModelEvent::LayerChange)).
pub fn simulate_formation(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
) -> Result<Simulation, ModelError> {
    let mut sys = Drillstring::with_formation(params, opts, formation)?;
    let times = output_times(opts.t_end, opts.output_dt);
    let mut sim = Simulation::with_capacity(times.len(), sys.model.f_bar);
    let mut acc = SummaryAccumulator::new(times.len(), params.omega_d);
    let result = {
        let sim = &mut sim;
        run(&mut sys, &times, &mut |s: &Drillstring, t, y| {
            sim.record(s, t, y);
            acc.push(&sample(s, t, y));
        })
    };
    match result {
        Ok(stats) => sim.stats = stats,
        Err(e) => sim.failure = Some(ModelError::Solve(e)),
    }
    sim.events = std::mem::take(&mut sys.log);
    sim.frictionless_fallbacks = sys.frictionless_fallbacks;
    sim.summary = acc.finish(&sys.counts);
    sim.failure = sim
        .failure
        .or_else(|| sim.summary.non_finite_failure(acc.t_last()));
    Ok(sim)
}

/// Runs `formation` like [`simulate_formation`] but keeps only the summary ([`RunSummary`]).
/// `Err` only for an invalid configuration.
pub fn simulate_summary(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
) -> Result<RunSummary, ModelError> {
    simulate_summary_with(params, opts, formation, &mut |_, _| {})
}

/// [`simulate_summary`] that also hands every summary sample, with its index on the output
/// grid, to `on_sample` (e.g. to keep a decimated series of a few signals).
pub fn simulate_summary_with(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    on_sample: &mut dyn FnMut(usize, &Sample),
) -> Result<RunSummary, ModelError> {
    let mut sys = Drillstring::with_formation(params, opts, formation)?;
    sys.keep_log = false;
    let times = output_times(opts.t_end, opts.output_dt);
    let mut acc = SummaryAccumulator::new(times.len(), params.omega_d);
    let mut index = 0;
    let result = run(&mut sys, &times, &mut |s: &Drillstring, t, y| {
        let x = sample(s, t, y);
        acc.push(&x);
        on_sample(index, &x);
        index += 1;
    });
    let mut out = RunSummary {
        f_bar: sys.model.f_bar,
        frictionless_fallbacks: sys.frictionless_fallbacks,
        counts: sys.counts,
        final_layer: sys.layer,
        t_reached: acc.t_last(),
        ..Default::default()
    };
    match result {
        Ok(stats) => out.stats = stats,
        Err(e) => out.failure = Some(ModelError::Solve(e)),
    }
    out.summary = acc.finish(&sys.counts);
    out.failure = out
        .failure
        .or_else(|| out.summary.non_finite_failure(acc.t_last()));
    Ok(out)
}

/// Integrates `sys` from its initial state to `t_end` with the run's integrator options.
fn run(
    sys: &mut Drillstring,
    times: &[f64],
    out: &mut dyn FnMut(&Drillstring, f64, &State),
) -> Result<Stats, integrate::SolveError> {
    let opts = sys.model.options;
    let y0 = sys.model.initial_state();
    let iopts = opts.integrator_options::<11>();
    integrate::solve(sys, 0.0, y0, opts.t_end, times, &iopts, out).map(|o| o.stats)
}

/// The model's derivative at (t, state) in public (polar) order, free flight (no wall force),
/// bit contact from the state itself (WOB = k_c (x − s) if x ≥ s), V_c from
/// `opts.controller`. r̈ = a_r + r θ̇², θ̈ = (a_θ − 2 ṙ θ̇)/r from the Cartesian accelerations;
/// requires r > 0 (θ̈ is singular on the axis).
pub fn derivative(
    params: &Params,
    opts: &ModelOptions,
    t: f64,
    state_public: &[f64; 11],
) -> Result<[f64; 11], ModelError> {
    let model = Model::new(*params, *opts)?;
    Ok(derivative_with(&model, t, state_public))
}

/// [`derivative`] for an already validated [`Model`] (F̄ from the model's initial state).
pub fn derivative_with(model: &Model, t: f64, state_public: &[f64; 11]) -> [f64; 11] {
    let y = to_internal(state_public);
    let v_c = model
        .options
        .controller
        .voltage(&model.params, &model.derived, t, &y);
    let dy = accelerations(model, t, &y, v_c, WallContact::Free).dy;
    let (r, rd, th, thd) = (
        state_public[0],
        state_public[1],
        state_public[2],
        state_public[3],
    );
    let (s, c) = th.sin_cos();
    let a_r = dy[idx::X_DOT] * c + dy[idx::Y_DOT] * s;
    let a_t = -dy[idx::X_DOT] * s + dy[idx::Y_DOT] * c;
    let mut out = [0.0; 11];
    out[0] = rd;
    out[1] = a_r + r * thd * thd;
    out[2] = thd;
    out[3] = (a_t - 2.0 * rd * thd) / r;
    out[4..].copy_from_slice(&dy.as_slice()[4..]);
    out
}
