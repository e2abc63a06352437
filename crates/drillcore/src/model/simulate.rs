//! The hybrid system (modes, event functions, jump maps) on top of the equations of motion,
//! and a run: outputs on a time grid, derived signals, event log and summary.

use nalgebra::SVector;

use crate::integrate::dense::Dense;
use crate::integrate::{self, Direction, Jump, Options, Stats, System};

use super::bit;
use super::contact::WallContact;
use super::formation::{Formation, Interface};
use super::rhs::{accelerations, accelerations_into, bit_forces, wob_at};
use super::state::{idx, to_internal, to_public, State};
use super::wall;
use super::{Model, ModelError, ModelOptions, Params, WallModel};

/// Bit speed below which the bit counts as stuck in [`Summary::stick_fraction`], rad/s.
pub const STICK_SPEED: f64 = 0.1;

/// Event index: bit/formation contact g = x − s(φ) (lift-off and touchdown).
pub const EV_BIT: usize = 0;
/// Event index: collar reaches the wall, g = (r² − c²)/(2c) (free flight).
pub const EV_WALL: usize = 1;
/// Event index: normal contact force vanishes, g = F_r (sustained contact).
pub const EV_LEAVE: usize = 2;
/// Event index: rolling friction leaves the cone, g = |F_θ| − μ_w F_r (rolling).
pub const EV_SLIP: usize = 3;
/// Event index: sliding stops, g = σ v_s − v_stick (sliding).
pub const EV_STICK: usize = 4;
/// Event index: the bit reaches the next formation interface, g = t − t_k (layered formation).
pub const EV_LAYER: usize = 5;
/// Event index: the slip runs against the sliding direction, g = σ v_s + `REVERSAL` v_stick
/// (sliding).
pub const EV_REVERSE: usize = 6;
const N_EVENTS: usize = 7;
/// Sliding that starts inside the stick band (|v_s| ≤ 2 v_stick: from a stick event, from
/// rolling, after an impact or at a layer change) has the direction in which the slip is
/// about to grow, so its stick event g = σ v_s − v_stick starts negative and cannot fire. If
/// the slip turns back before it has grown, the reversal event fires when σ v_s falls to
/// −`REVERSAL` v_stick (starting at ≥ 2 v_stick > 0, so always seen); without it friction
/// would push along the slip and pump energy into the collar without bound.
const REVERSAL: f64 = 4.0;
/// Relative distance inside the wall at which free flight restarts after an impact or a
/// departure from the wall.
const INSIDE: f64 = 1e-9;

/// Collar/wall contact mode, as reported in outputs and the event log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactMode {
    /// No wall force (code 0).
    Free,
    /// Sustained contact, rolling without slip (code 1).
    Rolling,
    /// Sustained contact, sliding (code 2).
    Sliding,
    /// Compliant wall, collar pressing into it (code 3).
    Compliant,
}

impl ContactMode {
    /// Numeric code used in outputs: 0 free, 1 rolling, 2 sliding, 3 compliant contact.
    pub fn code(self) -> u8 {
        match self {
            ContactMode::Free => 0,
            ContactMode::Rolling => 1,
            ContactMode::Sliding => 2,
            ContactMode::Compliant => 3,
        }
    }
}

/// One entry of the event log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModelEvent {
    /// A collar/wall impact (Eqs. 15–17).
    Impact {
        /// Time, s.
        t: f64,
        /// Approach velocity ṙ⁻ > 0, m/s.
        approach_velocity: f64,
        /// Normal impulse, N s.
        p_r: f64,
        /// Tangential impulse, N s.
        p_theta: f64,
        /// Rolling (true) or sliding (false) after the impact.
        rolling: bool,
    },
    /// The bit leaves the formation (WOB becomes 0).
    LiftOff {
        /// Time, s.
        t: f64,
    },
    /// The bit touches the formation again.
    TouchDown {
        /// Time, s.
        t: f64,
    },
    /// A change of collar/wall contact mode.
    ContactMode {
        /// Time, s.
        t: f64,
        /// Mode before.
        from: ContactMode,
        /// Mode after.
        to: ContactMode,
    },
    /// The bit enters formation layer `layer` ([`Formation::Layered`]).
    LayerChange {
        /// Time, s.
        t: f64,
        /// Index of the layer entered (0 = top).
        layer: usize,
    },
}

impl ModelEvent {
    /// Time of the event.
    pub fn t(&self) -> f64 {
        match *self {
            ModelEvent::Impact { t, .. }
            | ModelEvent::LiftOff { t }
            | ModelEvent::TouchDown { t }
            | ModelEvent::ContactMode { t, .. }
            | ModelEvent::LayerChange { t, .. } => t,
        }
    }
}

