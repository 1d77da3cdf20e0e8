//! Variationally consistent integration (VCI; Chen, Hillman & Rüter 2013,
//! "An arbitrary order variationally consistent integration for Galerkin
//! meshfree methods", IJNME 95:387): a correction of the *test* function
//! gradients at the integration points that makes any quadrature pass the
//! patch test of the basis's order.
//!
//! # Why
//! The Galerkin solution reproduces a field of the basis's order exactly
//! only if the quadrature satisfies the divergence identity for every test
//! function N_I and every monomial q of degree < n (n = 1 for the linear
//! basis, 2 for the quadratic):
//! ```text
//! Σ_g [∇N_I(X_g) q(X_g) + N_I(X_g) ∇q(X_g)] w_g = Σ_b N_I(X_b) q(X_b) n(X_b) w_b
//! ```
//! (g the domain points, b the boundary points of the same body). MLS
//! functions are rational, so Gauss cells leave a residual: on the
//! quadratic basis with 2×2 points per cell an error of 1.3% of the stress
//! on the patch that does not fall with h (docs/verification.md).
//!
//! # The correction
//! With the scaled monomials p(X) = [1, (X − X_I)/h, (Y − Y_I)/h] (the
//! first k = 1 entry for the linear basis, all k = 3 for the quadratic),
//! the corrected gradient on the points of I's support is
//! ```text
//! ∇̃N_I(X_g) = ∇N_I(X_g) + Ξ_I p(X_g),     Ξ_I ∈ R^{2×k}
//! ```
//! and the identity for q = p_1 … p_k is the k×k system per component c
//! ```text
//! M_I ξ_{I,c} = r_{I,c},   M_I = Σ_g p pᵀ w_g,
//! r_{I,c} = Σ_b N_I p n_c w_b − Σ_g (∂_c N_I p + N_I ∂_c p) w_g .
//! ```
//! The boundary points are the 2-point Gauss rule on pieces of length ≤ h/2
//! of every boundary edge ([`segment_quadrature`], the rule of the traction
//! loads, so a uniform traction balances the corrected internal force
//! exactly), over the polygonal boundary that the cut-cell rule integrates.
//!
//! Only the test side is corrected (Petrov–Galerkin): the deformation
//! gradient keeps the uncorrected ∇N_J, which reproduces the basis's
//! fields; the corrected ones do not (Σ_I u_I Ξ_I p ≠ 0 for a linear u).
//! The tangent K_IJ = Σ_g w_g ∇̃N_I · A · ∇N_J is then not symmetric (the
//! Newton solver uses FGMRES, src/solver/newton.rs), and
//! the internal force is not the exact gradient of the stored energy (the
//! difference is the quadrature error the correction removes).
//!
//! # Cracks
//! The correction is computed for the uncracked body at build (refused
//! with pre-cracks, which cut supports there). A crack grown later is
//! carried by enriched unknowns, whose test functions are not corrected
//! (their identity would need the crack faces as boundaries); where a cut
//! rebuilds shape rows (the particle representation), every particle with
//! a changed entry loses its Ξ_I ([`GradientCorrection::clear`]), so no
//! correction is applied to a function it was not computed for.

// The small dense loops below index as the formulas do (M_I[a][b], r_I[c][a]).
#![allow(clippy::needless_range_loop)]

use super::mls::{shape_row, MlsError, MlsParams, ShapeRow, Visibility};
use super::neighbours::CellGrid;
use super::quadrature::{segment_quadrature, IntegrationRule};

/// How many monomials the correction spans: 1 (the linear basis: the
/// constant, Chen et al.'s first-order VCI) or 3 (the quadratic basis:
/// constant and linear, second order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CorrectionOrder {
    /// p = [1].
    Linear,
    /// p = [1, (X − X_I)/h, (Y − Y_I)/h].
    Quadratic,
}

impl CorrectionOrder {
    fn terms(self) -> usize {
        match self {
            CorrectionOrder::Linear => 1,
            CorrectionOrder::Quadratic => 3,
        }
    }
}

