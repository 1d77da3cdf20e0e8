//! Integration of the weak form: background-cell Gauss quadrature and
//! stabilised conforming nodal integration (SCNI).
//!
//! Both produce an [`IntegrationRule`]: points X_g with weights w_g, and the
//! shape table at those points, so the momentum term is written once:
//! f_int,I = Σ_g w_g P(F_g) ∇N_I(X_g).
//!
//! * **Gauss** (the accurate default): the bounding box is tiled by square
//!   cells whose side divides it exactly; each cell carries an n×n
//!   Gauss–Legendre rule. Cells within half a diagonal of the boundary are
//!   split 2×2 first. A (sub-)cell that no boundary edge crosses is wholly
//!   inside or outside and keeps its n×n rule or none. A sub-cell that a
//!   boundary edge crosses is integrated on cell ∩ material exactly (for the
//!   polygonal boundary): it is cut into vertical slabs at every boundary
//!   vertex and every crossing of the cell sides, each slab into trapezoids
//!   between the boundary chords that span it, and each material trapezoid
//!   gets an n×n collapsed Gauss rule ([`cut_cell_points`]). All points are
//!   strictly inside the material and all weights positive; Σ w_g is the
//!   polygonal area to round-off.
//! * **Nodal / SCNI** (Chen, Wu, Yoon & You 2001, IJNME 50:435): one point per
//!   particle L, weight A_L = area of its smoothing cell Ω_L (Voronoi cell ∩
//!   body), and the smoothed gradient
//!   ```text
//!   ∇̃N_I(X_L) = (1/A_L) ∮_{∂Ω_L} N_I(X) n(X) dΓ
//!   ```
//!   evaluated with a 2-point Gauss rule on every cell edge. Because the cells
//!   tile the body, Σ_L A_L ∇̃N_I = ∮_{∂Ω} N_I n dΓ: the integration constraint
//!   holds exactly and the linear patch test passes to round-off (the edge rule
//!   is exact for the linear fields MLS reproduces). Values N_I(X_L) are the
//!   nodal ones.

use super::mls::{build_table, shape_row, MlsError, MlsParams, ShapeRow, ShapeTable, Visibility};
use super::neighbours::CellGrid;
use rayon::prelude::*;

/// What the Gauss rule needs to know about the body.
pub trait Region: Sync {
    /// Is the point inside the material?
    fn contains(&self, x: [f64; 2]) -> bool;
    /// Distance to the nearest boundary.
    fn distance_to_boundary(&self, x: [f64; 2]) -> f64;
    /// Bounding box (lower-left, upper-right).
    fn bounding_box(&self) -> ([f64; 2], [f64; 2]);
    /// Appends to `out` every boundary edge (a, b) that may meet the box
    /// `[lo, hi]` (a superset is fine; each edge at most once). A region
    /// that reports none is integrated by the point test alone (a staircase
    /// of the cut cells).
    fn boundary_edges_in_box(
        &self,
        _lo: [f64; 2],
        _hi: [f64; 2],
        _out: &mut Vec<([f64; 2], [f64; 2])>,
    ) {
    }
}

/// Integration points, weights and the shape table at them.
#[derive(Debug, Clone, Default)]
pub struct IntegrationRule {
    /// Points X_g (reference configuration).
    pub points: Vec<[f64; 2]>,
    /// Weights w_g [m²] (per unit thickness).
    pub weights: Vec<f64>,
    /// N_I(X_g) and ∇N_I(X_g) (smoothed gradients for SCNI).
    pub shapes: ShapeTable,
}

impl IntegrationRule {
    /// Number of integration points.
    pub fn len(&self) -> usize {
        self.points.len()
    }
    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
    /// Σ w_g: the integrated area.
    pub fn area(&self) -> f64 {
        self.weights.iter().sum()
    }
}

