//! Loss of material stability: the acoustic tensor of the consistent
//! tangent (Hill 1962; Rice 1976; Rudnicki & Rice 1975).
//!
//! In the total Lagrangian setting the incremental equilibrium admits a
//! discontinuous velocity gradient ⟦Ḟ⟧ = m ⊗ N across a surface of
//! reference normal N exactly when
//! ```text
//! Q(N) m = 0,   Q_ik(N) = A_iJkL N_J N_L,   A = ∂P/∂F   (the algorithmic tangent)
//! ```
//! has a non-trivial solution m, i.e. det Q(N) = 0: the rate equations lose
//! ellipticity. A material point is *unstable* when min_N det Q(N) ≤ 0.
//!
//! Plane strain, N = (cos θ, sin θ): Q is 2 × 2 and det Q(θ) is a
//! trigonometric polynomial of degree 4 with period π. It is sampled at
//! `GRID` angles (1°) and the smallest sample refined by golden-section
//! search on the bracketing 2°, which finds the minimum to ~1e-9 rad (a
//! degree-4 polynomial has at most four minima per period, far more than
//! 1° apart unless they merge, where the value is flat anyway).
//!
//! The tangent read is `Material::stability_tangent`: the consistent
//! tangent without a rate-dependent model's viscous term (∂σ_y/∂ε̄̇ᵖ)/Δt,
//! which grows as 1/Δt and would keep every state elliptic; with heat on,
//! Johnson–Cook's adiabatic in-step heating puts thermal softening into it.
//!
//! The jump direction m is the eigenvector of the smallest eigenvalue of
//! the symmetric part of Q(N) at the critical normal. Its angle to N
//! separates the failure modes (the source paper's 45° cut-off): below 45°
//! the jump is mostly an opening — mode I, a crack; above, mostly a sliding
//! — mode II, a shear band.

use crate::material::Tangent2;

/// Grid of normal angles over [0, π) sampled before refinement (1°).
pub const GRID: usize = 180;

/// Failure mode from the angle between the jump m and the normal N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mode {
    /// ∠(m, N) < 45°: opening (a crack).
    I,
    /// ∠(m, N) ≥ 45°: sliding (a shear band).
    II,
}

/// The outcome of a stability check at one material point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// min_θ det Q(θ) [Pa²].
    pub det_min: f64,
    /// The critical normal angle θ ∈ [0, π) [rad].
    pub theta: f64,
    /// The critical reference normal N = (cos θ, sin θ).
    pub normal: [f64; 2],
    /// The jump direction m (unit).
    pub jump: [f64; 2],
    /// Angle between m and N, in [0, 90°] [rad].
    pub jump_angle: f64,
    /// Mode by the 45° cut-off.
    pub mode: Mode,
}

impl Stability {
    /// True when det Q has reached `threshold` (0: exact loss of
    /// ellipticity; a small positive fraction of the elastic value flags
    /// the approach, as Tahoe's 1% of C₁₁).
    pub fn unstable(&self, threshold: f64) -> bool {
        self.det_min <= threshold
    }
}

/// Q(θ) = N·A·N for N = (cos θ, sin θ): `q[i][k] = Σ_JL A[2i+J][2k+L] N_J N_L`.
pub fn acoustic_tensor(a: &Tangent2, theta: f64) -> [[f64; 2]; 2] {
    acoustic_tensor_of(a, [theta.cos(), theta.sin()])
}

/// [`acoustic_tensor`] for the unit normal `n` itself.
fn acoustic_tensor_of(a: &Tangent2, n: [f64; 2]) -> [[f64; 2]; 2] {
    let mut q = [[0.0; 2]; 2];
    for (i, qi) in q.iter_mut().enumerate() {
        for (k, qik) in qi.iter_mut().enumerate() {
            let mut s = 0.0;
            for (j, nj) in n.iter().enumerate() {
                for (l, nl) in n.iter().enumerate() {
                    s += a[2 * i + j][2 * k + l] * nj * nl;
                }
            }
            *qik = s;
        }
    }
    q
}

/// det Q(θ).
pub fn det_q(a: &Tangent2, theta: f64) -> f64 {
    det_q_of(a, [theta.cos(), theta.sin()])
}

/// det Q for the unit normal `n`.
fn det_q_of(a: &Tangent2, n: [f64; 2]) -> f64 {
    let q = acoustic_tensor_of(a, n);
    q[0][0] * q[1][1] - q[0][1] * q[1][0]
}

