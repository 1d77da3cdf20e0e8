//! Moving least squares (MLS) shape functions with a linear basis, and the
//! compact table that stores them once in the reference configuration.
//!
//! # Maths
//! With the basis p(x) = [1, x, y] and weights w_I(x) (cubic spline, support ρ),
//! the moment matrix and shape functions are
//!
//! ```text
//! A(x)   = Σ_I w_I(x) p(x_I) p(x_I)ᵀ
//! γ(x)   = A(x)⁻¹ p(x)
//! N_I(x) = γ(x)ᵀ p(x_I) w_I(x)
//! ```
//! and, differentiating A γ = p,
//! ```text
//! γ_,k   = A⁻¹ (p_,k − A_,k γ),      A_,k = Σ_I w_I,k p(x_I) p(x_I)ᵀ
//! N_I,k  = γ_,kᵀ p(x_I) w_I + γᵀ p(x_I) w_I,k
//! ```
//! For conditioning the basis is shifted and scaled about the evaluation point
//! x₀: p(y) = [1, (y₁ − x₀₁)/ρ, (y₂ − x₀₂)/ρ]. x₀ is a constant (numerically equal
//! to x), so the formulas above hold with p(x) = [1, 0, 0] and p_,1 = [0, 1/ρ, 0],
//! p_,2 = [0, 0, 1/ρ]. A linear basis makes N reproduce linear fields exactly:
//! Σ N_I = 1, Σ N_I x_I = x, Σ ∇N_I = 0, Σ x_I ⊗ ∇N_I = I.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::neighbours::CellGrid;
use super::weight::{weight, SupportShape};

/// Which particles may influence a point: the visibility criterion of EFG
/// (a particle does not influence points it cannot "see" across a notch or a
/// hole; Belytschko, Lu & Gu 1994).
pub trait Visibility: Sync {
    /// Cheap pre-test: can any segment from `x` of length ≤ `radius` be blocked?
    fn near_boundary(&self, x: [f64; 2], radius: f64) -> bool;
    /// Does the straight segment a–b stay inside the material?
    fn visible(&self, a: [f64; 2], b: [f64; 2]) -> bool;
}

/// No obstacles: every particle in the support counts (convex bodies without notches).
pub struct Unobstructed;

impl Visibility for Unobstructed {
    fn near_boundary(&self, _x: [f64; 2], _radius: f64) -> bool {
        false
    }
    fn visible(&self, _a: [f64; 2], _b: [f64; 2]) -> bool {
        true
    }
}

/// Parameters of the MLS approximation.
#[derive(Debug, Clone, Copy)]
pub struct MlsParams {
    /// Support shape.
    pub shape: SupportShape,
    /// Support radius / half-width ρ = dilation × spacing [m].
    pub rho: f64,
}

/// MLS failure at an evaluation point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MlsError {
    /// The moment matrix is singular: fewer than 3 non-collinear particles
    /// in the support (support too small, or a point cut off by a notch).
    #[error(
        "MLS moment matrix singular at ({:.6e}, {:.6e}) with {} particles in the support: increase discretization.dilation",
        .at[0], .at[1], .neighbours
    )]
    SingularMoment {
        /// The evaluation point.
        at: [f64; 2],
        /// Number of particles found in the support.
        neighbours: usize,
    },
}

/// Shape functions and gradients at a list of evaluation points, stored as
/// compressed rows: row g holds the particles `index[offsets[g]..offsets[g+1]]`
/// with values `n[..]` and gradients `grad[..]` (in the reference configuration).
#[derive(Debug, Clone, Default)]
pub struct ShapeTable {
    /// Row offsets (length = rows + 1).
    pub offsets: Vec<usize>,
    /// Particle indices.
    pub index: Vec<u32>,
    /// N_I(x_g).
    pub n: Vec<f64>,
    /// ∇N_I(x_g) (reference configuration).
    pub grad: Vec<[f64; 2]>,
}

