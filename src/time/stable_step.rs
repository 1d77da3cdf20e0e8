//! The stable time step of the central-difference scheme.
//!
//! Central differences are stable for Δt ≤ 2/ω_max, ω²_max the largest
//! eigenvalue of M⁻¹K. It is estimated by power iteration on M⁻¹K at the
//! reference state with the Rayleigh quotient
//! ```text
//! x_{k+1} = M⁻¹ K x_k / ‖M⁻¹ K x_k‖∞,    R_k = (x_kᵀ K x_k) / (x_kᵀ M x_k)
//! ```
//! R_k increases monotonically towards ω²_max from below, so the estimate is
//! optimistic by the unconverged part; iteration stops when R changes by less
//! than `rtol` relatively. Constraints are left out: they can only lower ω_max
//! (eigenvalue interlacing), so the unconstrained estimate is safe. The
//! returned step is 2/√R; the problem's safety factor multiplies it.

use crate::discretization::IntegrationRule;
use crate::physics::momentum::{linear_stiffness_action, Transpose};
use crate::solver::mass::Mass;

/// Result of the power iteration.
#[derive(Debug, Clone, Copy)]
pub struct StableStep {
    /// Critical step 2/ω_max [s].
    pub dt_critical: f64,
    /// ω²_max estimate [1/s²].
    pub omega2: f64,
    /// Iterations used.
    pub iterations: usize,
    /// Relative change of R at the last iteration.
    pub last_change: f64,
}

/// Power iteration for ω²_max of M⁻¹K (K: small-strain tangent with Lamé λ, μ).
pub fn stable_step(
    rule: &IntegrationRule,
    tr: &Transpose,
    mass: &mut Mass,
    lame: (f64, f64),
    rtol: f64,
    max_iter: usize,
) -> StableStep {
    let n = mass.n();
    // Deterministic pseudo-random start (SplitMix64): reaches every mode.
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut rnd = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut x: Vec<[f64; 2]> = (0..n).map(|_| [rnd(), rnd()]).collect();
    let mut kx = vec![[0.0; 2]; n];
    let mut mx = vec![[0.0; 2]; n];
    let mut stress: Vec<[f64; 4]> = Vec::new();
    let dot = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| p[0] * q[0] + p[1] * q[1])
            .sum::<f64>()
    };
    let mut r_old = 0.0;
    let mut change = f64::INFINITY;
    let mut it = 0;
    while it < max_iter {
        it += 1;
        linear_stiffness_action(rule, tr, lame, &x, &mut stress, &mut kx);
        mass.apply(&x, &mut mx);
        let r = dot(&x, &kx) / dot(&x, &mx);
        change = ((r - r_old) / r).abs();
        r_old = r;
        // x ← M⁻¹ K x, normalised.
        mass.solve_in_place(&mut kx);
        let norm = kx
            .iter()
            .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
        for (xi, ki) in x.iter_mut().zip(&kx) {
            *xi = [ki[0] / norm, ki[1] / norm];
        }
        if change < rtol && it > 10 {
            break;
        }
    }
    StableStep {
        dt_critical: 2.0 / r_old.sqrt(),
        omega2: r_old,
        iterations: it,
        last_change: change,
    }
}
