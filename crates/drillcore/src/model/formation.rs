//! Formation models: the homogeneous rock of the paper and a layered formation along depth
//! ("the bit enters a softer formation", Section 4).
//!
//! A layer carries the rock/bit properties of Eqs. 9–13 that belong to the formation: contact
//! stiffness k_c, surface amplitude s_0, bit factor n_b, friction μ, cutting ζ and the ROP
//! constants c_1, c_2. Everything else (the drillstring, the drive, the applied WOB F_0, ω_d)
//! is in [`Params`].
//!
//! **Depth.** The bit starts at the top of layer 0 (depth 0) at t = 0 and advances at the ROP
//! of the layer it is in (Eq. 13 with that layer's c_1, c_2 and the applied F_0, ω_d), so depth
//! is piecewise linear in time and the interface times are known up front:
//! t_k = t_{k−1} + thickness_{k−1} / ROP_{k−1}. The last layer extends to infinite depth (its
//! thickness is not used; `f64::INFINITY` is allowed for any layer). ROP enters only through
//! the depth and δ_c (Eq. 12), as in the paper: the axial coordinate x stays the bit
//! displacement relative to the formation surface (Eq. 9), the surface does not advance.
//!
//! **At an interface** the model's formation parameters switch to those of the new layer (a
//! time event, `Jump::Continue`: the state is continuous, the right-hand side is not, so the
//! integrator restarts at the interface). Consequences, all physical:
//! * WOB jumps, since F = k_c (x − s) with x continuous and k_c (and s_0, n_b) new — a softer
//!   rock carries the same penetration with a smaller force, and the axial dynamics then
//!   relax towards the new equilibrium x = F_0 / k_c (more penetration);
//! * F̄ of Eq. 8 is unchanged (the applied hook load stays: "keeping the applied WOB the same");
//! * ROP, δ_c and hence the cutting term ζ √(r_h δ_c) of the TOB are those of the new layer;
//! * if the new surface puts the bit on or off bottom, a `TouchDown` / `LiftOff` is logged at
//!   the interface; a collar in sustained wall contact re-chooses its contact mode (the TOB,
//!   and hence the constraint forces, change).
//!
//! Random formations (per-case draws, random layer fields) are produced by the caller
//! (Python); the core only needs deterministic layers.

use super::params::{Derived, Params};
use super::{Model, ModelError};

/// The rock/bit properties of one layer and its thickness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layer {
    /// Thickness along the hole, m (> 0; may be infinite; unused for the last layer).
    pub thickness: f64,
    /// Contact stiffness k_c (Eq. 9), N/m.
    pub k_c: f64,
    /// Surface amplitude s_0 (Eq. 10), m.
    pub s_0: f64,
    /// Friction factor μ (Eq. 11).
    pub mu: f64,
    /// Cutting factor ζ (Eq. 11).
    pub zeta: f64,
    /// Bit factor n_b (Eq. 10).
    pub n_b: f64,
    /// ROP constant c_1 (Eq. 13), m/(s N (rad/s)^½).
    pub c_1: f64,
    /// ROP constant c_2 (Eq. 13), m/s.
    pub c_2: f64,
}

/// Names of the per-layer fields, as in [`Layer`] and [`Params`] (thickness first).
pub const LAYER_FIELDS: [&str; 8] = ["thickness", "k_c", "s_0", "mu", "zeta", "n_b", "c_1", "c_2"];

impl Layer {
    /// A layer with the formation properties of `p` and the given thickness.
    pub fn from_params(p: &Params, thickness: f64) -> Self {
        Self {
            thickness,
            k_c: p.k_c,
            s_0: p.s_0,
            mu: p.mu,
            zeta: p.zeta,
            n_b: p.n_b,
            c_1: p.c_1,
            c_2: p.c_2,
        }
    }

    /// Writes this layer's formation properties into `p` (the thickness is not a parameter).
    pub fn apply_to(&self, p: &mut Params) {
        p.k_c = self.k_c;
        p.s_0 = self.s_0;
        p.mu = self.mu;
        p.zeta = self.zeta;
        p.n_b = self.n_b;
        p.c_1 = self.c_1;
        p.c_2 = self.c_2;
    }