/// Gauss–Legendre points and weights on [−1, 1], n = 1..=8, by Newton's
/// method on P_n from the Chebyshev guesses (converged to round-off).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // P_n(z) and P_n'(z) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 1 { z } else { p1 };
            let pm = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pm) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
    }
    if n == 1 {
        x[0] = 0.0;
        w[0] = 2.0;
    }
    (x, w)
}

/// Background-cell Gauss points over `region`: cells of side about `cell`
/// (adjusted so they tile the bounding box exactly), `order`² points per cell.
pub fn gauss_points(region: &dyn Region, cell: f64, order: usize) -> (Vec<[f64; 2]>, Vec<f64>) {
    let (lo, hi) = region.bounding_box();
    let nx = (((hi[0] - lo[0]) / cell).round() as usize).max(1);
    let ny = (((hi[1] - lo[1]) / cell).round() as usize).max(1);
    let hx = (hi[0] - lo[0]) / nx as f64;
    let hy = (hi[1] - lo[1]) / ny as f64;
    let (gx, gw) = gauss_legendre(order);
    let half_diag = 0.5 * (hx * hx + hy * hy).sqrt();
    // Cells in chunks of CELL_CHUNK, each chunk's points in one pair of
    // vectors (no allocation per cell), concatenated in cell order.
    const CELL_CHUNK: usize = 1024;
    let ncell = nx * ny;
    let chunks: Vec<(Vec<[f64; 2]>, Vec<f64>)> = (0..ncell.div_ceil(CELL_CHUNK))
        .into_par_iter()
        .map(|ch| {
            let mut pts = Vec::new();
            let mut wts = Vec::new();
            let mut segs = Vec::new();
            for c in ch * CELL_CHUNK..((ch + 1) * CELL_CHUNK).min(ncell) {
                let (i, j) = (c % nx, c / nx);
                let x0 = [lo[0] + i as f64 * hx, lo[1] + j as f64 * hy];
                let centre = [x0[0] + 0.5 * hx, x0[1] + 0.5 * hy];
                let split = if region.distance_to_boundary(centre) < half_diag {
                    2
                } else {
                    1
                };
                if split == 1 && !region.contains(centre) {
                    // An interior-distance test says the whole cell is on one side.
                    continue;
                }
                let (sx, sy) = (hx / split as f64, hy / split as f64);
                for b in 0..split {
                    for a in 0..split {
                        let o = [x0[0] + a as f64 * sx, x0[1] + b as f64 * sy];
                        if split > 1 {
                            let top = [o[0] + sx, o[1] + sy];
                            segs.clear();
                            region.boundary_edges_in_box(o, top, &mut segs);
                            if cut_cell_points(region, o, top, &segs, &gx, &gw, &mut pts, &mut wts)
                            {
                                continue;
                            }
                        }
                        for (q, &wq) in gw.iter().enumerate() {
                            for (p, &wp) in gw.iter().enumerate() {
                                let x = [
                                    o[0] + 0.5 * sx * (1.0 + gx[p]),
                                    o[1] + 0.5 * sy * (1.0 + gx[q]),
                                ];
                                if split == 1 || region.contains(x) {
                                    pts.push(x);
                                    wts.push(0.25 * sx * sy * wp * wq);
                                }
                            }
                        }
                    }
                }
            }
            (pts, wts)
        })
        .collect();
    let total: usize = chunks.iter().map(|c| c.0.len()).sum();
    let mut points = Vec::with_capacity(total);
    let mut weights = Vec::with_capacity(total);
    for (p, w) in chunks {
        points.extend_from_slice(&p);
        weights.extend_from_slice(&w);
    }
    (points, weights)
}

/// Clips the segment a–b to the box `[lo, hi]` (Liang–Barsky); `None` when
/// nothing of positive length is left.
fn clip_to_box(
    a: [f64; 2],
    b: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
) -> Option<([f64; 2], [f64; 2])> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        for (p, q) in [(-d[k], a[k] - lo[k]), (d[k], hi[k] - a[k])] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    (t1 > t0).then(|| {
        (
            [a[0] + t0 * d[0], a[1] + t0 * d[1]],
            [a[0] + t1 * d[0], a[1] + t1 * d[1]],
        )
    })
}

