//! The schema: every configuration key with its symbol, unit, range, unit-slip hint and
//! one-line doc, written once. Defaults are not repeated here: they are the values of
//! [`RunConfig::default`] (Table 1, [`Params::table1`](crate::model::Params::table1)).
//!
//! Each [`Field`] reads and writes its slot of a [`RunConfig`]; checking a value against its
//! [`Kind`] and writing it is [`Field::assign`], the only place a value enters a configuration.

use std::f64::consts::PI;

use super::value::Value;
use super::ConfigError;
use super::{ControllerKind, DragReading, RunConfig, TobReading, WallKind};
use super::{INTERPOLATIONS, INTERPOLATION_NAMES};
use crate::input::text::{g, g_prec, tuple};
use crate::model::setpoint::MAX_POINTS;
use crate::model::{Interpolation, Schedule};

/// The sections of a configuration, in TOML order.
pub const SECTIONS: [&str; 8] = [
    "params",
    "controller",
    "sensors",
    "setpoint",
    "wall",
    "solver",
    "run",
    "model",
];

/// An interval of allowed values; `None` bounds are open to infinity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Lower bound.
    pub lo: Option<f64>,
    /// Upper bound.
    pub hi: Option<f64>,
    /// Whether `lo` itself is allowed.
    pub lo_inclusive: bool,
    /// Whether `hi` itself is allowed.
    pub hi_inclusive: bool,
}

impl Range {
    /// Any finite value.
    pub const ANY: Range = Range::new(None, None, true, true);
    /// `> 0`.
    pub const POSITIVE: Range = Range::new(Some(0.0), None, false, true);
    /// `>= 0`.
    pub const NON_NEGATIVE: Range = Range::new(Some(0.0), None, true, true);

    /// The interval between `lo` and `hi`.
    pub const fn new(lo: Option<f64>, hi: Option<f64>, lo_inc: bool, hi_inc: bool) -> Self {
        Self {
            lo,
            hi,
            lo_inclusive: lo_inc,
            hi_inclusive: hi_inc,
        }
    }

    /// `>= lo`.
    pub const fn at_least(lo: f64) -> Self {
        Self::new(Some(lo), None, true, true)
    }

    /// Whether `v` (finite) lies in the interval.
    pub fn contains(&self, v: f64) -> bool {
        let above = match self.lo {
            None => true,
            Some(lo) => v > lo || (self.lo_inclusive && v == lo),
        };
        let below = match self.hi {
            None => true,
            Some(hi) => v < hi || (self.hi_inclusive && v == hi),
        };
        above && below
    }

    /// The interval in words: `[0, 1]`, `> 0 m`, `any finite value (in m)`.
    pub fn text(&self, unit: &str) -> String {
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        match (self.lo, self.hi) {
            (Some(lo), Some(hi)) => {
                let l = if self.lo_inclusive { "[" } else { "(" };
                let r = if self.hi_inclusive { "]" } else { ")" };
                format!("{l}{}, {}{r}{u}", g(lo), g(hi))
            }
            (Some(lo), None) => {
                let op = if self.lo_inclusive { ">=" } else { ">" };
                format!("{op} {}{u}", g(lo))
            }
            (None, Some(hi)) => {
                let op = if self.hi_inclusive { "<=" } else { "<" };
                format!("{op} {}{u}", g(hi))
            }
            (None, None) if unit.is_empty() => "any finite value".into(),
            (None, None) => format!("any finite value (in {unit})"),
        }
    }
}

/// A likely unit slip, recognised by its magnitude, and what was probably meant. Where a
/// magnitude is clearly in the wrong unit the allowed range stops short of it (orders of
/// magnitude away from any real rig) and the hint names the unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Hint {
    /// No hint.
    None,
    /// A force in kN given as N (`f_0 = 100`).
    Kilonewtons,
    /// A stiffness in kN/m given as N/m.
    KilonewtonsPerMetre,
    /// A speed in rpm given as rad/s.
    Rpm,
    /// A modulus in GPa given as Pa.
    Gigapascals,
    /// A density in g/cm³ given as kg/m³.
    GramsPerCubicCentimetre,
    /// A length in mm or inches given as m.
    Millimetres,
}

impl Hint {
    /// The hint for the rejected value `v` of the field `name`, if it looks like this slip.
    pub fn text(self, name: &str, v: f64) -> Option<String> {
        match self {
            Hint::None => None,
            Hint::Kilonewtons if 0.0 < v && v < 1e3 => Some(format!(
                "{name} is in newtons; did you mean {}e3 ({} kN)?",
                g(v),
                g(v)
            )),
            Hint::KilonewtonsPerMetre if 0.0 < v && v < 1e4 => Some(format!(
                "{name} is in N/m; did you mean {}e3 N/m ({} kN/m)?",
                g(v),
                g(v)
            )),
            Hint::Rpm if v > 100.0 => Some(format!(
                "{name} is in rad/s, not rpm; {} rpm is {} rad/s",
                g(v),
                g_prec(v * PI / 30.0, 4)
            )),
            Hint::Gigapascals if 0.0 < v && v < 1e6 => Some(format!(
                "{name} is in Pa; did you mean {}e9 Pa ({} GPa)?",
                g(v),
                g(v)
            )),
            Hint::GramsPerCubicCentimetre if 0.0 < v && v < 100.0 => Some(format!(
                "{name} is in kg/m^3; did you mean {} kg/m^3 ({} g/cm^3)?",
                g(v * 1e3),
                g(v)
            )),
            Hint::Millimetres if v > 5.0 => {
                let mut guess = format!("{} m ({} mm)", g(v / 1e3), g(v));
                if v * 0.0254 <= 5.0 {
                    guess.push_str(&format!(" or {} m ({} in)", g(v * 0.0254), g(v)));
                }
                Some(format!("{name} is in metres; did you mean {guess}?"))
            }
            _ => None,
        }
    }

