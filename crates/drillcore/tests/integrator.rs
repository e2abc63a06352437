//! The integrator against mathematics: tableau order, convergence, Hairer's reference
//! statistics, exact event times, jumps, accumulation and bad input.

use drillcore::integrate::dopri5::Dopri5;
use drillcore::integrate::{
    solve, solve_dense, Direction, Jump, Options, SolveError, System, Termination,
};
use nalgebra::{SVector, Vector1, Vector2, Vector4};

/// `y'' = −y`, exact solution `(cos t, −sin t)`.
struct Oscillator;
impl System<2> for Oscillator {
    fn rhs(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        *dy = Vector2::new(y[1], -y[0]);
    }
}

fn exact_oscillator(t: f64) -> Vector2<f64> {
    Vector2::new(t.cos(), -t.sin())
}

/// Options that make every step exactly `h`: a tolerance no error reaches.
fn fixed_step<const N: usize>(h: f64) -> Options<N> {
    let mut o = Options::new(1e10, 1e10);
    o.first_step = Some(h);
    o.max_step = h;
    o
}

fn slope(h: &[f64], err: &[f64]) -> f64 {
    // least-squares slope of log err against log h
    let n = h.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = h.iter().zip(err).map(|(h, e)| (h.ln(), e.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let num: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = lx.iter().map(|x| (x - mx).powi(2)).sum();
    num / den
}

#[test]
fn dp5_converges_with_order_five_in_a_fixed_step_sweep() {
    let t_end = 4.0;
    let hs: Vec<f64> = [8, 16, 32, 64]
        .iter()
        .map(|n| t_end / f64::from(*n))
        .collect();
    let errs: Vec<f64> = hs
        .iter()
        .map(|&h| {
            let sol = solve_dense(
                &mut Oscillator,
                0.0,
                exact_oscillator(0.0),
                t_end,
                &[],
                &fixed_step(h),
            )
            .unwrap();
            assert_eq!(sol.outcome.stats.n_rejected, 0);
            (sol.outcome.y - exact_oscillator(t_end)).norm()
        })
        .collect();
    let order = slope(&hs, &errs);
    assert!(
        (order - 5.0).abs() < 0.3,
        "measured order {order}, errors {errs:?}"
    );
}

#[test]
fn dense_output_has_order_four() {
    // Local error of the interpolant inside one step from the exact state is O(h^5): order 4.
    let hs = [0.4, 0.2, 0.1, 0.05];
    let errs: Vec<f64> = hs
        .iter()
        .map(|&h| {
            let opts = fixed_step::<2>(h);
            let mut s = Dopri5::new(&Oscillator, 0.0, exact_oscillator(0.0), 10.0, &opts).unwrap();
            s.step(&Oscillator, 10.0, &opts).unwrap();
            (0..=20)
                .map(|j| {
                    let t = h * f64::from(j) / 20.0;
                    (s.dense.eval(t) - exact_oscillator(t)).norm()
                })
                .fold(0.0, f64::max)
        })
        .collect();
    let order = slope(&hs, &errs) - 1.0;
    assert!(
        (order - 4.0).abs() < 0.3,
        "dense order {order}, errors {errs:?}"
    );
}

#[test]
fn dense_output_reproduces_the_step_ends() {
    let opts = Options::new(1e-8, 1e-10);
    let mut s = Dopri5::new(&Oscillator, 0.0, exact_oscillator(0.0), 10.0, &opts).unwrap();
    let y0 = s.y;
    s.step(&Oscillator, 10.0, &opts).unwrap();
    assert_eq!(s.dense.eval(s.dense.t0), y0);
    assert!((s.dense.eval(s.t) - s.y).norm() <= 4.0 * f64::EPSILON);
}

/// The restricted three-body problem: Arenstorf's periodic orbit (Hairer, Nørsett & Wanner, II.0).
struct Arenstorf;
const MU: f64 = 0.012277471;
impl System<4> for Arenstorf {
    fn rhs(&self, _t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>) {
        let mu1 = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1].powi(2)).powf(1.5);
        let d2 = ((y[0] - mu1).powi(2) + y[1].powi(2)).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mu1 * (y[0] + MU) / d1 - MU * (y[0] - mu1) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mu1 * y[1] / d1 - MU * y[1] / d2;
    }
}
#[allow(clippy::excessive_precision)] // the digits of Hairer's driver, kept verbatim
const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.00158510637908252240537862224];
#[allow(clippy::excessive_precision)]
const ARENSTORF_T: f64 = 17.0652165601579625588917206249;