impl ShapeTable {
    /// Number of rows (evaluation points).
    pub fn rows(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The range of entries of row g.
    #[inline]
    pub fn range(&self, g: usize) -> std::ops::Range<usize> {
        self.offsets[g]..self.offsets[g + 1]
    }

    /// Concatenates rows of (particle, N, ∇N) in order.
    pub fn from_rows(rows: Vec<ShapeRow>) -> Self {
        let total: usize = rows.iter().map(|r| r.len()).sum();
        let mut t = ShapeTable {
            offsets: Vec::with_capacity(rows.len() + 1),
            index: Vec::with_capacity(total),
            n: Vec::with_capacity(total),
            grad: Vec::with_capacity(total),
        };
        t.offsets.push(0);
        for r in rows {
            for (k, n, g) in r {
                t.index.push(k);
                t.n.push(n);
                t.grad.push(g);
            }
            t.offsets.push(t.index.len());
        }
        t
    }

    /// Sets row g's values and gradients to zero, keeping its particles
    /// (a dropped point: it carries no stress, the structure stays valid).
    pub fn zero_row(&mut self, g: usize) {
        for e in self.range(g) {
            self.n[e] = 0.0;
            self.grad[e] = [0.0, 0.0];
        }
    }

    /// Mean number of particles per row.
    pub fn mean_row_len(&self) -> f64 {
        if self.rows() == 0 {
            0.0
        } else {
            self.index.len() as f64 / self.rows() as f64
        }
    }

    /// Bytes held by the table.
    pub fn bytes(&self) -> usize {
        self.offsets.len() * 8 + self.index.len() * 4 + self.n.len() * 8 + self.grad.len() * 16
    }

    /// Interpolates nodal coefficients d_I (2 components) at row g: Σ N_I d_I.
    #[inline]
    pub fn interpolate(&self, g: usize, d: &[[f64; 2]]) -> [f64; 2] {
        let mut s = [0.0; 2];
        for e in self.range(g) {
            let v = d[self.index[e] as usize];
            s[0] += self.n[e] * v[0];
            s[1] += self.n[e] * v[1];
        }
        s
    }

    /// Displacement gradient H = Σ d_I ⊗ ∇N_I at row g, row-major [H11, H12, H21, H22].
    #[inline(always)]
    pub fn gradient(&self, g: usize, d: &[[f64; 2]]) -> [f64; 4] {
        let mut h = [0.0; 4];
        for e in self.range(g) {
            let v = d[self.index[e] as usize];
            let dn = self.grad[e];
            h[0] += v[0] * dn[0];
            h[1] += v[0] * dn[1];
            h[2] += v[1] * dn[0];
            h[3] += v[1] * dn[1];
        }
        h
    }
}

/// One row of shape functions: (particle, N, ∇N).
pub type ShapeRow = Vec<(u32, f64, [f64; 2])>;

/// Evaluates the MLS shape functions and gradients at `x`.
///
/// Candidates come from `grid`; a particle counts when x lies in its support
/// and, near obstacles, when it is visible from x.
pub fn shape_row(
    x: [f64; 2],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    row: &mut ShapeRow,
) -> Result<(), MlsError> {
    row.clear();
    let rho = params.rho;
    let check_vis = vis.near_boundary(x, rho * std::f64::consts::SQRT_2);
    // Weights and shifted basis of the particles in the support.
    let mut w_list: Vec<(u32, f64, [f64; 2], Vector3<f64>)> = Vec::with_capacity(32);
    grid.for_each_candidate(x, rho, |k| {
        let xi = particles[k];
        if let Some((w, gw)) = weight(params.shape, x, xi, rho) {
            if w > 0.0 && (!check_vis || vis.visible(x, xi)) {
                let p = Vector3::new(1.0, (xi[0] - x[0]) / rho, (xi[1] - x[1]) / rho);
                w_list.push((k as u32, w, gw, p));
            }
        }
    });
    let mut a = Matrix3::zeros();
    let mut ax = Matrix3::zeros();
    let mut ay = Matrix3::zeros();
    for &(_, w, gw, p) in &w_list {
        let pp = p * p.transpose();
        a += pp * w;
        ax += pp * gw[0];
        ay += pp * gw[1];
    }
    let inv = invert_moment(&a).ok_or(MlsError::SingularMoment {
        at: x,
        neighbours: w_list.len(),
    })?;
    let gamma = inv.column(0).into_owned(); // A⁻¹ p(x), p(x) = [1, 0, 0]
    let gx = inv * (Vector3::new(0.0, 1.0 / rho, 0.0) - ax * gamma);
    let gy = inv * (Vector3::new(0.0, 0.0, 1.0 / rho) - ay * gamma);
    for &(k, w, gw, p) in &w_list {
        let gp = gamma.dot(&p);
        let n = gp * w;
        let dnx = gx.dot(&p) * w + gp * gw[0];
        let dny = gy.dot(&p) * w + gp * gw[1];
        row.push((k, n, [dnx, dny]));
    }
    Ok(())
}

/// Builds the shape table at all `points` in parallel. Rows are computed
/// independently and concatenated in order, so the result does not depend on
/// the number of threads.
pub fn build_table(
    points: &[[f64; 2]],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
) -> Result<ShapeTable, MlsError> {
    let rows: Vec<ShapeRow> = points
        .par_iter()
        .map_init(ShapeRow::new, |buf, &x| {
            shape_row(x, particles, grid, params, vis, buf).map(|_| buf.clone())
        })
        .collect::<Result<_, _>>()?;
    Ok(ShapeTable::from_rows(rows))
}

/// Largest growth of a rebuilt row's shape-function gradient, max|∇N|
/// new over old, that a row may take; beyond it the point is dropped.
pub const DROP_AMPLIFICATION: f64 = 1.2;

/// What a rebuild did to its rows.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Rebuilt {
    /// Rows evaluated again.
    pub rows: usize,
    /// Rows dropped (all N = 0, ∇N = 0).
    pub dropped: usize,
}

