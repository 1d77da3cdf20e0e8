//! The 3D constitutive cores' tensor types: `M3`, a row-major `m[i][j]`
//! array, is the exchange format (states, results, tests); the algebra is
//! done on nalgebra's `Matrix3` ([`mat`], [`arr`] convert). Fourth-order
//! tensors are 9×9 matrices `a[3i + j][3k + l] = ∂P_ij/∂F_kl`.
//!
//! Kept by hand: the symmetric eigen-decomposition [`sym_eigen`] (cyclic
//! Jacobi, faster here than `nalgebra::SymmetricEigen`, measured in
//! docs/performance.md) and [`von_mises`].

use nalgebra::{Matrix3, Vector3};

/// 3×3 matrix, row-major.
pub type M3 = [[f64; 3]; 3];

/// 3D fourth-order tangent `a[3i + j][3k + l]`.
pub type Tangent3 = [[f64; 9]; 9];

/// Identity.
pub const I3: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Row-major array → `Matrix3`.
#[inline]
pub fn mat(a: &M3) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

/// `Matrix3` → row-major array.
#[inline]
pub fn arr(m: &Matrix3<f64>) -> M3 {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

/// Symmetric part ½(a + aᵀ) (the diagonal is kept exactly).
#[inline]
pub fn sym(a: &Matrix3<f64>) -> Matrix3<f64> {
    (a + a.transpose()) * 0.5
}

/// Q diag(d) Qᵀ, exactly symmetric.
#[inline]
pub fn from_spectral(q: &Matrix3<f64>, d: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| {
        let (i, j) = (i.min(j), i.max(j));
        q[(i, 0)] * d[0] * q[(j, 0)] + q[(i, 1)] * d[1] * q[(j, 1)] + q[(i, 2)] * d[2] * q[(j, 2)]
    })
}

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations:
/// returns (eigenvalues d, orthonormal eigenvectors as the *columns* of Q)
/// with a = Q diag(d) Qᵀ.
///
/// Jacobi returns an orthonormal Q to round-off even for repeated or nearly
/// repeated eigenvalues, which the tangent's divided differences rely on.
/// Entries that are exactly zero are skipped, so a plane-strain matrix
/// (xz = yz = 0) costs one rotation. Converges quadratically; at most 32
/// sweeps.
pub fn sym_eigen(a: &Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let mut m = sym(a);
    let mut q = Matrix3::identity();
    let scale = m[(0, 0)].abs() + m[(1, 1)].abs() + m[(2, 2)].abs() + 1e-300;
    for _sweep in 0..32 {
        let off = m[(0, 1)].abs() + m[(0, 2)].abs() + m[(1, 2)].abs();
        if off <= 1e-18 * scale {
            break;
        }
        for (p, r) in [(0usize, 1usize), (0, 2), (1, 2)] {
            let apr = m[(p, r)];
            if apr == 0.0 {
                continue;
            }
            let theta = (m[(r, r)] - m[(p, p)]) / (2.0 * apr);
            let t = if theta.abs() > 1e150 {
                0.5 / theta
            } else {
                theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
            };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // m ← Jᵀ m J, q ← q J with J = I except J_pp = J_rr = c,
            // J_pr = s, J_rp = −s.
            for k in 0..3 {
                let (mkp, mkr) = (m[(k, p)], m[(k, r)]);
                m[(k, p)] = c * mkp - s * mkr;
                m[(k, r)] = s * mkp + c * mkr;
            }
            for k in 0..3 {
                let (mpk, mrk) = (m[(p, k)], m[(r, k)]);
                m[(p, k)] = c * mpk - s * mrk;
                m[(r, k)] = s * mpk + c * mrk;
            }
            m[(p, r)] = 0.0;
            m[(r, p)] = 0.0;
            for k in 0..3 {
                let (qp, qr) = (q[(k, p)], q[(k, r)]);
                q[(k, p)] = c * qp - s * qr;
                q[(k, r)] = s * qp + c * qr;
            }
        }
    }
    (m.diagonal(), q)
}

/// Von Mises equivalent √(3/2 dev(s):dev(s)) of a (symmetric) 3×3 stress.
#[inline]
pub fn von_mises(s: &M3) -> f64 {
    let p = (s[0][0] + s[1][1] + s[2][2]) / 3.0;
    let mut acc = 0.0;
    for (i, row) in s.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            let d = if i == j { v - p } else { v };
            acc += d * d;
        }
    }
    (1.5 * acc).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reconstruction and orthogonality to round-off (1e-14 of the norm),
    /// including exactly repeated and nearly repeated eigenvalues.
    #[test]
    fn jacobi_reconstructs() {
        let cases: [M3; 4] = [
            [[2.0, 0.3, -0.1], [0.3, 1.5, 0.2], [-0.1, 0.2, 0.9]],
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [[1.0, 1e-12, 0.0], [1e-12, 1.0, 0.0], [0.0, 0.0, 3.0]],
            [[1.2, 0.4, 0.0], [0.4, 0.7, 0.0], [0.0, 0.0, 1.0]],
        ];
        for a in cases {
            let a = mat(&a);
            let (d, q) = sym_eigen(&a);
            let r = from_spectral(&q, &d);
            let qtq = q.transpose() * q;
            assert!((r - a).amax() < 1e-14 * 3.0);
            assert!((qtq - Matrix3::identity()).amax() < 1e-14);
        }
    }
}
