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

use crate::integrate::dopri5::{stages, StageRhs};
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
    /// 8 lanes (AVX-512).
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
                run.fulfil(|k, y_stage6, y1| batch.scatter(i, k, y_stage6, y1));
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

    /// Writes lane `i`'s stages, stage-6 argument and solution; returns its error norm.
    fn scatter(
        &self,
        i: usize,
        k: &mut [SVector<f64, 11>; 7],
        y_stage6: &mut SVector<f64, 11>,
        y1: &mut SVector<f64, 11>,
    ) -> f64 {
        for (ks, lanes) in k.iter_mut().zip(&self.k).skip(1) {
            for (v, l) in ks.iter_mut().zip(lanes.iter()) {
                *v = l.get(i);
            }
        }
        for (v, l) in y_stage6.iter_mut().zip(self.y_stage6.iter()) {
            *v = l.get(i);
        }
        for (v, l) in y1.iter_mut().zip(self.y1.iter()) {
            *v = l.get(i);
        }
        self.err.get(i)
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

/// How the lanes' motor voltage is computed: in lanes when every lane runs the same built-in
/// law (open loop, a held voltage, Eq. 21) at a constant setpoint, else per lane.
enum Voltage<const W: usize> {
    /// V_c = K_m n ω_d.
    Open { omega_d: Lanes<W> },
    /// A held voltage (a sampled law between its samples).
    Held(Lanes<W>),
    /// Eq. 21 with per-lane gains, ω_d and reference-angle offset.
    Eq21 {
        k: [Lanes<W>; 5],
        omega_d: Lanes<W>,
        offset: Lanes<W>,
    },
    /// Each lane's own law ([`Drillstring::voltage`](super::Drillstring::voltage)).
    PerLane,
}

impl<const W: usize> Voltage<W> {
    /// The common law of `sims`, if they share one.
    fn of(sims: &[&Simulator; W]) -> Self {
        let mut v = match Self::lane(sims[0], 0, Self::PerLane) {
            Some(v) => v,
            None => return Self::PerLane,
        };
        for (i, sim) in sims.iter().enumerate().skip(1) {
            match Self::lane(sim, i, v) {
                Some(next) => v = next,
                None => return Self::PerLane,
            }
        }
        v
    }

    /// `v` with lane `i` set from `sim`'s law, or `None` if it is not of `v`'s kind (or not
    /// a built-in law at a constant setpoint). `PerLane` takes the kind of lane `i`.
    fn lane(sim: &Simulator, i: usize, v: Self) -> Option<Self> {
        let sys = sim.system();
        let m = &sys.model;
        if sys.custom_law.is_some() || !m.options.setpoints.is_constant() {
            return None;
        }
        let z = Lanes::splat(0.0);
        let w = m.params.omega_d;
        let offset = m.options.setpoints.angle_offset;
        let mut v = match (v, m.options.controller) {
            (Self::PerLane, Controller::OpenLoop) => Self::Open { omega_d: z },
            (Self::PerLane, Controller::Voltage(_)) => Self::Held(z),
            (Self::PerLane, Controller::StateFeedback { .. }) => Self::Eq21 {
                k: [z; 5],
                omega_d: z,
                offset: z,
            },
            (v @ Self::Open { .. }, Controller::OpenLoop)
            | (v @ Self::Held(_), Controller::Voltage(_))
            | (v @ Self::Eq21 { .. }, Controller::StateFeedback { .. }) => v,
            _ => return None,
        };
        match (&mut v, m.options.controller) {
            (Self::Open { omega_d }, _) => omega_d.set(i, w),
            (Self::Held(held), Controller::Voltage(u)) => held.set(i, u),
            (
                Self::Eq21 {
                    k,
                    omega_d,
                    offset: o,
                },
                Controller::StateFeedback { k: gains },
            ) => {
                for (kj, g) in k.iter_mut().zip(gains) {
                    kj.set(i, g);
                }
                omega_d.set(i, w);
                o.set(i, offset);
            }
            _ => unreachable!("matched above"),
        }
        Some(v)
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
        let v_c = match &self.voltage {
            Voltage::Open { omega_d } => c.n_k_m * *omega_d,
            Voltage::Held(v) => *v,
            Voltage::Eq21 { k, omega_d, offset } => {
                let angle = constant_angle(*omega_d, t, *offset);
                let (phi, phi_rt) = (y[idx::PHI], y[idx::PHI_RT]);
                let x = [
                    phi - phi_rt,
                    y[idx::PHI_DOT],
                    phi_rt,
                    y[idx::PHI_RT_DOT],
                    y[idx::CURRENT],
                ];
                eq21(k, c.n_k_m * *omega_d, *omega_d, angle, x)
            }
            Voltage::PerLane => Lanes(std::array::from_fn(|i| {
                self.sims[i].system().voltage(t.get(i), &lane_of(y, i))
            })),
        };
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
    let mut t = Lanes::splat(0.0);
    let mut h = Lanes::splat(0.0);
    let mut y: LaneState<W> = SVector::from_element(Lanes::splat(0.0));
    for (i, sim) in sims.iter().enumerate() {
        let (ti, hi, yi, k0) = sim.posted().expect("every filled lane has posted");
        t.set(i, ti);
        h.set(i, hi);
        for c in 0..11 {
            y[c].set(i, yi[c]);
            batch.k[0][c].set(i, k0[c]);
        }
    }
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
}

/// [`kernel`] at 4 lanes, compiled for AVX2 (and AVX-512) and the baseline, chosen at run time.
#[multiversion(targets("x86_64+avx2", "x86_64+avx512f"))]
fn kernel_4(batch: &mut Batch<4>, sims: &[Option<&Simulator>; 4]) {
    kernel(batch, sims)
}

/// [`kernel`] at 8 lanes, compiled for AVX-512 and the baseline, chosen at run time.
#[multiversion(targets("x86_64+avx512f"))]
fn kernel_8(batch: &mut Batch<8>, sims: &[Option<&Simulator>; 8]) {
    kernel(batch, sims)
}