    /// The fields by name, in the order of [`LAYER_FIELDS`].
    pub fn fields_mut(&mut self) -> [(&'static str, &mut f64); 8] {
        [
            ("thickness", &mut self.thickness),
            ("k_c", &mut self.k_c),
            ("s_0", &mut self.s_0),
            ("mu", &mut self.mu),
            ("zeta", &mut self.zeta),
            ("n_b", &mut self.n_b),
            ("c_1", &mut self.c_1),
            ("c_2", &mut self.c_2),
        ]
    }

    /// ROP in this layer at the applied WOB and speed of `p` (Eq. 13), m/s.
    pub fn rop(&self, p: &Params) -> f64 {
        self.c_1 * p.f_0 * p.omega_d.sqrt() + self.c_2
    }
}

/// One layer of a formation template: the [`LAYER_FIELDS`] values, `None` meaning "the value
/// of the case's parameters" (so a per-case `params.k_c` reaches layers that do not set it).
pub type LayerTemplate = [Option<f64>; 8];

/// Resolves a template against a case's parameters: no layers is the homogeneous formation.
pub fn resolve(template: &[LayerTemplate], params: &Params) -> Formation {
    if template.is_empty() {
        return Formation::Homogeneous;
    }
    let layers = template
        .iter()
        .map(|t| {
            let mut layer = Layer::from_params(params, t[0].unwrap_or(f64::NAN));
            for ((_, slot), v) in layer.fields_mut().into_iter().zip(t) {
                if let Some(v) = v {
                    *slot = *v;
                }
            }
            layer
        })
        .collect();
    Formation::Layered { layers }
}

/// The formation the bit drills.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum Formation {
    /// One rock throughout, with the formation properties of [`Params`] (the paper).
    #[default]
    Homogeneous,
    /// Layers from the top (the bit starts at the top of `layers[0]`); each layer's properties
    /// replace those of [`Params`] while the bit is in it.
    Layered {
        /// The layers, top first (at least one).
        layers: Vec<Layer>,
    },
}

/// The bit reaching the top of a layer at a time known up front.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interface {
    /// Time the bit reaches the interface, s.
    pub t: f64,
    /// Depth of the interface below the starting point, m.
    pub depth: f64,
    /// Index of the layer below the interface.
    pub layer: usize,
    /// That layer's properties.
    pub props: Layer,
}