    /// A short name of the hint (for the schema export).
    pub fn name(self) -> &'static str {
        match self {
            Hint::None => "",
            Hint::Kilonewtons => "kN",
            Hint::KilonewtonsPerMetre => "kN/m",
            Hint::Rpm => "rpm",
            Hint::Gigapascals => "GPa",
            Hint::GramsPerCubicCentimetre => "g/cm^3",
            Hint::Millimetres => "mm",
        }
    }
}

/// What a field holds, how it is checked, and where it lives in a [`RunConfig`].
#[derive(Clone, Copy)]
pub enum Kind {
    /// A finite float in `range`.
    Real {
        /// The allowed values.
        range: Range,
        /// Reads the slot.
        get: fn(&RunConfig) -> f64,
        /// Writes the slot.
        set: fn(&mut RunConfig, f64),
    },
    /// An integer in `[lo, hi]`.
    Count {
        /// Smallest allowed.
        lo: usize,
        /// Largest allowed.
        hi: usize,
        /// Reads the slot.
        get: fn(&RunConfig) -> usize,
        /// Writes the slot.
        set: fn(&mut RunConfig, usize),
    },
    /// `true` or `false`.
    Flag {
        /// Reads the slot.
        get: fn(&RunConfig) -> bool,
        /// Writes the slot.
        set: fn(&mut RunConfig, bool),
    },
    /// One of `names`, stored as its index.
    Choice {
        /// The allowed names.
        names: &'static [&'static str],
        /// Reads the slot (an index into `names`).
        get: fn(&RunConfig) -> usize,
        /// Writes the slot.
        set: fn(&mut RunConfig, usize),
    },
    /// The five gains K_1..K_5 of Eq. 21, each finite, with their units.
    Gains {
        /// Units of K_1..K_5.
        units: [&'static str; 5],
        /// Reads the slot.
        get: fn(&RunConfig) -> [f64; 5],
        /// Writes the slot.
        set: fn(&mut RunConfig, [f64; 5]),
    },
    /// A schedule: up to [`MAX_POINTS`] points `[t, value]`, the times t ≥ 0 s strictly
    /// increasing, each value in `range` (checked by [`Schedule::new`]); empty: the constant of
    /// the parameters. Not sweepable.
    Points {
        /// The allowed values (in the field's unit).
        range: Range,
        /// The interpolation the schedule is built with.
        interpolation: fn(&RunConfig) -> Interpolation,
        /// Reads the slot.
        get: fn(&RunConfig) -> Schedule,
        /// Writes the slot.
        set: fn(&mut RunConfig, Schedule),
    },
}

/// Which configurations use a field (a controller gain is used by some kinds only).
#[derive(Clone, Copy)]
pub struct UsedBy {
    /// Whether the configuration uses the field.
    pub test: fn(&RunConfig) -> bool,
    /// The choosing key, in words (`controller kind`).
    pub by: &'static str,
    /// The configuration's current choice.
    pub current: fn(&RunConfig) -> &'static str,
    /// The choices that use the field (`('pi', 'torque_feedback')`).
    pub text: &'static str,
    /// The key to change (`kind`).
    pub change: &'static str,
}

impl UsedBy {
    /// `… is not used by controller kind 'lqr' (only by ('pi', 'torque_feedback'))`.
    pub fn explain(&self, name: &str, cfg: &RunConfig) -> String {
        let current = crate::input::text::quote((self.current)(cfg), usize::MAX);
        format!(
            "{name} is not used by {} {current} (only by {})",
            self.by, self.text
        )
    }
}

/// One configuration key.
#[derive(Clone, Copy)]
pub struct Field {
    /// Section (one of [`SECTIONS`]).
    pub section: &'static str,
    /// Name within the section (`f_0`); the key is `section.name`.
    pub name: &'static str,
    /// The paper's symbol (`F_0`).
    pub symbol: &'static str,
    /// SI unit (`N`; empty for dimensionless).
    pub unit: &'static str,
    /// One-line meaning.
    pub doc: &'static str,
    /// Unit-slip hint.
    pub hint: Hint,
    /// Type, range and slot.
    pub kind: Kind,
    /// Which configurations use it (`None`: all); setting it in another is an error.
    pub used_by: Option<UsedBy>,
    /// Which configurations it has an effect in (`None`: all); it may be set in any (it keeps
    /// its value), but a per-case override of it in another is an error.
    pub effective: Option<UsedBy>,
}

impl Field {
    /// The dotted key, `section.name`.
    pub fn key(&self) -> String {
        format!("{}.{}", self.section, self.name)
    }

    /// The field's value in `cfg`.
    pub fn get(&self, cfg: &RunConfig) -> Value {
        match self.kind {
            Kind::Real { get, .. } => Value::Real(get(cfg)),
            Kind::Count { get, .. } => Value::Int(get(cfg) as i64),
            Kind::Flag { get, .. } => Value::Bool(get(cfg)),
            Kind::Choice { names, get, .. } => Value::Text(names[get(cfg)].to_string()),
            Kind::Gains { get, .. } => Value::List(get(cfg).map(Value::Real).to_vec()),
            Kind::Points { get, .. } => Value::List(
                get(cfg)
                    .points()
                    .map(|(t, v)| Value::List(vec![Value::Real(t), Value::Real(v)]))
                    .collect(),
            ),
        }
    }

    /// Its default, the value in [`RunConfig::default`].
    pub fn default_value(&self) -> Value {
        self.get(&RunConfig::default())
    }

    /// Whether `cfg` uses this field.
    pub fn is_used(&self, cfg: &RunConfig) -> bool {
        self.used_by.is_none_or(|u| (u.test)(cfg))
    }

