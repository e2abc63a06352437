//! Running the model: whole runs with stored outputs, summary-only runs, and the right-hand
//! side in the public state order.

use crate::integrate::Stats;

use super::contact::WallContact;
use super::formation::Formation;
use super::hybrid::Drillstring;
use super::log::EventCounts;
use super::outputs::Simulation;
use super::rhs::accelerations;
use super::simulator::{Drive, Recording, Simulator};
use super::state::{idx, to_internal};
use super::summary::{Envelope, RunSummary, Sample, SummaryAccumulator};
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
    run_full(params, opts, formation, Drive::Options)
}

/// A whole run closed by `drive`, with its outputs (as [`simulate_formation`]).
pub fn run_full(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    drive: Drive,
) -> Result<Simulation, ModelError> {
    match start(params, opts, formation, drive, Recording::Full)? {
        Ok(mut sim) => {
            // A failure is kept in the simulator and reported by `finish`.
            let _ = sim.advance_to(opts.t_end);
            Ok(sim.finish())
        }
        Err((failure, f_bar)) => {
            let mut out = Simulation::with_capacity(0, f_bar);
            out.summary =
                SummaryAccumulator::new(0, Envelope::NONE).finish(&EventCounts::default());
            out.failure = Some(failure);
            Ok(out)
        }
    }
}

/// [`Simulator::new`], with a run that cannot start — the integrator refuses the initial
/// state (not finite, e.g. from a subnormal gear ratio) — as `Ok(Err((failure, F̄)))`: a failed
/// run at t = 0, not an invalid configuration.
fn start(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    drive: Drive,
    recording: Recording,
) -> Result<Result<Simulator, (ModelError, f64)>, ModelError> {
    match Simulator::new(params, opts, formation, drive, recording) {
        Ok(sim) => Ok(Ok(sim)),
        Err(e @ ModelError::Solve(_)) => {
            let f_bar = Drillstring::with_formation(params, opts, formation)?
                .model
                .f_bar;
            Ok(Err((e, f_bar)))
        }
        Err(e) => Err(e),
    }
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
    run_summary(params, opts, formation, Drive::Options, on_sample)
}

/// [`simulate_summary_with`] closed by `drive` (the batch engine's observer-based LQR).
pub fn run_summary(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    drive: Drive,
    on_sample: &mut dyn FnMut(usize, &Sample),
) -> Result<RunSummary, ModelError> {
    match start_summary(params, opts, formation, drive)? {
        Ok(mut sim) => {
            let _ = sim.advance_with(opts.t_end, on_sample);
            Ok(sim.finish_summary())
        }
        Err(failed) => Ok(failed),
    }
}

/// A summary-only [`Simulator`] at t = 0, or the summary of a run that cannot start (see
/// [`start`]); `Err` for an invalid configuration.
pub(crate) fn start_summary(
    params: &Params,
    opts: &ModelOptions,
    formation: &Formation,
    drive: Drive,
) -> Result<Result<Simulator, RunSummary>, ModelError> {
    Ok(
        start(params, opts, formation, drive, Recording::Summary)?.map_err(|(failure, f_bar)| {
            let acc = SummaryAccumulator::new(0, Envelope::NONE);
            RunSummary {
                summary: acc.finish(&EventCounts::default()),
                stats: Stats::default(),
                f_bar,
                frictionless_fallbacks: 0,
                counts: EventCounts::default(),
                final_layer: 0,
                t_reached: acc.t_last(),
                failure: Some(failure),
            }
        }),
    )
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
    let sp = model.options.setpoints.at(&model.params, t);
    let v_c = model.options.controller.voltage(&model.derived, &sp, &y);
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
