//! The free-flight shortcut of event location (`System::events_cannot_cross`) must not change
//! anything: the same run with the shortcut disabled (every step's interior sampled) gives
//! bitwise the same outputs, events and counters.

use drillcore::integrate::{self, Direction, Jump, Options, System};
use drillcore::model::Drillstring;
use drillcore::model::{Controller, Model, ModelOptions, Params, State};

/// `Drillstring` without the shortcut (the trait's default, `false`).
struct Sampled(Drillstring);

impl System<11> for Sampled {
    fn rhs(&self, t: f64, y: &State, dy: &mut State) {
        self.0.rhs(t, y, dy);
    }
    fn n_events(&self) -> usize {
        self.0.n_events()
    }
    fn events(&self, t: f64, y: &State, g: &mut [f64]) {
        self.0.events(t, y, g);
    }
    fn direction(&self, i: usize) -> Direction {
        self.0.direction(i)
    }
    fn jump(&mut self, i: usize, t: f64, y: &mut State) -> Jump {
        self.0.jump(i, t, y)
    }
}

fn options(o: &ModelOptions) -> Options<11> {
    let mut i = Options::new(o.rtol, o.atol);
    i.max_step = o.max_step;
    i.event_samples = o.event_samples;
    i.zeno_events = 1000;
    i.zeno_window = 1e-6;
    i
}

fn run<S: System<11>>(sys: &mut S, y0: State, o: &ModelOptions) -> (Vec<u64>, String) {
    let times: Vec<f64> = (0..=1000)
        .map(|k| f64::from(k) * o.t_end / 1000.0)
        .collect();
    let mut bits = Vec::new();
    let out = integrate::solve(
        sys,
        0.0,
        y0,
        o.t_end,
        &times,
        &options(o),
        &mut |_, t, y| {
            bits.push(t.to_bits());
            bits.extend(y.iter().map(|v| v.to_bits()));
        },
    )
    .unwrap();
    bits.extend(out.y.iter().map(|v| v.to_bits()));
    (bits, format!("{:?} {:?}", out.stats, out.events))
}

fn same_with_and_without_shortcut(p: Params, o: ModelOptions) {
    let model = Model::new(p, o).unwrap();
    let y0 = model.initial_state();
    let mut fast = Drillstring::new(model);
    let mut slow = Sampled(Drillstring::new(model));
    let a = run(&mut fast, y0, &o);
    let b = run(&mut slow, y0, &o);
    assert_eq!(a.1, b.1);
    assert!(a.0 == b.0, "outputs differ");
    assert!(fast.log == slow.0.log, "event logs differ");
}

#[test]
fn open_loop_bit_bounce_is_unchanged() {
    let o = ModelOptions {
        t_end: 10.0,
        ..Default::default()
    };
    same_with_and_without_shortcut(Params::table1(), o);
}

#[test]
fn closed_loop_with_wall_impacts_is_unchanged() {
    let o = ModelOptions {
        t_end: 12.0,
        controller: Controller::table1_state_feedback(),
        ..Default::default()
    };
    same_with_and_without_shortcut(Params::table1(), o);
}

#[test]
fn impacts_and_sustained_contact_are_unchanged() {
    let mut p = Params::table1();
    p.omega_d = 6.5;
    p.e_0 = 0.03;
    let o = ModelOptions {
        t_end: 15.0,
        ..Default::default()
    };
    same_with_and_without_shortcut(p, o);
}
