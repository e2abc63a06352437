//! The model's right-hand side and event functions allocate nothing, in every contact mode.

mod common;

use common::allocations;
use drillcore::integrate::System;
use drillcore::model::Drillstring;
use drillcore::model::{to_internal, Model, ModelOptions, Params, WallContact};

#[test]
fn rhs_and_events_do_not_allocate() {
    let opts = ModelOptions {
        controller: drillcore::model::Controller::table1_state_feedback(),
        ..Default::default()
    };
    let model = Model::new(Params::table1(), opts).unwrap();
    let mut sys = Drillstring::new(model);
    let c = model.derived.clearance;
    let s = [c, 0.0, 0.4, -5.0, 1.0, 8.0, 1.1, 11.6, 150.0, 0.004, 0.0];
    let y = to_internal(&s);
    let mut dy = y;
    let mut g = vec![0.0; sys.n_events()];
    let mut acc = 0.0;
    for wall in [
        WallContact::Free,
        WallContact::Rolling,
        WallContact::Sliding { direction: 1.0 },
    ] {
        sys.wall = wall;
        let before = allocations();
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            sys.rhs(t, &y, &mut dy);
            sys.events(t, &y, &mut g);
            acc += dy[5] + g[2];
        }
        let after = allocations();
        assert_eq!(after, before, "{wall:?} allocated");
    }
    assert!(acc.is_finite());
}
