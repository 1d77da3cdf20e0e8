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
    /// [`Visibility::visible`] allowing a–b to clip a boundary corner by a
    /// small fraction of the boundary's polygonisation resolution: used
    /// only for a point whose visible support is singular (see
    /// [`shape_row`]). The default is `visible`.
    fn visible_grazing(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.visible(a, b)
    }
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
    /// Polynomial basis.
    pub basis: Basis,
}

/// The polynomial basis p of the MLS approximation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Basis {
    /// p = [1, ξ, η]: reproduces linear fields (the paper's basis).
    #[default]
    Linear,
    /// p = [1, ξ, η, ξ², ξη, η²]: reproduces quadratic fields, so the
    /// gradient (and the stress) reproduces linear fields, and its error at
    /// a boundary point, where the linear basis's one-sided fit has an O(ρ)
    /// gradient error, is O(ρ²). Needs at least six particles in every
    /// support not on one conic: dilation ≥ 2.5 (3 recommended).
    Quadratic,
}

/// MLS failure at an evaluation point.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MlsError {
    /// The moment matrix is singular: fewer than 3 non-collinear particles
    /// in the support (support too small, or a point cut off by a notch).
    #[error("{}", singular_message(.at, *.neighbours, *.hidden))]
    SingularMoment {
        /// The evaluation point.
        at: [f64; 2],
        /// Number of particles found in the support.
        neighbours: usize,
        /// Particles inside the support radius that the visibility
        /// criterion hid (behind a notch, a hole or a crack).
        hidden: usize,
    },
}

