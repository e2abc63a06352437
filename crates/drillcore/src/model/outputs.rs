//! The stored outputs of a run (internal states and wall modes on the output grid) and the
//! signals derived from them on request.

use crate::integrate::Stats;

use super::contact::WallContact;
use super::hybrid::{lateral_r, reported_mode, rhs_contact, Drillstring};
use super::log::ModelEvent;
use super::rhs::{accelerations, bit_forces};
use super::state::{idx, to_public, State};
use super::summary::{top_torque, Sample, Summary};
use super::{Model, ModelError};

/// Derived signals at the output times.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signals {
    /// WOB F (Eq. 9), N.
    pub wob: Vec<f64>,
    /// TOB T (Eq. 11), N m.
    pub tob: Vec<f64>,
    /// Top torque k_T (φ_rt − φ), N m.
    pub top_torque: Vec<f64>,
    /// Motor voltage V_c, V: the voltage the right-hand side used (a sampled law's held
    /// voltage, a manual voltage, a continuous law at the sample's state).
    pub v_c: Vec<f64>,
    /// The setpoint ω_d(t) in force, rad/s.
    pub omega_d: Vec<f64>,
    /// Motor current I, A.
    pub current: Vec<f64>,
    /// Bit speed φ̇, rad/s.
    pub bit_speed: Vec<f64>,
    /// Rotary table speed φ̇_rt, rad/s.
    pub table_speed: Vec<f64>,
    /// Lateral displacement r, m.
    pub lateral_r: Vec<f64>,
    /// Wall contact normal force F_r, N (0 in free flight).
    pub wall_force: Vec<f64>,
    /// Contact mode code ([`ContactMode::code`](super::ContactMode::code)).
    pub contact_mode: Vec<u8>,
    /// Bit speed estimated by the observer, ω_d + ẑ_4, rad/s (`observer::simulate_observed`);
    /// empty for the other controllers.
    pub bit_speed_estimate: Vec<f64>,
}

impl Signals {
    /// Empty signals with room for `n` samples (not the observer estimate, which only
    /// observer runs fill).
    fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            wob: v(),
            tob: v(),
            top_torque: v(),
            v_c: v(),
            omega_d: v(),
            current: v(),
            bit_speed: v(),
            table_speed: v(),
            lateral_r: v(),
            wall_force: v(),
            contact_mode: Vec::with_capacity(n),
            bit_speed_estimate: Vec::new(),
        }
    }
}

/// The result of [`simulate`](super::simulate()).
///
/// While integrating, a run stores per output time only the internal state, the wall mode, and
/// the inputs the right-hand side used — the motor voltage V_c and the setpoint ω_d — (and the
/// observer's estimate); the public polar states and the
/// derived signals are computed from them on request ([`Simulation::states`],
/// [`Simulation::signals`]), with the same expressions the run itself uses, so a caller pays
/// for what it reads.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Simulation {
    /// Output times reached, s.
    pub t: Vec<f64>,
    /// Internal states ([`State`] order, lateral motion in Cartesian coordinates) at `t`.
    pub y: Vec<State>,
    /// Hybrid wall mode at each output time (before any jump at that time).
    wall: Vec<SampleWall>,
    /// The model in force from each sample index on (a new entry per formation layer and per
    /// change of a setpoint, [`Drillstring::revision`]).
    models: Vec<ModelSpan>,
    /// Motor voltage V_c and setpoint ω_d the right-hand side used at `t`.
    inputs: Inputs,
    /// Estimated bit speed at `t` for a controller that estimates it (an observer); empty
    /// otherwise.
    bit_speed_estimate: Vec<f64>,
    /// Event log in time order.
    pub events: Vec<ModelEvent>,
    /// Integrator statistics (zero if the integration failed).
    pub stats: Stats,
    /// Summary over the outputs computed.
    pub summary: Summary,
    /// F̄ of Eq. 8, N.
    pub f_bar: f64,
    /// Impacts that fell back to the frictionless map (see `wall::impact`).
    pub frictionless_fallbacks: usize,
    /// `None` if the run reached `t_end`; otherwise why and when it stopped
    /// ([`ModelError::time`]). The outputs and events up to the failure are kept.
    pub failure: Option<ModelError>,
}

/// The hybrid wall mode of one output sample (the compact form of [`WallContact`]; a
/// compliant wall's law comes from the model options).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SampleWall {
    Free,
    Rolling,
    SlidingPositive,
    SlidingNegative,
}

impl SampleWall {
    fn of(w: WallContact) -> Self {
        match w {
            WallContact::Rolling => Self::Rolling,
            WallContact::Sliding { direction } if direction > 0.0 => Self::SlidingPositive,
            WallContact::Sliding { .. } => Self::SlidingNegative,
            WallContact::Free | WallContact::Compliant { .. } => Self::Free,
        }
    }