/// The hybrid drillstring system driven by the integrator.
#[derive(Clone, Debug)]
pub struct Drillstring {
    /// The validated model.
    pub model: Model,
    /// Current wall contact (mode of the hybrid system).
    pub wall: WallContact,
    /// Event log.
    pub log: Vec<ModelEvent>,
    /// Impact times for chatter detection (ring buffer).
    recent_impacts: Vec<f64>,
    /// Number of impact-map fallbacks to the frictionless impact.
    pub frictionless_fallbacks: usize,
    /// Largest r − c seen at impacts and mode switches (tunnelling diagnostic), m.
    pub max_overshoot: f64,
    /// Formation interfaces still ahead and behind ([`Formation::interfaces`]).
    interfaces: Vec<Interface>,
    /// Index into `interfaces` of the next interface.
    next_interface: usize,
    /// Index of the layer the bit is in (0 for a homogeneous formation).
    pub layer: usize,
    /// Whether events are stored in `log` (false: only counted, O(1) memory).
    pub keep_log: bool,
    /// Events counted so far (also when `keep_log` is false).
    pub counts: EventCounts,
}

/// Numbers of logged events by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// Collar/wall impacts.
    pub impacts: usize,
    /// Lift-offs of the bit.
    pub lift_offs: usize,
    /// Touchdowns of the bit.
    pub touch_downs: usize,
    /// Contact-mode changes.
    pub contact_modes: usize,
    /// Formation layer changes.
    pub layer_changes: usize,
}

impl Drillstring {
    /// A system in free flight.
    pub fn new(model: Model) -> Self {
        Self {
            model,
            wall: WallContact::Free,
            log: Vec::new(),
            recent_impacts: Vec::with_capacity(model.options.contact.chatter_impacts),
            frictionless_fallbacks: 0,
            max_overshoot: 0.0,
            interfaces: Vec::new(),
            next_interface: 0,
            layer: 0,
            keep_log: true,
            counts: EventCounts::default(),
        }
    }

    /// A system drilling `formation`: validates it against `params`, builds the model with the
    /// properties of the top layer (so x(0) and F̄ of Eq. 8 use its k_c) and schedules the
    /// interfaces.
    pub fn with_formation(
        params: &Params,
        options: &ModelOptions,
        formation: &Formation,
    ) -> Result<Self, ModelError> {
        formation.validate(params)?;
        let model = Model::new(formation.initial_params(params), *options)?;
        let mut sys = Self::new(model);
        sys.interfaces = formation.interfaces(params);
        Ok(sys)
    }

    /// Logs an event (stored only when `keep_log`), counting it by kind.
    fn note(&mut self, e: ModelEvent) {
        let c = &mut self.counts;
        match e {
            ModelEvent::Impact { .. } => c.impacts += 1,
            ModelEvent::LiftOff { .. } => c.lift_offs += 1,
            ModelEvent::TouchDown { .. } => c.touch_downs += 1,
            ModelEvent::ContactMode { .. } => c.contact_modes += 1,
            ModelEvent::LayerChange { .. } => c.layer_changes += 1,
        }
        if self.keep_log {
            self.log.push(e);
        }
    }

    /// Whether the bit is on bottom (x ≥ s(φ)) for the current layer.
    fn on_bottom(&self, y: &State) -> bool {
        y[idx::AX] >= bit::surface(&self.model.params, y[idx::PHI])
    }

    /// The bit crosses a formation interface: switch the layer, and log the consequences
    /// (see `formation.rs`).
    fn enter_layer(&mut self, t: f64, y: &mut State) -> Jump {
        let Some(next) = self.interfaces.get(self.next_interface).copied() else {
            return Jump::Continue;
        };
        let was_on = self.on_bottom(y);
        self.model.set_layer(&next.props);
        self.next_interface += 1;
        self.layer = next.layer;
        self.note(ModelEvent::LayerChange {
            t,
            layer: next.layer,
        });
        let now_on = self.on_bottom(y);
        if self.model.options.bit_contact && was_on != now_on {
            self.note(if now_on {
                ModelEvent::TouchDown { t }
            } else {
                ModelEvent::LiftOff { t }
            });
        }
        if matches!(
            (self.model.options.wall_model, self.wall),
            (
                WallModel::Impact,
                WallContact::Rolling | WallContact::Sliding { .. }
            )
        ) {
            // The TOB changed, and with it the constraint forces: re-choose the mode.
            let v_c = self.voltage(t, y);
            let stick = self.model.options.contact.stick_velocity;
            match wall::choose_contact(&self.model, t, y, v_c, 2.0 * stick) {
                Some(mode) => self.set_mode(t, mode),
                None => return self.leave_wall(t, y),
            }
        }
        Jump::Continue
    }