/// Re-evaluates the rows of `table` at `points[g]` for the given rows with
/// the visibility `vis`, keeping the table's structure: a particle that is
/// no longer visible from the point keeps its slot with N = 0, ∇N = 0
/// (so the transpose tables stay valid). The new row is a subset of the
/// old one in the same order (the same grid walk, fewer particles pass),
/// which the merge below relies on.
///
/// A point right next to a new crack may see only a few, nearly collinear
/// particles on its side: its moment matrix is ill-conditioned and its
/// gradients grow, and with them the local stiffness, so the critical time
/// step the run was set up with may no longer hold. A row whose largest
/// |∇N| grows by more than [`DROP_AMPLIFICATION`] is therefore dropped:
/// the point lies on the crack, carries no stress and releases its stored
/// energy. (The rule was introduced when the Kalthoff run blew up at
/// safety 0.8; that blow-up turned out to come from the force assembly's
/// stale cached gradients, fixed by `Transpose::refresh`. With the fix the
/// run is stable without the rule too, at 59.4° instead of 68.8° at 10 mm
/// on 1 mm: the rule is kept as a safeguard, and its effect on the path
/// is stated in docs/validation.md.) A row whose moment matrix becomes singular
/// is dropped the same way. With `drop` false (an interpolation table such
/// as the particles' own rows) such a row is kept as it was instead.
#[allow(clippy::too_many_arguments)]
pub fn rebuild_rows(
    table: &mut ShapeTable,
    rows: &[usize],
    points: &[[f64; 2]],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    buf: &mut ShapeRow,
    drop: bool,
) -> Rebuilt {
    let mut r = Rebuilt {
        rows: rows.len(),
        ..Rebuilt::default()
    };
    let gmax = |it: &mut dyn Iterator<Item = [f64; 2]>| {
        it.map(|d| (d[0] * d[0] + d[1] * d[1]).sqrt())
            .fold(0.0f64, f64::max)
    };
    for &g in rows {
        let old_max = gmax(&mut table.range(g).map(|e| table.grad[e]));
        if old_max == 0.0 {
            // Dropped by an earlier rebuild: it stays dropped.
            r.rows -= 1;
            continue;
        }
        let ok = shape_row(points[g], particles, grid, params, vis, buf).is_ok();
        if !ok || gmax(&mut buf.iter().map(|x| x.2)) > DROP_AMPLIFICATION * old_max {
            if !drop {
                // An interpolation table (the particles' own rows, for
                // output): keep the row as it was.
                continue;
            }
            r.dropped += 1;
            table.zero_row(g);
            continue;
        }
        let mut k = 0;
        for e in table.range(g) {
            if k < buf.len() && buf[k].0 == table.index[e] {
                table.n[e] = buf[k].1;
                table.grad[e] = buf[k].2;
                k += 1;
            } else {
                table.n[e] = 0.0;
                table.grad[e] = [0.0, 0.0];
            }
        }
        debug_assert_eq!(k, buf.len(), "the new row is a subset of the old one");
    }
    r
}

/// Inverse of the (symmetric) moment matrix by the adjugate; `None` when
/// it is numerically singular: det ≤ 1e-10 (tr/3)³, i.e. the reciprocal
/// condition number is below about 1e-10 (a linear basis on nearly
/// collinear particles). Written out rather than `Matrix3::try_inverse`
/// (which divides each entry by det instead of multiplying by 1/det): the
/// last bits of N and ∇N, and with them the Newton iteration pins of the
/// plastic tests, stay those of the pinned results (docs/performance.md).
fn invert_moment(a: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let c = |i: usize, j: usize| a[(i, j)];
    let c00 = c(1, 1) * c(2, 2) - c(1, 2) * c(2, 1);
    let c01 = c(1, 2) * c(2, 0) - c(1, 0) * c(2, 2);
    let c02 = c(1, 0) * c(2, 1) - c(1, 1) * c(2, 0);
    let det = c(0, 0) * c00 + c(0, 1) * c01 + c(0, 2) * c02;
    let tr = (c(0, 0) + c(1, 1) + c(2, 2)) / 3.0;
    if det.is_nan() || det <= 1e-10 * tr * tr * tr || !det.is_finite() {
        return None;
    }
    let d = 1.0 / det;
    Some(Matrix3::new(
        c00 * d,
        (c(0, 2) * c(2, 1) - c(0, 1) * c(2, 2)) * d,
        (c(0, 1) * c(1, 2) - c(0, 2) * c(1, 1)) * d,
        c01 * d,
        (c(0, 0) * c(2, 2) - c(0, 2) * c(2, 0)) * d,
        (c(0, 2) * c(1, 0) - c(0, 0) * c(1, 2)) * d,
        c02 * d,
        (c(0, 1) * c(2, 0) - c(0, 0) * c(2, 1)) * d,
        (c(0, 0) * c(1, 1) - c(0, 1) * c(1, 0)) * d,
    ))
}
