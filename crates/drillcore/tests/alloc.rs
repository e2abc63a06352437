//! Stepping allocates nothing: a counting global allocator sees the same number of
//! allocations for a short and a 100× longer integration (allocation happens only at set-up).

mod common;

use common::allocations;
use drillcore::integrate::{solve, Direction, Jump, Options, System};
use nalgebra::Vector2;

/// An oscillator with two event functions that are sampled every step but never fire
/// before `t = 1e6`, and a jump map (so the event machinery runs in full).
struct Watched;
impl System<2> for Watched {
    fn rhs(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        *dy = Vector2::new(y[1], -y[0]);
    }
    fn n_events(&self) -> usize {
        2
    }
    fn events(&self, t: f64, y: &Vector2<f64>, g: &mut [f64]) {
        g[0] = y[0] - 2.0;
        g[1] = t - 1e6;
    }
    fn direction(&self, _i: usize) -> Direction {
        Direction::Rising
    }
    fn jump(&mut self, _i: usize, _t: f64, _y: &mut Vector2<f64>) -> Jump {
        Jump::Stop
    }
}

fn allocations_for(t_end: f64) -> (usize, usize) {
    let opts = Options::new(1e-8, 1e-10);
    let before = allocations();
    let out = solve(
        &mut Watched,
        0.0,
        Vector2::new(1.0, 0.0),
        t_end,
        &[],
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    (allocations() - before, out.stats.n_accepted)
}

#[test]
fn stepping_allocates_nothing() {
    let (short, short_steps) = allocations_for(10.0);
    let (long, long_steps) = allocations_for(1000.0);
    assert!(
        long_steps > 50 * short_steps,
        "{short_steps} vs {long_steps} steps"
    );
    assert_eq!(short, long, "allocations grow with the number of steps");
}