    /// The contact the right-hand side uses in the current mode. A wrapper system with more
    /// states (e.g. an observer that computes its own V_c) reuses the hybrid logic by calling
    /// [`System::events`] / [`System::jump`] of this system on the first 11 components and
    /// `accelerations(&self.model, t, y, v_c, self.contact())` for the right-hand side.
    #[inline]
    pub fn contact(&self) -> WallContact {
        rhs_contact(&self.model, self.wall)
    }

    /// Motor voltage at (t, y).
    #[inline]
    pub fn voltage(&self, t: f64, y: &State) -> f64 {
        let m = &self.model;
        m.options.controller.voltage(&m.params, &m.derived, t, y)
    }

    /// Reported contact mode at state `y`.
    pub fn mode(&self, y: &State) -> ContactMode {
        reported_mode(&self.model, self.contact(), y)
    }

    fn set_mode(&mut self, t: f64, to: WallContact) {
        let from = mode_of(self.wall);
        self.wall = to;
        let to = mode_of(to);
        if from != to {
            self.note(ModelEvent::ContactMode { t, from, to });
        }
    }

    fn record_impact(&mut self, t: f64) -> bool {
        let c = &self.model.options.contact;
        if self.recent_impacts.len() == c.chatter_impacts {
            self.recent_impacts.remove(0);
        }
        self.recent_impacts.push(t);
        self.recent_impacts.len() == c.chatter_impacts
            && t - self.recent_impacts[0] <= c.chatter_window
    }

    fn wall_hit(&mut self, t: f64, y: &mut State) -> Jump {
        let c = self.model.derived.clearance;
        let r = y[idx::X].hypot(y[idx::Y]);
        self.max_overshoot = self.max_overshoot.max(r - c);
        wall::project_to_radius(y, c);
        let approach = wall::radial_velocity(y);
        let chatter = self.record_impact(t);
        let opts = self.model.options.contact;
        let e = self.model.params.restitution;
        if approach < opts.sticking_velocity || chatter {
            // Plastic impact with friction, then sustained contact if the wall has to push.
            let mut z = *y;
            let imp = wall::impact(&self.model, &mut z, 0.0);
            wall::remove_radial_velocity(&mut z);
            let v_c = self.voltage(t, &z);
            if let Some(mode) = wall::choose_contact(&self.model, t, &z, v_c, opts.stick_velocity) {
                self.note_impact(t, &imp);
                *y = z;
                self.recent_impacts.clear();
                self.set_mode(t, mode);
                return Jump::Reset;
            }
        }
        let imp = wall::impact(&self.model, y, e);
        self.note_impact(t, &imp);
        // Restart just inside the wall: the wall function starts negative, so the next
        // crossing is seen however soon it comes (a start at g = 0 would hide it).
        wall::project_to_radius(y, c * (1.0 - INSIDE));
        Jump::Reset
    }

    fn note_impact(&mut self, t: f64, imp: &wall::ImpactOutcome) {
        if imp.frictionless_fallback {
            self.frictionless_fallbacks += 1;
        }
        self.note(ModelEvent::Impact {
            t,
            approach_velocity: imp.approach_velocity,
            p_r: imp.p_r,
            p_theta: imp.p_theta,
            rolling: imp.rolling,
        });
    }

    /// The slip of a sliding contact has turned back against its direction σ (see
    /// [`EV_REVERSE`]): re-choose the mode with the slip (4 v_stick) inside the band, so
    /// rolling is taken if the cone holds; otherwise slide with the actual slip, never again
    /// in the direction that has just failed.
    fn slip_reversed(&mut self, t: f64, y: &mut State) -> Jump {
        let WallContact::Sliding { direction } = self.wall else {
            return Jump::Continue;
        };
        let v_c = self.voltage(t, y);
        let band = 2.0 * REVERSAL * self.model.options.contact.stick_velocity;
        let mode = match wall::choose_contact(&self.model, t, y, v_c, band) {
            Some(WallContact::Sliding { direction: d }) if d == direction => {
                let w = WallContact::Sliding {
                    direction: -direction,
                };
                (accelerations(&self.model, t, y, v_c, w).forces.f_r > 0.0).then_some(w)
            }
            other => other,
        };
        match mode {
            Some(mode) => {
                self.set_mode(t, mode);
                Jump::Continue
            }
            None => self.leave_wall(t, y),
        }
    }

    fn leave_wall(&mut self, t: f64, y: &mut State) -> Jump {
        let c = self.model.derived.clearance;
        let r = y[idx::X].hypot(y[idx::Y]);
        self.max_overshoot = self.max_overshoot.max(r - c);
        // Just inside the wall, moving inwards or tangentially, so the wall event does not
        // fire again at once.
        wall::project_to_radius(y, c * (1.0 - INSIDE));
        if wall::radial_velocity(y) > 0.0 {
            wall::remove_radial_velocity(y);
        }
        self.set_mode(t, WallContact::Free);
        Jump::Reset
    }
}