    fn contact(self) -> WallContact {
        match self {
            Self::Free => WallContact::Free,
            Self::Rolling => WallContact::Rolling,
            Self::SlidingPositive => WallContact::Sliding { direction: 1.0 },
            Self::SlidingNegative => WallContact::Sliding { direction: -1.0 },
        }
    }
}

/// The model (layer properties, setpoints) in force from sample `from` on.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ModelSpan {
    from: usize,
    revision: u64,
    model: Model,
}

/// The inputs of the right-hand side at each output time.
#[derive(Clone, Debug, Default, PartialEq)]
struct Inputs {
    v_c: Vec<f64>,
    omega_d: Vec<f64>,
}

impl Simulation {
    /// An empty simulation with room for `n` output samples (for a system that wraps the
    /// drillstring and records its samples, e.g. the observer loop).
    pub fn with_capacity(n: usize, f_bar: f64) -> Self {
        Self {
            t: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            wall: Vec::with_capacity(n),
            inputs: Inputs {
                v_c: Vec::with_capacity(n),
                omega_d: Vec::with_capacity(n),
            },
            f_bar,
            ..Default::default()
        }
    }

    /// Stores the output sample `x` of system `s` at state `y` (its wall mode, the inputs the
    /// right-hand side used, and, when a layer or a setpoint changed, its model).
    pub(crate) fn record(&mut self, s: &Drillstring, y: &State, x: &Sample) {
        if self.models.last().is_none_or(|m| m.revision != s.revision) {
            self.models.push(ModelSpan {
                from: self.t.len(),
                revision: s.revision,
                model: s.model,
            });
        }
        self.t.push(x.t);
        self.y.push(*y);
        self.wall.push(SampleWall::of(s.wall));
        self.inputs.v_c.push(x.v_c);
        self.inputs.omega_d.push(x.omega_d);
    }

    /// [`Simulation::record`] for a controller that estimates the bit speed (an observer),
    /// with its estimate at the sample.
    pub(crate) fn record_estimated(
        &mut self,
        s: &Drillstring,
        y: &State,
        x: &Sample,
        bit_speed_estimate: f64,
    ) {
        self.record(s, y, x);
        self.bit_speed_estimate.push(bit_speed_estimate);
    }

    /// The states in public order `[r, ṙ, θ, θ̇, φ, φ̇, φ_rt, φ̇_rt, I, x, ẋ]` at `t`
    /// ([`to_public`] of [`Simulation::y`]).
    pub fn states(&self) -> Vec<[f64; 11]> {
        self.y.iter().map(to_public).collect()
    }

    /// The derived signals at `t`: Eq. 9 WOB, Eq. 11 TOB, top torque, V_c, I, speeds, r, the
    /// wall force (from the right-hand side in sustained contact) and the contact mode, each
    /// with the model and wall mode of its sample.
    pub fn signals(&self) -> Signals {
        let n = self.t.len();
        let mut g = Signals::with_capacity(n);
        for (k, span) in self.models.iter().enumerate() {
            let to = self.models.get(k + 1).map_or(n, |next| next.from);
            let m = &span.model;
            for i in span.from..to {
                let (t, y) = (self.t[i], &self.y[i]);
                let contact = rhs_contact(m, self.wall[i].contact());
                let v_c = self.inputs.v_c[i];
                // In free flight the wall force is zero and only the bit forces are needed.
                let (wob, tob, f_r) = match contact {
                    WallContact::Free => {
                        let (wob, tob) = bit_forces(m, y, libm::sin(y[idx::PHI]));
                        (wob, tob, 0.0)
                    }
                    contact => {
                        let f = accelerations(m, t, y, v_c, contact).forces;
                        (f.wob, f.tob, f.f_r)
                    }
                };
                g.wob.push(wob);
                g.tob.push(tob);
                g.top_torque.push(top_torque(m, y));
                g.v_c.push(v_c);
                g.omega_d.push(self.inputs.omega_d[i]);
                g.current.push(y[idx::CURRENT]);
                g.bit_speed.push(y[idx::PHI_DOT]);
                g.table_speed.push(y[idx::PHI_RT_DOT]);
                g.lateral_r.push(lateral_r(y));
                g.wall_force.push(f_r);
                g.contact_mode.push(reported_mode(m, contact, y).code());
            }
        }
        g.bit_speed_estimate.clone_from(&self.bit_speed_estimate);
        g
    }
}

/// Output grid 0, dt, 2dt, … ≤ t_end, with t_end appended when it is not on the grid
/// ([`OutputGrid`](super::grid::OutputGrid) collected).
pub fn output_times(t_end: f64, dt: f64) -> Vec<f64> {
    super::grid::OutputGrid::new(t_end, dt).iter().collect()
}
