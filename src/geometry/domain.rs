//! The material domain: outer polygon minus notches minus holes.

use super::grid::EdgeGrid;
use super::{
    add, cross, dist, norm, point_in_polygon, point_segment_distance, scale, segments_intersect,
    signed_area, sub, GeometryError, Item, Point,
};
use std::collections::HashMap;
use std::f64::consts::PI;

/// A slit cut into the plate.
///
/// With `r = width / 2` the notch is the set of points within distance `r` of the axis
/// segment from `start` to `start + (length - r) * direction` (a *stadium*: two straight
/// faces at distance `r` from the axis and round caps of radius `r`; the apex of the tip
/// cap is at distance `length` from `start`).  The cap at `start` usually lies outside the
/// plate and is cut away.  Requires `length > width / 2`.
///
/// In the [`Domain`] the caps are replaced by inscribed polygons with
/// `max(ceil(pi r / resolution), 4)` chords each (rounded up to even), so the apex and both face ends are
/// exact vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct Notch {
    /// Start point of the notch axis (typically on the plate edge).
    pub start: Point,
    /// Unit direction of the notch axis (normalised by [`Notch::new`] and by [`Domain::new`]).
    pub direction: Point,
    /// Distance from `start` to the apex of the round tip.
    pub length: f64,
    /// Full width of the slit (twice the tip radius).
    pub width: f64,
}

impl Notch {
    /// Creates a notch, normalising `direction` (a zero direction is kept as is and
    /// rejected later by [`Domain::new`]).
    pub fn new(start: Point, direction: Point, length: f64, width: f64) -> Notch {
        let n = norm(direction);
        let direction = if n > 0.0 && n.is_finite() {
            scale(direction, 1.0 / n)
        } else {
            direction
        };
        Notch {
            start,
            direction,
            length,
            width,
        }
    }

    /// The apex of the tip, `start + length * direction`.
    pub fn apex(&self) -> Point {
        add(self.start, scale(self.direction, self.length))
    }

    /// Counter-clockwise inscribed polygon of the stadium (caps with `m` chords each).
    fn polygon(&self, resolution: f64) -> Vec<Point> {
        let r = 0.5 * self.width;
        let d = self.direction;
        let n = [-d[1], d[0]];
        let e = add(self.start, scale(d, self.length - r));
        let m = ((PI * r / resolution).ceil() as usize).clamp(4, 100_000);
        let m = m + m % 2; // even, so that the apex is a vertex
        let mut v = Vec::with_capacity(2 * m + 2);
        let cap = |c: Point, theta: f64| {
            add(c, add(scale(d, r * theta.cos()), scale(n, r * theta.sin())))
        };
        for k in 0..=m {
            let th = -0.5 * PI + PI * k as f64 / m as f64;
            v.push(match k {
                0 => sub(e, scale(n, r)),
                _ if 2 * k == m => add(e, scale(d, r)),
                _ if k == m => add(e, scale(n, r)),
                _ => cap(e, th),
            });
        }
        for k in 0..=m {
            let th = 0.5 * PI + PI * k as f64 / m as f64;
            v.push(match k {
                0 => add(self.start, scale(n, r)),
                _ if k == m => sub(self.start, scale(n, r)),
                _ => cap(self.start, th),
            });
        }
        v
    }
}

/// A hole cut out of the plate.
#[derive(Debug, Clone, PartialEq)]
pub enum Hole {
    /// Circular hole, discretised as an inscribed regular polygon with
    /// `max(ceil(2 pi radius / resolution), 12)` vertices.
    Circle {
        /// Centre of the circle.
        center: Point,
        /// Radius of the circle.
        radius: f64,
    },
    /// Polygonal hole (simple polygon, any orientation).
    Polygon {
        /// Vertices of the polygon.
        vertices: Vec<Point>,
    },
}

