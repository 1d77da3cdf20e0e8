//! Cracked particles (Rabczuk & Belytschko 2004): the set of cracked
//! particles, their step-function enrichment, and the visibility their
//! crack segments impose on the other particles' shape functions.
//!
//! ```text
//! u(X) = Σ_I N_I(X) u_I + Σ_{J cracked} N_J(X) S_J(X) q_J,   S_J(X) = sign(n_J · (X − A_J))
//! F    = I + Σ_I u_I ⊗ ∇N_I + Σ_J S_J q_J ⊗ ∇N_J              (S_J is constant on each side)
//! f_q,J = Σ_g w_g S_J(X_g) P_g ∇N_J(X_g)                      (the force on q_J)
//! m_q,J = Σ_g ρ w_g N_J(X_g) S_J² = m_J                       (lumped; no u–q coupling)
//! ```
//! Particles that are not cracked do not see across a crack segment (the
//! visibility criterion, as at notches): their supports stop at the crack,
//! so two sides can separate completely. A cracked particle sees both
//! sides of its own crack; the step function separates its two
//! contributions, u_J + q_J on one side and u_J − q_J on the other. With
//! this, two rigidly separated halves u = ±a are represented exactly
//! (u_I = ±a off the crack, u_J = 0 and q_J = a on it), which is what a
//! traction-free crack needs. A_J is the point of the crack nearest X_J:
//! X_J itself for a segment grown through the particle, the foot of X_J on
//! a pre-crack (the step must jump where the visibility cuts, on the
//! crack, or the points between the crack and X_J's parallel line take
//! the other face's enriched displacement).
//!
//! This first version has pre-cracks only (`[fracture] initial_cracks`): a
//! straight segment; the cracked particles are those within a quarter
//! spacing of it, with the segment's normal. Initiation, growth and
//! cohesion come next (docs/fracture.md).

use std::collections::HashSet;

use crate::discretization::Visibility;

/// The cracked particles of a model.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct CrackSet {
    /// Crack segments (obstacles for the visibility criterion).
    pub segments: Vec<[[f64; 2]; 2]>,
    /// Cracked particles, in increasing index order.
    pub particles: Vec<usize>,
    /// Unit normal of each cracked particle's segment.
    pub normal: Vec<[f64; 2]>,
    /// For every particle, its index in `particles` (u32::MAX: not cracked).
    pub crack_of: Vec<u32>,
    /// Lumped mass of each enriched unknown [kg per unit thickness].
    pub mass: Vec<f64>,
    /// The grown crack each cracked particle belongs to (u32::MAX: a pre-crack).
    pub crack: Vec<u32>,
    /// Mode of each cracked particle (pre-cracks: I).
    pub mode: Vec<super::Mode>,
    /// Time each particle cracked [s] (pre-cracks: 0).
    pub time: Vec<f64>,
    /// Band enrichment: the crack path near each enriched particle, as a
    /// polyline (its vertices), whose side S_J(X) is (empty: the particle's
    /// own straight segment through its anchor with normal n_J).
    pub path: Vec<Vec<[f64; 2]>>,
    /// The point of the crack nearest each enriched particle [m]: its own
    /// position for a segment grown through it, the foot of the particle
    /// on a pre-crack; a particle's own segment passes through it.
    pub anchor: Vec<[f64; 2]>,
    /// Length of crack surface each enriched unknown carries in the
    /// cohesive law [m]: h for a particle's own segment, ∫_Γ N_J dΓ over
    /// its path with band enrichment (the lumped quadrature of the
    /// cohesive work, so that Σ_J of it is the length of the crack).
    pub length: Vec<f64>,
    /// Mass coupling d_J = m_J⁺ − m_J⁻ between u_J and q_J [kg per unit
    /// thickness]: 0 for a particle's own segment (no u–q coupling); with
    /// band enrichment the lumped mass of each side of the crack in J's
    /// support, so that the two sides' fields u_J ± q_J carry the masses
    /// m_J^± of their sides (see `Own::coupling`).
    pub coupling: Vec<f64>,
    /// Band enrichment: the step still follows the tip's straight
    /// continuation (the tip is inside the support); it takes the grown
    /// path when the tip leaves.
    pub provisional: Vec<bool>,
}