/// Gauss points on `[lo, hi] ∩ material` when boundary edges cross the
/// box; returns `false` (and adds nothing) when none does, i.e. the box is
/// wholly inside or outside.
///
/// The edges are clipped to the box. An edge *crosses* the box when the
/// midpoint of its clipped part lies farther than `tol = 10⁻⁹ · size` from
/// all four sides (an edge lying along a side, or touching a corner, does
/// not). Then, with the abscissae x₀ = lo_x < x₁ < … < x_m = hi_x of the box
/// sides and of every clipped endpoint, each slab [x_k, x_{k+1}] contains no
/// boundary vertex, so the clipped edges that span it are straight lines
/// y = ℓ_j(x) that do not cross inside it (the boundary is simple). Sorted
/// by height and bracketed by the box's bottom and top, consecutive lines
/// bound trapezoids T = {x_k ≤ x ≤ x_{k+1}, ℓ_lo(x) ≤ y ≤ ℓ_hi(x)}, each
/// wholly material or void (decided at its centre). A material trapezoid
/// gets the collapsed n×n rule
/// ```text
/// x = x_k + (x_{k+1} − x_k)(1 + ξ_p)/2,   y = ℓ_lo(x) + (ℓ_hi(x) − ℓ_lo(x))(1 + ξ_q)/2,
/// w = w_p w_q (x_{k+1} − x_k)/2 · (ℓ_hi(x) − ℓ_lo(x))/2,
/// ```
/// whose Jacobian is linear in ξ_p: exact for polynomials of degree
/// 2n − 2 in x and y on T (the area for every n ≥ 1), with every point
/// strictly inside T.
#[allow(clippy::too_many_arguments)]
pub fn cut_cell_points(
    region: &dyn Region,
    lo: [f64; 2],
    hi: [f64; 2],
    edges: &[([f64; 2], [f64; 2])],
    gx: &[f64],
    gw: &[f64],
    pts: &mut Vec<[f64; 2]>,
    wts: &mut Vec<f64>,
) -> bool {
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let tol = 1e-9 * size;
    let mut segs: Vec<([f64; 2], [f64; 2])> = Vec::new();
    let mut crosses = false;
    for &(a, b) in edges {
        if let Some((p, q)) = clip_to_box(a, b, lo, hi) {
            let m = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
            let inner = m[0] - lo[0] > tol
                && hi[0] - m[0] > tol
                && m[1] - lo[1] > tol
                && hi[1] - m[1] > tol;
            crosses |= inner;
            // Order by x (vertical pieces only add abscissae).
            segs.push(if p[0] <= q[0] { (p, q) } else { (q, p) });
        }
    }
    if !crosses {
        return false;
    }
    let mut xs: Vec<f64> = vec![lo[0], hi[0]];
    for &(p, q) in &segs {
        for x in [p[0], q[0]] {
            if x - lo[0] > tol && hi[0] - x > tol {
                xs.push(x);
            }
        }
    }
    xs.sort_by(f64::total_cmp);
    xs.dedup_by(|b, a| *b - *a <= tol);
    // Lines y = y_a + (y_b − y_a)(x − x_a)/(x_b − x_a) over a slab.
    let mut lines: Vec<(f64, f64)> = Vec::new();
    for w in xs.windows(2) {
        let (xa, xb) = (w[0], w[1]);
        if xb - xa <= tol {
            continue;
        }
        lines.clear();
        lines.push((lo[1], lo[1]));
        for &(p, q) in &segs {
            let dx = q[0] - p[0];
            if dx <= tol || p[0] > xa + tol || q[0] < xb - tol {
                continue;
            }
            let at = |x: f64| (p[1] + (q[1] - p[1]) * (x - p[0]) / dx).clamp(lo[1], hi[1]);
            lines.push((at(xa), at(xb)));
        }
        lines.push((hi[1], hi[1]));
        lines.sort_by(|l, u| (l.0 + l.1).total_cmp(&(u.0 + u.1)));
        for k in 0..lines.len() - 1 {
            let (l, u) = (lines[k], lines[k + 1]);
            if (u.0 - l.0) + (u.1 - l.1) <= tol {
                continue;
            }
            let centre = [0.5 * (xa + xb), 0.25 * (l.0 + l.1 + u.0 + u.1)];
            if !region.contains(centre) {
                continue;
            }
            for (p, &wp) in gw.iter().enumerate() {
                let s = 0.5 * (1.0 + gx[p]);
                let x = xa + (xb - xa) * s;
                let ylo = l.0 + (l.1 - l.0) * s;
                let yhi = u.0 + (u.1 - u.0) * s;
                for (q, &wq) in gw.iter().enumerate() {
                    let y = ylo + (yhi - ylo) * 0.5 * (1.0 + gx[q]);
                    pts.push([x, y]);
                    wts.push(0.25 * (xb - xa) * (yhi - ylo) * wp * wq);
                }
            }
        }
    }
    true
}