/// The material region: a simple outer polygon minus notches minus holes, in its
/// polygonal (discretised-arc) representation.
///
/// **Representation.** All queries ([`contains`](Domain::contains),
/// [`distance_to_boundary`](Domain::distance_to_boundary), [`area`](Domain::area),
/// visibility) refer to the same polygonal region bounded by
/// [`boundary_loops`](Domain::boundary_loops): circle holes and notch caps are replaced
/// by inscribed polygons whose chords are at most `resolution` long (with a minimum chord
/// count), so the region differs from the exact one only by the circular segments between
/// arcs and chords (sagitta `s = R (1 - cos(pi/n))`, e.g. `< resolution^2 / (8 R)`).
///
/// **Boundary assembly.** The edges of the outer polygon, of every notch stadium and of
/// every hole polygon are split at all their mutual intersections (intersection points are
/// computed once and shared, with snapping to existing vertices, so the pieces join
/// bit-exactly).  A piece is kept if its midpoint lies on the material boundary: outer
/// pieces outside every notch/hole, notch pieces inside the outer polygon and outside
/// all other notches/holes, hole pieces outside every notch.  Outer pieces keep the
/// counter-clockwise orientation, notch and hole pieces are reversed (material on the
/// left), and pieces are chained end-to-start into closed loops.  Loops are sorted by
/// decreasing signed area, so the outer loop (CCW, with the notches cut in) comes first
/// and hole loops (CW) follow.  A notch face exactly collinear with an outer edge is not
/// supported.
///
/// **Acceleration.** The loop edges are binned in a uniform grid of cell size
/// `h = clamp(resolution, extent/1024, extent/16)`; see the query methods.
#[derive(Debug, Clone)]
pub struct Domain {
    outer: Vec<Point>,
    notches: Vec<Notch>,
    holes: Vec<Hole>,
    resolution: f64,
    loops: Vec<Vec<Point>>,
    pub(crate) edges: Vec<(Point, Point)>,
    pub(crate) grid: EdgeGrid,
    area: f64,
    bbox: (Point, Point),
    pub(crate) tol: f64,
}

fn finite(p: Point) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

fn bbox_of(pts: &[Point]) -> (Point, Point) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn boxes_overlap(a: &(Point, Point), b: &(Point, Point)) -> bool {
    a.0[0] <= b.1[0] && b.0[0] <= a.1[0] && a.0[1] <= b.1[1] && b.0[1] <= a.1[1]
}

fn poly_edges(poly: &[Point]) -> impl Iterator<Item = (Point, Point)> + '_ {
    (0..poly.len()).map(move |k| (poly[k], poly[(k + 1) % poly.len()]))
}

fn distance_to_polygon(p: Point, poly: &[Point]) -> f64 {
    poly_edges(poly)
        .map(|(a, b)| point_segment_distance(p, a, b))
        .fold(f64::INFINITY, f64::min)
}

/// Validates a simple polygon and returns it counter-clockwise without repeated vertices.
fn validate_polygon(item: Item, verts: &[Point]) -> Result<Vec<Point>, GeometryError> {
    if verts.iter().any(|&p| !finite(p)) {
        return Err(GeometryError::NonFinite { item });
    }
    let mut v: Vec<Point> = Vec::with_capacity(verts.len());
    for &p in verts {
        if v.last() != Some(&p) {
            v.push(p);
        }
    }
    while v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    if v.len() < 3 {
        return Err(GeometryError::TooFewVertices {
            item,
            count: v.len(),
        });
    }
    let (lo, hi) = bbox_of(&v);
    let ext = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let a = signed_area(&v);
    if a.is_nan() || a.abs() <= 1e-12 * ext * ext {
        return Err(GeometryError::DegenerateArea {
            item,
            area: a.abs(),
        });
    }
    let n = v.len();
    for i in 0..n {
        for j in (i + 1)..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let (p0, p1) = (v[i], v[(i + 1) % n]);
            let (q0, q1) = (v[j], v[(j + 1) % n]);
            if adjacent {
                // Adjacent edges may only share their common vertex: reject folding back.
                let (s, o, t) = if j == i + 1 {
                    (p0, p1, q1)
                } else {
                    (q0, q1, p1)
                };
                let c = cross(sub(o, s), sub(t, o));
                if c == 0.0 && super::dot(sub(o, s), sub(t, o)) < 0.0 {
                    return Err(GeometryError::SelfIntersecting {
                        item,
                        edges: (i, j),
                    });
                }
                continue;
            }
            if segments_intersect(p0, p1, q0, q1) {
                return Err(GeometryError::SelfIntersecting {
                    item,
                    edges: (i, j),
                });
            }
        }
    }
    if a < 0.0 {
        v.reverse();
    }
    Ok(v)
}

