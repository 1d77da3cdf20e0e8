//! Particle (node) generation.

use super::grid::PointGrid;
use super::{dist, Domain, GeometryError, Point};

/// Interior particle arrangement for [`generate_particles`].
#[derive(Debug, Clone, PartialEq)]
pub enum Arrangement {
    /// Square lattice of pitch `spacing` aligned to the lower-left corner of the domain's
    /// bounding box.
    Regular,
    /// Regular lattice points moved by a uniform random offset in
    /// `[-amplitude, amplitude]^2 * spacing`, `0 <= amplitude < 0.5`.
    Jittered {
        /// Jitter amplitude as a fraction of the spacing.
        amplitude: f64,
        /// PRNG seed (the result is deterministic in the seed).
        seed: u64,
    },
    /// Poisson-disk (Bridson) sampling: near-uniform spacing without lattice alignment.
    Unstructured {
        /// PRNG seed (the result is deterministic in the seed).
        seed: u64,
    },
}

/// A set of particles; boundary particles come first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleSet {
    /// Particle positions.
    pub positions: Vec<Point>,
    /// `true` for particles placed on the boundary loops.
    pub on_boundary: Vec<bool>,
}

/// SplitMix64 (Steele, Lea & Flood 2014): `z += 0x9e3779b97f4a7c15`, then two
/// xor-shift-multiply rounds.  Small, fast, passes BigCrush; good enough for sampling.
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)` with 53 random bits.
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform index in `0..n` (`n > 0`), by multiply-shift.
    fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }
}

/// Poisson-disk radius as a multiple of the spacing, calibrated so that the mean
/// nearest-neighbour distance equals the spacing (see [`generate_particles`]).
const POISSON_RADIUS_FACTOR: f64 = 0.87;
/// Candidates tried per active sample in Bridson's algorithm.
const POISSON_K: usize = 30;

/// Generates particles in `domain` at nominal `spacing`.
///
/// **Boundary particles** (first in the output, `on_boundary = true`): along every
/// boundary loop at about `spacing`, corners (turn ≥ 60°) and notch apexes always
/// included, vertices closer than the spacing merged, see [`boundary_particles`]; no
/// point is emitted twice.
///
/// **Regular**: the lattice `lower_left + spacing (i, j)` over the bounding box; a lattice
/// point is kept if it is inside the material and its distance to the boundary is
/// `>= 0.5 spacing`.  For a rectangle whose sides are multiples of the spacing this
/// reproduces the full lattice, `(nx+1)(ny+1)` points without duplicates.
///
/// **Jittered**: each regular interior point is moved by `spacing * (U(-a,a), U(-a,a))`;
/// the moved point must be inside with boundary distance `>= 0.25 spacing`, otherwise up
/// to 8 new offsets are drawn and finally the unmoved lattice point is kept.  Boundary
/// particles are not moved.  Deterministic from the seed (SplitMix64 PRNG).
///
/// **Unstructured**: Bridson's Poisson-disk sampling (SIGGRAPH 2007 sketch) with minimum
/// distance `r = 0.87 spacing`, seeded by the boundary particles: the active list starts
/// with all boundary particles; an active sample spawns up to 30 candidates uniformly in
/// the annulus `[r, 2r]`; a candidate is accepted if it is inside the material, at least
/// `0.5 r` from the boundary edges, and at least `r` from every accepted interior particle
/// (background grid of cell `r/sqrt(2)`, one sample per cell, 5x5 neighbourhood) and from
/// every boundary particle (separate grid of cell `r`); a sample with 30 failures is
/// retired.  O(N) time and memory.  Measured on the Kalthoff–Winkler plate (0.1 m square,
/// spacing 1e-3, seed 42, see NOTES.md): interior nearest-neighbour distance
/// min/mean/max = 0.870/0.945/1.401 spacing, particle count 0.84 area/spacing^2.
/// (With `r = 0.92 spacing` the mean NN distance is 1.001 spacing but the count drops to
/// 0.75 area/spacing^2: a Poisson-disk set cannot match both; 0.87 keeps the mean NN
/// distance within 6% and the count within 16%.)
///
/// Errors: `spacing` not positive/finite, or larger than a third of the smaller side of
/// the bounding box (fewer than ~4 particles across), or so small that more than 1e9
/// particles would result; jitter amplitude outside `[0, 0.5)`.
pub fn generate_particles(
    domain: &Domain,
    spacing: f64,
    arrangement: &Arrangement,
) -> Result<ParticleSet, GeometryError> {
    let (lo, hi) = domain.bounding_box();
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let bad = |detail: &str| GeometryError::InvalidSpacing {
        value: spacing,
        detail: detail.to_string(),
    };
    if !(spacing > 0.0 && spacing.is_finite()) {
        return Err(bad("must be positive and finite"));
    }
    if 3.0 * spacing > w.min(h) {
        return Err(bad(
            "larger than the domain (fewer than 4 particles across)",
        ));
    }
    if w * h / (spacing * spacing) > 1e9 {
        return Err(bad("too small: more than 1e9 particles"));
    }
    if let Arrangement::Jittered { amplitude, .. } = arrangement {
        if !(*amplitude >= 0.0 && *amplitude < 0.5) {
            return Err(GeometryError::InvalidArrangement {
                detail: format!("jitter amplitude {amplitude} not in [0, 0.5)"),
            });
        }
    }
    let mut out = ParticleSet::default();
    let apexes: Vec<Point> = domain.notches().iter().map(|n| n.apex()).collect();
    for lp in domain.boundary_loops() {
        boundary_particles(lp, &apexes, spacing, &mut out.positions);
    }
    out.on_boundary = vec![true; out.positions.len()];
    let interior = match arrangement {
        Arrangement::Regular => regular(domain, spacing),
        Arrangement::Jittered { amplitude, seed } => {
            let mut rng = SplitMix64(*seed);
            let a = *amplitude;
            regular(domain, spacing)
                .into_iter()
                .map(|p| {
                    for _ in 0..8 {
                        let q = [
                            p[0] + spacing * a * (2.0 * rng.next_f64() - 1.0),
                            p[1] + spacing * a * (2.0 * rng.next_f64() - 1.0),
                        ];
                        if domain.contains(q) && !domain.near_boundary(q, 0.25 * spacing) {
                            return q;
                        }
                    }
                    p
                })
                .collect()
        }
        Arrangement::Unstructured { seed } => poisson(domain, spacing, &out.positions, *seed),
    };
    out.on_boundary
        .resize(out.positions.len() + interior.len(), false);
    out.positions.extend(interior);
    Ok(out)
}

/// Turning angle at or above which a boundary vertex is a corner (and always a particle).
pub const CORNER_ANGLE_DEG: f64 = 60.0;
/// Largest piece, in spacings, that the vertex merging of [`boundary_particles`] forms.
const MERGE_REACH: f64 = 1.25;
/// Shortest last piece before an anchor, in spacings, that the merging keeps.
const MERGE_TAIL: f64 = 0.5;

/// The vertices kept by the merging rule of [`boundary_particles`] on a run with
/// arc-length coordinates `s` (first and last always kept): from the current vertex,
/// the farthest vertex with `s_j − s_cur ≤ 1.25 h`; if that one is closer than `0.5 h`
/// (a short edge before a long one), the next vertex instead; if none is within reach,
/// the next vertex. A last piece shorter than `0.5 h` is merged into the one before.
pub(crate) fn keep_vertices(s: &[f64], spacing: f64) -> Vec<usize> {
    let m = s.len() - 1;
    let mut kept = vec![0usize];
    let mut cur = 0;
    while cur < m {
        let mut j = cur + 1;
        while j < m && s[j + 1] - s[cur] <= MERGE_REACH * spacing {
            j += 1;
        }
        if j < m && s[j] - s[cur] < MERGE_TAIL * spacing {
            j += 1;
        }
        kept.push(j);
        cur = j;
    }
    if kept.len() > 2 && s[m] - s[kept[kept.len() - 2]] < MERGE_TAIL * spacing {
        let last = kept.len() - 2;
        kept.remove(last);
    }
    kept
}

/// The input polygon `poly` (closed) with the vertices closer than `spacing` merged by
/// the rule of [`boundary_particles`] (corners turning by ≥ 60° kept): the polygonal
/// representation of a densely sampled curve at the resolution of the arcs.
pub(crate) fn merge_close_vertices(poly: &[Point], spacing: f64) -> Vec<Point> {
    let n = poly.len();
    let anchors: Vec<usize> = (0..n).filter(|&k| is_anchor(poly, k, &[])).collect();
    let anchors = if anchors.is_empty() { vec![0] } else { anchors };
    let mut out = Vec::with_capacity(n);
    for (ai, &a0) in anchors.iter().enumerate() {
        let a1 = anchors[(ai + 1) % anchors.len()];
        let len = if a1 > a0 { a1 - a0 } else { a1 + n - a0 };
        let mut s = vec![0.0; len + 1];
        for j in 1..=len {
            s[j] = s[j - 1] + dist(poly[(a0 + j - 1) % n], poly[(a0 + j) % n]);
        }
        let kept = keep_vertices(&s, spacing);
        out.extend(kept[..kept.len() - 1].iter().map(|&j| poly[(a0 + j) % n]));
    }
    out
}

/// Whether vertex `k` of the closed loop `lp` is an anchor: a corner (the boundary
/// turns by at least [`CORNER_ANGLE_DEG`]) or a notch apex.
fn is_anchor(lp: &[Point], k: usize, apexes: &[Point]) -> bool {
    let n = lp.len();
    let (a, b, c) = (lp[(k + n - 1) % n], lp[k], lp[(k + 1) % n]);
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
    let turn = (u[0] * v[1] - u[1] * v[0])
        .atan2(u[0] * v[0] + u[1] * v[1])
        .abs();
    turn >= (CORNER_ANGLE_DEG - 1e-6).to_radians() || apexes.contains(&b)
}

/// Boundary particles of one closed loop at about `spacing`, whatever the spacing of
/// the loop's vertices.
///
/// * **Anchors** — corners (turning angle ≥ 60°) and notch apexes — are always
///   particles. A loop without anchors (a circle hole) is anchored at its first vertex.
/// * Between two consecutive anchors the loop is a polyline with arc-length
///   coordinates `s_0 = 0 < s_1 < … < s_m = L`. Starting from the anchor, the next kept
///   vertex is the farthest one with `s_j − s_cur ≤ 1.25 h`, or the next vertex if even
///   that one is farther; when the last piece before the next anchor would be shorter
///   than `0.5 h`, the last kept vertex is dropped (merged into the previous piece).
///   Vertices closer than the spacing are thus skipped, and vertices at the spacing
///   or farther apart are all kept.
/// * Each piece between kept vertices (length `ℓ`, measured along the loop) is split
///   into `n = max(1, round(ℓ / h))` equal arc-length parts, the points placed on the
///   loop itself, so the spacing along the boundary lies in `[2h/3, 1.5h)` except for
///   pieces shorter than the spacing between two anchors.
///
/// For a polygon whose edges are multiples of the spacing (a rectangle at its lattice
/// pitch) this gives the points `v_k + (v_{k+1} − v_k) j/n` of every edge, as before.
pub fn boundary_particles(lp: &[Point], apexes: &[Point], spacing: f64, out: &mut Vec<Point>) {
    let n = lp.len();
    if n == 0 {
        return;
    }
    let anchors: Vec<usize> = (0..n).filter(|&k| is_anchor(lp, k, apexes)).collect();
    let anchors = if anchors.is_empty() { vec![0] } else { anchors };
    for (ai, &a0) in anchors.iter().enumerate() {
        let a1 = anchors[(ai + 1) % anchors.len()];
        // The run of vertices from anchor a0 to anchor a1 (the whole loop if one anchor).
        let len = if a1 > a0 { a1 - a0 } else { a1 + n - a0 };
        let run: Vec<Point> = (0..=len).map(|j| lp[(a0 + j) % n]).collect();
        let mut s = vec![0.0; run.len()];
        for j in 1..run.len() {
            s[j] = s[j - 1] + dist(run[j - 1], run[j]);
        }
        let kept = keep_vertices(&s, spacing);
        for w in kept.windows(2) {
            let (k0, k1) = (w[0], w[1]);
            let l = s[k1] - s[k0];
            let parts = ((l / spacing).round() as usize).max(1);
            let mut seg = k0;
            for p in 0..parts {
                let target = s[k0] + l * p as f64 / parts as f64;
                while seg + 1 < k1 && s[seg + 1] <= target {
                    seg += 1;
                }
                let (a, b) = (run[seg], run[seg + 1]);
                let el = s[seg + 1] - s[seg];
                let t = if p == 0 || el <= 0.0 {
                    0.0
                } else if k1 == k0 + 1 {
                    // One edge: the points v_k + (v_{k+1} − v_k) p/n exactly.
                    p as f64 / parts as f64
                } else {
                    ((target - s[seg]) / el).clamp(0.0, 1.0)
                };
                out.push(if t == 0.0 {
                    a
                } else {
                    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
                });
            }
        }
    }
}

fn regular(domain: &Domain, spacing: f64) -> Vec<Point> {
    let (lo, hi) = domain.bounding_box();
    let nx = ((hi[0] - lo[0]) / spacing + 1e-9).floor() as usize;
    let ny = ((hi[1] - lo[1]) / spacing + 1e-9).floor() as usize;
    let mut v = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let p = [lo[0] + i as f64 * spacing, lo[1] + j as f64 * spacing];
            if domain.contains(p) && !domain.near_boundary(p, 0.5 * spacing) {
                v.push(p);
            }
        }
    }
    v
}

fn poisson(domain: &Domain, spacing: f64, boundary: &[Point], seed: u64) -> Vec<Point> {
    let r = POISSON_RADIUS_FACTOR * spacing;
    let r2 = r * r;
    let (lo, hi) = domain.bounding_box();
    let cs = r / std::f64::consts::SQRT_2;
    let nx = ((hi[0] - lo[0]) / cs).floor() as usize + 1;
    let ny = ((hi[1] - lo[1]) / cs).floor() as usize + 1;
    const EMPTY: u32 = u32::MAX;
    let mut cells = vec![EMPTY; nx * ny];
    let bgrid = PointGrid::new(boundary, r);
    let mut rng = SplitMix64(seed ^ 0x5eed_0fc0_ffee);
    let mut pts: Vec<Point> = Vec::new();
    // Sources: boundary particles (index < nb) and accepted interior particles.
    let nb = boundary.len();
    let mut active: Vec<u32> = (0..nb as u32).collect();
    let source = |k: u32, pts: &Vec<Point>| {
        if (k as usize) < nb {
            boundary[k as usize]
        } else {
            pts[k as usize - nb]
        }
    };
    while !active.is_empty() {
        let ai = rng.below(active.len());
        let s = source(active[ai], &pts);
        let mut found = false;
        for _ in 0..POISSON_K {
            let rho = (r2 * (1.0 + 3.0 * rng.next_f64())).sqrt();
            let th = std::f64::consts::TAU * rng.next_f64();
            let c = [s[0] + rho * th.cos(), s[1] + rho * th.sin()];
            if !(c[0] >= lo[0] && c[0] <= hi[0] && c[1] >= lo[1] && c[1] <= hi[1]) {
                continue;
            }
            let ci = (((c[0] - lo[0]) / cs) as usize).min(nx - 1);
            let cj = (((c[1] - lo[1]) / cs) as usize).min(ny - 1);
            if cells[cj * nx + ci] != EMPTY {
                continue;
            }
            let mut ok = true;
            'grid: for j in cj.saturating_sub(2)..=(cj + 2).min(ny - 1) {
                for i in ci.saturating_sub(2)..=(ci + 2).min(nx - 1) {
                    let q = cells[j * nx + i];
                    if q != EMPTY {
                        let p = pts[q as usize];
                        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                        if dx * dx + dy * dy < r2 {
                            ok = false;
                            break 'grid;
                        }
                    }
                }
            }
            if !ok {
                continue;
            }
            let (bi, bj) = bgrid.cell_coords(c);
            'bgrid: for j in bj.saturating_sub(1)..=(bj + 1).min(bgrid.ny - 1) {
                for i in bi.saturating_sub(1)..=(bi + 1).min(bgrid.nx - 1) {
                    for &q in bgrid.cell(i, j) {
                        let p = boundary[q as usize];
                        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                        if dx * dx + dy * dy < r2 {
                            ok = false;
                            break 'bgrid;
                        }
                    }
                }
            }
            if !ok || !domain.contains(c) || domain.near_boundary(c, 0.5 * r) {
                continue;
            }
            cells[cj * nx + ci] = pts.len() as u32;
            active.push((nb + pts.len()) as u32);
            pts.push(c);
            found = true;
            break;
        }
        if !found {
            active.swap_remove(ai);
        }
    }
    pts
}

/// Distance from every point to its nearest other point (uniform grid search, O(N) for
/// quasi-uniform sets; infinite for a single point).  Useful to check particle sets.
pub fn nearest_neighbour_distances(points: &[Point]) -> Vec<f64> {
    if points.is_empty() {
        return Vec::new();
    }
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let area = ((hi[0] - lo[0]) * (hi[1] - lo[1])).max(f64::MIN_POSITIVE);
    let mut h = (area / points.len() as f64).sqrt();
    if !(h > 0.0 && h.is_finite()) {
        h = ((hi[0] - lo[0]).max(hi[1] - lo[1]) / points.len() as f64).max(1e-300);
    }
    let grid = PointGrid::new(points, h);
    (0..points.len())
        .map(|k| grid.nearest_distance(points, k))
        .collect()
}

/// Pairs of mutually visible particles closer than `factor * spacing` of which at least
/// one is a boundary particle: `(i, j, distance)` with `i < j`, sorted by distance.
///
/// A boundary feature smaller than the spacing (two corners closer than `h`, a notch
/// cap or a polygon edge shorter than `h` between corners) puts particles that see
/// each other much closer than the spacing; the integration points near them are then
/// fewer than the particles whose shape functions they must resolve (a locally
/// rank-deficient stiffness), and the boundary stress is meaningless.  Particles on
/// opposite faces of a slit do not see each other and are not reported.
pub fn close_boundary_pairs(
    domain: &Domain,
    set: &ParticleSet,
    spacing: f64,
    factor: f64,
) -> Vec<(usize, usize, f64)> {
    let pts = &set.positions;
    if pts.is_empty() {
        return Vec::new();
    }
    let r = factor * spacing;
    let grid = PointGrid::new(pts, spacing.max(r));
    let mut out = Vec::new();
    for (i, &p) in pts.iter().enumerate() {
        if !set.on_boundary[i] {
            continue;
        }
        let (ci, cj) = grid.cell_coords(p);
        for j in cj.saturating_sub(1)..=(cj + 1).min(grid.ny - 1) {
            for ii in ci.saturating_sub(1)..=(ci + 1).min(grid.nx - 1) {
                for &q in grid.cell(ii, j) {
                    let q = q as usize;
                    if q == i || (set.on_boundary[q] && q < i) {
                        continue;
                    }
                    let d = dist(p, pts[q]);
                    if d < r && domain.segment_visible(p, pts[q]) {
                        out.push((i.min(q), i.max(q), d));
                    }
                }
            }
        }
    }
    out.sort_by(|a, b| a.2.total_cmp(&b.2));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spacings(pts: &[Point]) -> Vec<f64> {
        (0..pts.len())
            .map(|k| dist(pts[k], pts[(k + 1) % pts.len()]))
            .collect()
    }

    #[test]
    fn boundary_particles_keep_the_spacing_whatever_the_vertices() {
        let h = 1.0;
        // A quarter disc of radius 5 whose arc has 48 chords (0.16 h) and
        // one of 7 chords (1.12 h): corners at the centre and the arc ends
        // kept, arc particles between 2h/3 and 1.5h apart.
        for chords in [48, 7] {
            let mut lp = vec![[0.0, 0.0]];
            for k in 0..=chords {
                let t = std::f64::consts::FRAC_PI_2 * k as f64 / chords as f64;
                lp.push([5.0 * t.cos(), 5.0 * t.sin()]);
            }
            let mut out = Vec::new();
            boundary_particles(&lp, &[], h, &mut out);
            for c in [[0.0, 0.0], [5.0, 0.0], lp[chords + 1]] {
                assert!(out.contains(&c), "{chords}: corner {c:?}");
            }
            let d = spacings(&out);
            assert!(
                d.iter().all(|&d| d >= 2.0 / 3.0 * h - 1e-9 && d < 1.5 * h),
                "{chords}: {d:?}"
            );
        }
        // A square of side 4 h: the lattice points of its edges, exactly.
        let sq = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        let mut out = Vec::new();
        boundary_particles(&sq, &[], h, &mut out);
        assert_eq!(out.len(), 16);
        assert!(out
            .iter()
            .all(|p| p[0].fract() == 0.0 && p[1].fract() == 0.0));
        // Merging an input polygon: a 400-gon of radius 5 becomes about 2π·5/h·(1/1.1) vertices.
        let ring: Vec<Point> = (0..400)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 400.0;
                [5.0 * t.cos(), 5.0 * t.sin()]
            })
            .collect();
        let m = merge_close_vertices(&ring, h);
        assert!(m.len() >= 25 && m.len() <= 32, "{}", m.len());
    }
}
