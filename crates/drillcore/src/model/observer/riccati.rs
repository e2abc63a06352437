//! Algebraic Riccati equations by the structure-preserving doubling algorithm (SDA).
//!
//! Both equations are written in the control form of the references, for n × n matrices with
//! G = Gᵀ ⪰ 0 and H = Hᵀ ⪰ 0:
//!
//! ```text
//! DARE:  X = Aᵀ X (I + G X)⁻¹ A + H        (= Aᵀ X A − Aᵀ X B (R + Bᵀ X B)⁻¹ Bᵀ X A + Q
//!                                            with G = B R⁻¹ Bᵀ, H = Q)
//! CARE:  Aᵀ X + X A − X G X + H = 0        (G = B R⁻¹ Bᵀ, H = Q)
//! ```
//!
//! The solution sought is the stabilising one: (I + G X)⁻¹ A has its eigenvalues inside the
//! unit circle, A − G X in the open left half-plane. (The Kalman filter of a system (A, C) with
//! noise intensities (W, V) is the dual: A → Aᵀ, G = Cᵀ V⁻¹ C, H = W.)
//!
//! **DARE** (Chu, Fan, Lin & Wang, "Structure-preserving algorithms for periodic discrete-time
//! algebraic Riccati equations", Int. J. Control 77 (2004) 767–788, Algorithm SDA): from
//! A₀ = A, G₀ = G, H₀ = H,
//!
//! ```text
//! A_{k+1} = A_k (I + G_k H_k)⁻¹ A_k
//! G_{k+1} = G_k + A_k (I + G_k H_k)⁻¹ G_k A_kᵀ
//! H_{k+1} = H_k + A_kᵀ H_k (I + G_k H_k)⁻¹ A_k
//! ```
//!
//! and H_k → X quadratically (the doubling: step k sums 2ᵏ terms of the Riccati recursion).
//!
//! **CARE** (Chu, Fan & Lin, "A structure-preserving doubling algorithm for continuous-time
//! algebraic Riccati equations", Linear Algebra Appl. 396 (2005) 55–80): the Cayley transform
//! with γ > 0 maps the Hamiltonian's stable eigenvalues λ into the unit circle,
//! (λ + γ)/(λ − γ), and gives a DARE of the form above with
//!
//! ```text
//! A_γ = A − γ I,   K = A_γ + G A_γ⁻ᵀ H,
//! A₀ = I + 2γ K⁻¹,   G₀ = 2γ A_γ⁻¹ G K⁻ᵀ,   H₀ = 2γ K⁻ᵀ H A_γ⁻¹,
//! ```
//!
//! whose doubling converges to the CARE's stabilising X. γ is free in exact arithmetic; it is
//! taken as max(2 ρ(A), ρ(G H)^½), the scale of the Hamiltonian's eigenvalues, beyond every
//! eigenvalue of A (so A_γ is invertible; 1 if both are 0).
//!
//! Each solution is checked before it is returned: finite, its relative residual small and
//! the closed loop stable; otherwise a [`RiccatiError`] says which.

use nalgebra::DMatrix;

/// Most doubling steps (each doubles the horizon: 60 steps are 2⁶⁰ Riccati iterations).
const MAX_STEPS: usize = 60;
/// Convergence: ‖H_{k+1} − H_k‖ ≤ TOL ‖H_{k+1}‖ (Frobenius norms).
const TOL: f64 = 1e-15;
/// Largest accepted relative residual of the returned solution.
const MAX_RESIDUAL: f64 = 1e-9;

/// Why a Riccati equation has no (computable) stabilising solution.
#[derive(Clone, Debug, PartialEq)]
pub enum RiccatiError {
    /// A matrix to invert was singular (e.g. A − γ I for the CARE).
    Singular(&'static str),
    /// The doubling did not converge in [`MAX_STEPS`] steps.
    NoConvergence,
    /// The iterates or the solution are not finite.
    NonFinite,
    /// The relative residual of the solution is too large.
    Residual(f64),
    /// The closed loop of the solution is not stable: largest |eigenvalue| (DARE) or largest
    /// real part (CARE). The pair is not stabilisable/detectable.
    NotStabilising(f64),
}

impl std::fmt::Display for RiccatiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RiccatiError::Singular(what) => write!(f, "{what} is singular"),
            RiccatiError::NoConvergence => {
                write!(f, "the doubling did not converge in {MAX_STEPS} steps")
            }
            RiccatiError::NonFinite => write!(f, "the solution is not finite"),
            RiccatiError::Residual(r) => write!(f, "relative residual {r:e} > {MAX_RESIDUAL:e}"),
            RiccatiError::NotStabilising(v) => write!(
                f,
                "the closed loop is not stable ({v:e}): the system is not detectable \
                 (stabilisable) with these weights"
            ),
        }
    }
}