/// The contact the right-hand side uses under `model` with hybrid wall mode `wall` (a compliant
/// wall acts through its force law whatever the mode).
#[inline]
fn rhs_contact(model: &Model, wall: WallContact) -> WallContact {
    match model.options.wall_model {
        WallModel::Compliant { k_w, c_w, v_eps } => WallContact::Compliant { k_w, c_w, v_eps },
        _ => wall,
    }
}

/// The contact mode reported at state `y` for the right-hand side's contact `contact`.
#[inline]
fn reported_mode(model: &Model, contact: WallContact, y: &State) -> ContactMode {
    match contact {
        WallContact::Free => ContactMode::Free,
        WallContact::Rolling => ContactMode::Rolling,
        WallContact::Sliding { .. } => ContactMode::Sliding,
        WallContact::Compliant { .. } => {
            if lateral_r(y) > model.derived.clearance {
                ContactMode::Compliant
            } else {
                ContactMode::Free
            }
        }
    }
}

/// Lateral displacement r = sqrt(X² + Y²) of the internal state, m (as [`to_public`]).
#[inline]
fn lateral_r(y: &State) -> f64 {
    (y[idx::X] * y[idx::X] + y[idx::Y] * y[idx::Y]).sqrt()
}

fn mode_of(w: WallContact) -> ContactMode {
    match w {
        WallContact::Free => ContactMode::Free,
        WallContact::Rolling => ContactMode::Rolling,
        WallContact::Sliding { .. } => ContactMode::Sliding,
        WallContact::Compliant { .. } => ContactMode::Compliant,
    }
}

impl System<11> for Drillstring {
    #[inline]
    fn rhs(&self, t: f64, y: &SVector<f64, 11>, dy: &mut SVector<f64, 11>) {
        let v_c = self.voltage(t, y);
        accelerations_into(&self.model, t, y, v_c, self.contact(), dy);
    }

    fn n_events(&self) -> usize {
        N_EVENTS
    }

    fn events(&self, t: f64, y: &SVector<f64, 11>, g: &mut [f64]) {
        let m = &self.model;
        let p = &m.params;
        g[EV_BIT] = if m.options.bit_contact {
            y[idx::AX] - bit::surface(p, y[idx::PHI])
        } else {
            1.0
        };
        let c = m.derived.clearance;
        let (x, yy) = (y[idx::X], y[idx::Y]);
        g[EV_WALL] = match (m.options.wall_model, self.wall) {
            (WallModel::None, _) => -1.0,
            (WallModel::Compliant { .. }, _) | (WallModel::Impact, WallContact::Free) => {
                (x * x + yy * yy - c * c) / (2.0 * c)
            }
            _ => -1.0,
        };
        g[EV_LEAVE] = 1.0;
        g[EV_SLIP] = -1.0;
        g[EV_STICK] = 1.0;
        g[EV_REVERSE] = 1.0;
        g[EV_LAYER] = match self.interfaces.get(self.next_interface) {
            Some(i) => t - i.t,
            None => -1.0,
        };
        // The wall forces do not depend on V_c (it only enters Eq. 5), so the event functions
        // do not evaluate the controller.
        match self.wall {
            WallContact::Rolling => {
                let f = accelerations(m, t, y, 0.0, self.wall).forces;
                g[EV_LEAVE] = f.f_r;
                g[EV_SLIP] = f.f_theta.abs() - p.mu_w * f.f_r;
            }
            WallContact::Sliding { direction } => {
                let f = accelerations(m, t, y, 0.0, self.wall).forces;
                g[EV_LEAVE] = f.f_r;
                let slip = direction * wall::slip_velocity(m, y);
                let stick = m.options.contact.stick_velocity;
                g[EV_STICK] = slip - stick;
                g[EV_REVERSE] = slip + REVERSAL * stick;
            }
            _ => {}
        }
    }