/// The message of [`MlsError::SingularMoment`]: where, how many particles
/// the point saw and, when the visibility criterion hid some, that the
/// point lies beside a boundary feature (a larger support is then not the
/// only remedy).
fn singular_message(at: &[f64; 2], neighbours: usize, hidden: usize) -> String {
    let mut m = format!(
        "MLS moment matrix singular at ({:.6e}, {:.6e}) with {} particles in the support",
        at[0], at[1], neighbours
    );
    if hidden > 0 {
        m.push_str(&format!(
            " ({hidden} more inside the support radius are hidden by the visibility criterion: \
             the point lies beside a notch, hole or crack corner); increase \
             discretization.dilation, refine particles.spacing or try another particles.seed"
        ));
    } else {
        m.push_str(": increase discretization.dilation");
    }
    m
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

    /// Appends one row (the table must hold its leading 0 offset).
    pub fn push_row(&mut self, row: &[(u32, f64, [f64; 2])]) {
        for &(k, n, g) in row {
            self.index.push(k);
            self.n.push(n);
            self.grad.push(g);
        }
        self.offsets.push(self.index.len());
    }

    /// Concatenates tables row-wise in order. The destination is allocated
    /// zeroed (its pages are mapped on their first write) and each part is
    /// copied into its own range in parallel: at 4M Gauss points the table
    /// holds 1.5 GB, and touching that much fresh memory from one thread
    /// was 3.6 s of the 12.7 s set-up at 1M particles (docs/performance.md,
    /// "Set-up at a million particles"). The same entries in the same
    /// order as a serial concatenation.
    pub fn concat(parts: Vec<ShapeTable>) -> Self {
        let total: usize = parts.iter().map(|t| t.index.len()).sum();
        let rows: usize = parts.iter().map(|t| t.rows()).sum();
        let mut offsets = Vec::with_capacity(rows + 1);
        offsets.push(0);
        for p in &parts {
            let base = offsets[offsets.len() - 1];
            offsets.extend(p.offsets[1..].iter().map(|&o| o + base));
        }
        let mut index = vec![0u32; total];
        let mut n = vec![0.0f64; total];
        let mut grad = vec![[0.0f64; 2]; total];
        // One disjoint destination range per part.
        let mut jobs = Vec::with_capacity(parts.len());
        let (mut ri, mut rn, mut rg) = (&mut index[..], &mut n[..], &mut grad[..]);
        for p in &parts {
            let len = p.index.len();
            let (a, rest) = std::mem::take(&mut ri).split_at_mut(len);
            ri = rest;
            let (b, rest) = std::mem::take(&mut rn).split_at_mut(len);
            rn = rest;
            let (c, rest) = std::mem::take(&mut rg).split_at_mut(len);
            rg = rest;
            jobs.push((p, a, b, c));
        }
        jobs.into_par_iter().for_each(|(p, a, b, c)| {
            a.copy_from_slice(&p.index);
            b.copy_from_slice(&p.n);
            c.copy_from_slice(&p.grad);
        });
        ShapeTable {
            offsets,
            index,
            n,
            grad,
        }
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
/// and, near obstacles, when it is visible from x. When the visible
/// support is singular and the criterion hid some particles, the row is
/// evaluated again with [`Visibility::visible_grazing`] (a segment may clip
/// a boundary corner by 1% of the arc resolution): a polygonised notch cap
/// can hide particles behind a corner smaller than its own sagitta
/// (docs/validation.md, "Seed 13 at 0.7 mm").
pub fn shape_row(
    x: [f64; 2],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    row: &mut ShapeRow,
) -> Result<(), MlsError> {
    shape_row_with(x, particles, grid, params, vis, true, row)
}

/// [`shape_row`] without the grazing retry: the strict visibility test
/// only. A rebuilt row must be a subset of the stored one
/// ([`rebuild_rows`]), which a grazing row need not be.
pub fn shape_row_strict(
    x: [f64; 2],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    row: &mut ShapeRow,
) -> Result<(), MlsError> {
    shape_row_with(x, particles, grid, params, vis, false, row)
}

fn shape_row_with(
    x: [f64; 2],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    allow_grazing: bool,
    row: &mut ShapeRow,
) -> Result<(), MlsError> {
    row.clear();
    let rho = params.rho;
    let check_vis = vis.near_boundary(x, rho * std::f64::consts::SQRT_2);
    // Weights and shifted basis of the particles in the support.
    SUPPORT.with(|w| {
        let mut w = w.borrow_mut();
        match shape_row_in(
            x, particles, grid, params, vis, check_vis, false, &mut w, row,
        ) {
            // The visibility criterion hid part of the support: try again
            // with segments allowed to graze a boundary corner (a hiding
            // feature smaller than the boundary's own polygonisation
            // error). Points whose support is regular never get here, so
            // their rows are those of the strict test.
            Err(MlsError::SingularMoment { hidden, .. }) if allow_grazing && hidden > 0 => {
                row.clear();
                shape_row_in(
                    x, particles, grid, params, vis, check_vis, true, &mut w, row,
                )
            }
            r => r,
        }
    })
}

/// The moment matrix A = Σ w p pᵀ and its derivatives A_,k = Σ w_,k p pᵀ
/// over a support. They are symmetric and p₀ = 1, so only the six upper
/// entries are accumulated, each as a_ij += (p_i p_j) w exactly as the full
/// outer-product form adds it (1 · p_j = p_j exactly), and mirrored: the
/// same matrices to the bit with 18 of the 54 multiply-adds per particle.
#[inline]
fn moments(w_list: &Support) -> (Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let mut a = [0.0f64; 6];
    let mut ax = [0.0f64; 6];
    let mut ay = [0.0f64; 6];
    for &(_, w, gw, p) in w_list.iter() {
        // (00, 01, 02, 11, 12, 22) of p pᵀ.
        let pp = [1.0, p[1], p[2], p[1] * p[1], p[1] * p[2], p[2] * p[2]];
        for k in 0..6 {
            a[k] += pp[k] * w;
            ax[k] += pp[k] * gw[0];
            ay[k] += pp[k] * gw[1];
        }
    }
    let full = |m: [f64; 6]| Matrix3::new(m[0], m[1], m[2], m[1], m[3], m[4], m[2], m[4], m[5]);
    (full(a), full(ax), full(ay))
}

/// The particles of one support: (index, w, ∇w, shifted basis p).
type Support = Vec<(u32, f64, [f64; 2], Vector3<f64>)>;

thread_local! {
    /// [`shape_row`]'s scratch support list, one per thread (no allocation
    /// per evaluation point).
    static SUPPORT: std::cell::RefCell<Support> = std::cell::RefCell::new(Vec::with_capacity(64));
}

/// [`shape_row`] with the support list `w_list` as scratch.
#[allow(clippy::too_many_arguments)]
#[inline]
fn shape_row_in(
    x: [f64; 2],
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    check_vis: bool,
    grazing: bool,
    w_list: &mut Support,
    row: &mut ShapeRow,
) -> Result<(), MlsError> {
    let rho = params.rho;
    w_list.clear();
    let mut hidden = 0usize;
    grid.for_each_candidate(x, rho, |k| {
        let xi = particles[k];
        if let Some((w, gw)) = weight(params.shape, x, xi, rho) {
            if w > 0.0 {
                let seen = || {
                    if grazing {
                        vis.visible_grazing(x, xi)
                    } else {
                        vis.visible(x, xi)
                    }
                };
                if !check_vis || seen() {
                    let p = Vector3::new(1.0, (xi[0] - x[0]) / rho, (xi[1] - x[1]) / rho);
                    w_list.push((k as u32, w, gw, p));
                } else {
                    hidden += 1;
                }
            }
        }
    });
    if params.basis == Basis::Quadratic {
        return quadratic_row(x, rho, w_list, hidden, row);
    }
    let (a, ax, ay) = moments(w_list);
    let inv = invert_moment(&a).ok_or(MlsError::SingularMoment {
        at: x,
        neighbours: w_list.len(),
        hidden,
    })?;
    let gamma = inv.column(0).into_owned(); // A⁻¹ p(x), p(x) = [1, 0, 0]
    let gx = inv * (Vector3::new(0.0, 1.0 / rho, 0.0) - ax * gamma);
    let gy = inv * (Vector3::new(0.0, 0.0, 1.0 / rho) - ay * gamma);
    for &(k, w, gw, p) in w_list.iter() {
        let gp = gamma.dot(&p);
        let n = gp * w;
        let dnx = gx.dot(&p) * w + gp * gw[0];
        let dny = gy.dot(&p) * w + gp * gw[1];
        row.push((k, n, [dnx, dny]));
    }
    Ok(())
}

/// The quadratic-basis row from the support list: the same formulas as
/// the linear one (module docs) with p(y) = [1, ξ, η, ξ², ξη, η²],
/// ξ = (y₁ − x₁)/ρ, η = (y₂ − x₂)/ρ. At the evaluation point p(x) = e₀ and,
/// since the quadratic terms have zero slope there, p_,1 = e₁/ρ and
/// p_,2 = e₂/ρ. A is factored by Cholesky; it counts as singular when a
/// pivot falls below 1e-12 of the largest diagonal entry (a reciprocal
/// condition number of about 1e-12: fewer than six particles, or all on
/// one conic).
fn quadratic_row(
    x: [f64; 2],
    rho: f64,
    w_list: &Support,
    hidden: usize,
    row: &mut ShapeRow,
) -> Result<(), MlsError> {
    type V6 = nalgebra::SVector<f64, 6>;
    type M6 = nalgebra::SMatrix<f64, 6, 6>;
    let p6 = |p: &Vector3<f64>| V6::from([1.0, p[1], p[2], p[1] * p[1], p[1] * p[2], p[2] * p[2]]);
    let mut a = M6::zeros();
    let mut ax = M6::zeros();
    let mut ay = M6::zeros();
    for (_, w, gw, p) in w_list.iter() {
        let q = p6(p);
        let qq = q * q.transpose();
        a += qq * *w;
        ax += qq * gw[0];
        ay += qq * gw[1];
    }
    let singular = || MlsError::SingularMoment {
        at: x,
        neighbours: w_list.len(),
        hidden,
    };
    let dmax = (0..6).map(|i| a[(i, i)]).fold(0.0f64, f64::max);
    let chol = nalgebra::Cholesky::new(a).ok_or_else(singular)?;
    let l = chol.l_dirty();
    for i in 0..6 {
        let piv = l[(i, i)] * l[(i, i)];
        if piv.is_nan() || piv <= 1e-12 * dmax {
            return Err(singular());
        }
    }
    let mut e = V6::zeros();
    e[0] = 1.0;
    let gamma = chol.solve(&e);
    let mut e1 = V6::zeros();
    e1[1] = 1.0 / rho;
    let mut e2 = V6::zeros();
    e2[2] = 1.0 / rho;
    let gx = chol.solve(&(e1 - ax * gamma));
    let gy = chol.solve(&(e2 - ay * gamma));
    for (k, w, gw, p) in w_list.iter() {
        let q = p6(p);
        let gp = gamma.dot(&q);
        row.push((
            *k,
            gp * w,
            [gx.dot(&q) * w + gp * gw[0], gy.dot(&q) * w + gp * gw[1]],
        ));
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
    // Rows in chunks of TABLE_CHUNK points, each chunk one flat table (no
    // per-row allocation), concatenated in order: the result does not
    // depend on the number of threads.
    let chunks: Vec<ShapeTable> = points
        .par_chunks(TABLE_CHUNK)
        .map_init(ShapeRow::new, |buf, xs| {
            let mut t = ShapeTable {
                offsets: Vec::with_capacity(xs.len() + 1),
                ..ShapeTable::default()
            };
            t.offsets.push(0);
            for &x in xs {
                shape_row(x, particles, grid, params, vis, buf)?;
                t.push_row(buf);
            }
            Ok(t)
        })
        .collect::<Result<_, _>>()?;
    Ok(ShapeTable::concat(chunks))
}

/// Points per parallel chunk of [`build_table`].
const TABLE_CHUNK: usize = 2048;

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
        // Strict visibility: a grazing row could hold particles the stored
        // row does not, which the merge below cannot place.
        let ok = shape_row_strict(points[g], particles, grid, params, vis, buf).is_ok();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The parallel concatenation holds exactly the rows of the serial
    /// one (`from_rows` over all rows in order), parts of uneven length and
    /// an empty part included.
    #[test]
    fn concat_matches_the_serial_rows_exactly() {
        let row = |g: usize| -> ShapeRow {
            (0..(g % 5))
                .map(|k| {
                    let v = (g * 7 + k) as f64 * 0.125;
                    ((g + k) as u32, v, [v + 1.0, -v])
                })
                .collect()
        };
        let rows: Vec<ShapeRow> = (0..40).map(row).collect();
        let serial = ShapeTable::from_rows(rows.clone());
        let mut parts = Vec::new();
        let mut it = rows.into_iter();
        for len in [3usize, 0, 17, 1, 19] {
            parts.push(ShapeTable::from_rows(it.by_ref().take(len).collect()));
        }
        let joined = ShapeTable::concat(parts);
        assert_eq!(joined.offsets, serial.offsets);
        assert_eq!(joined.index, serial.index);
        assert_eq!(joined.n, serial.n);
        assert_eq!(joined.grad, serial.grad);
    }

    /// The singular-moment message names the point and the support and,
    /// when the visibility criterion hid particles, says so and names the
    /// keys that can help besides the dilation.
    #[test]
    fn singular_message_names_hidden_particles() {
        let with = MlsError::SingularMoment {
            at: [0.0498, 0.0251],
            neighbours: 2,
            hidden: 5,
        }
        .to_string();
        for part in [
            "MLS moment matrix singular at (4.980000e-2, 2.510000e-2)",
            "with 2 particles in the support",
            "5 more inside the support radius are hidden by the visibility criterion",
            "particles.seed",
        ] {
            assert!(with.contains(part), "missing `{part}` in {with}");
        }
        let without = MlsError::SingularMoment {
            at: [0.0, 0.0],
            neighbours: 2,
            hidden: 0,
        }
        .to_string();
        assert!(
            without.ends_with(": increase discretization.dilation"),
            "{without}"
        );
    }

    #[test]
    fn moments_match_the_outer_product_form_bit_for_bit() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for _ in 0..20000 {
            let n = 5 + (rnd().abs() * 40.0) as usize;
            let list: Support = (0..n)
                .map(|k| {
                    (
                        k as u32,
                        rnd().abs(),
                        [rnd() * 3.0, rnd() * 7.0],
                        Vector3::new(1.0, rnd() * 2.0, rnd() * 2.0),
                    )
                })
                .collect();
            let mut a = Matrix3::zeros();
            let mut ax = Matrix3::zeros();
            let mut ay = Matrix3::zeros();
            for &(_, w, gw, p) in list.iter() {
                let pp = p * p.transpose();
                a += pp * w;
                ax += pp * gw[0];
                ay += pp * gw[1];
            }
            let (b, bx, by) = moments(&list);
            for i in 0..9 {
                assert_eq!(a[i].to_bits(), b[i].to_bits());
                assert_eq!(ax[i].to_bits(), bx[i].to_bits());
                assert_eq!(ay[i].to_bits(), by[i].to_bits());
            }
        }
    }
}