type Mat = DMatrix<f64>;

fn inverse(m: Mat, what: &'static str) -> Result<Mat, RiccatiError> {
    m.try_inverse().ok_or(RiccatiError::Singular(what))
}

fn finite(m: &Mat) -> bool {
    m.iter().all(|v| v.is_finite())
}

fn symmetric(m: &Mat) -> Mat {
    (m + m.transpose()) * 0.5
}

/// The doubling iteration from (A₀, G₀, H₀); returns the limit of H_k (symmetrised).
fn doubling(mut a: Mat, mut g: Mat, mut h: Mat) -> Result<Mat, RiccatiError> {
    let eye = Mat::identity(a.nrows(), a.nrows());
    for _ in 0..MAX_STEPS {
        let m = inverse(&eye + &g * &h, "I + G H")?;
        let ma = &m * &a;
        let a_next = &a * &ma;
        let g_next = &g + &a * &m * &g * a.transpose();
        let h_next = &h + a.transpose() * &h * &ma;
        if !(finite(&a_next) && finite(&g_next) && finite(&h_next)) {
            return Err(RiccatiError::NonFinite);
        }
        let change = (&h_next - &h).norm();
        a = a_next;
        g = symmetric(&g_next);
        h = symmetric(&h_next);
        if change <= TOL * h.norm() {
            return Ok(h);
        }
    }
    Err(RiccatiError::NoConvergence)
}