#[test]
fn arenstorf_statistics_match_hairer_dopri5() {
    // dopri5.f with ITOL = 0, RTOL = ATOL = 1e-7 and H = 1e-4 takes 238 steps: 217 accepted,
    // 21 rejected, 1429 function calls (6 per step + the initial one); the end state is the
    // one printed by that code (as reproduced by russell_ode's test of it).
    let mut opts = Options::new(1e-7, 1e-7);
    opts.first_step = Some(1e-4);
    let sol = solve_dense(
        &mut Arenstorf,
        0.0,
        Vector4::from(ARENSTORF_Y0),
        ARENSTORF_T,
        &[],
        &opts,
    )
    .unwrap();
    let s = sol.outcome.stats;
    assert_eq!((s.n_rhs, s.n_accepted, s.n_rejected), (1429, 217, 21));
    let y_ref = [
        0.9940021704037415,
        9.040893396741956e-06,
        0.0014597586885445324,
        -2.0012455157289244,
    ];
    for (y, r) in sol.outcome.y.iter().zip(y_ref) {
        assert!((y - r).abs() < 1e-9, "{y} vs {r}");
    }
    assert!(!s.stiff);
}

#[test]
fn arenstorf_with_hairers_initial_step_closes_the_orbit() {
    let opts = Options::new(1e-10, 1e-10);
    let sol = solve_dense(
        &mut Arenstorf,
        0.0,
        Vector4::from(ARENSTORF_Y0),
        ARENSTORF_T,
        &[],
        &opts,
    )
    .unwrap();
    // The orbit is periodic: the end state is the start state.
    let gap = (sol.outcome.y - Vector4::from(ARENSTORF_Y0)).norm();
    assert!(gap < 1e-5, "orbit does not close: {gap}");
    // HINIT costs one extra evaluation: 6 per step attempt + 2.
    let s = sol.outcome.stats;
    let attempts = s.n_accepted + s.n_rejected;
    assert!(
        s.n_rhs >= 6 * attempts + 2 && s.n_rhs <= 6 * (attempts + 3) + 2,
        "{s:?}"
    );
}

/// `y' = 1` with one event `y + 5`.
struct Ramp {
    stop: bool,
}
impl System<1> for Ramp {
    fn rhs(&self, _t: f64, _y: &Vector1<f64>, dy: &mut Vector1<f64>) {
        dy[0] = 1.0;
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&self, _t: f64, y: &Vector1<f64>, g: &mut [f64]) {
        g[0] = y[0] + 5.0;
    }
    fn jump(&mut self, _i: usize, _t: f64, _y: &mut Vector1<f64>) -> Jump {
        if self.stop {
            Jump::Stop
        } else {
            Jump::Continue
        }
    }
}

#[test]
fn linear_event_lands_at_t_5() {
    let out = solve(
        &mut Ramp { stop: true },
        0.0,
        Vector1::new(-10.0),
        20.0,
        &[],
        &Options::new(1e-6, 1e-9),
        &mut |_, _, _| {},
    )
    .unwrap();
    match out.termination {
        Termination::Stopped { t, index } => {
            assert_eq!(index, 0);
            assert!((t - 5.0).abs() < 1e-12, "t = {t}");
        }
        Termination::Completed => panic!("event not found"),
    }
    assert!((out.y[0] + 5.0).abs() < 1e-12);
}

/// A ball falling under gravity onto a floor at height 0, bouncing with restitution `e`.
struct Ball {
    e: f64,
    direction: Direction,
    impacts: Vec<(f64, f64, f64)>, // (t, speed before, speed after)
}
const G: f64 = 9.81;
impl System<2> for Ball {
    fn rhs(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        *dy = Vector2::new(y[1], -G);
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&self, _t: f64, y: &Vector2<f64>, g: &mut [f64]) {
        g[0] = y[0];
    }
    fn direction(&self, _i: usize) -> Direction {
        self.direction
    }
    fn jump(&mut self, _i: usize, t: f64, y: &mut Vector2<f64>) -> Jump {
        let before = y[1];
        y[1] *= -self.e;
        self.impacts.push((t, before, y[1]));
        Jump::Reset
    }
}