/// The grid normals (cos θ_k, sin θ_k), θ_k = k π / GRID, computed once
/// (the same values the sweep computed at every check: the grid search
/// is bit-identical, without 2 × 180 trigonometric calls per check).
fn grid_normals() -> &'static [[f64; 2]; GRID] {
    static NORMALS: std::sync::OnceLock<[[f64; 2]; GRID]> = std::sync::OnceLock::new();
    NORMALS.get_or_init(|| {
        let step = std::f64::consts::PI / GRID as f64;
        std::array::from_fn(|k| {
            let t = k as f64 * step;
            [t.cos(), t.sin()]
        })
    })
}

/// Golden-section refinement of the grid minimum k (bracket
/// [θ_k − Δ, θ_k + Δ]); returns (θ ∈ [0, π), det Q(θ)), the grid sample
/// itself when it is lower (a flat or merged minimum).
fn refine(a: &Tangent2, k: usize) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let step = pi / GRID as f64;
    let d_k = det_q_of(a, grid_normals()[k]);
    let (mut lo, mut hi) = ((k as f64 - 1.0) * step, (k as f64 + 1.0) * step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let (mut f1, mut f2) = (det_q(a, x1), det_q(a, x2));
    while hi - lo > 1e-9 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = det_q(a, x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = det_q(a, x2);
        }
    }
    let mut theta = 0.5 * (lo + hi);
    let mut det = det_q(a, theta);
    if d_k < det {
        theta = k as f64 * step;
        det = d_k;
    }
    (theta.rem_euclid(pi), det)
}

/// The stability record of normal angle θ with det Q(θ) = `det`: the jump
/// m is the eigenvector of Q(θ)'s smallest eigenvalue, the mode by the 45°
/// cut-off on ∠(m, N).
fn classify(a: &Tangent2, theta: f64, det_min: f64) -> Stability {
    let pi = std::f64::consts::PI;
    let normal = [theta.cos(), theta.sin()];
    let jump = smallest_eigenvector(&acoustic_tensor(a, theta));
    let c = (jump[0] * normal[0] + jump[1] * normal[1]).abs().min(1.0);
    let jump_angle = c.acos();
    Stability {
        det_min,
        theta,
        normal,
        jump,
        jump_angle,
        mode: if jump_angle < 0.25 * pi {
            Mode::I
        } else {
            Mode::II
        },
    }
}

/// Searches the normal that minimises det Q (grid, then golden section)
/// and classifies the jump.
pub fn check(a: &Tangent2) -> Stability {
    let (mut k_min, mut d_min) = (0usize, f64::INFINITY);
    for (k, &n) in grid_normals().iter().enumerate() {
        let d = det_q_of(a, n);
        if d < d_min {
            d_min = d;
            k_min = k;
        }
    }
    let (theta, det_min) = refine(a, k_min);
    classify(a, theta, det_min)
}

/// Like [`check`], but where det Q has more than one local minimum at or
/// below `limit` [Pa²] (J2 plasticity in shear has two, the conjugate band
/// directions ±45° about the principal axes, of nearly equal depth), the
/// one whose band direction t ⟂ N is closest to `reference` (|t·ref|
/// largest) is returned: a band grows along its path, not across it. With
/// no minimum at or below `limit`, the global minimum ([`check`]).
pub fn check_towards(a: &Tangent2, limit: f64, reference: [f64; 2]) -> Stability {
    let mut d = [0.0; GRID];
    for (dk, &n) in d.iter_mut().zip(grid_normals()) {
        *dk = det_q_of(a, n);
    }
    let mut best: Option<(f64, f64, f64)> = None;
    for k in 0..GRID {
        let (prev, next) = (d[(k + GRID - 1) % GRID], d[(k + 1) % GRID]);
        if !(d[k] <= prev && d[k] < next) {
            continue;
        }
        let (theta, det) = refine(a, k);
        if det > limit {
            continue;
        }
        let t = [-theta.sin(), theta.cos()];
        let along = (t[0] * reference[0] + t[1] * reference[1]).abs();
        if best.is_none_or(|b| along > b.2) {
            best = Some((theta, det, along));
        }
    }
    match best {
        Some((theta, det, _)) => classify(a, theta, det),
        None => check(a),
    }
}

