//! The ensemble engine: `W` runs integrated side by side, one per SIMD lane, each with its own
//! time, step size, error control, events, jumps and contact mode.
//!
//! Every run is a [`Simulator`] whose integrator posts its attempts instead of evaluating them
//! (`Simulator::await_stages`). One round: each run goes on until it posts its next attempt
//! (accepting or rejecting the previous one, locating and handling its events, emitting its
//! outputs, taking its samples — all in the scalar code of one run); then the posted attempts
//! are evaluated together: the Dormand–Prince stages (`integrate::dopri5::stages`, the code the
//! scalar stepper runs at `f64`) and the free-flight right-hand side ([`free_flight_into`]) in
//! [`Lanes<W>`], the motor voltage in lanes when every lane runs the same built-in law (else per
//! lane, the same arithmetic), and a lane in wall contact or with a WOB schedule by its own
//! scalar right-hand side. Lanes are refilled from the queue as runs end.
//!
//! What a lane computes depends on its own run only (its switches are per lane, whether it is
//! evaluated by itself is its own state), so a run's result does not depend on its neighbours,
//! the width, the thread count or the blocks. It differs from the scalar engine's by the vector
//! sin/cos/exp of [`Lane`] (integrate::lane), grown by the dynamics: docs/performance.md has the
//! distribution. The kernel is compiled for AVX-512, AVX2 and the baseline and chosen at run
//! time (`multiversion`); [`Width::detect`] picks 8 lanes with AVX-512F, else 4.

use std::panic::{catch_unwind, AssertUnwindSafe};

use multiversion::multiversion;
use nalgebra::SVector;

use crate::integrate::controller::{beta_power, expo1_power};
use crate::integrate::dopri5::{stages, StageRhs, Stages};
use crate::integrate::lane::{Lane, Lanes};

use super::contact::WallContact;
use super::drive::{eq21, Controller};
use super::rhs::{free_flight_into, Coefficients, Switches};
use super::setpoint::constant_angle;
use super::simulator::Simulator;
use super::state::idx;
use super::summary::{RunSummary, Sample};
use crate::integrate::System;

/// How many runs share a kernel call.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// 4 lanes (AVX2 where the CPU has it, else the baseline instruction set).
    Four,
    /// 8 lanes (AVX-512; on AVX2 two registers a lane vector).
    Eight,
}

impl Width {
    /// The widest the CPU runs: 8 lanes with AVX-512F, else 4.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Width::Eight;
        }
        Width::Four
    }

    /// Lanes per kernel call.
    pub fn lanes(self) -> usize {
        match self {
            Width::Four => 4,
            Width::Eight => 8,
        }
    }
}

/// How a run of the ensemble ended.
pub(crate) enum Ended {
    /// The run reached its end or failed (the failure is in the summary).
    Finished(Box<RunSummary>),
    /// Its scalar code panicked, with this message.
    Panicked(String),
    /// The lane kernel panicked while it was in it: the run must be redone alone.
    Redo,
}

/// One run in a lane, with the caller's `tag` (case index, kept series).
struct Slot<T> {
    sim: Simulator,
    tag: T,
    /// The formation layer its coefficients were gathered at.
    layer: usize,
}

/// Runs every simulator `next` hands out (`None`: the queue is empty) `width` at a time;
/// `on_sample(tag, i, sample)` gets each run's summary samples, `done(tag, ended)` each end.
pub(crate) fn run<T>(
    width: Width,
    next: &mut dyn FnMut() -> Option<(Simulator, T)>,
    on_sample: &mut dyn FnMut(&mut T, usize, &Sample),
    done: &mut dyn FnMut(T, Ended),
) {
    match width {
        Width::Four => run_lanes::<4, T>(next, on_sample, done, kernel_4),
        Width::Eight => run_lanes::<8, T>(next, on_sample, done, kernel_8),
    }
}

/// Evaluates the posted attempts of the filled lanes (see [`kernel`]).
type Kernel<const W: usize> = fn(&mut Batch<W>, &[Option<&Simulator>; W]);