    /// `v` against the range of this real field, the error naming `name` (the caller's
    /// spelling of the key, e.g. a `ModelOptions` field).
    pub fn check_real(&self, name: &str, v: f64) -> Result<(), ConfigError> {
        let range = self.range().unwrap_or(Range::ANY);
        if v.is_finite() && range.contains(v) {
            return Ok(());
        }
        Err(ConfigError::out_of_range(name, v, self.allowed(), None))
    }

    /// `v` against the bounds of this integer field, the error naming `name`.
    pub fn check_count(&self, name: &str, v: usize) -> Result<(), ConfigError> {
        match self.kind {
            Kind::Count { lo, hi, .. } if v < lo || v > hi => Err(ConfigError::out_of_range(
                name,
                v as f64,
                self.allowed(),
                None,
            )),
            _ => Ok(()),
        }
    }

    /// The allowed values of a real field or of the values of a schedule.
    pub fn range(&self) -> Option<Range> {
        match self.kind {
            Kind::Real { range, .. } | Kind::Points { range, .. } => Some(range),
            _ => None,
        }
    }

    /// The allowed values in words (`>= 1000 N`, `one of ('impact', 'compliant')`).
    pub fn allowed(&self) -> String {
        match self.kind {
            Kind::Real { range, .. } => range.text(self.unit),
            Kind::Count { lo, hi, .. } => format!("an integer >= {lo} and <= {hi}"),
            Kind::Flag { .. } => "true or false".into(),
            Kind::Choice { names, .. } => format!("one of {}", tuple(names)),
            Kind::Gains { .. } => "a list of 5 finite numbers [K1, K2, K3, K4, K5]".into(),
            Kind::Points { range, .. } => format!(
                "a list of at most {MAX_POINTS} pairs [t, value], t >= 0 s strictly increasing, \
                 value {}",
                range.text(self.unit)
            ),
        }
    }

    /// The error for setting this field (called `name` in the message) in a configuration
    /// that does not use it ([`Field::used_by`]), if `cfg` is one.
    pub fn unused_error(&self, name: &str, cfg: &RunConfig) -> Option<ConfigError> {
        let u = self.used_by.filter(|u| !(u.test)(cfg))?;
        let why = u.explain(name, cfg);
        let message = format!("{why}; remove it or change {}", u.change);
        Some(ConfigError::value(name, message, "absent"))
    }

    /// Checks `value` and writes it into `cfg`. Errors name the field (relative to its
    /// section: `f_0`; [`ConfigError::with_prefix`] qualifies it).
    pub fn assign(&self, cfg: &mut RunConfig, value: &Value) -> Result<(), ConfigError> {
        let name = self.name;
        if let Some(e) = self.unused_error(name, cfg) {
            return Err(e);
        }
        match self.kind {
            Kind::Real { range, set, .. } => set(cfg, self.real(name, value, range)?),
            Kind::Count { lo, hi, set, .. } => {
                let allowed = self.allowed();
                let n = match *value {
                    Value::Int(i) => i,
                    Value::Real(x) if x.fract() == 0.0 && x.abs() < 9e15 => x as i64,
                    _ => {
                        return Err(ConfigError::type_error(
                            name,
                            format!(
                                "{name} must be an integer >= {lo}, got {} {}",
                                value.type_name(),
                                value.repr()
                            ),
                            allowed,
                        ))
                    }
                };
                if n < lo as i64 || n > hi as i64 {
                    let mut e = ConfigError::value(
                        name,
                        format!("{name} = {n} is out of range: allowed {allowed}"),
                        allowed,
                    );
                    e.value = Some(n.to_string());
                    e.number = Some(n as f64);
                    return Err(e);
                }
                set(cfg, n as usize);
            }
            Kind::Flag { set, .. } => match *value {
                Value::Bool(b) => set(cfg, b),
                _ => {
                    return Err(ConfigError::type_error(
                        name,
                        format!(
                            "{name} must be true or false, got {} {}",
                            value.type_name(),
                            value.repr()
                        ),
                        "true or false",
                    ))
                }
            },
            Kind::Choice { names, set, .. } => {
                let allowed = format!("one of {}", tuple(names));
                let Value::Text(s) = value else {
                    return Err(ConfigError::type_error(
                        name,
                        format!(
                            "{name} must be a string, {allowed}, got {} {}",
                            value.type_name(),
                            value.repr()
                        ),
                        allowed,
                    ));
                };
                match names.iter().position(|n| n == s) {
                    Some(i) => set(cfg, i),
                    None => {
                        let hint = crate::input::text::closest(s, names)
                            .map(|c| {
                                format!("; did you mean {}?", crate::input::text::quote(c, 80))
                            })
                            .unwrap_or_default();
                        let mut e = ConfigError::value(
                            name,
                            format!(
                                "{name} = {} is not allowed: allowed {allowed}{hint}",
                                value.repr()
                            ),
                            allowed,
                        );
                        e.value = Some(value.repr());
                        return Err(e);
                    }
                }
            }
            Kind::Gains { units, set, .. } => {
                let allowed = self.allowed();
                let Value::List(items) = value else {
                    return Err(ConfigError::type_error(
                        name,
                        format!(
                            "{name} must be a list of 5 numbers [K1, K2, K3, K4, K5], got {} {}",
                            value.type_name(),
                            value.repr()
                        ),
                        allowed,
                    ));
                };
                if items.len() != 5 {
                    return Err(ConfigError::value(
                        name,
                        format!(
                            "{name} must have 5 entries [K1, K2, K3, K4, K5], got {}",
                            items.len()
                        ),
                        "5 entries",
                    ));
                }
                let mut k = [0.0; 5];
                for (i, (slot, item)) in k.iter_mut().zip(items).enumerate() {
                    let sub = Field {
                        unit: units[i],
                        hint: Hint::None,
                        ..*self
                    };
                    *slot = sub.real(&format!("{name}[{i}]"), item, Range::ANY)?;
                }
                set(cfg, k);
            }
            Kind::Points {
                range,
                interpolation,
                set,
                ..
            } => set(cfg, self.schedule(name, value, range, interpolation(cfg))?),
        }
        Ok(())
    }

