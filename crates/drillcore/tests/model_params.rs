//! Table 1, Appendix A, critical frequencies and parameter validation.

use drillcore::model::{ModelError, ModelOptions, Params};

fn within(value: f64, paper: f64, rel: f64) -> bool {
    ((value - paper) / paper).abs() <= rel
}

#[test]
fn critical_frequencies_match_section_4() {
    let p = Params::table1();
    let f = p.derived().critical_frequencies(&p);
    eprintln!("{f:?}");
    assert!(within(f.axial, 3.97, 0.015), "axial {}", f.axial);
    assert!(within(f.torsional, 1.3, 0.015), "torsional {}", f.torsional);
    assert!(within(f.whirl, 6.65, 0.015), "whirl {}", f.whirl);
    assert!(
        within(f.axial_in_contact, 26.3, 0.015),
        "in contact {}",
        f.axial_in_contact
    );
}

#[test]
fn appendix_a_values() {
    let p = Params::table1();
    let d = p.derived();
    // Hand-computed from Table 1.
    assert!(within(d.m, 2836.8, 1e-3), "m {}", d.m);
    assert!(within(d.m_f, 1104.5, 1e-3), "m_f {}", d.m_f);
    assert!(within(d.k_0, 1.742e5, 2e-3), "k0 {}", d.k_0);
    assert!(within(d.k_a, 5.858e5, 1e-3), "k_a {}", d.k_a);
    assert!(within(d.c_h, 1441.5, 1e-3), "c_h {}", d.c_h);
    assert!(within(d.c_v, 3.753, 1e-3), "c_v {}", d.c_v);
    assert!(within(d.clearance, 0.1, 1e-12));
    assert!(within(d.rop, 4.408e-3, 1e-3), "ROP {}", d.rop);
    // k(F, T) decreases with WOB and TOB (A.4).
    assert!(d.bending_stiffness(p.f_0, 7.8e3) < d.k_0);
    assert!(within(
        d.bending_stiffness(p.f_0, 0.0),
        d.k_0 - p.f_0 * 9.8696 / (2.0 * 19.81),
        1e-4
    ));
}

fn rejected(p: Params) -> (String, String) {
    match p.validate() {
        Err(ModelError::InvalidConfig(e)) => {
            let key = e
                .key
                .strip_prefix("params.")
                .expect("a params key")
                .to_string();
            (key, e.message)
        }
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn bad_parameters_are_rejected_with_the_field_named() {
    let base = Params::table1();
    // Negative density gives negative masses.
    let (f, msg) = rejected(Params {
        rho: -7850.0,
        ..base
    });
    assert_eq!(f, "rho");
    assert!(msg.contains("rho") && msg.contains("-7850"), "{msg}");
    let (f, _) = rejected(Params { j_m: -1.0, ..base });
    assert_eq!(f, "j_m");
    // Collar must fit in the hole (the borehole is named: it is what must exceed d_o).
    let (f, msg) = rejected(Params { d_o: 0.5, ..base });
    assert_eq!(f, "d_h");
    assert!(msg.contains("d_o = 0.5"), "{msg}");
    let (f, _) = rejected(Params {
        d_o: base.d_h,
        ..base
    });
    assert_eq!(f, "d_h");
    let (f, _) = rejected(Params { d_i: 0.3, ..base });
    assert_eq!(f, "d_i");
    let (f, _) = rejected(Params {
        dbar_i: 0.2,
        ..base
    });
    assert_eq!(f, "dbar_i");
    let (f, _) = rejected(Params {
        e_0: f64::NAN,
        ..base
    });
    assert_eq!(f, "e_0");
    let (f, _) = rejected(Params {
        k_c: f64::INFINITY,
        ..base
    });
    assert_eq!(f, "k_c");
    let (f, _) = rejected(Params {
        restitution: 1.5,
        ..base
    });
    assert_eq!(f, "restitution");
    let (f, _) = rejected(Params { mu_w: -0.1, ..base });
    assert_eq!(f, "mu_w");
    let (f, _) = rejected(Params {
        omega_d: 0.0,
        ..base
    });
    assert_eq!(f, "omega_d");
    // F_0 in kN is caught as a unit slip, before it would make the ROP (Eq. 13) negative.
    let (f, msg) = rejected(Params { f_0: 100.0, ..base });
    assert_eq!(f, "f_0");
    assert!(msg.contains("did you mean 100e3 (100 kN)?"), "{msg}");
    // ROP must be positive.
    let (f, msg) = rejected(Params { c_2: -1e-2, ..base });
    assert_eq!(f, "c_2");
    assert!(msg.contains("ROP"), "{msg}");
    assert!(base.validate().is_ok());
}

#[test]
fn bad_options_are_rejected() {
    let p = Params::table1();
    let o = ModelOptions {
        t_end: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        o.validate(&p),
        Err(ModelError::InvalidOption { field: "t_end", .. })
    ));
    let mut o = ModelOptions::default();
    o.initial.r = 0.2;
    assert!(matches!(
        o.validate(&p),
        Err(ModelError::InvalidOption {
            field: "initial.r",
            ..
        })
    ));
    let o = ModelOptions {
        rtol: f64::NAN,
        ..Default::default()
    };
    assert!(matches!(
        o.validate(&p),
        Err(ModelError::InvalidOption { field: "rtol", .. })
    ));
    let err = drillcore::model::simulate(&Params { d_h: 0.2, ..p }, &ModelOptions::default());
    assert!(matches!(err, Err(ModelError::InvalidConfig(ref e)) if e.key == "params.d_h"));
}