impl Formation {
    /// Checks the formation against the (otherwise valid) parameters `p`: at least one layer;
    /// every thickness > 0 (NaN rejected, +∞ allowed); each layer's properties pass
    /// [`Params::validate`] (the same ranges as the homogeneous rock, including ROP > 0).
    /// Errors name the layer and field ([`ModelError::InvalidLayer`]).
    pub fn validate(&self, p: &Params) -> Result<(), ModelError> {
        let Formation::Layered { layers } = self else {
            return Ok(());
        };
        if layers.is_empty() {
            return Err(ModelError::InvalidLayer {
                layer: 0,
                field: "thickness",
                value: f64::NAN,
                allowed: "at least one layer".into(),
            });
        }
        for (k, layer) in layers.iter().enumerate() {
            if layer.thickness.is_nan() || layer.thickness <= 0.0 {
                return Err(ModelError::InvalidLayer {
                    layer: k,
                    field: "thickness",
                    value: layer.thickness,
                    allowed: "> 0 (may be infinite)".into(),
                });
            }
            let mut q = *p;
            layer.apply_to(&mut q);
            match q.validate() {
                Ok(()) => {}
                Err(ModelError::InvalidConfig(e)) => {
                    return Err(
                        match LAYER_FIELDS
                            .iter()
                            .find(|f| e.key.strip_prefix("params.") == Some(**f))
                        {
                            Some(field) => ModelError::InvalidLayer {
                                layer: k,
                                field,
                                value: e.number.unwrap_or(f64::NAN),
                                allowed: e.allowed,
                            },
                            None => ModelError::InvalidConfig(e),
                        },
                    )
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }

    /// `p` with the properties of the layer the bit starts in (`p` itself if homogeneous).
    pub fn initial_params(&self, p: &Params) -> Params {
        let mut q = *p;
        if let Formation::Layered { layers } = self {
            if let Some(first) = layers.first() {
                first.apply_to(&mut q);
            }
        }
        q
    }

    /// The interfaces the bit reaches, in time order: t_k = t_{k−1} + thickness_{k−1} /
    /// ROP_{k−1}, ROP from Eq. 13 with the layer's c_1, c_2 and the applied F_0, ω_d of `p`.
    /// Interfaces at infinite time (below an infinitely thick layer) are left out.
    pub fn interfaces(&self, p: &Params) -> Vec<Interface> {
        let Formation::Layered { layers } = self else {
            return Vec::new();
        };
        let mut out = Vec::with_capacity(layers.len().saturating_sub(1));
        let (mut t, mut depth) = (0.0, 0.0);
        for (k, w) in layers.windows(2).enumerate() {
            t += w[0].thickness / w[0].rop(p);
            depth += w[0].thickness;
            if !t.is_finite() {
                break;
            }
            out.push(Interface {
                t,
                depth,
                layer: k + 1,
                props: w[1],
            });
        }
        out
    }

    /// Depth drilled by time `t` (piecewise linear, ROP of each layer), m.
    pub fn depth_at(&self, p: &Params, t: f64) -> f64 {
        let first = self.initial_params(p);
        let mut rop = first.rop();
        let (mut t0, mut d0) = (0.0, 0.0);
        for i in self.interfaces(p) {
            if i.t > t {
                break;
            }
            t0 = i.t;
            d0 = i.depth;
            rop = i.props.rop(p);
        }
        d0 + rop * (t - t0)
    }
}

impl Model {
    /// Switches the model's formation properties to `layer` (at an interface): k_c, s_0, μ,
    /// ζ, n_b, c_1, c_2 and the constants that depend on them (ROP, δ_c, the cutting term of
    /// the TOB, the friction lever). F̄ is left unchanged (the applied hook load stays).
    pub fn set_layer(&mut self, layer: &Layer) {
        layer.apply_to(&mut self.params);
        let derived = Derived::new(&self.params);
        *self = Self::with_derived(self.params, derived, self.options, self.f_bar);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_layers() -> (Params, Formation) {
        let p = Params::table1();
        let top = Layer::from_params(&p, 0.05);
        let soft = Layer {
            k_c: p.k_c / 10.0,
            ..Layer::from_params(&p, f64::INFINITY)
        };
        (
            p,
            Formation::Layered {
                layers: vec![top, soft],
            },
        )
    }

    #[test]
    fn interface_times_follow_the_rop() {
        let (p, f) = two_layers();
        f.validate(&p).unwrap();
        let i = f.interfaces(&p);
        assert_eq!(i.len(), 1);
        assert!((i[0].t - 0.05 / p.rop()).abs() < 1e-12);
        assert_eq!(i[0].layer, 1);
        assert!((f.depth_at(&p, 2.0 * i[0].t) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn errors_name_the_layer_and_field() {
        let (p, mut f) = two_layers();
        if let Formation::Layered { layers } = &mut f {
            layers[1].k_c = -1.0;
        }
        let e = f.validate(&p).unwrap_err();
        assert_eq!(
            e,
            ModelError::InvalidLayer {
                layer: 1,
                field: "k_c",
                value: -1.0,
                allowed: ">= 10000 N/m".into()
            }
        );
        assert!(e.to_string().contains("layer 1"), "{e}");
        if let Formation::Layered { layers } = &mut f {
            layers[1].k_c = 1e6;
            layers[0].thickness = 0.0;
        }
        let e = f.validate(&p).unwrap_err();
        assert!(matches!(
            e,
            ModelError::InvalidLayer {
                layer: 0,
                field: "thickness",
                ..
            }
        ));
    }
}