    /// Reads a list of `[t, value]` pairs and builds its schedule with [`Schedule::new`], the
    /// one check of the times and values.
    fn schedule(
        &self,
        name: &str,
        value: &Value,
        range: Range,
        interpolation: Interpolation,
    ) -> Result<Schedule, ConfigError> {
        let unit = if self.unit.is_empty() {
            "dimensionless units"
        } else {
            self.unit
        };
        let shape = format!("[t, value] (t in s, value in {unit})");
        let Value::List(items) = value else {
            return Err(ConfigError::type_error(
                name,
                format!(
                    "{name} must be a list of pairs {shape}, e.g. [[0.0, 5.0], [10.0, 11.6]], \
                     got {} {}",
                    value.type_name(),
                    value.repr()
                ),
                self.allowed(),
            ));
        };
        let mut points = Vec::with_capacity(items.len().min(MAX_POINTS + 1));
        for (i, item) in items.iter().enumerate().take(MAX_POINTS + 1) {
            let pair = match item {
                Value::List(pair) if pair.len() == 2 => pair,
                Value::List(other) => {
                    let mut e = ConfigError::value(
                        name,
                        format!(
                            "{name}[{i}] must be a pair {shape}, got {} entries {}",
                            other.len(),
                            item.repr()
                        ),
                        "a pair [t, value]",
                    );
                    e.value = Some(item.repr());
                    return Err(e);
                }
                _ => {
                    return Err(ConfigError::type_error(
                        name,
                        format!(
                            "{name}[{i}] must be a pair {shape}, got {} {}",
                            item.type_name(),
                            item.repr()
                        ),
                        "a pair [t, value]",
                    ))
                }
            };
            let mut xy = [0.0; 2];
            for (j, (slot, x)) in xy.iter_mut().zip(pair).enumerate() {
                *slot = x.as_f64().ok_or_else(|| {
                    let what = if j == 0 { "time" } else { "value" };
                    let u = if j == 0 { "s" } else { unit };
                    ConfigError::type_error(
                        name,
                        format!(
                            "{name}[{i}] {what} must be a real number in {u}, got {} {}",
                            x.type_name(),
                            x.repr()
                        ),
                        "a real number",
                    )
                })?;
            }
            points.push((xy[0], xy[1]));
        }
        if items.len() > MAX_POINTS {
            // Schedule::new names the limit; the points beyond it were not read.
            points.resize(items.len(), (f64::NAN, f64::NAN));
        }
        let allowed = range.text(self.unit);
        Schedule::new(
            name,
            &points,
            interpolation,
            |v| range.contains(v),
            &allowed,
        )
        .map_err(|mut e| {
            let hint = e
                .number
                .filter(|_| e.allowed == allowed)
                .and_then(|v| self.hint.text(self.name, v));
            if let Some(h) = hint {
                e.message.push_str("; ");
                e.message.push_str(&h);
            }
            e
        })
    }

    /// Checks a real number: a number (not a boolean), finite, in `range`.
    fn real(&self, name: &str, value: &Value, range: Range) -> Result<f64, ConfigError> {
        let unit = self.unit;
        let Some(v) = value.as_f64() else {
            let units = if unit.is_empty() {
                "dimensionless units"
            } else {
                unit
            };
            return Err(ConfigError::type_error(
                name,
                format!(
                    "{name} must be a real number in {units}, got {} {}",
                    value.type_name(),
                    value.repr()
                ),
                "a real number",
            ));
        };
        if !v.is_finite() {
            let allowed = format!("a finite number, {}", range.text(unit));
            return Err(ConfigError::out_of_range(name, v, allowed, None));
        }
        if !range.contains(v) {
            return Err(ConfigError::out_of_range(
                name,
                v,
                range.text(unit),
                self.hint.text(self.name, v),
            ));
        }
        Ok(v)
    }
}

/// The field of `section` named `name`.
pub fn field(section: &str, name: &str) -> Option<&'static Field> {
    FIELDS
        .iter()
        .find(|f| f.section == section && f.name == name)
}

/// The field of a dotted key (`params.f_0`).
pub fn field_of_key(key: &str) -> Option<&'static Field> {
    let (section, name) = key.split_once('.')?;
    field(section, name)
}

/// The fields of `section`, in schema order.
pub fn section_fields(section: &str) -> impl Iterator<Item = &'static Field> + '_ {
    FIELDS.iter().filter(move |f| f.section == section)
}

/// The range of a desired rotary speed, `params.omega_d` and the points of `setpoint.omega_d`.
pub const OMEGA_D: Range = Range::new(Some(0.0), Some(100.0), false, true);

macro_rules! param {
    ($name:ident, $sym:literal, $unit:literal, $range:expr, $hint:ident, $doc:literal) => {
        Field {
            section: "params",
            name: stringify!($name),
            symbol: $sym,
            unit: $unit,
            doc: $doc,
            hint: Hint::$hint,
            kind: Kind::Real {
                range: $range,
                get: |c| c.params.$name,
                set: |c, v| c.params.$name = v,
            },
            used_by: None,
            effective: None,
        }
    };
}

macro_rules! real {
    ($sec:ident . $name:ident, $sym:literal, $unit:literal, $range:expr, $used:expr, $doc:literal) => {
        Field {
            section: stringify!($sec),
            name: stringify!($name),
            symbol: $sym,
            unit: $unit,
            doc: $doc,
            hint: Hint::None,
            kind: Kind::Real {
                range: $range,
                get: |c| c.$sec.$name,
                set: |c, v| c.$sec.$name = v,
            },
            used_by: $used,
            effective: None,
        }
    };
}