/// A validated polygon with the vertices closer than `resolution` merged
/// ([`super::particles::merge_close_vertices`]: corners kept), so that a densely
/// sampled curve is represented at the same resolution as a circle hole; the polygon
/// as given if the merged one would not be simple.
fn merged(item: Item, v: Vec<Point>, resolution: f64) -> Vec<Point> {
    let m = super::particles::merge_close_vertices(&v, resolution);
    if m.len() == v.len() {
        return v;
    }
    match validate_polygon(item, &m) {
        Ok(m) => m,
        Err(_) => v,
    }
}

#[inline]
fn key(p: Point) -> (u64, u64) {
    ((p[0] + 0.0).to_bits(), (p[1] + 0.0).to_bits())
}

/// Splits the edges of `shapes` at their mutual intersections.  `pairs` lists the shape
/// pairs to intersect.  Returns, per shape and edge, the sorted split points.
fn split_edges(shapes: &[Vec<Point>], pairs: &[(usize, usize)]) -> Vec<Vec<Vec<(f64, Point)>>> {
    let mut splits: Vec<Vec<Vec<(f64, Point)>>> =
        shapes.iter().map(|s| vec![Vec::new(); s.len()]).collect();
    const EPS: f64 = 1e-12;
    for &(sa, sb) in pairs {
        let (a, b) = (&shapes[sa], &shapes[sb]);
        for ia in 0..a.len() {
            let (p0, p1) = (a[ia], a[(ia + 1) % a.len()]);
            let ba = bbox_of(&[p0, p1]);
            for ib in 0..b.len() {
                let (q0, q1) = (b[ib], b[(ib + 1) % b.len()]);
                if !boxes_overlap(&ba, &bbox_of(&[q0, q1])) {
                    continue;
                }
                let r = sub(p1, p0);
                let s = sub(q1, q0);
                let den = cross(r, s);
                if den.abs() <= 1e-14 * norm(r) * norm(s) {
                    continue; // parallel (collinear overlaps are not supported)
                }
                let w = sub(q0, p0);
                let t = cross(w, s) / den;
                let u = cross(w, r) / den;
                if !(-EPS..=1.0 + EPS).contains(&t) || !(-EPS..=1.0 + EPS).contains(&u) {
                    continue;
                }
                let x = if u <= EPS {
                    q0
                } else if u >= 1.0 - EPS {
                    q1
                } else if t <= EPS {
                    p0
                } else if t >= 1.0 - EPS {
                    p1
                } else {
                    add(p0, scale(r, t))
                };
                if t > EPS && t < 1.0 - EPS && x != p0 && x != p1 {
                    splits[sa][ia].push((t, x));
                }
                if u > EPS && u < 1.0 - EPS && x != q0 && x != q1 {
                    splits[sb][ib].push((u, x));
                }
            }
        }
    }
    for s in splits.iter_mut() {
        for e in s.iter_mut() {
            e.sort_by(|x, y| x.0.total_cmp(&y.0));
            e.dedup_by(|x, y| x.1 == y.1);
        }
    }
    splits
}

