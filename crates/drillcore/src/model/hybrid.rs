//! The hybrid drillstring system on top of the equations of motion: the contact modes, the
//! event functions and the jump maps (impacts, lift-off and touchdown, mode changes, layers).

use nalgebra::SVector;

use crate::integrate::dense::Dense;
use crate::integrate::{Direction, Jump, System};

use super::bit;
use super::contact::WallContact;
use super::drive::CustomLaw;
use super::formation::{Formation, Interface};
use super::log::{ContactMode, EventCounts, ModelEvent};
use super::rhs::{accelerations, accelerations_into};
use super::state::{idx, State};
use super::wall;
use super::{Model, ModelError, ModelOptions, Params, WallModel};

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
    /// Changes of the model since the start (a layer change, a setpoint change): the outputs
    /// keep one copy of the model per revision.
    pub revision: u64,
    /// Whether events are stored in `log` (false: only counted, O(1) memory).
    pub keep_log: bool,
    /// Events counted so far (also when `keep_log` is false).
    pub counts: EventCounts,
    /// A user's continuous law, used instead of `model.options.controller` when set.
    pub custom_law: Option<CustomLaw>,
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
            revision: 0,
            keep_log: true,
            counts: EventCounts::default(),
            custom_law: None,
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
            ModelEvent::Setpoint { .. } => {}
        }
        if self.keep_log {
            self.log.push(e);
        }
    }

    /// Whether the bit is on bottom (x ≥ s(φ)) for the current layer.
    fn on_bottom(&self, y: &State) -> bool {
        y[idx::AX] >= bit::surface(self.model.params.s_0, self.model.params.n_b, y[idx::PHI])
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
        self.revision += 1;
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

    /// Motor voltage at (t, y): the custom law if one is set, else `model.options.controller`,
    /// at the setpoint of `model.options.setpoints`.
    #[inline]
    pub fn voltage(&self, t: f64, y: &State) -> f64 {
        let m = &self.model;
        let sp = m.options.setpoints.at(&m.params, t);
        match &self.custom_law {
            None => m.options.controller.voltage(&m.derived, &sp, y),
            Some(law) => law.0.voltage(m, t, y, &sp),
        }
    }

    /// Logs that a setpoint schedule has a kink at `t` (the integration stops there).
    pub fn note_setpoint(&mut self, t: f64) {
        self.revision += 1;
        self.note(ModelEvent::Setpoint { t });
    }

    /// Free flight from `t` on (a state set from outside: [`Simulator::set_state`]
    /// (super::Simulator::set_state)).
    pub(crate) fn set_free(&mut self, t: f64) {
        self.recent_impacts.clear();
        if !matches!(self.wall, WallContact::Compliant { .. }) {
            self.set_mode(t, WallContact::Free);
        }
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
pub(crate) fn rhs_contact(model: &Model, wall: WallContact) -> WallContact {
    match model.options.wall_model {
        WallModel::Compliant { k_w, c_w, v_eps } => WallContact::Compliant { k_w, c_w, v_eps },
        _ => wall,
    }
}

/// The contact mode reported at state `y` for the right-hand side's contact `contact`.
#[inline]
pub(crate) fn reported_mode(model: &Model, contact: WallContact, y: &State) -> ContactMode {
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
pub(crate) fn lateral_r(y: &State) -> f64 {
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
        let m = &self.model;
        let v_c = self.voltage(t, y);
        accelerations_into(m, t, y, v_c, self.contact(), dy);
        if !m.options.setpoints.f_0.is_empty() {
            // A change of the applied WOB changes the hook load F̄ of Eq. 8 by as much (Eq. 6;
            // docs/model.md, "Setpoint schedules").
            let df_0 = m.options.setpoints.at(&m.params, t).df_0;
            dy[idx::AX_DOT] += df_0 * m.inv.m_a;
        }
    }

    fn n_events(&self) -> usize {
        N_EVENTS
    }

    fn events(&self, t: f64, y: &SVector<f64, 11>, g: &mut [f64]) {
        let m = &self.model;
        let p = &m.params;
        g[EV_BIT] = if m.options.bit_contact {
            y[idx::AX] - bit::surface(p.s_0, p.n_b, y[idx::PHI])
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
                    y[idx::AX] >= bit::surface(p.s_0, p.n_b, phi)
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