fn run_lanes<const W: usize, T>(
    next: &mut dyn FnMut() -> Option<(Simulator, T)>,
    on_sample: &mut dyn FnMut(&mut T, usize, &Sample),
    done: &mut dyn FnMut(T, Ended),
    kernel: Kernel<W>,
) {
    let mut slots: [Option<Slot<T>>; W] = std::array::from_fn(|_| None);
    let mut batch: Option<Batch<W>> = None;
    loop {
        // Every lane goes on to its next posted attempt (refilled as runs end).
        for (i, lane) in slots.iter_mut().enumerate() {
            loop {
                if lane.is_none() {
                    let Some((mut sim, tag)) = next() else { break };
                    sim.await_stages();
                    batch
                        .get_or_insert_with(|| Batch::new(&sim))
                        .gather_run(i, &sim);
                    let layer = sim.system().layer;
                    *lane = Some(Slot { sim, tag, layer });
                }
                let slot = lane.as_mut().expect("filled above");
                let t_end = slot.sim.t_end();
                let (sim, tag) = (&mut slot.sim, &mut slot.tag);
                let step = catch_unwind(AssertUnwindSafe(|| {
                    sim.advance_or_post(t_end, &mut |k, x| on_sample(tag, k, x))
                }));
                match step {
                    Ok(Ok(false)) => {
                        if slot.sim.system().layer != slot.layer {
                            slot.layer = slot.sim.system().layer;
                            if let Some(b) = &mut batch {
                                b.gather_run(i, &slot.sim);
                            }
                        }
                        break;
                    }
                    Ok(_) => {
                        // Reached t_end, or failed (the failure is kept in the summary).
                        let Slot { sim, tag, .. } = lane.take().expect("filled");
                        done(tag, Ended::Finished(Box::new(sim.finish_summary())));
                    }
                    Err(payload) => {
                        let Slot { tag, .. } = lane.take().expect("filled");
                        done(tag, Ended::Panicked(panic_message(payload)));
                    }
                }
            }
        }
        if slots.iter().all(Option::is_none) {
            return;
        }
        let batch = batch.as_mut().expect("made with the first run");
        let sims: [Option<&Simulator>; W] =
            std::array::from_fn(|i| slots[i].as_ref().map(|s| &s.sim));
        if catch_unwind(AssertUnwindSafe(|| kernel(batch, &sims))).is_err() {
            for lane in &mut slots {
                if let Some(slot) = lane.take() {
                    done(slot.tag, Ended::Redo);
                }
            }
            continue;
        }
        for (i, lane) in slots.iter_mut().enumerate() {
            if let Some(slot) = lane {
                let (_, run) = slot.sim.parts();
                run.fulfil(|out| batch.scatter(i, out));
            }
        }
    }
}

fn panic_message(payload: Box<dyn std::any::Any + Send>) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

type LaneState<const W: usize> = SVector<Lanes<W>, 11>;

/// The lane-side data of one kernel call: per-run constants (gathered when a run enters a lane
/// or changes layer) and the attempt's stages.
struct Batch<const W: usize> {
    coef: Coefficients<Lanes<W>>,
    switches: Switches<[bool; W]>,
    rtol: LaneState<W>,
    atol: LaneState<W>,
    k: [LaneState<W>; 7],
    y_stage6: LaneState<W>,
    y1: LaneState<W>,
    err: Lanes<W>,
    /// err^EXPO1 and max(err, MIN_ERR_OLD)^BETA for the step-size controller.
    fac11: Lanes<W>,
    err_beta: Lanes<W>,
}

impl<const W: usize> Batch<W> {
    /// Every lane with the constants of `sim`.
    fn new(sim: &Simulator) -> Self {
        let z = SVector::from_element(Lanes::splat(0.0));
        let mut batch = Self {
            coef: Coefficients::splat(&sim.system().model.coef),
            switches: Switches {
                bit_contact: [true; W],
                n_b_is_one: [true; W],
                elastic_moment: [true; W],
            },
            rtol: z,
            atol: z,
            k: [z; 7],
            y_stage6: z,
            y1: z,
            err: Lanes::splat(0.0),
            fac11: Lanes::splat(0.0),
            err_beta: Lanes::splat(0.0),
        };
        for i in 0..W {
            batch.gather_run(i, sim);
        }
        batch
    }