macro_rules! count {
    ($sec:ident . $name:ident, $lo:expr, $hi:expr, $doc:literal) => {
        Field {
            section: stringify!($sec),
            name: stringify!($name),
            symbol: stringify!($name),
            unit: "",
            doc: $doc,
            hint: Hint::None,
            kind: Kind::Count {
                lo: $lo,
                hi: $hi,
                get: |c| c.$sec.$name,
                set: |c, v| c.$sec.$name = v,
            },
            used_by: None,
            effective: None,
        }
    };
}

macro_rules! flag {
    ($sec:ident . $name:ident, $doc:literal) => {
        Field {
            section: stringify!($sec),
            name: stringify!($name),
            symbol: stringify!($name),
            unit: "",
            doc: $doc,
            hint: Hint::None,
            kind: Kind::Flag {
                get: |c| c.$sec.$name,
                set: |c, v| c.$sec.$name = v,
            },
            used_by: None,
            effective: None,
        }
    };
}

macro_rules! choice {
    ($sec:ident . $name:ident : $ty:ident, $doc:literal) => {
        Field {
            section: stringify!($sec),
            name: stringify!($name),
            symbol: stringify!($name),
            unit: "",
            doc: $doc,
            hint: Hint::None,
            kind: Kind::Choice {
                names: &$ty::NAMES,
                get: |c| c.$sec.$name as usize,
                set: |c, i| c.$sec.$name = $ty::ALL[i],
            },
            used_by: None,
            effective: None,
        }
    };
}

/// One setting `q` (period, delay, noise, quantum) of the sensor of signal `i` of
/// [`SIGNALS`](crate::model::sensor::SIGNALS), `sensors.<signal>_<q>`.
macro_rules! sensor {
    ($q:ident, $i:literal, $signal:literal, $sym:literal, $unit:literal, $doc:expr) => {
        Field {
            section: "sensors",
            name: concat!($signal, "_", stringify!($q)),
            symbol: $sym,
            unit: $unit,
            doc: $doc,
            hint: Hint::None,
            kind: Kind::Real {
                range: Range::NON_NEGATIVE,
                get: |c| c.sensors.signals[$i].$q,
                set: |c, v| c.sensors.signals[$i].$q = v,
            },
            used_by: None,
            effective: None,
        }
    };
}

/// The doc of one setting of the sensor of the signal described as `$what`.
macro_rules! sensor_docs {
    (period, $what:literal) => {
        concat!(
            "sample period of the ",
            $what,
            " sensor (a multiple of controller.period; 0 = every controller sample)"
        )
    };
    (delay, $what:literal) => {
        concat!(
            "delay of the ",
            $what,
            " measurement (a multiple of controller.period)"
        )
    };
    (noise, $what:literal) => {
        concat!(
            "standard deviation of the additive Gaussian noise on the ",
            $what
        )
    };
    (quantum, $what:literal) => {
        concat!("quantization step of the ", $what, " (0 = none)")
    };
}

fn kind_name(c: &RunConfig) -> &'static str {
    c.controller.kind.name()
}

const KIND_LQR: UsedBy = UsedBy {
    test: lqr_kinds,
    by: "controller kind",
    current: kind_name,
    text: "('lqr', 'lqr_observer')",
    change: "kind",
};
const KIND_PI: UsedBy = UsedBy {
    test: pi_kinds,
    text: "('pi', 'torque_feedback')",
    ..KIND_LQR
};
const KIND_TORQUE: UsedBy = UsedBy {
    test: torque_kind,
    text: "('torque_feedback',)",
    ..KIND_LQR
};
/// The compliant wall's settings have an effect with that wall only.
const COMPLIANT: UsedBy = UsedBy {
    test: |c| c.wall.model == WallKind::Compliant,
    by: "wall model",
    current: |c| WallKind::NAMES[c.wall.model as usize],
    text: "('compliant',)",
    change: "wall.model",
};

/// The given friction arm is used by that reading only.
const ARM: UsedBy = UsedBy {
    test: |c| c.model.tob_model == TobReading::Arm,
    by: "tob_model",
    current: |c| TobReading::NAMES[c.model.tob_model as usize],
    text: "('arm',)",
    change: "tob_model",
};

const fn lqr_kinds(c: &RunConfig) -> bool {
    matches!(
        c.controller.kind,
        ControllerKind::Lqr | ControllerKind::LqrObserver
    )
}

const fn pi_kinds(c: &RunConfig) -> bool {
    matches!(
        c.controller.kind,
        ControllerKind::Pi | ControllerKind::TorqueFeedback
    )
}

const fn torque_kind(c: &RunConfig) -> bool {
    matches!(c.controller.kind, ControllerKind::TorqueFeedback)
}

/// The range of a sampled-data controller's period `controller.period` when it is not 0 (the
/// continuous law): a period below a microsecond (a megahertz loop, far above any drive's) is
/// a unit slip. `RunConfig::validate` also keeps t_end / period within `solver.max_steps`.
pub const SAMPLED_PERIOD: Range = Range::at_least(1e-6);

/// The range of a motor voltage V_c held by `Simulator::set_voltage` (no configuration key
/// sets one): the Table 1 drive runs near 500 V and drilling drives are rated below about
/// 1 kV (medium-voltage motors below 15 kV), so a magnitude above 100 kV is a unit slip (mV,
/// kV) rather than a drive.
pub const VOLTAGE: Range = Range::new(Some(-1e5), Some(1e5), true, true);

/// Upper bound of a length field: a diameter or offset above 5 m is a unit slip.
const LENGTH: Range = Range::new(Some(0.0), Some(5.0), false, true);
/// Same, zero allowed.
const LENGTH0: Range = Range::new(Some(0.0), Some(5.0), true, true);