    /// Free flight only (in sustained contact or with a compliant wall every step is
    /// sampled). Each event function is shown to keep a strict sign over the step:
    ///
    /// * bit: g = x − s_0 sin(n_b φ) differs from its end value `g_end` by at most
    ///   (x_hi − x_lo) + s_0 n_b (φ_hi − φ_lo) (|sin a − sin b| ≤ |a − b|), so it keeps the
    ///   sign of `g_end` if |g_end| exceeds that (plus a rounding margin);
    /// * wall (rigid, free flight): r² < c² on the whole box;
    /// * layer: t − t_k < 0 up to the step end;
    /// * leave, slip, stick, reversal: constant in free flight.
    fn events_cannot_cross(&self, dense: &Dense<11>, g_end: &[f64]) -> bool {
        if self.wall != WallContact::Free {
            return false;
        }
        let m = &self.model;
        if m.options.bit_contact {
            let p = &m.params;
            let (x_lo, x_hi) = dense.bounds(idx::AX);
            let (phi_lo, phi_hi) = dense.bounds(idx::PHI);
            let spread = (x_hi - x_lo) + p.s_0 * p.n_b * (phi_hi - phi_lo);
            let margin = 1e-9 * (x_lo.abs().max(x_hi.abs()) + p.s_0);
            // (NaN bounds fail every comparison here, so they never skip sampling.)
            let clear = g_end[EV_BIT].abs() > spread + margin;
            if !clear {
                return false;
            }
        }
        match m.options.wall_model {
            WallModel::None => {}
            WallModel::Impact => {
                let c = m.derived.clearance;
                let sq = |i: usize| {
                    let (lo, hi) = dense.bounds(i);
                    (lo * lo).max(hi * hi)
                };
                let inside = sq(idx::X) + sq(idx::Y) < c * c * (1.0 - 1e-6);
                if !inside {
                    return false;
                }
            }
            WallModel::Compliant { .. } => return false,
        }
        if let Some(i) = self.interfaces.get(self.next_interface) {
            let t1 = dense.t1();
            let before = t1 + 1e-9 * (t1.abs() + 1.0) < i.t;
            if !before {
                return false;
            }
        }
        true
    }

    fn direction(&self, i: usize) -> Direction {
        match i {
            EV_BIT => Direction::Either,
            EV_WALL => match self.model.options.wall_model {
                WallModel::Compliant { .. } => Direction::Either,
                _ => Direction::Rising,
            },
            EV_LEAVE => Direction::Falling,
            EV_SLIP | EV_LAYER => Direction::Rising,
            _ => Direction::Falling,
        }
    }

    fn jump(&mut self, i: usize, t: f64, y: &mut SVector<f64, 11>) -> Jump {
        match i {
            EV_BIT => {
                let p = &self.model.params;
                let phi = y[idx::PHI];
                let gdot =
                    y[idx::AX_DOT] - p.s_0 * p.n_b * libm::cos(p.n_b * phi) * y[idx::PHI_DOT];
                let on = if gdot != 0.0 {
                    gdot > 0.0
                } else {
                    y[idx::AX] >= bit::surface(p, phi)
                };
                self.note(if on {
                    ModelEvent::TouchDown { t }
                } else {
                    ModelEvent::LiftOff { t }
                });
                Jump::Continue
            }
            EV_WALL => match self.model.options.wall_model {
                WallModel::Compliant { .. } => {
                    let outward = wall::radial_velocity(y) > 0.0;
                    let (from, to) = if outward {
                        (ContactMode::Free, ContactMode::Compliant)
                    } else {
                        (ContactMode::Compliant, ContactMode::Free)
                    };
                    self.note(ModelEvent::ContactMode { t, from, to });
                    Jump::Continue
                }
                _ => self.wall_hit(t, y),
            },
            EV_LEAVE => self.leave_wall(t, y),
            EV_LAYER => self.enter_layer(t, y),
            EV_REVERSE => self.slip_reversed(t, y),
            EV_SLIP => {
                let v_c = self.voltage(t, y);
                let f = accelerations(&self.model, t, y, v_c, WallContact::Rolling).forces;
                let direction = if f.f_theta != 0.0 {
                    -f.f_theta.signum()
                } else {
                    1.0
                };
                self.set_mode(t, WallContact::Sliding { direction });
                Jump::Continue
            }
            _ => {
                let v_c = self.voltage(t, y);
                let stick = self.model.options.contact.stick_velocity;
                match wall::choose_contact(&self.model, t, y, v_c, 2.0 * stick) {
                    Some(mode) => {
                        self.set_mode(t, mode);
                        Jump::Continue
                    }
                    None => self.leave_wall(t, y),
                }
            }
        }
    }
}

/// Derived signals at the output times.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Signals {
    /// WOB F (Eq. 9), N.
    pub wob: Vec<f64>,
    /// TOB T (Eq. 11), N m.
    pub tob: Vec<f64>,
    /// Top torque k_T (φ_rt − φ), N m.
    pub top_torque: Vec<f64>,
    /// Motor voltage V_c, V.
    pub v_c: Vec<f64>,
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
    /// Contact mode code ([`ContactMode::code`]).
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