/// Unit eigenvector of the smallest eigenvalue of the symmetric part of q.
pub fn smallest_eigenvector(q: &[[f64; 2]; 2]) -> [f64; 2] {
    let (a, b, d) = (q[0][0], 0.5 * (q[0][1] + q[1][0]), q[1][1]);
    // Eigenvalues of [[a, b], [b, d]]: m ± r; the smaller is m − r.
    let m = 0.5 * (a + d);
    let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let lambda = m - r;
    // (a − λ) x + b y = 0 or b x + (d − λ) y = 0, whichever is better conditioned.
    let v = if (a - lambda).abs() + b.abs() >= (d - lambda).abs() + b.abs() {
        [-b, a - lambda]
    } else {
        [d - lambda, -b]
    };
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if n < f64::MIN_POSITIVE {
        // q is a multiple of the identity: any direction; take the first axis.
        return [1.0, 0.0];
    }
    [v[0] / n, v[1] / n]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Isotropic small-strain tangent A_iJkL = λ δ_iJ δ_kL + μ (δ_ik δ_JL + δ_iL δ_Jk).
    fn isotropic(l: f64, mu: f64) -> Tangent2 {
        let d = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
        let mut a = [[0.0; 4]; 4];
        for i in 0..2 {
            for j in 0..2 {
                for k in 0..2 {
                    for m in 0..2 {
                        a[2 * i + j][2 * k + m] =
                            l * d(i, j) * d(k, m) + mu * (d(i, k) * d(j, m) + d(i, m) * d(j, k));
                    }
                }
            }
        }
        a
    }

    #[test]
    fn isotropic_elasticity_is_stable_in_every_direction() {
        // det Q = μ (λ + 2μ) for every N (exact up to round-off of the sums).
        let (l, mu) = (1.1e11, 7.3e10);
        for k in 0..36 {
            let d = det_q(&isotropic(l, mu), k as f64 * 0.0873);
            assert!((d - mu * (l + 2.0 * mu)).abs() < 1e-12 * d);
        }
        assert!(!check(&isotropic(l, mu)).unstable(0.0));
    }

    #[test]
    fn vanishing_p_wave_modulus_is_mode_one_and_vanishing_shear_is_mode_two() {
        // λ + 2μ = 0: Q = μ (I − N⊗N), null vector m = N: an opening (mode I).
        let s = check(&isotropic(-2.0, 1.0));
        assert!(s.det_min.abs() < 1e-12);
        assert_eq!(s.mode, Mode::I);
        assert!(s.jump_angle < 1e-6);
        // μ = 0: Q = λ N⊗N, null vector m ⟂ N: a sliding (mode II).
        let s = check(&isotropic(1.0, 0.0));
        assert!(s.det_min.abs() < 1e-12);
        assert_eq!(s.mode, Mode::II);
        assert!((s.jump_angle - 0.5 * std::f64::consts::PI).abs() < 1e-6);
    }
    /// Rudnicki & Rice 1975 (localisation in elastic–perfectly plastic
    /// solids): the plane tangent A = C − 2μ n̂⊗n̂ of a perfectly plastic
    /// J2 point in pure shear, n̂ = (e₁⊗e₂ + e₂⊗e₁)/√2, loses ellipticity
    /// exactly (det Q = 0) on two conjugate planes, N = e₁ and N = e₂, both
    /// in mode II. `check_towards` picks the one whose band runs along the
    /// reference: a band along x (N = e₂) for a reference near x, along y
    /// (N = e₁) for a reference near y.
    #[test]
    fn rudnicki_rice_1975_conjugate_bands_follow_the_reference() {
        let (l, mu) = (1.1e11, 7.3e10);
        let mut a = isotropic(l, mu);
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let n = [0.0, r, r, 0.0];
        for p in 0..4 {
            for q in 0..4 {
                a[p][q] -= 2.0 * mu * n[p] * n[q];
            }
        }
        // det Q at the two planes is a rounding residue of products of
        // size μ(λ+2μ): 1e-9 of it is a safe "at or below zero".
        let limit = 1e-9 * mu * (l + 2.0 * mu);
        let pi = std::f64::consts::PI;
        for (reference, theta) in [
            ([1.0, 0.0], 0.5 * pi),
            (
                [10f64.to_radians().cos(), 10f64.to_radians().sin()],
                0.5 * pi,
            ),
            ([0.0, 1.0], 0.0),
            ([-0.3, 0.95], 0.0),
        ] {
            let s = check_towards(&a, limit, reference);
            assert!(s.det_min <= limit, "{}", s.det_min);
            let dt = (s.theta - theta).abs().min(pi - (s.theta - theta).abs());
            assert!(dt < 1e-6, "reference {reference:?}: θ = {}", s.theta);
            assert_eq!(s.mode, Mode::II);
        }
    }
}
