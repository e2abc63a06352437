//! Dormand–Prince 5(4) coefficients (Dormand & Prince 1980; Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, Table II.5.2) and the dense-output coefficients of Hairer's `dopri5.f`.
//!
//! Names follow the Butcher tableau: nodes `C`, stage matrix `A` (lower triangular, row `i`
//! gives stage `i`), 5th-order weights `B` (equal to the last row of `A`: the method is FSAL),
//! error weights `E = B − B̂` against the embedded 4th-order solution, and the dense-output
//! weights `D` of the 4th-order continuous extension.

/// Number of stages, counting the FSAL stage.
pub const STAGES: usize = 7;

/// Nodes `c_i`.
pub const C: [f64; STAGES] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

/// Stage matrix `a_ij` (row `i` = stage `i`, zero-padded).
pub const A: [[f64; STAGES]; STAGES] = [
    [0.0; STAGES],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
        0.0,
    ],
    B_ROW,
];

const B_ROW: [f64; STAGES] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];

/// 5th-order weights `b_i` (the solution that is propagated; the stepper uses the equal last
/// row of `A`, FSAL, so only the self-checks read `B`).
#[cfg(test)]
pub const B: [f64; STAGES] = B_ROW;

/// Error weights `e_i = b_i − b̂_i`; `h Σ e_i k_i` estimates the local error.
pub const E: [f64; STAGES] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Dense-output weights of the 4th-order continuous extension (Hairer's `dopri5.f`, `D1…D7`).
pub const D: [f64; STAGES] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Order of the propagated solution.
pub const ORDER: u32 = 5;

#[cfg(test)]
mod tests {
    use super::*;

    const TOL: f64 = 1e-15;

    #[test]
    fn rows_of_a_sum_to_c() {
        for (i, row) in A.iter().enumerate() {
            let s: f64 = row.iter().sum();
            assert!((s - C[i]).abs() < TOL, "row {i}: {s} != {}", C[i]);
        }
    }

    #[test]
    fn a_is_strictly_lower_triangular() {
        for (i, row) in A.iter().enumerate() {
            assert!(
                row[i..].iter().all(|&a| a == 0.0),
                "row {i} is not explicit"
            );
        }
    }

    #[test]
    fn weights_sum_to_one_and_error_weights_to_zero() {
        assert!((B.iter().sum::<f64>() - 1.0).abs() < TOL);
        assert!(E.iter().sum::<f64>().abs() < TOL);
        // The embedded solution b̂ = b − e is a consistent method too.
        let bhat: f64 = B.iter().zip(E).map(|(b, e)| b - e).sum();
        assert!((bhat - 1.0).abs() < TOL);
        // Dense weights: the interpolant's 4th-order correction integrates to zero.
        assert!(D.iter().sum::<f64>().abs() < 1e-12);
    }

    #[test]
    fn order_conditions_up_to_five_hold_for_b() {
        // Quadrature conditions Σ b_i c_i^(q-1) = 1/q for q = 1..5.
        for q in 1..=ORDER as i32 {
            let s: f64 = B.iter().zip(C).map(|(b, c)| b * c.powi(q - 1)).sum();
            assert!((s - 1.0 / f64::from(q)).abs() < TOL, "q = {q}: {s}");
        }
        // One tree of order 3: Σ b_i a_ij c_j = 1/6.
        let mut s = 0.0;
        for i in 0..STAGES {
            for j in 0..STAGES {
                s += B[i] * A[i][j] * C[j];
            }
        }
        assert!((s - 1.0 / 6.0).abs() < TOL);
    }

    #[test]
    fn the_method_is_fsal() {
        assert_eq!(A[STAGES - 1], B);
        assert_eq!(C[STAGES - 1], 1.0);
    }
}