impl CrackSet {
    /// The cracked particles of `segments`: every particle within
    /// `0.25 h` of a segment, with that segment's normal, anchored at the
    /// segment's point nearest it: its step S_J jumps on the pre-crack's
    /// line, not on the parallel line through X_J (up to h/4 away), which
    /// would give the integration points between the two lines the other
    /// face's enriched displacement while the visibility puts them on
    /// their own face ([`CrackSet::side`], docs/fracture.md).
    pub fn from_segments(particles: &[[f64; 2]], segments: &[[[f64; 2]; 2]], h: f64) -> Self {
        let mut crack_of = vec![u32::MAX; particles.len()];
        let mut list = Vec::new();
        let mut normal = Vec::new();
        let mut anchor = Vec::new();
        for (i, x) in particles.iter().enumerate() {
            for s in segments {
                if distance_to_segment(*x, s) <= 0.25 * h {
                    let d = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
                    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
                    crack_of[i] = list.len() as u32;
                    list.push(i);
                    normal.push([d[1] / l, -d[0] / l]);
                    anchor.push(nearest_on_segment(*x, s));
                    break;
                }
            }
        }
        let n = list.len();
        CrackSet {
            segments: segments.to_vec(),
            particles: list,
            normal,
            crack_of,
            mass: Vec::new(),
            crack: vec![u32::MAX; n],
            mode: vec![super::Mode::I; n],
            time: vec![0.0; n],
            path: vec![Vec::new(); n],
            anchor,
            length: vec![h; n],
            coupling: vec![0.0; n],
            provisional: vec![false; n],
        }
    }

    /// Cracks particle `i` during the run, with unit normal `normal`,
    /// enriched mass `mass`, for grown crack `crack`; `obstacle` (the piece
    /// of the crack path from the previous cracked particle, or the notch
    /// tip, to this one) joins the visibility segments. The caller rebuilds
    /// the shape rows the obstacle cuts ([`crate::discretization::mls::rebuild_rows`]).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        i: usize,
        normal: [f64; 2],
        mass: f64,
        crack: u32,
        mode: super::Mode,
        time: f64,
        obstacle: Option<[[f64; 2]; 2]>,
        own: Own,
    ) {
        if let Some(s) = obstacle {
            self.segments.push(s);
        }
        self.path.push(own.path);
        self.anchor.push(own.anchor);
        self.length.push(own.length);
        self.coupling.push(own.coupling);
        self.provisional.push(own.provisional);
        self.crack_of[i] = self.particles.len() as u32;
        self.particles.push(i);
        self.normal.push(normal);
        self.mass.push(mass);
        self.crack.push(crack);
        self.mode.push(mode);
        self.time.push(time);
    }

    /// Number of cracked particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// True when no particle is cracked.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// S_J(X) for the cracked particle of index `c`: the side of its own
    /// segment, the line through its anchor A_J with normal n_J, or with
    /// band enrichment the side of the crack path ([`polyline_side`]).
    /// A_J is X_J for a particle cracked during a run (its segment passes
    /// through it) and the nearest point of the pre-crack for a
    /// pre-cracked one; `_xj`, the particle's position X_J, is therefore
    /// not what the step is measured from.
    #[inline]
    pub fn side(&self, c: usize, _xj: [f64; 2], x: [f64; 2]) -> f64 {
        if !self.path[c].is_empty() {
            return polyline_side(&self.path[c], x);
        }
        let n = self.normal[c];
        let a = self.anchor[c];
        if n[0] * (x[0] - a[0]) + n[1] * (x[1] - a[1]) >= 0.0 {
            1.0
        } else {
            -1.0
        }
    }
}