/// Quadrature points (x, w) along the segment a–b: a 2-point Gauss rule on
/// `⌈2 len / h⌉` equal pieces of length ≤ h/2 (exact for the linear part of
/// N; the rest converges as O(h⁴)). Lazy: a segment far longer than the
/// body (bad input) costs nothing until its first point fails.
pub fn segment_quadrature(
    seg: [[f64; 2]; 2],
    spacing: f64,
) -> impl Iterator<Item = ([f64; 2], f64)> {
    let (a, b) = (seg[0], seg[1]);
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let pieces = ((2.0 * len / spacing).ceil() as usize).max(1);
    let g = 0.5 / 3f64.sqrt();
    let w = 0.5 * len / pieces as f64;
    (0..pieces).flat_map(move |p| {
        [0.5 - g, 0.5 + g].into_iter().map(move |s| {
            let t = (p as f64 + s) / pieces as f64;
            ([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], w)
        })
    })
}

/// Builds the Gauss integration rule.
pub fn gauss_rule(
    region: &dyn Region,
    particles: &[[f64; 2]],
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
    cell: f64,
    order: usize,
) -> Result<IntegrationRule, MlsError> {
    let (points, weights) = gauss_points(region, cell, order);
    let shapes = build_table(&points, particles, grid, params, vis)?;
    Ok(IntegrationRule {
        points,
        weights,
        shapes,
    })
}

/// A smoothing cell: its area and its boundary as directed edges,
/// counter-clockwise (outward normal of (a, b) is (b − a) turned by −90°).
pub struct CellBoundary<'a> {
    /// Area A_L.
    pub area: f64,
    /// Directed boundary edges.
    pub edges: &'a [([f64; 2], [f64; 2])],
}

/// Particle index → slot in a smoothed row under construction: an
/// open-addressing hash table (linear probing, 256 slots, a row holds a
/// few dozen particles), so merging an edge point's row into the cell's
/// row costs O(1) per entry instead of a scan of the row. Only the lookup
/// changed: the row's order and every sum are those of the scan.
struct SlotMap {
    keys: [u32; SlotMap::SIZE],
    vals: [u32; SlotMap::SIZE],
    /// Entries held.
    len: usize,
    /// More than half the slots would be taken: the map stops inserting
    /// and [`SlotMap::find`] scans the row instead (never met by a
    /// smoothed row of a few dozen particles, but correct for any).
    full: bool,
}

impl Default for SlotMap {
    fn default() -> Self {
        SlotMap {
            keys: [u32::MAX; SlotMap::SIZE],
            vals: [0; SlotMap::SIZE],
            len: 0,
            full: false,
        }
    }
}

impl SlotMap {
    const SIZE: usize = 256;

    fn clear(&mut self) {
        self.keys = [u32::MAX; SlotMap::SIZE];
        self.len = 0;
        self.full = false;
    }

    #[inline]
    fn hash(k: u32) -> usize {
        (k.wrapping_mul(0x9E37_79B9) >> 24) as usize
    }