/// Run summary, computed from the output samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Largest bit speed, rad/s.
    pub peak_bit_speed: f64,
    /// Smallest bit speed, rad/s.
    pub min_bit_speed: f64,
    /// Fraction of samples with |φ̇| < [`STICK_SPEED`] (0.1 rad/s).
    pub stick_fraction: f64,
    /// Fraction of samples with the bit off bottom (WOB = 0).
    pub off_bottom_fraction: f64,
    /// Number of collar/wall impacts.
    pub n_impacts: usize,
    /// Number of lift-offs (bit bounce).
    pub n_lift_offs: usize,
    /// Largest lateral displacement r, m.
    pub peak_lateral: f64,
    /// RMS of the top torque, N m.
    pub rms_top_torque: f64,
    /// Largest |top torque|, N m.
    pub peak_top_torque: f64,
    /// Mean WOB over the second half of the run, N.
    pub mean_wob_last_half: f64,
    /// Mean bit speed over the second half of the run, rad/s.
    pub mean_bit_speed_last_half: f64,
    /// Largest |φ̇_rt − ω_d| over the run, rad/s.
    pub max_table_speed_deviation: f64,
    /// Fraction of samples in sustained or compliant wall contact.
    pub wall_contact_fraction: f64,
}

impl Summary {
    /// The float metrics by name, in declaration order (the one list the bindings export).
    pub fn floats(&self) -> [(&'static str, f64); 11] {
        [
            ("peak_bit_speed", self.peak_bit_speed),
            ("min_bit_speed", self.min_bit_speed),
            ("stick_fraction", self.stick_fraction),
            ("off_bottom_fraction", self.off_bottom_fraction),
            ("peak_lateral", self.peak_lateral),
            ("rms_top_torque", self.rms_top_torque),
            ("peak_top_torque", self.peak_top_torque),
            ("mean_wob_last_half", self.mean_wob_last_half),
            ("mean_bit_speed_last_half", self.mean_bit_speed_last_half),
            ("max_table_speed_deviation", self.max_table_speed_deviation),
            ("wall_contact_fraction", self.wall_contact_fraction),
        ]
    }

    /// The count metrics by name.
    pub fn counts(&self) -> [(&'static str, usize); 2] {
        [
            ("n_impacts", self.n_impacts),
            ("n_lift_offs", self.n_lift_offs),
        ]
    }
}

/// The result of [`simulate`].
///
/// While integrating, a run stores per output time only the internal state and the wall mode
/// (and the controller's own outputs for the observer loop); the public polar states and the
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
    /// The model in force from each sample index on (a new entry per formation layer).
    models: Vec<ModelSpan>,
    /// Motor voltage and estimated bit speed at `t` for a controller with its own states (the
    /// observer loop); empty otherwise.
    observed: Observed,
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

/// The model (layer properties) in force from sample `from` on.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ModelSpan {
    from: usize,
    layer: usize,
    model: Model,
}

/// Controller outputs computed outside the model (the observer loop).
#[derive(Clone, Debug, Default, PartialEq)]
struct Observed {
    v_c: Vec<f64>,
    bit_speed_estimate: Vec<f64>,
}

impl Simulation {
    /// An empty simulation with room for `n` output samples.
    pub(crate) fn with_capacity(n: usize, f_bar: f64) -> Self {
        Self {
            t: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            wall: Vec::with_capacity(n),
            f_bar,
            ..Default::default()
        }
    }

    /// Stores the output sample (t, y) of system `s` (its wall mode and, at a layer change,
    /// its model).
    fn record(&mut self, s: &Drillstring, t: f64, y: &State) {
        if self.models.last().is_none_or(|m| m.layer != s.layer) {
            self.models.push(ModelSpan {
                from: self.t.len(),
                layer: s.layer,
                model: s.model,
            });
        }
        self.t.push(t);
        self.y.push(*y);
        self.wall.push(SampleWall::of(s.wall));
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
                let v_c = match self.observed.v_c.get(i) {
                    Some(&v) => v,
                    None => m.options.controller.voltage(&m.params, &m.derived, t, y),
                };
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
                g.current.push(y[idx::CURRENT]);
                g.bit_speed.push(y[idx::PHI_DOT]);
                g.table_speed.push(y[idx::PHI_RT_DOT]);
                g.lateral_r.push(lateral_r(y));
                g.wall_force.push(f_r);
                g.contact_mode.push(reported_mode(m, contact, y).code());
            }
        }
        g.bit_speed_estimate
            .clone_from(&self.observed.bit_speed_estimate);
        g
    }
}

/// Output grid 0, dt, 2dt, … ≤ t_end, with t_end appended when it is not on the grid.
pub fn output_times(t_end: f64, dt: f64) -> Vec<f64> {
    let n = (t_end / dt + 1e-9).floor() as usize;
    let mut t: Vec<f64> = (0..=n).map(|k| (k as f64 * dt).min(t_end)).collect();
    if t_end - t[n] > 1e-9 * dt {
        t.push(t_end);
    }
    t
}