/// What an enriched unknown carries besides its particle: the crack path
/// its step function follows (empty: its own segment), the nearest point of
/// the crack and its cohesive length ([`CrackSet::path`], `anchor`, `length`).
#[derive(Debug, Clone)]
pub struct Own {
    /// Polyline vertices (empty: the particle's own segment).
    pub path: Vec<[f64; 2]>,
    /// The nearest point of the crack [m].
    pub anchor: [f64; 2],
    /// Cohesive length [m].
    pub length: f64,
    /// u–q mass coupling d_J = m_J⁺ − m_J⁻ [kg per unit thickness]: the
    /// kinetic energy of the pair is ½ m_J (|u̇_J|² + |q̇_J|²) + d_J u̇_J·q̇_J
    /// = ½ m⁺ |u̇_J + q̇_J|² + ½ m⁻ |u̇_J − q̇_J|², the side-lumped mass of
    /// the two fields u_J ± q_J (the phantom-node lumping). Without it
    /// (d = 0) a particle whose support the crack barely cuts has, in the
    /// mode u̇_J + q̇_J of its large side, the mass m_J/2 instead of m⁺ ≈ m_J:
    /// a frequency √2 above the uncut one, beyond the explicit step.
    pub coupling: f64,
    /// The step still follows the tip's straight continuation
    /// ([`CrackSet::provisional`]).
    pub provisional: bool,
}