/// Why the correction could not be built.
#[derive(Debug, thiserror::Error)]
pub enum CorrectionError {
    /// A shape row at a boundary point failed.
    #[error("{0}")]
    Mls(#[from] MlsError),
    /// M_I is not positive definite: the particle's support holds too few
    /// integration points for the correction's monomials.
    #[error("the integration correction of the particle at ({x:.6e}, {y:.6e}) m is singular: its support holds {points} integration points (the quadratic correction needs them spread in two directions)")]
    Singular {
        /// Particle position x.
        x: f64,
        /// Particle position y.
        y: f64,
        /// Integration points in its support.
        points: usize,
    },
}

/// The coefficients Ξ_I of every particle.
#[derive(Debug, Clone)]
pub struct GradientCorrection {
    order: CorrectionOrder,
    /// 1/h of the scaled monomials.
    inv_h: f64,
    centre: Vec<[f64; 2]>,
    /// Ξ_I: row c (the gradient component) times the k monomials.
    xi: Vec<[[f64; 3]; 2]>,
}

impl GradientCorrection {
    #[inline]
    fn monomials(&self, i: usize, x: [f64; 2]) -> [f64; 3] {
        match self.order {
            CorrectionOrder::Linear => [1.0, 0.0, 0.0],
            CorrectionOrder::Quadratic => {
                let c = self.centre[i];
                [1.0, (x[0] - c[0]) * self.inv_h, (x[1] - c[1]) * self.inv_h]
            }
        }
    }

    /// Ξ_I p(X): what is added to ∇N_I at X (a point of I's support).
    #[inline]
    pub fn at(&self, i: usize, x: [f64; 2]) -> [f64; 2] {
        let p = self.monomials(i, x);
        let xi = &self.xi[i];
        [
            xi[0][0] * p[0] + xi[0][1] * p[1] + xi[0][2] * p[2],
            xi[1][0] * p[0] + xi[1][1] * p[1] + xi[1][2] * p[2],
        ]
    }

    /// Removes particle i's correction (Ξ_I = 0): its test gradient is the
    /// plain one from then on. Used when a crack changes N_I, for which Ξ_I
    /// was not computed.
    pub fn clear(&mut self, i: usize) {
        self.xi[i] = [[0.0; 3]; 2];
    }