/// Integrator options of a run (shared with wrapper systems of more states).
pub(crate) fn integrator_options<const N: usize>(opts: &ModelOptions) -> Options<N> {
    let mut iopts = Options::<N>::new(opts.rtol, opts.atol);
    iopts.max_step = opts.max_step;
    iopts.event_samples = opts.event_samples;
    iopts.max_steps = opts.max_steps;
    // Ordinary event bursts (wall hit + mode change at one instant) are not accumulation; a
    // genuine Zeno sequence is caught by the chatter logic long before this.
    iopts.zeno_events = 1000;
    iopts.zeno_window = 1e-6;
    iopts
}

/// Runs the model: validates `params` and `opts` (an invalid configuration is an `Err`),
/// integrates from the initial state of [`Model::initial_state`] to `opts.t_end` and returns
/// the outputs. An integration failure is not an `Err`: the outputs up to the failure are
/// returned with [`Simulation::failure`] set. The formation is homogeneous (the paper); see
/// [`simulate_formation`].
pub fn simulate(params: &Params, opts: &ModelOptions) -> Result<Simulation, ModelError> {
    simulate_formation(params, opts, &Formation::Homogeneous)
}

/// [`simulate`] drilling `formation` (layer changes are logged as
/// [`ModelEvent::LayerChange`]).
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
    Ok(sim)
}

/// A summary-only run: the [`Summary`] and counters of [`simulate_formation`], computed
/// while integrating (the same samples on the `output_dt` grid, so the summary is identical),
/// without storing outputs or the event log: memory is independent of the run length.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// The summary, as [`Simulation::summary`].
    pub summary: Summary,
    /// Integrator statistics (zero if the integration failed).
    pub stats: Stats,
    /// F̄ of Eq. 8, N.
    pub f_bar: f64,
    /// Impacts that fell back to the frictionless map.
    pub frictionless_fallbacks: usize,
    /// Events by kind.
    pub counts: EventCounts,
    /// Layer the bit is in at the end (0 for a homogeneous formation).
    pub final_layer: usize,
    /// Last output time reached, s (`t_end` unless the integration failed).
    pub t_reached: f64,
    /// `None` if the run reached `t_end`; otherwise why and when it stopped.
    pub failure: Option<ModelError>,
}