#[test]
fn free_fall_hits_the_floor_at_sqrt_2h_over_g() {
    let h = 10.0;
    let mut ball = Ball {
        e: 0.0,
        direction: Direction::Falling,
        impacts: vec![],
    };
    let _ = solve(
        &mut ball,
        0.0,
        Vector2::new(h, 0.0),
        1.5,
        &[],
        &Options::new(1e-6, 1e-9),
        &mut |_, _, _| {},
    )
    .unwrap();
    let t = ball.impacts[0].0;
    assert!((t - (2.0 * h / G).sqrt()).abs() < 1e-10, "{t}");
}

fn bouncing(direction: Direction) -> (Ball, Result<f64, SolveError>, Vec<f64>) {
    let (h, e) = (10.0, 0.8);
    let mut ball = Ball {
        e,
        direction,
        impacts: vec![],
    };
    let mut opts = Options::new(1e-9, 1e-12);
    opts.zeno_events = 20;
    opts.zeno_window = 1e-3;
    let grid: Vec<f64> = (0..20_000).map(|i| f64::from(i) * 1e-3).collect();
    let mut heights = vec![];
    let r = solve(
        &mut ball,
        0.0,
        Vector2::new(h, 0.0),
        19.999,
        &grid,
        &opts,
        &mut |_, _, y| heights.push(y[0]),
    );
    (ball, r.map(|o| o.t), heights)
}

#[test]
fn bouncing_ball_matches_the_analytic_impacts_and_stops_at_accumulation() {
    let (h, e) = (10.0, 0.8);
    let (ball, result, heights) = bouncing(Direction::Falling);
    let t1 = (2.0 * h / G).sqrt();
    let v1 = G * t1;
    let t_inf = t1 + 2.0 * v1 * e / (G * (1.0 - e));
    assert!(
        ball.impacts.len() >= 50,
        "only {} impacts",
        ball.impacts.len()
    );
    let mut t_k = t1;
    for (k, &(t, before, after)) in ball.impacts.iter().enumerate() {
        assert!(
            (t - t_k).abs() < 1e-8 * (1.0 + k as f64),
            "impact {k}: {t} vs {t_k}"
        );
        let v_k = v1 * e.powi(k as i32);
        assert!(
            (before.abs() - v_k).abs() < 1e-7 * v1,
            "impact {k} speed {before} vs {v_k}"
        );
        // Kinetic energy at the floor (all of it) drops by e² at every impact.
        assert!(((after / before).powi(2) - e * e).abs() < 1e-12);
        t_k += 2.0 * v_k * e / G;
    }
    // It never falls through the floor.
    let lowest = heights.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(lowest > -1e-9, "fell through the floor: {lowest}");
    // It ends with a clear error at the accumulation time.
    match result {
        Err(SolveError::EventAccumulation { t, events, .. }) => {
            assert_eq!(events, 20);
            assert!(
                (t - t_inf).abs() < 1e-4,
                "accumulation at {t}, expected {t_inf}"
            );
        }
        other => panic!("expected accumulation error, got {other:?}"),
    }
}

#[test]
fn an_either_direction_event_does_not_refire_right_after_its_jump() {
    // With Direction::Either the post-jump state sits just below the floor and rises through
    // it at once; the guard must keep that echo from firing (which would reverse the ball).
    let (falling, _, _) = bouncing(Direction::Falling);
    let (either, _, _) = bouncing(Direction::Either);
    assert_eq!(falling.impacts.len(), either.impacts.len());
    for (a, b) in falling.impacts.iter().zip(&either.impacts) {
        assert!((a.0 - b.0).abs() < 1e-9);
        assert!(b.1 < 0.0, "fired on the rising echo at {}", b.0);
    }
}