    /// Lane `i` takes the constants of `sim`'s model and tolerances.
    fn gather_run(&mut self, i: usize, sim: &Simulator) {
        let m = &sim.system().model;
        self.coef.set_lane(i, &m.coef);
        self.switches.set_lane(i, m.switches);
        let opts = sim.integrator_options();
        for c in 0..11 {
            self.rtol[c].set(i, opts.rtol[c]);
            self.atol[c].set(i, opts.atol[c]);
        }
    }

    /// Writes lane `i`'s stages, stage-6 argument and solution; returns its error norm and,
    /// where they are finite, the controller's powers of it.
    fn scatter(&self, i: usize, out: &mut Stages<11>) -> (f64, Option<(f64, f64)>) {
        for (ks, lanes) in out.k.iter_mut().zip(&self.k).skip(1) {
            for (v, l) in ks.iter_mut().zip(lanes.iter()) {
                *v = l.get(i);
            }
        }
        for (v, l) in out.y_stage6.iter_mut().zip(self.y_stage6.iter()) {
            *v = l.get(i);
        }
        for (v, l) in out.y1.iter_mut().zip(self.y1.iter()) {
            *v = l.get(i);
        }
        let err = self.err.get(i);
        let (fac11, err_beta) = (self.fac11.get(i), self.err_beta.get(i));
        // Zero, subnormal or non-finite norms take the scalar path (ln of them).
        let usable = err.is_normal() && fac11.is_normal() && err_beta.is_normal();
        (err, usable.then_some((fac11, err_beta)))
    }
}

fn lane_of<const W: usize>(y: &LaneState<W>, i: usize) -> SVector<f64, 11> {
    SVector::from_fn(|c, _| y[c].get(i))
}

/// A lane the vector right-hand side does not cover: wall contact or a WOB schedule (its F̄
/// term). The decision is the lane's own, so no lane's result depends on its neighbours.
fn by_itself(sim: &Simulator) -> bool {
    let sys = sim.system();
    sys.contact() != WallContact::Free || !sys.model.options.setpoints.f_0.is_empty()
}

/// The built-in law every lane runs at a constant setpoint, if they share one: then the motor
/// voltage is computed in lanes, else per lane ([`Drillstring::voltage`](super::Drillstring::voltage),
/// the same arithmetic).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Law {
    /// V_c = K_m n ω_d.
    Open,
    /// A held voltage (a sampled law between its samples).
    Held,
    /// Eq. 21.
    Eq21,
    /// Each lane's own law.
    PerLane,
}

/// The lanes' law and its per-lane inputs (gains, ω_d, reference-angle offset, held voltage).
struct Voltage<const W: usize> {
    law: Law,
    k: [Lanes<W>; 5],
    omega_d: Lanes<W>,
    offset: Lanes<W>,
    held: Lanes<W>,
}

impl<const W: usize> Voltage<W> {
    /// The law of `sims` and its inputs, read lane by lane.
    fn of(sims: &[&Simulator; W]) -> Self {
        let z = Lanes::splat(0.0);
        let mut v = Self {
            law: Law::PerLane,
            k: [z; 5],
            omega_d: z,
            offset: z,
            held: z,
        };
        for (i, sim) in sims.iter().enumerate() {
            let sys = sim.system();
            let m = &sys.model;
            let law = match m.options.controller {
                _ if sys.custom_law.is_some() || !m.options.setpoints.is_constant() => Law::PerLane,
                Controller::OpenLoop => Law::Open,
                Controller::Voltage(u) => {
                    v.held.set(i, u);
                    Law::Held
                }
                Controller::StateFeedback { k } => {
                    for (kj, g) in v.k.iter_mut().zip(k) {
                        kj.set(i, g);
                    }
                    Law::Eq21
                }
                _ => Law::PerLane,
            };
            if law == Law::PerLane || (i > 0 && law != v.law) {
                v.law = Law::PerLane;
                return v;
            }
            v.law = law;
            v.omega_d.set(i, m.params.omega_d);
            v.offset.set(i, m.options.setpoints.angle_offset);
        }
        v
    }