impl Domain {
    /// Builds and validates a domain.
    ///
    /// * `outer`: simple polygon, any orientation (stored counter-clockwise);
    /// * `notches`, `holes`: removed from the outer polygon;
    /// * `resolution`: target chord length for arcs (callers pass the particle spacing).
    ///
    /// Errors: fewer than 3 vertices, zero area, self-intersection or non-finite
    /// coordinates of a polygon; notch with `length <= width/2`, `width <= 0` or zero
    /// direction; notch whose start is outside the outer polygon by more than `width`, or
    /// whose apex is outside; hole not strictly inside the outer polygon; holes
    /// overlapping or touching each other; non-positive resolution; boundary loops that
    /// cannot be assembled.
    pub fn new(
        outer: Vec<Point>,
        notches: Vec<Notch>,
        holes: Vec<Hole>,
        resolution: f64,
    ) -> Result<Domain, GeometryError> {
        if !(resolution > 0.0 && resolution.is_finite()) {
            return Err(GeometryError::InvalidResolution { value: resolution });
        }
        let outer = merged(
            Item::Outer,
            validate_polygon(Item::Outer, &outer)?,
            resolution,
        );
        let (olo, ohi) = bbox_of(&outer);
        let extent = (ohi[0] - olo[0]).max(ohi[1] - olo[1]);
        let mut shapes: Vec<Vec<Point>> = vec![outer.clone()];
        let mut notches_n = Vec::with_capacity(notches.len());
        for (i, n) in notches.iter().enumerate() {
            if !(finite(n.start)
                && finite(n.direction)
                && n.length.is_finite()
                && n.width.is_finite())
            {
                return Err(GeometryError::NonFinite {
                    item: Item::Notch(i),
                });
            }
            let inv = |detail: &str| GeometryError::InvalidNotch {
                index: i,
                detail: detail.to_string(),
            };
            if n.width <= 0.0 {
                return Err(inv("width must be positive"));
            }
            if n.length <= 0.0 {
                return Err(inv("length must be positive"));
            }
            if n.length <= 0.5 * n.width {
                return Err(inv("length must exceed width/2"));
            }
            if norm(n.direction) == 0.0 {
                return Err(inv("zero direction"));
            }
            let n = Notch::new(n.start, n.direction, n.length, n.width);
            if !point_in_polygon(n.start, &outer) && distance_to_polygon(n.start, &outer) > n.width
            {
                return Err(GeometryError::NotchOutside {
                    index: i,
                    detail: format!(
                        "start {:?} is farther than the width from the outer polygon",
                        n.start
                    ),
                });
            }
            if !point_in_polygon(n.apex(), &outer) {
                return Err(GeometryError::NotchOutside {
                    index: i,
                    detail: format!("apex {:?} is outside the outer polygon", n.apex()),
                });
            }
            shapes.push(n.polygon(resolution));
            notches_n.push(n);
        }
        let nn = notches_n.len();
        for (i, h) in holes.iter().enumerate() {
            let poly = match h {
                Hole::Circle { center, radius } => {
                    if !(finite(*center) && radius.is_finite()) {
                        return Err(GeometryError::NonFinite {
                            item: Item::Hole(i),
                        });
                    }
                    if *radius <= 0.0 {
                        return Err(GeometryError::InvalidHole {
                            index: i,
                            detail: "radius must be positive".into(),
                        });
                    }
                    if !point_in_polygon(*center, &outer)
                        || distance_to_polygon(*center, &outer) <= *radius
                    {
                        return Err(GeometryError::HoleOutside {
                            index: i,
                            detail: "circle reaches the outer boundary".into(),
                        });
                    }
                    let m = ((2.0 * PI * radius / resolution).ceil() as usize).clamp(12, 1_000_000);
                    (0..m)
                        .map(|k| {
                            let th = 2.0 * PI * k as f64 / m as f64;
                            [center[0] + radius * th.cos(), center[1] + radius * th.sin()]
                        })
                        .collect()
                }
                Hole::Polygon { vertices } => {
                    let v = merged(
                        Item::Hole(i),
                        validate_polygon(Item::Hole(i), vertices)?,
                        resolution,
                    );
                    for &p in &v {
                        if !point_in_polygon(p, &outer) || distance_to_polygon(p, &outer) == 0.0 {
                            return Err(GeometryError::HoleOutside {
                                index: i,
                                detail: format!("vertex {p:?} is not strictly inside"),
                            });
                        }
                    }
                    for (a, b) in poly_edges(&v) {
                        if poly_edges(&outer).any(|(c, d)| segments_intersect(a, b, c, d)) {
                            return Err(GeometryError::HoleOutside {
                                index: i,
                                detail: "an edge crosses the outer polygon".into(),
                            });
                        }
                    }
                    v
                }
            };
            shapes.push(poly);
        }
        // Pairwise overlap of holes (exact circles, polygons as given).
        for i in 0..holes.len() {
            for j in (i + 1)..holes.len() {
                let overlap = match (&holes[i], &holes[j]) {
                    (
                        Hole::Circle {
                            center: c1,
                            radius: r1,
                        },
                        Hole::Circle {
                            center: c2,
                            radius: r2,
                        },
                    ) => dist(*c1, *c2) <= r1 + r2,
                    (Hole::Circle { center, radius }, Hole::Polygon { .. })
                    | (Hole::Polygon { .. }, Hole::Circle { center, radius }) => {
                        let poly = if matches!(holes[i], Hole::Polygon { .. }) {
                            &shapes[1 + nn + i]
                        } else {
                            &shapes[1 + nn + j]
                        };
                        point_in_polygon(*center, poly)
                            || distance_to_polygon(*center, poly) <= *radius
                    }
                    (Hole::Polygon { .. }, Hole::Polygon { .. }) => {
                        let (a, b) = (&shapes[1 + nn + i], &shapes[1 + nn + j]);
                        point_in_polygon(a[0], b)
                            || point_in_polygon(b[0], a)
                            || poly_edges(a).any(|(p, q)| {
                                poly_edges(b).any(|(r, s)| segments_intersect(p, q, r, s))
                            })
                    }
                };
                if overlap {
                    return Err(GeometryError::HolesOverlap {
                        first: i,
                        second: j,
                    });
                }
            }
        }
        let loops = assemble_loops(&shapes, nn)?;
        let edges: Vec<(Point, Point)> = loops.iter().flat_map(|l| poly_edges(l)).collect();
        let all: Vec<Point> = loops.iter().flatten().copied().collect();
        let bbox = bbox_of(&all);
        let ext = (bbox.1[0] - bbox.0[0]).max(bbox.1[1] - bbox.0[1]);
        let h = resolution.clamp(ext / 1024.0, ext / 16.0);
        let grid = EdgeGrid::new(&edges, bbox.0, bbox.1, h);
        let area = loops.iter().map(|l| signed_area(l)).sum();
        Ok(Domain {
            outer,
            notches: notches_n,
            holes,
            resolution,
            loops,
            edges,
            grid,
            area,
            bbox,
            tol: 1e-9 * extent,
        })
    }