/// `y' = 1` with `g = (y − 5)(y − 5.2)`: two roots that one large step spans.
struct TwoRoots {
    hits: Vec<f64>,
}
impl System<1> for TwoRoots {
    fn rhs(&self, _t: f64, _y: &Vector1<f64>, dy: &mut Vector1<f64>) {
        dy[0] = 1.0;
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&self, _t: f64, y: &Vector1<f64>, g: &mut [f64]) {
        g[0] = (y[0] - 5.0) * (y[0] - 5.2);
    }
    fn jump(&mut self, _i: usize, t: f64, _y: &mut Vector1<f64>) -> Jump {
        self.hits.push(t);
        Jump::Continue
    }
}

#[test]
fn two_roots_inside_one_step_are_caught_by_interior_samples() {
    let run = |samples| {
        let mut sys = TwoRoots { hits: vec![] };
        let mut opts = Options::new(1e-6, 1e-9);
        opts.event_samples = samples;
        opts.first_step = Some(4.0);
        let out = solve(
            &mut sys,
            0.0,
            Vector1::new(0.0),
            10.0,
            &[],
            &opts,
            &mut |_, _, _| {},
        )
        .unwrap();
        assert!(
            out.stats.n_accepted <= 4,
            "the steps were not large: {:?}",
            out.stats
        );
        sys.hits
    };
    // The limitation, stated honestly: with no interior samples both roots hide in one step.
    assert!(run(0).is_empty());
    let hits = run(16);
    assert_eq!(hits.len(), 2, "{hits:?}");
    assert!(
        (hits[0] - 5.0).abs() < 1e-12 && (hits[1] - 5.2).abs() < 1e-12,
        "{hits:?}"
    );
}

/// `y' = −y`; at `t = 1` (event on the clock state) the state jumps by `+10`.
struct Kick {
    mode_fast: bool,
    /// Added to y at the event.
    kick: f64,
    /// Whether the rate switches from 1 to 1000 at the event.
    to_fast: bool,
    /// What the jump map reports.
    jump: Jump,
}
impl System<2> for Kick {
    fn rhs(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        let rate = if self.mode_fast { 1000.0 } else { 1.0 };
        *dy = Vector2::new(-rate * y[0], 1.0);
    }
    fn n_events(&self) -> usize {
        1
    }
    fn events(&self, _t: f64, y: &Vector2<f64>, g: &mut [f64]) {
        g[0] = y[1] - 1.0;
    }
    fn jump(&mut self, _i: usize, _t: f64, y: &mut Vector2<f64>) -> Jump {
        y[0] += self.kick;
        self.mode_fast |= self.to_fast;
        self.jump
    }
}