impl RunSummary {
    /// The float columns of a batch result: the summary's floats, `f_bar` and `t_reached`.
    pub fn float_columns(&self) -> [(&'static str, f64); 13] {
        let f = self.summary.floats();
        std::array::from_fn(|i| match i {
            11 => ("f_bar", self.f_bar),
            12 => ("t_reached", self.t_reached),
            _ => f[i],
        })
    }

    /// The integer columns of a batch result: the summary's counts, the event counts, the
    /// final layer and the integrator statistics.
    pub fn count_columns(&self) -> [(&'static str, usize); 10] {
        let [impacts, lift_offs] = self.summary.counts();
        [
            impacts,
            lift_offs,
            ("n_touch_downs", self.counts.touch_downs),
            ("n_contact_mode_changes", self.counts.contact_modes),
            ("final_layer", self.final_layer),
            ("n_rhs", self.stats.n_rhs),
            ("n_accepted", self.stats.n_accepted),
            ("n_rejected", self.stats.n_rejected),
            ("n_events", self.stats.n_events),
            ("frictionless_fallbacks", self.frictionless_fallbacks),
        ]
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
        t_reached: acc.t_last,
        ..Default::default()
    };
    match result {
        Ok(stats) => out.stats = stats,
        Err(e) => out.failure = Some(ModelError::Solve(e)),
    }
    out.summary = acc.finish(&sys.counts);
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
    let iopts = integrator_options::<11>(&opts);
    integrate::solve(sys, 0.0, y0, opts.t_end, times, &iopts, out).map(|o| o.stats)
}

/// The quantities of one output sample that the summary uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// WOB, N.
    pub wob: f64,
    /// Bit speed, rad/s.
    pub bit_speed: f64,
    /// Table speed, rad/s.
    pub table_speed: f64,
    /// Top torque, N m.
    pub top_torque: f64,
    /// Lateral displacement r, m.
    pub lateral_r: f64,
    /// Axial bit displacement x, m.
    pub axial: f64,
    /// Contact-mode code.
    pub contact_mode: u8,
}

/// The summary sample at (t, y) without the full right-hand side: the WOB is Eq. 9 exactly as
/// [`Simulation::signals`] computes it (same expressions, so bitwise equal).
#[inline]
fn sample(s: &Drillstring, t: f64, y: &State) -> Sample {
    let m = &s.model;
    let wob = wob_at(m, y, || libm::sin(y[idx::PHI]));
    Sample {
        t,
        wob,
        bit_speed: y[idx::PHI_DOT],
        table_speed: y[idx::PHI_RT_DOT],
        top_torque: top_torque(m, y),
        lateral_r: lateral_r(y),
        axial: y[idx::AX],
        contact_mode: s.mode(y).code(),
    }
}

/// Top torque k_T (φ_rt − φ), N m.
#[inline]
fn top_torque(m: &Model, y: &State) -> f64 {
    m.derived.k_t * (y[idx::PHI_RT] - y[idx::PHI])
}

/// Stores the output sample (t, y) of the observer loop, with the observer's motor voltage
/// `v_c` and bit-speed estimate, and returns the sample the summary uses.
pub(crate) fn record_observed(
    sim: &mut Simulation,
    s: &Drillstring,
    t: f64,
    y: &State,
    v_c: f64,
    bit_speed_estimate: f64,
) -> Sample {
    sim.record(s, t, y);
    sim.observed.v_c.push(v_c);
    sim.observed.bit_speed_estimate.push(bit_speed_estimate);
    sample(s, t, y)
}

/// The [`Summary`] computed one sample at a time (O(1) memory). "Second half" means the
/// samples with index ≥ n/2 of the `n` planned output times (t ≥ t_end/2 on the grid);
/// fractions and the RMS are over the samples reached.
#[derive(Clone, Copy, Debug)]
pub struct SummaryAccumulator {
    half: usize,
    omega_d: f64,
    n: usize,
    t_last: f64,
    peak_bit_speed: f64,
    min_bit_speed: f64,
    n_stick: usize,
    n_off_bottom: usize,
    peak_lateral: f64,
    sum_top_torque_sq: f64,
    peak_top_torque: f64,
    sum_wob_last: f64,
    sum_bit_speed_last: f64,
    n_last: usize,
    max_table_dev: f64,
    n_wall: usize,
}

impl SummaryAccumulator {
    /// An empty accumulator for a run with `n_planned` output times at rotary speed
    /// `omega_d`.
    pub fn new(n_planned: usize, omega_d: f64) -> Self {
        Self {
            half: n_planned / 2,
            omega_d,
            n: 0,
            t_last: 0.0,
            peak_bit_speed: f64::NEG_INFINITY,
            min_bit_speed: f64::INFINITY,
            n_stick: 0,
            n_off_bottom: 0,
            peak_lateral: 0.0,
            sum_top_torque_sq: 0.0,
            peak_top_torque: 0.0,
            sum_wob_last: 0.0,
            sum_bit_speed_last: 0.0,
            n_last: 0,
            max_table_dev: 0.0,
            n_wall: 0,
        }
    }

    /// Adds one output sample.
    pub fn push(&mut self, s: &Sample) {
        self.t_last = s.t;
        self.peak_bit_speed = self.peak_bit_speed.max(s.bit_speed);
        self.min_bit_speed = self.min_bit_speed.min(s.bit_speed);
        self.n_stick += usize::from(s.bit_speed.abs() < STICK_SPEED);
        self.n_off_bottom += usize::from(s.wob == 0.0);
        self.peak_lateral = self.peak_lateral.max(s.lateral_r);
        self.sum_top_torque_sq += s.top_torque * s.top_torque;
        self.peak_top_torque = self.peak_top_torque.max(s.top_torque.abs());
        if self.n >= self.half {
            self.sum_wob_last += s.wob;
            self.sum_bit_speed_last += s.bit_speed;
            self.n_last += 1;
        }
        self.max_table_dev = self.max_table_dev.max((s.table_speed - self.omega_d).abs());
        self.n_wall += usize::from(s.contact_mode != 0);
        self.n += 1;
    }

    /// The summary so far, with the event counts of the run. Means over the second half are
    /// NaN if no sample of the second half was reached (a run that failed early).
    pub fn finish(&self, counts: &EventCounts) -> Summary {
        if self.n == 0 {
            return Summary::default();
        }
        let nf = self.n as f64;
        let last = self.n_last as f64;
        Summary {
            peak_bit_speed: self.peak_bit_speed,
            min_bit_speed: self.min_bit_speed,
            stick_fraction: self.n_stick as f64 / nf,
            off_bottom_fraction: self.n_off_bottom as f64 / nf,
            n_impacts: counts.impacts,
            n_lift_offs: counts.lift_offs,
            peak_lateral: self.peak_lateral,
            rms_top_torque: (self.sum_top_torque_sq / nf).sqrt(),
            peak_top_torque: self.peak_top_torque,
            mean_wob_last_half: self.sum_wob_last / last,
            mean_bit_speed_last_half: self.sum_bit_speed_last / last,
            max_table_speed_deviation: self.max_table_dev,
            wall_contact_fraction: self.n_wall as f64 / nf,
        }
    }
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