    /// The outer polygon (counter-clockwise).
    pub fn outer(&self) -> &[Point] {
        &self.outer
    }

    /// The notches (directions normalised).
    pub fn notches(&self) -> &[Notch] {
        &self.notches
    }

    /// The holes as given.
    pub fn holes(&self) -> &[Hole] {
        &self.holes
    }

    /// The arc resolution given to [`Domain::new`].
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Whether `p` lies inside the material (even-odd rule over all boundary loops,
    /// accelerated by the edge grid: O(1) away from the boundary).  The result for points
    /// exactly on the boundary is unspecified.
    pub fn contains(&self, p: Point) -> bool {
        self.grid.contains(p, &self.edges)
    }

    /// Unsigned distance from `p` to the nearest boundary edge (outer edges, notch faces
    /// and caps, hole edges) of the polygonal representation.
    pub fn distance_to_boundary(&self, p: Point) -> f64 {
        self.grid.distance(p, &self.edges)
    }

    /// Area of the material, `sum over loops of 1/2 sum_k (x_k y_{k+1} - x_{k+1} y_k)`
    /// (hole loops are clockwise and count negatively).  Exact for the polygonal
    /// representation, i.e. exact up to the arc discretisation (circle holes and notch
    /// caps are inscribed polygons, so the area is slightly *larger* than the exact one).
    pub fn area(&self) -> f64 {
        self.area
    }

    /// Appends every boundary edge registered in an edge-grid cell that overlaps the box
    /// `[lo, hi]` (a superset of the edges meeting the box), each once.
    pub fn edges_in_box(&self, lo: Point, hi: Point, out: &mut Vec<(Point, Point)>) {
        let mut ids: Vec<usize> = Vec::new();
        self.grid.any_in_box(lo, hi, |e| {
            ids.push(e);
            false
        });
        ids.sort_unstable();
        ids.dedup();
        out.extend(ids.into_iter().map(|e| self.edges[e]));
    }

    /// Axis-aligned bounding box `(lower_left, upper_right)` of the material boundary.
    pub fn bounding_box(&self) -> (Point, Point) {
        self.bbox
    }

    /// The material boundary as closed polylines (last vertex joins the first): the outer
    /// loop counter-clockwise with the notches cut in first, hole loops clockwise after,
    /// arcs discretised at `resolution`.  The material is always on the left.
    pub fn boundary_loops(&self) -> &[Vec<Point>] {
        &self.loops
    }
}

/// Splits, classifies, orients and chains the shape edges (see [`Domain`]).
/// `shapes[0]` is the outer polygon, `shapes[1..=nn]` the notches, the rest the holes
/// (all counter-clockwise).
fn assemble_loops(shapes: &[Vec<Point>], nn: usize) -> Result<Vec<Vec<Point>>, GeometryError> {
    let boxes: Vec<(Point, Point)> = shapes.iter().map(|s| bbox_of(s)).collect();
    let mut pairs = Vec::new();
    for a in 1..=nn {
        for b in 0..shapes.len() {
            if b != a && !(b >= 1 && b <= nn && b < a) && boxes_overlap(&boxes[a], &boxes[b]) {
                pairs.push((a, b));
            }
        }
    }
    let splits = split_edges(shapes, &pairs);
    let inside =
        |s: usize, p: Point| boxes_overlap(&boxes[s], &(p, p)) && point_in_polygon(p, &shapes[s]);
    let mut pieces: Vec<(Point, Point)> = Vec::new();
    for (si, shape) in shapes.iter().enumerate() {
        for (ei, sp) in splits[si].iter().enumerate() {
            let mut pts = vec![shape[ei]];
            pts.extend(sp.iter().map(|x| x.1));
            pts.push(shape[(ei + 1) % shape.len()]);
            for w in pts.windows(2) {
                let (a, b) = (w[0], w[1]);
                if a == b {
                    continue;
                }
                let m = scale(add(a, b), 0.5);
                let keep = if si == 0 {
                    !(1..shapes.len()).any(|s| inside(s, m))
                } else if si <= nn {
                    inside(0, m) && !(1..shapes.len()).any(|s| s != si && inside(s, m))
                } else {
                    !(1..=nn).any(|s| inside(s, m))
                };
                if keep {
                    pieces.push(if si == 0 { (a, b) } else { (b, a) });
                }
            }
        }
    }
    let mut by_start: HashMap<(u64, u64), Vec<usize>> = HashMap::new();
    for (k, p) in pieces.iter().enumerate() {
        by_start.entry(key(p.0)).or_default().push(k);
    }
    let mut used = vec![false; pieces.len()];
    let mut loops: Vec<Vec<Point>> = Vec::new();
    for s in 0..pieces.len() {
        if used[s] {
            continue;
        }
        let start = key(pieces[s].0);
        let mut lp = Vec::new();
        let mut cur = s;
        loop {
            used[cur] = true;
            lp.push(pieces[cur].0);
            let end = key(pieces[cur].1);
            if end == start {
                break;
            }
            let next = by_start
                .get(&end)
                .and_then(|v| v.iter().copied().find(|&k| !used[k]));
            match next {
                Some(k) => cur = k,
                None => {
                    return Err(GeometryError::DegenerateBoundary {
                        detail: format!("boundary open at {:?}", pieces[cur].1),
                    })
                }
            }
        }
        if lp.len() >= 3 {
            loops.push(lp);
        }
    }
    if loops.is_empty() {
        return Err(GeometryError::DegenerateBoundary {
            detail: "no material left".into(),
        });
    }
    loops.sort_by(|a, b| signed_area(b).total_cmp(&signed_area(a)));
    Ok(loops)
}