    /// V_c of the lanes at times `t` and states `y` (coefficients `c`).
    #[inline(always)]
    fn at(
        &self,
        c: &Coefficients<Lanes<W>>,
        sims: &[&Simulator; W],
        t: Lanes<W>,
        y: &LaneState<W>,
    ) -> Lanes<W> {
        match self.law {
            Law::Open => c.n_k_m * self.omega_d,
            Law::Held => self.held,
            Law::Eq21 => {
                let angle = constant_angle(self.omega_d, t, self.offset);
                let (phi, phi_rt) = (y[idx::PHI], y[idx::PHI_RT]);
                let x = [
                    phi - phi_rt,
                    y[idx::PHI_DOT],
                    phi_rt,
                    y[idx::PHI_RT_DOT],
                    y[idx::CURRENT],
                ];
                eq21(&self.k, c.n_k_m * self.omega_d, self.omega_d, angle, x)
            }
            Law::PerLane => Lanes(std::array::from_fn(|i| {
                sims[i].system().voltage(t.get(i), &lane_of(y, i))
            })),
        }
    }
}

/// The right-hand side of the lanes: [`free_flight_into`] in lanes, the voltage in lanes or
/// per lane, and the lanes [`by_itself`] by their own scalar right-hand side.
struct LaneRhs<'a, const W: usize> {
    sims: [&'a Simulator; W],
    alone: [bool; W],
    coef: &'a Coefficients<Lanes<W>>,
    switches: Switches<[bool; W]>,
    voltage: Voltage<W>,
}

impl<const W: usize> StageRhs<Lanes<W>, 11> for LaneRhs<'_, W> {
    #[inline(always)]
    fn eval(&mut self, t: Lanes<W>, y: &LaneState<W>, dy: &mut LaneState<W>) {
        let c = self.coef;
        let v_c = self.voltage.at(c, &self.sims, t, y);
        free_flight_into(c, self.switches, y, v_c, dy);
        for i in (0..W).filter(|&i| self.alone[i]) {
            let mut dyi = SVector::zeros();
            self.sims[i]
                .system()
                .rhs(t.get(i), &lane_of(y, i), &mut dyi);
            for (k, v) in dyi.iter().enumerate() {
                dy[k].set(i, *v);
            }
        }
    }
}

/// The posted attempts of the filled lanes of `sims`, evaluated together into `batch`. An empty
/// lane repeats the first filled one (its results are not read).
#[inline(always)]
fn kernel<const W: usize>(batch: &mut Batch<W>, sims: &[Option<&Simulator>; W]) {
    let first = sims
        .iter()
        .position(Option::is_some)
        .expect("a filled lane");
    let sims: [&Simulator; W] = std::array::from_fn(|i| sims[i].or(sims[first]).expect("filled"));
    let posted = sims.map(|sim| sim.posted().expect("every filled lane has posted"));
    let t = Lanes(posted.map(|p| p.0));
    let h = Lanes(posted.map(|p| p.1));
    let y: LaneState<W> = SVector::from_fn(|c, _| Lanes(std::array::from_fn(|i| posted[i].2[c])));
    batch.k[0] = SVector::from_fn(|c, _| Lanes(std::array::from_fn(|i| posted[i].3[c])));
    let mut rhs = LaneRhs {
        alone: std::array::from_fn(|i| by_itself(sims[i])),
        voltage: Voltage::of(&sims),
        sims,
        coef: &batch.coef,
        switches: batch.switches,
    };
    batch.err = stages(
        t,
        h,
        &y,
        &mut batch.k,
        &mut batch.y_stage6,
        &mut batch.y1,
        &batch.rtol,
        &batch.atol,
        &mut rhs,
    );
    // ln per lane (libm's; the vector exps are within 1 ulp).
    let ln_err = batch.err.map(f64::ln);
    batch.fac11 = expo1_power(ln_err);
    batch.err_beta = beta_power(ln_err);
}

/// [`kernel`] at 4 lanes, compiled for AVX2 (and AVX-512) and the baseline, chosen at run time.
#[multiversion(targets("x86_64+avx2", "x86_64+avx512f"))]
fn kernel_4(batch: &mut Batch<4>, sims: &[Option<&Simulator>; 4]) {
    kernel(batch, sims)
}

/// [`kernel`] at 8 lanes, compiled for AVX-512, AVX2 (two registers a lane vector) and the
/// baseline, chosen at run time.
#[multiversion(targets("x86_64+avx2", "x86_64+avx512f"))]
fn kernel_8(batch: &mut Batch<8>, sims: &[Option<&Simulator>; 8]) {
    kernel(batch, sims)
}
