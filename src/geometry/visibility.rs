//! The EFG visibility criterion and related boundary-proximity queries.

use super::{add, cross, dist, scale, sub, Domain, Point};

impl Domain {
    /// Cheap early-out: whether some boundary edge passes strictly closer than `radius`
    /// to `p`.  Only the edge-grid cells overlapping the square `p ± radius` are visited.
    pub fn near_boundary(&self, p: Point, radius: f64) -> bool {
        self.grid.near(p, radius, &self.edges)
    }

    /// Visibility criterion of EFG (Belytschko et al. 1994): whether the straight
    /// segment `a`-`b` stays in the material.
    ///
    /// Returns `false` for non-finite input.  Algorithm, with `L = |b - a|` and the length tolerance `tol = 1e-9 * extent`:
    /// 1. If no boundary edge passes within `L/2 + tol` of the midpoint, the segment is
    ///    visible iff the midpoint is inside the material.
    /// 2. For every boundary edge `c`-`d` registered in grid cells overlapping the
    ///    segment's bounding box, solve `a + t (b - a) = c + u (d - c)`; the segment is
    ///    blocked if `t` is in `(eps, 1 - eps)` (interior of `a`-`b`; `eps` = `tol / L`)
    ///    and `u` is in `[0, 1]` (closed, so passing exactly through a boundary vertex
    ///    blocks conservatively).  Parallel/collinear edges are skipped, and crossings at
    ///    the endpoints (`t` near 0 or 1) are ignored, so boundary particles lying ON an
    ///    edge do not block themselves: two particles on the same straight notch face see
    ///    each other.
    /// 3. Otherwise the segment is blocked iff its midpoint or one of its quarter points
    ///    is outside the material by more than `tol` (i.e. not contained and farther than
    ///    `tol` from the boundary).  This catches segments that run entirely through a
    ///    gap without crossing an edge, e.g. from the upper face of a slit to the point
    ///    directly across on the lower face.
    pub fn segment_visible(&self, a: Point, b: Point) -> bool {
        self.segment_visible_within(a, b, 0.0)
    }

    /// [`Domain::segment_visible`] that lets the segment clip a boundary
    /// corner by up to [`GRAZE`] × the arc resolution: a crossing within
    /// that distance of an edge's end, by a segment passing within it of
    /// that vertex, does not block, and the quarter points may lie that
    /// far outside. The fallback of a point whose visible support is
    /// singular (src/discretization/mls.rs, `shape_row`): at a corner of a
    /// polygonised arc a segment can dip into the void by less than the
    /// polygon's own sagitta, hiding a particle the true arc would not.
    pub fn segment_visible_grazing(&self, a: Point, b: Point) -> bool {
        self.segment_visible_within(a, b, GRAZE * self.resolution())
    }

    fn segment_visible_within(&self, a: Point, b: Point, graze: f64) -> bool {
        let l = dist(a, b);
        let mid = scale(add(a, b), 0.5);
        if !l.is_finite() {
            return false; // non-finite input
        }
        if l == 0.0 {
            return self.contains(a) || self.distance_to_boundary(a) <= self.tol;
        }
        if !self.near_boundary(mid, 0.5 * l + self.tol) {
            return self.contains(mid);
        }
        let r = sub(b, a);
        let eps = self.tol / l;
        let lo = [a[0].min(b[0]) - self.tol, a[1].min(b[1]) - self.tol];
        let hi = [a[0].max(b[0]) + self.tol, a[1].max(b[1]) + self.tol];
        let blocked = self.grid.any_in_box(lo, hi, |e| {
            let (c, d) = self.edges[e];
            let s = sub(d, c);
            let den = cross(r, s);
            let ls = s[0].hypot(s[1]);
            if den.abs() <= 1e-12 * l * ls {
                return false;
            }
            let w = sub(c, a);
            let t = cross(w, s) / den;
            let u = cross(w, r) / den;
            let ueps = 1e-12;
            let crosses = t > eps && t < 1.0 - eps && u >= -ueps && u <= 1.0 + ueps;
            crosses
                && !(graze > 0.0
                    && (near_vertex(a, r, c, u * ls, graze)
                        || near_vertex(a, r, d, (1.0 - u) * ls, graze)))
        });
        if blocked {
            return false;
        }
        for f in [0.25, 0.5, 0.75] {
            let q = add(a, scale(r, f));
            if !self.contains(q) && self.distance_to_boundary(q) > self.tol.max(graze) {
                return false;
            }
        }
        true
    }
}

/// Fraction of the arc resolution by which a grazing segment may clip a
/// boundary corner ([`Domain::segment_visible_grazing`]): 7 µm at 0.7 mm
/// and 20 µm at 2 mm, against the 2 µm dip through the cap's corner that
/// hid the particles of the seed-13 support and the 300 µm of a Kalthoff
/// notch slot. The test is looser than the strict one in one more way: a
/// crossing near *any* vertex is excused, so a segment passing two
/// unrelated vertices within the tolerance is not blocked by either. It is
/// used only for points whose strict support is singular.
pub const GRAZE: f64 = 0.01;

/// Whether the crossing `along` from vertex `v` on its edge is within
/// `graze` of `v` and the segment a + t r passes within `graze` of `v`.
fn near_vertex(a: Point, r: Point, v: Point, along: f64, graze: f64) -> bool {
    if along > graze {
        return false;
    }
    let rr = r[0] * r[0] + r[1] * r[1];
    let t = (((v[0] - a[0]) * r[0] + (v[1] - a[1]) * r[1]) / rr).clamp(0.0, 1.0);
    let p = add(a, scale(r, t));
    dist(p, v) <= graze
}