/// Every configuration key, section by section, in the order of the TOML layout and of
/// Table 1.
#[rustfmt::skip]
pub static FIELDS: &[Field] = &[
    // Drillstring
    param!(
        young_modulus,
        "E",
        "Pa",
        Range::at_least(1e6),
        Gigapascals,
        "Young's modulus of the steel"
    ),
    param!(
        poisson_ratio,
        "nu",
        "",
        Range::new(Some(-1.0), Some(0.5), false, false),
        None,
        "Poisson's ratio; G = E / (2 (1 + nu)) in k_T (A.5)"
    ),
    param!(
        rho,
        "rho",
        "kg/m^3",
        Range::at_least(100.0),
        GramsPerCubicCentimetre,
        "density of the drillstring material"
    ),
    param!(
        d_o,
        "d_o",
        "m",
        LENGTH,
        Millimetres,
        "outside diameter of the drill collars"
    ),
    param!(
        d_i,
        "d_i",
        "m",
        LENGTH0,
        Millimetres,
        "inside diameter of the drill collars (< d_o)"
    ),
    param!(
        e_0,
        "e_0",
        "m",
        LENGTH0,
        Millimetres,
        "eccentricity of the collars' mass centre (< d_o / 2)"
    ),
    param!(
        l_1,
        "l_1",
        "m",
        Range::POSITIVE,
        None,
        "length of the stabilised collar section (lateral beam)"
    ),
    param!(
        l_2,
        "l_2",
        "m",
        Range::POSITIVE,
        None,
        "length of the drill collars (torsional inertia, c_v)"
    ),
    param!(
        l_3,
        "l_3",
        "m",
        Range::POSITIVE,
        None,
        "length of the drill pipe"
    ),
    param!(
        dbar_o,
        "dbar_o",
        "m",
        LENGTH,
        Millimetres,
        "outside diameter of the drill pipe"
    ),
    param!(
        dbar_i,
        "dbar_i",
        "m",
        LENGTH0,
        Millimetres,
        "inside diameter of the drill pipe (< dbar_o)"
    ),
    param!(
        c_a,
        "c_a",
        "N s/m",
        Range::NON_NEGATIVE,
        None,
        "effective damping of the axial motion"
    ),
    // Drilling mud
    param!(
        rho_f,
        "rho_f",
        "kg/m^3",
        Range::NON_NEGATIVE,
        None,
        "density of the drilling mud"
    ),
    param!(
        drag_coefficient,
        "C_D",
        "",
        Range::NON_NEGATIVE,
        None,
        "drag coefficient of the collars in the mud"
    ),
    param!(
        added_mass_coefficient,
        "C_A",
        "",
        Range::NON_NEGATIVE,
        None,
        "added-mass coefficient"
    ),
    param!(
        mu_f,
        "mu_f",
        "N s/m^2",
        Range::NON_NEGATIVE,
        None,
        "viscosity of the drilling mud"
    ),
    // Borehole
    param!(
        d_h,
        "d_h",
        "m",
        LENGTH,
        Millimetres,
        "borehole diameter (> d_o); bit radius r_h = d_h / 2"
    ),
    // Rotary drive system
    param!(
        j_rt,
        "J_rt",
        "kg m^2",
        Range::POSITIVE,
        None,
        "inertia of the rotary table"
    ),
    param!(
        j_m,
        "J_m",
        "kg m^2",
        Range::NON_NEGATIVE,
        None,
        "inertia of the drive motor"
    ),
    param!(
        c_rt,
        "c_rt",
        "N m s",
        Range::NON_NEGATIVE,
        None,
        "viscous damping of the rotary table"
    ),
    param!(
        n,
        "n",
        "",
        Range::POSITIVE,
        None,
        "gear ratio motor : table"
    ),
    param!(
        r_m,
        "R_m",
        "ohm",
        Range::NON_NEGATIVE,
        None,
        "armature resistance"
    ),
    param!(l_m, "L", "H", Range::POSITIVE, None, "armature inductance"),
    param!(k_m, "K_m", "V s", Range::POSITIVE, None, "motor constant"),
    // Weight and torque on bit
    param!(
        f_0,
        "F_0",
        "N",
        Range::at_least(1e3),
        Kilonewtons,
        "applied weight on bit (WOB)"
    ),
    param!(
        k_c,
        "k_c",
        "N/m",
        Range::at_least(1e4),
        KilonewtonsPerMetre,
        "bit/formation contact stiffness"
    ),
    param!(
        s_0,
        "s_0",
        "m",
        LENGTH0,
        Millimetres,
        "amplitude of the formation surface profile (Eq. 10)"
    ),
    param!(
        mu,
        "mu",
        "",
        Range::NON_NEGATIVE,
        None,
        "bit friction factor (Eq. 11)"
    ),
    param!(
        zeta,
        "zeta",
        "",
        Range::NON_NEGATIVE,
        None,
        "bit cutting factor (Eq. 11)"
    ),
    param!(
        alpha_1,
        "alpha_1",
        "s/rad",
        Range::NON_NEGATIVE,
        None,
        "speed-factor coefficient (Eq. 14)"
    ),
    param!(
        alpha_2,
        "alpha_2",
        "s^2/rad^2",
        Range::NON_NEGATIVE,
        None,
        "speed-factor coefficient (Eq. 14)"
    ),
    param!(
        c_1,
        "c_1",
        "m/(N s^0.5)",
        Range::ANY,
        None,
        "penetration-rate constant (Eq. 13)"
    ),
    param!(
        c_2,
        "c_2",
        "m/s",
        Range::ANY,
        None,
        "penetration-rate constant (Eq. 13)"
    ),
    param!(
        n_b,
        "n_b",
        "",
        Range::POSITIVE,
        None,
        "bit factor: lobes of the formation profile (Eq. 10)"
    ),
    // Operating point
    param!(
        omega_d,
        "omega_d",
        "rad/s",
        OMEGA_D,
        Rpm,
        "desired rotary table speed"
    ),
    // Wall impact (Eqs. 15-17; not given in the paper, docs/model.md)
    param!(
        restitution,
        "e",
        "",
        Range::new(Some(0.0), Some(1.0), true, true),
        None,
        "coefficient of restitution of collar/wall impacts"
    ),
    param!(
        mu_w,
        "mu_w",
        "",
        Range::NON_NEGATIVE,
        None,
        "collar/wall friction coefficient"
    ),
    // Controller
    choice!(controller.kind: ControllerKind,
        "control law of the motor voltage V_c (Eq. 21 and alternatives)"),
    Field {
        section: "controller",
        name: "gains",
        symbol: "K_1..K_5",
        unit: "V/rad, V/rad, V s/rad, V s/rad, V/A",
        doc: "gains of Eq. 21 (lqr, lqr_observer); default Table 1",
        hint: Hint::None,
        kind: Kind::Gains {
            units: ["V/rad", "V/rad", "V s/rad", "V s/rad", "V/A"],
            get: |c| c.controller.gains,
            set: |c, k| c.controller.gains = k,
        },
        used_by: Some(KIND_LQR),
        effective: None,
    },
    real!(
        controller.kp,
        "k_p",
        "V s/rad",
        Range::NON_NEGATIVE,
        Some(KIND_PI),
        "proportional gain on the table speed error (pi, torque_feedback)"
    ),
    real!(
        controller.ki,
        "k_i",
        "V/rad",
        Range::NON_NEGATIVE,
        Some(KIND_PI),
        "integral gain on the table angle error (pi, torque_feedback)"
    ),
    real!(
        controller.kt,
        "k_t",
        "V/(N m)",
        Range::NON_NEGATIVE,
        Some(KIND_TORQUE),
        "gain on the measured top torque (torque_feedback)"
    ),
    real!(
        controller.period,
        "T",
        "s",
        Range::NON_NEGATIVE,
        None,
        "sample period of a sampled-data controller with zero-order hold (>= 1e-06 s and at most solver.max_steps samples per run); 0 = continuous (the law inside every right-hand side)"
    ),
    // Sensors of a sampled-data controller (drillcore::model::sensor; controller.period > 0)
    // table_angle
    sensor!(period, 0, "table_angle", "T_phi_rt", "s", sensor_docs!(period, "table angle phi_rt")),
    sensor!(delay, 0, "table_angle", "D_phi_rt", "s", sensor_docs!(delay, "table angle phi_rt")),
    sensor!(noise, 0, "table_angle", "sigma_phi_rt", "rad", sensor_docs!(noise, "table angle phi_rt")),
    sensor!(quantum, 0, "table_angle", "q_phi_rt", "rad", sensor_docs!(quantum, "table angle phi_rt")),
    // table_speed
    sensor!(period, 1, "table_speed", "T_dphi_rt", "s", sensor_docs!(period, "table speed dphi_rt")),
    sensor!(delay, 1, "table_speed", "D_dphi_rt", "s", sensor_docs!(delay, "table speed dphi_rt")),
    sensor!(noise, 1, "table_speed", "sigma_dphi_rt", "rad/s", sensor_docs!(noise, "table speed dphi_rt")),
    sensor!(quantum, 1, "table_speed", "q_dphi_rt", "rad/s", sensor_docs!(quantum, "table speed dphi_rt")),
    // current
    sensor!(period, 2, "current", "T_I", "s", sensor_docs!(period, "motor current I")),
    sensor!(delay, 2, "current", "D_I", "s", sensor_docs!(delay, "motor current I")),
    sensor!(noise, 2, "current", "sigma_I", "A", sensor_docs!(noise, "motor current I")),
    sensor!(quantum, 2, "current", "q_I", "A", sensor_docs!(quantum, "motor current I")),
    // top_torque
    sensor!(period, 3, "top_torque", "T_T_top", "s", sensor_docs!(period, "top torque k_T (phi_rt - phi)")),
    sensor!(delay, 3, "top_torque", "D_T_top", "s", sensor_docs!(delay, "top torque k_T (phi_rt - phi)")),
    sensor!(noise, 3, "top_torque", "sigma_T_top", "N m", sensor_docs!(noise, "top torque k_T (phi_rt - phi)")),
    sensor!(quantum, 3, "top_torque", "q_T_top", "N m", sensor_docs!(quantum, "top torque k_T (phi_rt - phi)")),
    // bit_speed
    sensor!(period, 4, "bit_speed", "T_dphi", "s", sensor_docs!(period, "bit speed dphi (downhole, by telemetry)")),
    sensor!(delay, 4, "bit_speed", "D_dphi", "s", sensor_docs!(delay, "bit speed dphi (downhole, by telemetry)")),
    sensor!(noise, 4, "bit_speed", "sigma_dphi", "rad/s", sensor_docs!(noise, "bit speed dphi (downhole, by telemetry)")),
    sensor!(quantum, 4, "bit_speed", "q_dphi", "rad/s", sensor_docs!(quantum, "bit speed dphi (downhole, by telemetry)")),
    // wob
    sensor!(period, 5, "wob", "T_F", "s", sensor_docs!(period, "weight on bit F (downhole, by telemetry)")),
    sensor!(delay, 5, "wob", "D_F", "s", sensor_docs!(delay, "weight on bit F (downhole, by telemetry)")),
    sensor!(noise, 5, "wob", "sigma_F", "N", sensor_docs!(noise, "weight on bit F (downhole, by telemetry)")),
    sensor!(quantum, 5, "wob", "q_F", "N", sensor_docs!(quantum, "weight on bit F (downhole, by telemetry)")),
    Field {
        section: "sensors",
        name: "seed",
        symbol: "seed",
        unit: "",
        doc: "seed of the sensor noise (one random stream per signal: the same seed, the same noise)",
        hint: Hint::None,
        kind: Kind::Count {
            lo: 0,
            hi: u32::MAX as usize,
            get: |c| c.sensors.seed as usize,
            set: |c, v| c.sensors.seed = v as u64,
        },
        used_by: None,
        effective: None,
    },
    // Setpoint schedules (drillcore::model::setpoint)
    Field {
        section: "setpoint",
        name: "omega_d",
        symbol: "omega_d(t)",
        unit: "rad/s",
        doc: "schedule of the desired rotary table speed, [t, omega_d] pairs; [] = the constant params.omega_d",
        hint: Hint::Rpm,
        kind: Kind::Points {
            range: OMEGA_D,
            interpolation: |c| c.setpoint.interpolation,
            get: |c| c.setpoint.omega_d,
            set: |c, s| c.setpoint.omega_d = s,
        },
        used_by: None,
        effective: None,
    },
    Field {
        section: "setpoint",
        name: "f_0",
        symbol: "F_0(t)",
        unit: "N",
        doc: "schedule of the applied weight on bit, [t, F_0] pairs; [] = the constant params.f_0",
        hint: Hint::None,
        kind: Kind::Points {
            range: Range::NON_NEGATIVE,
            interpolation: |c| c.setpoint.interpolation,
            get: |c| c.setpoint.f_0,
            set: |c, s| c.setpoint.f_0 = s,
        },
        used_by: None,
        effective: None,
    },
    Field {
        section: "setpoint",
        name: "interpolation",
        symbol: "interpolation",
        unit: "",
        doc: "between the points of both schedules: linear (ramps) or step (value held from each t_i)",
        hint: Hint::None,
        kind: Kind::Choice {
            names: &INTERPOLATION_NAMES,
            get: |c| c.setpoint.interpolation as usize,
            set: |c, i| c.setpoint.set_interpolation(INTERPOLATIONS[i]),
        },
        used_by: None,
        effective: None,
    },
    // Wall
    choice!(wall.model: WallKind,
        "collar/borehole-wall contact: impact (Eqs. 15-17), compliant, none (no wall)"),
    Field {
        effective: Some(COMPLIANT),
        ..real!(
        wall.k_w,
        "k_w",
        "N/m",
        Range::POSITIVE,
        None,
        "compliant wall stiffness"
    )
    },
    Field {
        effective: Some(COMPLIANT),
        ..real!(
        wall.c_w,
        "c_w",
        "N s/m",
        Range::NON_NEGATIVE,
        None,
        "compliant wall damping (2.7e5: a restitution of about 0.5 at k_w = 1e8 N/m)"
    )
    },
    Field {
        effective: Some(COMPLIANT),
        ..real!(
        wall.v_eps,
        "v_eps",
        "m/s",
        Range::POSITIVE,
        None,
        "compliant wall: slip speed of the regularised Coulomb friction"
    )
    },
    real!(
        wall.rest_threshold,
        "v_rest",
        "m/s",
        Range::NON_NEGATIVE,
        None,
        "impact wall: approach speed below which the collar stays in sustained contact"
    ),
    // Solver
    real!(
        solver.rtol,
        "rtol",
        "",
        Range::new(Some(0.0), Some(1.0), false, false),
        None,
        "relative tolerance of the adaptive Dormand-Prince integrator"
    ),
    real!(
        solver.atol,
        "atol",
        "",
        Range::POSITIVE,
        None,
        "absolute tolerance"
    ),
    real!(
        solver.max_step,
        "h_max",
        "s",
        Range::POSITIVE,
        None,
        "largest step"
    ),
    count!(
        solver.event_samples,
        1,
        64,
        "interior points per step at which event functions are sampled"
    ),
    count!(
        solver.max_steps,
        1,
        100_000_000,
        "step budget of the whole run (and of each case of a study)"
    ),
    // Run
    real!(
        run.t_end,
        "t_end",
        "s",
        Range::POSITIVE,
        None,
        "simulated time"
    ),
    real!(
        run.dt,
        "dt",
        "s",
        Range::POSITIVE,
        None,
        "output sampling interval (<= t_end)"
    ),
    real!(
        run.r0,
        "r_0",
        "m",
        Range::NON_NEGATIVE,
        None,
        "initial lateral offset of the collar centre (< the clearance (d_h - d_o) / 2)"
    ),
    real!(run.theta0, "theta_0", "rad", Range::ANY, None,
        "initial direction of the lateral offset"),
    real!(run.phi0, "phi_0", "rad", Range::ANY, None,
        "initial bit angle (phase of the formation surface and of the unbalance)"),
    count!(
        run.max_samples,
        1,
        1_000_000_000,
        "budget of output samples t_end / dt + 1 (about 420 bytes each when stored)"
    ),
    // Model readings (docs/model.md)
    choice!(model.tob_model: TobReading,
        "friction arm of Eq. 11: radius_scaled r_h, literal (none), flat_bit 2 r_h / 3, arm"),
    real!(model.friction_arm, "a", "m", Range::POSITIVE, Some(ARM),
        "friction arm of Eq. 11 with tob_model = 'arm'"),
    choice!(model.drag_length: DragReading,
        "collar length of the drag (A.6): diameter d_o (as printed) or radius d_o / 2"),
    flag!(
        model.elastic_moment,
        "include the moment of the elastic bending force about the mass centre in Eq. 3"
    ),
    flag!(
        model.bit_contact,
        "bit/formation contact (Eq. 9); false keeps the bit off bottom (verification)"
    ),
];