    /// Inserts a new key (not present).
    #[inline]
    fn insert(&mut self, k: u32, v: usize) {
        if self.full || self.len >= SlotMap::SIZE / 2 {
            self.full = true;
            return;
        }
        let mut h = Self::hash(k);
        while self.keys[h] != u32::MAX {
            h = (h + 1) % SlotMap::SIZE;
        }
        self.keys[h] = k;
        self.vals[h] = v as u32;
        self.len += 1;
    }

    /// The slot of `k` in `row` (whose entries were all inserted).
    #[inline]
    fn find(&self, k: u32, row: &[(u32, f64, [f64; 2])]) -> Option<usize> {
        if self.full {
            return row.iter().position(|e| e.0 == k);
        }
        let mut h = Self::hash(k);
        loop {
            match self.keys[h] {
                u32::MAX => return None,
                key if key == k => return Some(self.vals[h] as usize),
                _ => h = (h + 1) % SlotMap::SIZE,
            }
        }
    }
}

/// Builds the SCNI rule from the particles' smoothing cells and the nodal
/// shape table (row L = shape functions at particle L).
pub fn nodal_rule(
    cells: &[CellBoundary<'_>],
    particles: &[[f64; 2]],
    nodal: &ShapeTable,
    grid: &CellGrid,
    params: MlsParams,
    vis: &dyn Visibility,
) -> Result<IntegrationRule, MlsError> {
    let g = 0.5 / 3f64.sqrt();
    let rows: Vec<Vec<(u32, f64, [f64; 2])>> = cells
        .par_iter()
        .enumerate()
        .map_init(
            || (ShapeRow::new(), SlotMap::default()),
            |(buf, slots), (l, cell)| {
                // Start from the nodal values, zero smoothed gradient.
                let mut acc: Vec<(u32, f64, [f64; 2])> = nodal
                    .range(l)
                    .map(|e| (nodal.index[e], nodal.n[e], [0.0, 0.0]))
                    .collect();
                slots.clear();
                for (s, e) in acc.iter().enumerate() {
                    slots.insert(e.0, s);
                }
                for &(a, b) in cell.edges {
                    let t = [b[0] - a[0], b[1] - a[1]];
                    // Outward normal times edge length: (t_y, −t_x).
                    let nl = [t[1], -t[0]];
                    for s in [0.5 - g, 0.5 + g] {
                        let x = [a[0] + s * t[0], a[1] + s * t[1]];
                        shape_row(x, particles, grid, params, vis, buf)?;
                        for &(k, n, _) in buf.iter() {
                            let c = 0.5 * n / cell.area;
                            match slots.find(k, &acc) {
                                Some(s) => {
                                    let e = &mut acc[s];
                                    e.2[0] += c * nl[0];
                                    e.2[1] += c * nl[1];
                                }
                                None => {
                                    slots.insert(k, acc.len());
                                    acc.push((k, 0.0, [c * nl[0], c * nl[1]]));
                                }
                            }
                        }
                    }
                }
                Ok(acc)
            },
        )
        .collect::<Result<_, MlsError>>()?;
    let t = ShapeTable::from_rows(rows);
    Ok(IntegrationRule {
        points: particles.to_vec(),
        weights: cells.iter().map(|c| c.area).collect(),
        shapes: t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A region given by closed polygon loops (even-odd), for the cut-cell tests.
    struct Loops(Vec<Vec<[f64; 2]>>);
    impl Loops {
        fn edges(&self) -> Vec<([f64; 2], [f64; 2])> {
            self.0
                .iter()
                .flat_map(|l| (0..l.len()).map(move |k| (l[k], l[(k + 1) % l.len()])))
                .collect()
        }
    }
    impl Region for Loops {
        fn contains(&self, x: [f64; 2]) -> bool {
            let mut inside = false;
            for (a, b) in self.edges() {
                if (a[1] > x[1]) != (b[1] > x[1])
                    && x[0] < a[0] + (x[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
                {
                    inside = !inside;
                }
            }
            inside
        }
        fn distance_to_boundary(&self, _x: [f64; 2]) -> f64 {
            0.0
        }
        fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
            ([0.0, 0.0], [1.0, 1.0])
        }
    }

    /// ∫ 1, ∫ x, ∫ y over cell ∩ material by the cut-cell rule.
    fn moments(r: &Loops, order: usize) -> (f64, f64, f64, Vec<[f64; 2]>) {
        let (gx, gw) = gauss_legendre(order);
        let (mut p, mut w) = (Vec::new(), Vec::new());
        assert!(cut_cell_points(
            r,
            [0.0, 0.0],
            [1.0, 1.0],
            &r.edges(),
            &gx,
            &gw,
            &mut p,
            &mut w
        ));
        let m0 = w.iter().sum();
        let mx = p.iter().zip(&w).map(|(p, w)| w * p[0]).sum();
        let my = p.iter().zip(&w).map(|(p, w)| w * p[1]).sum();
        assert!(w.iter().all(|&w| w > 0.0));
        (m0, mx, my, p)
    }

    #[test]
    fn cut_cell_rule_is_exact_on_a_cut_triangle_and_a_slit() {
        // The unit cell cut by the line x + y = 1.3 (material below):
        // area 1 − 0.7²/2 = 0.755, first moments by the corner triangle.
        let tri = Loops(vec![vec![[-1.0, -1.0], [2.3, -1.0], [-1.0, 2.3]]]);
        let (m0, mx, my, pts) = moments(&tri, 2);
        let a_t = 0.5 * 0.7 * 0.7;
        let c_t = 1.0 - 0.7 / 3.0;
        // Exact to round-off (the rule is exact for degree ≤ 2n − 2 on every trapezoid).
        assert!((m0 - (1.0 - a_t)).abs() < 1e-14, "{m0}");
        assert!((mx - (0.5 - a_t * c_t)).abs() < 1e-14, "{mx}");
        assert!((my - (0.5 - a_t * c_t)).abs() < 1e-14, "{my}");
        assert!(pts.iter().all(|p| p[0] + p[1] < 1.3));
        // A slit 0.03 wide through the cell (a notch narrower than the
        // cell): material on both faces, none inside the slit.
        let slit = Loops(vec![
            vec![[-1.0, -1.0], [2.0, -1.0], [2.0, 2.0], [-1.0, 2.0]],
            vec![
                [-1.0, 0.4],
                [0.6, 0.4],
                [0.615, 0.415],
                [0.6, 0.43],
                [-1.0, 0.43],
            ],
        ]);
        let (m0, _, _, pts) = moments(&slit, 3);
        let hole = 0.6 * 0.03 + 0.5 * 0.03 * 0.015;
        assert!((m0 - (1.0 - hole)).abs() < 1e-14, "{m0}");
        assert!(pts.iter().all(|&p| slit.contains(p)));
        // An edge along a cell side does not cut: the cell keeps its rule.
        let side = Loops(vec![vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]]);
        let (gx, gw) = gauss_legendre(2);
        let (mut p, mut w) = (Vec::new(), Vec::new());
        assert!(!cut_cell_points(
            &side,
            [0.0, 0.0],
            [1.0, 1.0],
            &side.edges(),
            &gx,
            &gw,
            &mut p,
            &mut w
        ));
        assert!(p.is_empty());
    }

    #[test]
    fn gauss_legendre_integrates_degree_2n_minus_1_exactly() {
        // ∫_{-1}^{1} x^k dx = 2/(k+1) for even k: exact to round-off (1e-14 for n ≤ 8).
        for n in 1..=8 {
            let (x, w) = gauss_legendre(n);
            for k in 0..2 * n {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k as i32)).sum();
                let exact = if k % 2 == 0 {
                    2.0 / (k as f64 + 1.0)
                } else {
                    0.0
                };
                assert!((q - exact).abs() < 1e-14, "n={n} k={k}: {q} vs {exact}");
            }
        }
    }
}
