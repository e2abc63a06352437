//! The event log of a run: contact modes, logged events and their counts.

/// Collar/wall contact mode, as reported in outputs and the event log.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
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

/// One entry of the event log (with the `serde` feature: tagged by `kind`, snake case, as
/// the bindings' event tables name them).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(tag = "kind", rename_all = "snake_case"))]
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
    /// The bit enters formation layer `layer` ([`Formation::Layered`](super::Formation::Layered)).
    LayerChange {
        /// Time, s.
        t: f64,
        /// Index of the layer entered (0 = top).
        layer: usize,
    },
    /// A kink of a setpoint schedule (the integration stops and restarts there).
    Setpoint {
        /// Time, s.
        t: f64,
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
            | ModelEvent::LayerChange { t, .. }
            | ModelEvent::Setpoint { t } => t,
        }
    }
}

/// Numbers of logged events by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