/// Largest modulus of the eigenvalues of `m`.
fn spectral_radius(m: &Mat) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Largest real part of the eigenvalues of `m`.
fn spectral_abscissa(m: &Mat) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The stabilising solution X of the DARE X = Aᵀ X (I + G X)⁻¹ A + H (square matrices of
/// one size, G and H symmetric positive semi-definite).
pub fn solve_dare(a: &Mat, g: &Mat, h: &Mat) -> Result<Mat, RiccatiError> {
    let x = doubling(a.clone(), g.clone(), h.clone())?;
    let eye = Mat::identity(a.nrows(), a.nrows());
    let closed = inverse(&eye + g * &x, "I + G X")? * a;
    let atxc = a.transpose() * &x * &closed;
    let residual = (&atxc + h - &x).norm() / (x.norm() + atxc.norm() + h.norm());
    let rho = spectral_radius(&closed);
    check(residual, rho - 1.0, rho)?;
    Ok(x)
}

/// The stabilising solution X of the CARE Aᵀ X + X A − X G X + H = 0 (square matrices of
/// one size, G and H symmetric positive semi-definite).
pub fn solve_care(a: &Mat, g: &Mat, h: &Mat) -> Result<Mat, RiccatiError> {
    let n = a.nrows();
    let eye = Mat::identity(n, n);
    let scale = (2.0 * spectral_radius(a)).max(spectral_radius(&(g * h)).sqrt());
    let gamma = if scale > 0.0 { scale } else { 1.0 };
    let a_g = a - &eye * gamma;
    let a_g_inv = inverse(a_g.clone(), "A − γ I")?;
    let k = &a_g + g * a_g_inv.transpose() * h;
    let k_inv = inverse(k, "A_γ + G A_γ⁻ᵀ H")?;
    let a0 = &eye + &k_inv * (2.0 * gamma);
    let g0 = &a_g_inv * g * k_inv.transpose() * (2.0 * gamma);
    let h0 = k_inv.transpose() * h * &a_g_inv * (2.0 * gamma);
    let x = doubling(a0, symmetric(&g0), symmetric(&h0))?;
    let ax = a.transpose() * &x;
    let xgx = &x * g * &x;
    let residual =
        (&ax + ax.transpose() - &xgx + h).norm() / (2.0 * ax.norm() + xgx.norm() + h.norm());
    let abscissa = spectral_abscissa(&(a - g * &x));
    check(residual, abscissa, abscissa)?;
    Ok(x)
}

/// Accepts a solution whose relative residual is small and whose closed loop is stable
/// (`margin` < 0; `shown` is reported).
fn check(residual: f64, margin: f64, shown: f64) -> Result<(), RiccatiError> {
    if !residual.is_finite() {
        return Err(RiccatiError::NonFinite);
    }
    if residual > MAX_RESIDUAL {
        return Err(RiccatiError::Residual(residual));
    }
    if margin.is_nan() || margin >= 0.0 {
        return Err(RiccatiError::NotStabilising(shown));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(v: f64) -> Mat {
        Mat::from_element(1, 1, v)
    }

    fn square(n: usize, rows: &[f64]) -> Mat {
        Mat::from_row_slice(n, n, rows)
    }

    /// Scalar CARE 2 a x − g x² + h = 0: x = (a + √(a² + g h)) / g.
    #[test]
    fn scalar_care_has_the_closed_form_root() {
        for (a, g, h) in [
            (1.0, 2.0, 3.0),
            (-0.5, 1.0, 0.25),
            (0.0, 4.0, 1.0),
            (3.0, 0.1, 7.0),
        ] {
            let x = solve_care(&scalar(a), &scalar(g), &scalar(h)).unwrap()[(0, 0)];
            let want = (a + (a * a + g * h).sqrt()) / g;
            assert!(
                (x - want).abs() <= 1e-13 * want.abs(),
                "{a} {g} {h}: {x} vs {want}"
            );
        }
    }

    /// Scalar DARE x = a² x / (1 + g x) + h: g x² + (1 − a² − g h) x − h = 0, positive root.
    #[test]
    fn scalar_dare_has_the_closed_form_root() {
        for (a, g, h) in [
            (1.0, 2.0, 3.0),
            (0.5, 1.0, 0.25),
            (2.0, 4.0, 1.0),
            (-1.5, 0.1, 7.0),
        ] {
            let x = solve_dare(&scalar(a), &scalar(g), &scalar(h)).unwrap()[(0, 0)];
            let b = 1.0 - a * a - g * h;
            let want = (-b + (b * b + 4.0 * g * h).sqrt()) / (2.0 * g);
            assert!(
                (x - want).abs() <= 1e-13 * want.abs(),
                "{a} {g} {h}: {x} vs {want}"
            );
        }
    }

    /// Random systems (A unstable in general, G = B Bᵀ of rank 2, H ≻ 0): the returned X is
    /// symmetric positive semi-definite, its residual is round-off and its closed loop stable,
    /// all computed here independently of the solver's own check.
    #[test]
    fn random_systems_give_stabilising_solutions() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let mut random = |r: usize, c: usize, scale: f64| {
            Mat::from_fn(r, c, |_, _| scale * (2.0 * rng.random::<f64>() - 1.0))
        };
        for _ in 0..50 {
            let n = 5;
            let a = random(n, n, 2.0);
            let b = random(n, 2, 1.0);
            let c = random(n, n, 1.0);
            let g = &b * b.transpose();
            let h = c.transpose() * &c + Mat::identity(n, n) * 1e-3;
            let x = solve_care(&a, &g, &h).unwrap();
            let ax = a.transpose() * &x;
            let res = (&ax + ax.transpose() - &x * &g * &x + &h).norm();
            assert!(res <= 1e-10 * (x.norm() * (a.norm() + g.norm() * x.norm()) + h.norm()));
            assert!((&x - x.transpose()).norm() <= 1e-12 * x.norm());
            assert!(x.clone().symmetric_eigenvalues().min() >= -1e-10 * x.norm());
            assert!(spectral_abscissa(&(&a - &g * &x)) < 0.0);
            // The DARE of the same data with A scaled into and beyond the unit disc.
            let a = &a * 0.5;
            let x = solve_dare(&a, &g, &h).unwrap();
            let eye = Mat::identity(n, n);
            let closed = (&eye + &g * &x).try_inverse().unwrap() * &a;
            let res = (a.transpose() * &x * &closed + &h - &x).norm();
            assert!(res <= 1e-10 * (x.norm() + h.norm()));
            assert!(x.clone().symmetric_eigenvalues().min() >= -1e-10 * x.norm());
            assert!(spectral_radius(&closed) < 1.0);
        }
    }

    /// An unstable mode that G cannot act on (not stabilisable) has no stabilising solution.
    #[test]
    fn an_unreachable_unstable_mode_is_an_error() {
        let a = square(2, &[1.0, 0.0, 0.0, -1.0]);
        let g = square(2, &[0.0, 0.0, 0.0, 1.0]);
        let h = Mat::identity(2, 2);
        assert!(solve_care(&a, &g, &h).is_err());
        let a = square(2, &[1.5, 0.0, 0.0, 0.5]);
        assert!(solve_dare(&a, &g, &h).is_err());
    }
}