/// The side of the polyline `v` (vertices v_0 … v_n, n ≥ 1) that `x` is on:
/// +1 on the side of the normal n = (d_y, −d_x)/|d| of the nearest piece
/// d = v_{i+1} − v_i, −1 on the other. The nearest piece is the one of
/// least distance; at a shared vertex the normal is the mean of the two
/// pieces' normals (the pseudo-normal, which makes the sign agree with the
/// side for every x near a kink), and the end pieces are taken as rays
/// (their lines beyond the ends), so the sign is defined in the whole
/// support.
pub fn polyline_side(v: &[[f64; 2]], x: [f64; 2]) -> f64 {
    let normal = |i: usize| {
        let d = [v[i + 1][0] - v[i][0], v[i + 1][1] - v[i][1]];
        let l = d[0].hypot(d[1]).max(f64::MIN_POSITIVE);
        [d[1] / l, -d[0] / l]
    };
    let last = v.len() - 2;
    let (mut best, mut piece, mut at) = (f64::INFINITY, 0, 0.5);
    for i in 0..=last {
        let d = [v[i + 1][0] - v[i][0], v[i + 1][1] - v[i][1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let mut t = if l2 > 0.0 {
            ((x[0] - v[i][0]) * d[0] + (x[1] - v[i][1]) * d[1]) / l2
        } else {
            0.0
        };
        // The end pieces extend as rays beyond the ends.
        let lo = if i == 0 { f64::NEG_INFINITY } else { 0.0 };
        let hi = if i == last { f64::INFINITY } else { 1.0 };
        t = t.clamp(lo, hi);
        let q = [v[i][0] + t * d[0], v[i][1] + t * d[1]];
        let dist = (x[0] - q[0]).powi(2) + (x[1] - q[1]).powi(2);
        if dist < best {
            (best, piece, at) = (dist, i, t);
        }
    }
    let mut n = normal(piece);
    // At an inner vertex: the pseudo-normal of the two pieces.
    let vertex = if at <= 0.0 && piece > 0 {
        Some(piece - 1)
    } else if at >= 1.0 && piece < last {
        Some(piece + 1)
    } else {
        None
    };
    let origin = if at >= 1.0 { v[piece + 1] } else { v[piece] };
    if let Some(o) = vertex {
        let m = normal(o);
        n = [n[0] + m[0], n[1] + m[1]];
    }
    if n[0] * (x[0] - origin[0]) + n[1] * (x[1] - origin[1]) >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// The point of the segment s nearest p.
pub fn nearest_on_segment(p: [f64; 2], s: &[[f64; 2]; 2]) -> [f64; 2] {
    let d = [s[1][0] - s[0][0], s[1][1] - s[0][1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = if l2 > 0.0 {
        (((p[0] - s[0][0]) * d[0] + (p[1] - s[0][1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [s[0][0] + t * d[0], s[0][1] + t * d[1]]
}

/// Distance from p to the segment s.
pub fn distance_to_segment(p: [f64; 2], s: &[[f64; 2]; 2]) -> f64 {
    let q = nearest_on_segment(p, s);
    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
}

/// True when the open segments a–b and c–d cross.
fn crosses(a: [f64; 2], b: [f64; 2], s: &[[f64; 2]; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (c, d) = (s[0], s[1]);
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// The body's visibility plus the crack segments: a particle that is not
/// cracked does not influence points across a crack.
pub struct CrackVisibility<'a> {
    /// The body's own visibility (notches, holes).
    pub inner: &'a dyn Visibility,
    /// The crack segments.
    pub segments: &'a [[[f64; 2]; 2]],
    /// Positions of the cracked particles (exact bit patterns).
    pub cracked: HashSet<(u64, u64)>,
}

impl<'a> CrackVisibility<'a> {
    /// Visibility for `set` over the body's `inner` visibility.
    pub fn new(inner: &'a dyn Visibility, set: &'a CrackSet, particles: &[[f64; 2]]) -> Self {
        CrackVisibility {
            inner,
            segments: &set.segments,
            cracked: set
                .particles
                .iter()
                .map(|&i| (particles[i][0].to_bits(), particles[i][1].to_bits()))
                .collect(),
        }
    }
}

impl Visibility for CrackVisibility<'_> {
    fn near_boundary(&self, x: [f64; 2], radius: f64) -> bool {
        self.inner.near_boundary(x, radius)
            || self
                .segments
                .iter()
                .any(|s| distance_to_segment(x, s) <= radius)
    }
    fn visible(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.inner.visible(a, b) && self.crack_lets_through(a, b)
    }
    /// The body's grazing test; the cracks block as always.
    fn visible_grazing(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.inner.visible_grazing(a, b) && self.crack_lets_through(a, b)
    }
}

impl CrackVisibility<'_> {
    /// Whether no crack segment blocks a–b (b is the particle: a cracked
    /// particle sees both sides of its crack).
    fn crack_lets_through(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        if self.cracked.contains(&(b[0].to_bits(), b[1].to_bits())) {
            return true;
        }
        !self.segments.iter().any(|s| crosses(a, b, s))
    }
}

#[cfg(test)]
mod tests {
    use super::polyline_side;

    /// The side of a kinked path: away from the kink it is the side of the
    /// nearest piece's line; near the kink's vertex, on either side, the
    /// pseudo-normal gives the side the point is on (a point inside the
    /// convex corner is closest to the vertex); beyond the ends, the side
    /// of the end pieces' lines (rays).
    #[test]
    fn polyline_side_of_a_kinked_path() {
        // (0,0) → (1,0) → (2,1): normal (d_y, −d_x) points to −y first.
        let v = [[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]];
        assert_eq!(polyline_side(&v, [0.5, -0.1]), 1.0);
        assert_eq!(polyline_side(&v, [0.5, 0.1]), -1.0);
        // Beside the second piece.
        assert_eq!(polyline_side(&v, [1.6, 0.4]), 1.0);
        assert_eq!(polyline_side(&v, [1.4, 0.6]), -1.0);
        // Near the vertex: below-right (outside the corner) and above-left
        // (inside it), where the nearest point is the vertex itself.
        assert_eq!(polyline_side(&v, [1.1, -0.05]), 1.0);
        assert_eq!(polyline_side(&v, [0.95, 0.1]), -1.0);
        assert_eq!(polyline_side(&v, [1.0 + 1e-3, -1e-3]), 1.0);
        // Beyond the ends: the rays.
        assert_eq!(polyline_side(&v, [-3.0, 0.2]), -1.0);
        assert_eq!(polyline_side(&v, [-3.0, -0.2]), 1.0);
        assert_eq!(polyline_side(&v, [5.0, 3.5]), 1.0);
        assert_eq!(polyline_side(&v, [5.0, 4.5]), -1.0);
    }
}