    /// The largest |Ξ_I p| relative to h⁻¹ over the particles' own
    /// positions (a size of the correction, for reports).
    pub fn largest(&self) -> f64 {
        (0..self.xi.len())
            .map(|i| {
                let d = self.at(i, self.centre[i]);
                d[0].hypot(d[1]) / self.inv_h
            })
            .fold(0.0, f64::max)
    }
}

/// Builds Ξ_I for every particle from the rule (points, weights, table)
/// and the body's boundary `loops` (closed polylines with the material on
/// the left, as [`crate::geometry::Domain::boundary_loops`] gives them).
#[allow(clippy::too_many_arguments)]
pub fn variational_correction(
    rule: &IntegrationRule,
    particles: &[[f64; 2]],
    loops: &[Vec<[f64; 2]>],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    spacing: f64,
    order: CorrectionOrder,
) -> Result<GradientCorrection, CorrectionError> {
    let np = particles.len();
    let k = order.terms();
    let mut corr = GradientCorrection {
        order,
        inv_h: 1.0 / spacing,
        centre: particles.to_vec(),
        xi: vec![[[0.0; 3]; 2]; np],
    };
    // M_I (upper 3×3, symmetric) and r_I per particle; the count of points.
    let mut m = vec![[[0.0f64; 3]; 3]; np];
    let mut r = vec![[[0.0f64; 3]; 2]; np];
    let mut count = vec![0usize; np];
    let t = &rule.shapes;
    // ∂_c p: zero for the constant, 1/h for the matching linear monomial.
    let dp = |c: usize, kk: usize| -> f64 {
        if kk == c + 1 {
            corr.inv_h
        } else {
            0.0
        }
    };
    for g in 0..t.rows() {
        let x = rule.points[g];
        let w = rule.weights[g];
        for e in t.range(g) {
            let i = t.index[e] as usize;
            let p = corr.monomials(i, x);
            count[i] += 1;
            for a in 0..k {
                for b in 0..k {
                    m[i][a][b] += w * p[a] * p[b];
                }
            }
            for c in 0..2 {
                for a in 0..k {
                    r[i][c][a] -= w * (t.grad[e][c] * p[a] + t.n[e] * dp(c, a));
                }
            }
        }
    }
    let mut row: ShapeRow = Vec::new();
    for lp in loops {
        for (v, &a) in lp.iter().enumerate() {
            let b = lp[(v + 1) % lp.len()];
            let d = [b[0] - a[0], b[1] - a[1]];
            let len = d[0].hypot(d[1]);
            if len == 0.0 {
                continue;
            }
            // Material on the left: the outward normal is d turned by −90°.
            let n = [d[1] / len, -d[0] / len];
            for (x, wb) in segment_quadrature([a, b], spacing) {
                shape_row(x, particles, grid, params, vis, &mut row)?;
                for &(i, ni, _) in &row {
                    let i = i as usize;
                    let p = corr.monomials(i, x);
                    for c in 0..2 {
                        for a in 0..k {
                            r[i][c][a] += wb * ni * p[a] * n[c];
                        }
                    }
                }
            }
        }
    }
    for i in 0..np {
        if count[i] == 0 {
            continue;
        }
        let Some(l) = cholesky3(&m[i], k) else {
            return Err(CorrectionError::Singular {
                x: particles[i][0],
                y: particles[i][1],
                points: count[i],
            });
        };
        for c in 0..2 {
            corr.xi[i][c] = solve3(&l, k, r[i][c]);
        }
    }
    Ok(corr)
}

/// Cholesky factor of the leading k×k block of a symmetric matrix; None
/// when a pivot is not positive (relative to the diagonal's size).
fn cholesky3(a: &[[f64; 3]; 3], k: usize) -> Option<[[f64; 3]; 3]> {
    let mut l = [[0.0; 3]; 3];
    let scale = (0..k).map(|i| a[i][i]).fold(0.0, f64::max);
    for j in 0..k {
        let mut d = a[j][j];
        for q in 0..j {
            d -= l[j][q] * l[j][q];
        }
        if d.is_nan() || d <= 1e-12 * scale {
            return None;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..k {
            let mut s = a[i][j];
            for q in 0..j {
                s -= l[i][q] * l[j][q];
            }
            l[i][j] = s / d;
        }
    }
    Some(l)
}

/// Solves L Lᵀ x = b on the leading k entries.
fn solve3(l: &[[f64; 3]; 3], k: usize, b: [f64; 3]) -> [f64; 3] {
    let mut y = [0.0; 3];
    for i in 0..k {
        let mut s = b[i];
        for q in 0..i {
            s -= l[i][q] * y[q];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; 3];
    for i in (0..k).rev() {
        let mut s = y[i];
        for q in i + 1..k {
            s -= l[q][i] * x[q];
        }
        x[i] = s / l[i][i];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 3×3 solve against a hand-made system: A = L Lᵀ with a known x.
    #[test]
    fn cholesky3_solves_a_known_system() {
        let a = [[4.0, 2.0, 0.4], [2.0, 5.0, 1.0], [0.4, 1.0, 3.0]];
        let x = [1.0, -2.0, 0.5];
        let b = [
            a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
            a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
            a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
        ];
        let l = cholesky3(&a, 3).unwrap();
        let y = solve3(&l, 3, b);
        for q in 0..3 {
            // A few ulps of the entries (condition number about 3).
            assert!((y[q] - x[q]).abs() < 1e-14, "{y:?}");
        }
        assert!(cholesky3(&[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]], 3).is_none());
    }
}