#[test]
fn after_a_jump_the_derivative_is_fresh() {
    // A stale FSAL derivative would carry −y(1⁻) into the first step after the jump.
    let mut sys = Kick {
        mode_fast: false,
        kick: 10.0,
        to_fast: false,
        jump: Jump::Reset,
    };
    let opts = Options::new(1e-10, 1e-12);
    let out = solve(
        &mut sys,
        0.0,
        Vector2::new(1.0, 0.0),
        2.0,
        &[],
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    let exact = ((-1.0f64).exp() + 10.0) * (-1.0f64).exp();
    assert!((out.y[0] - exact).abs() < 1e-8, "{} vs {exact}", out.y[0]);
    assert_eq!(out.stats.n_events, 1);
}

#[test]
fn after_a_mode_change_the_step_size_is_not_stale() {
    // The rate jumps from 1 to 1000 at t = 1 (Jump::Continue: state unchanged, the derivative
    // re-evaluated). The carried-over step suits rate 1; the solution must still be accurate,
    // and with Jump::Reset the step is re-chosen so no step after the jump is rejected.
    let opts = Options::new(1e-8, 1e-12);
    let exact = (-1.0f64).exp() * (-1000.0f64 * 0.01).exp();
    let mut carried = Kick {
        mode_fast: false,
        kick: 0.0,
        to_fast: true,
        jump: Jump::Continue,
    };
    let out = solve(
        &mut carried,
        0.0,
        Vector2::new(1.0, 0.0),
        1.01,
        &[],
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    assert!((out.y[0] - exact).abs() < 1e-9, "{} vs {exact}", out.y[0]);
    let rejected_carried = out.stats.n_rejected;

    let mut reset = Kick {
        mode_fast: false,
        kick: 0.0,
        to_fast: true,
        jump: Jump::Reset,
    };
    let out = solve(
        &mut reset,
        0.0,
        Vector2::new(1.0, 0.0),
        1.01,
        &[],
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    assert!((out.y[0] - exact).abs() < 1e-9);
    assert!(
        out.stats.n_rejected < rejected_carried,
        "reset {} vs carried {rejected_carried}",
        out.stats.n_rejected
    );
    assert!(out.stats.n_rejected <= 2, "{:?}", out.stats);
    eprintln!(
        "rejected after the jump: carried step {rejected_carried}, re-chosen {}",
        out.stats.n_rejected
    );
}

#[test]
fn outputs_come_from_the_dense_output_and_cost_no_steps() {
    let opts = Options::new(1e-9, 1e-12);
    let sparse = solve_dense(
        &mut Oscillator,
        0.0,
        exact_oscillator(0.0),
        10.0,
        &[10.0],
        &opts,
    )
    .unwrap();
    let grid: Vec<f64> = (0..=10_000).map(|i| f64::from(i) * 1e-3).collect();
    let dense = solve_dense(
        &mut Oscillator,
        0.0,
        exact_oscillator(0.0),
        10.0,
        &grid,
        &opts,
    )
    .unwrap();
    assert_eq!(sparse.outcome.stats, dense.outcome.stats);
    assert_eq!(dense.t.len(), grid.len());
    let worst = dense
        .t
        .iter()
        .zip(&dense.y)
        .map(|(t, y)| (y - exact_oscillator(*t)).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-7, "{worst}");
}

/// Van der Pol with μ = 1000: stiff.
struct VanDerPol(f64);
impl System<2> for VanDerPol {
    fn rhs(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        *dy = Vector2::new(y[1], self.0 * ((1.0 - y[0] * y[0]) * y[1]) - y[0]);
    }
}

#[test]
fn stiffness_is_detected_and_reported() {
    let mut opts = Options::new(1e-6, 1e-6);
    opts.stiffness_check = 1;
    let stiff = solve(
        &mut VanDerPol(1000.0),
        0.0,
        Vector2::new(2.0, 0.0),
        1.0,
        &[],
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    assert!(stiff.stats.stiff);
    let calm = solve(
        &mut Oscillator,
        0.0,
        exact_oscillator(0.0),
        50.0,
        &[],
        &opts,
        &mut |_, _, _| {},
    )
    .unwrap();
    assert!(!calm.stats.stiff);
}

#[test]
fn per_component_tolerances_are_honoured() {
    // A loose tolerance on the velocity and a tight one on the position still resolves the
    // position tightly.
    let mut opts = Options::new(1e-12, 1e-12);
    opts.rtol[1] = 1e-3;
    opts.atol[1] = 1e-3;
    let loose = solve_dense(
        &mut Oscillator,
        0.0,
        exact_oscillator(0.0),
        5.0,
        &[],
        &Options::<2>::new(1e-3, 1e-3),
    )
    .unwrap();
    let mixed = solve_dense(&mut Oscillator, 0.0, exact_oscillator(0.0), 5.0, &[], &opts).unwrap();
    assert!(mixed.outcome.stats.n_accepted > 3 * loose.outcome.stats.n_accepted);
    assert!((mixed.outcome.y[0] - 5.0f64.cos()).abs() < 1e-8);
}

fn run_with(opts: &Options<2>, t0: f64, t_end: f64, y0: Vector2<f64>) -> Result<(), SolveError> {
    solve(&mut Oscillator, t0, y0, t_end, &[], opts, &mut |_, _, _| {}).map(|_| ())
}

#[test]
fn bad_input_is_a_typed_error() {
    let y0 = exact_oscillator(0.0);
    for (rtol, atol, name) in [
        (-1e-6, 1e-9, "rtol"),
        (0.0, 1e-9, "rtol"),
        (1e-6, 0.0, "atol"),
        (1e-6, f64::NAN, "atol"),
    ] {
        match run_with(&Options::new(rtol, atol), 0.0, 1.0, y0) {
            Err(e @ SolveError::InvalidOption { name: n, .. }) => {
                assert_eq!(n, name);
                assert!(
                    e.to_string().contains(name) && e.to_string().contains("> 0"),
                    "{e}"
                );
            }
            other => panic!("{other:?}"),
        }
    }
    let ok = Options::new(1e-6, 1e-9);
    assert!(matches!(
        run_with(&ok, 1.0, 0.0, y0),
        Err(SolveError::InvalidTimeSpan { .. })
    ));
    assert!(matches!(
        run_with(&ok, 0.0, f64::INFINITY, y0),
        Err(SolveError::InvalidTimeSpan { .. })
    ));
    assert!(matches!(
        run_with(&ok, 0.0, 1.0, Vector2::new(f64::NAN, 0.0)),
        Err(SolveError::NonFiniteInitialState { index: 0, .. })
    ));
    let r = solve(
        &mut Oscillator,
        0.0,
        y0,
        1.0,
        &[0.5, 0.2],
        &ok,
        &mut |_, _, _| {},
    );
    assert!(matches!(
        r,
        Err(SolveError::InvalidOutputTime { index: 1, .. })
    ));
    let mut tiny = ok.clone();
    tiny.max_steps = 5;
    assert!(matches!(
        run_with(&tiny, 0.0, 100.0, y0),
        Err(SolveError::TooManySteps { max_steps: 5, .. })
    ));
}

/// `y' = sqrt(1 − t)`-like blow-up: the right-hand side is NaN past t = 1.
struct NanAfterOne;
impl System<1> for NanAfterOne {
    fn rhs(&self, t: f64, _y: &Vector1<f64>, dy: &mut Vector1<f64>) {
        dy[0] = (1.0 - t).sqrt();
    }
}

struct NanEverywhere;
impl System<1> for NanEverywhere {
    fn rhs(&self, _t: f64, _y: &Vector1<f64>, dy: &mut Vector1<f64>) {
        dy[0] = f64::NAN;
    }
}

#[test]
fn a_nan_right_hand_side_is_reported_with_its_time() {
    let opts = Options::new(1e-6, 1e-9);
    let r = solve(
        &mut NanEverywhere,
        0.0,
        Vector1::new(0.0),
        1.0,
        &[],
        &opts,
        &mut |_, _, _| {},
    );
    assert_eq!(r.err(), Some(SolveError::NonFinite { t: 0.0 }));
    let r = solve(
        &mut NanAfterOne,
        0.0,
        Vector1::new(0.0),
        2.0,
        &[],
        &opts,
        &mut |_, _, _| {},
    );
    match r {
        Err(e @ SolveError::NonFinite { t }) => {
            assert!((t - 1.0).abs() < 1e-3, "{e}");
            assert!(e.to_string().contains("non-finite"));
            assert_eq!(e.time(), Some(t));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_vanishing_step_is_step_size_too_small_with_its_time() {
    // y' = y², y(0) = 1 blows up at t = 1.
    struct Blowup;
    impl System<1> for Blowup {
        fn rhs(&self, _t: f64, y: &Vector1<f64>, dy: &mut Vector1<f64>) {
            dy[0] = y[0] * y[0];
        }
    }
    let r = solve(
        &mut Blowup,
        0.0,
        Vector1::new(1.0),
        2.0,
        &[],
        &Options::new(1e-6, 1e-9),
        &mut |_, _, _| {},
    );
    match r {
        Err(SolveError::StepSizeTooSmall { t, .. }) | Err(SolveError::NonFinite { t }) => {
            assert!((t - 1.0).abs() < 1e-3, "{t}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn generic_over_the_state_dimension() {
    // Twelve uncoupled decays with different rates: each matches its exponential.
    struct Decays;
    impl System<12> for Decays {
        fn rhs(&self, _t: f64, y: &SVector<f64, 12>, dy: &mut SVector<f64, 12>) {
            for i in 0..12 {
                dy[i] = -(i as f64 + 1.0) * y[i];
            }
        }
    }
    let out = solve_dense(
        &mut Decays,
        0.0,
        SVector::repeat(1.0),
        1.0,
        &[],
        &Options::new(1e-10, 1e-14),
    )
    .unwrap();
    for i in 0..12 {
        let exact = (-(i as f64 + 1.0)).exp();
        assert!((out.outcome.y[i] - exact).abs() < 1e-9 * exact.max(1e-3));
    }
}
