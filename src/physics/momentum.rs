//! The momentum weak form in the total Lagrangian setting.
//!
//! ```text
//! ∫Ω₀ ρ₀ δu·ü dV + ∫Ω₀ P : ∇₀δu dV = ∫Γt δu·t̄ dA
//! f_int,I = Σ_g w_g P(F_g) ∇₀N_I(X_g),   F_g = I + Σ_I u_I ⊗ ∇₀N_I(X_g)
//! ```
//! The force is computed in two deterministic parallel passes: (1) the
//! stress at every integration point, (2) a gather per particle over the
//! integration points in its support, in a fixed order. No scatter, so no
//! atomics and results independent of the thread count.

use rayon::prelude::*;

use crate::discretization::{GradientCorrection, IntegrationRule, ShapeTable};
use crate::material::{Material, MaterialError, PointInput, PointOutput, Tensor2};

/// Particle → integration points map for the gather: for particle I the
/// entries `start[I]..start[I+1]` give the integration point `g`, the entry
/// `e` of the shape table (so N_I(X_g) = shapes.n[e]) and w_g ∇N_I(X_g).
#[derive(Debug, Clone, Default)]
pub struct Transpose {
    /// Offsets per particle.
    pub start: Vec<usize>,
    /// Integration point index.
    pub point: Vec<u32>,
    /// Entry in the shape table.
    pub entry: Vec<u32>,
    /// w_g ∇N_I(X_g), or w_g ∇̃N_I(X_g) with the variationally consistent
    /// correction (the test side only; the table keeps ∇N_I).
    pub wgrad: Vec<[f64; 2]>,
    /// The test-gradient correction Ξ_I p(X) (`discretization.correction =
    /// "variational"`), applied by [`Transpose::new_corrected`] and kept
    /// through [`Transpose::refresh`].
    pub correction: Option<GradientCorrection>,
}

/// w_g ∇̃N_I(X_g) of entry e (particle I) of row g: the table's gradient
/// plus the correction where there is one.
#[inline]
fn test_gradient(
    rule: &IntegrationRule,
    correction: Option<&GradientCorrection>,
    g: usize,
    e: usize,
    w: f64,
) -> [f64; 2] {
    let d = rule.shapes.grad[e];
    match correction {
        None => [w * d[0], w * d[1]],
        Some(c) => {
            let k = rule.shapes.index[e] as usize;
            let x = c.at(k, rule.points[g]);
            [w * (d[0] + x[0]), w * (d[1] + x[1])]
        }
    }
}

impl Transpose {
    /// Builds the map from a rule (counting sort: O(nnz)).
    pub fn new(rule: &IntegrationRule, n_particles: usize) -> Self {
        Self::new_corrected(rule, n_particles, None)
    }

    /// [`Transpose::new`] with the test gradients corrected:
    /// w_g (∇N_I(X_g) + Ξ_I p(X_g)) (src/discretization/consistency.rs).
    pub fn new_corrected(
        rule: &IntegrationRule,
        n_particles: usize,
        correction: Option<GradientCorrection>,
    ) -> Self {
        let t = &rule.shapes;
        let mut start = vec![0usize; n_particles + 1];
        for &k in &t.index {
            start[k as usize + 1] += 1;
        }
        for i in 0..n_particles {
            start[i + 1] += start[i];
        }
        let nnz = t.index.len();
        let mut point = vec![0u32; nnz];
        let mut entry = vec![0u32; nnz];
        let mut wgrad = vec![[0.0; 2]; nnz];
        let mut fill = start.clone();
        for g in 0..t.rows() {
            let w = rule.weights[g];
            for e in t.range(g) {
                let k = t.index[e] as usize;
                let s = fill[k];
                point[s] = g as u32;
                entry[s] = e as u32;
                wgrad[s] = test_gradient(rule, correction.as_ref(), g, e, w);
                fill[k] += 1;
            }
        }
        Transpose {
            start,
            point,
            entry,
            wgrad,
            correction,
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.start.len() * 8 + self.point.len() * 24
    }

    /// Refreshes the cached w_g ∇N_I(X_g) of every entry of the given rows
    /// after their shape functions changed in place (a crack's shape-row
    /// rebuild): the force assembly reads these, the deformation gradient
    /// reads the table, and the two must agree for the internal force to be
    /// the gradient of the stored energy. Each entry is found among its
    /// particle's slots (a particle has a few dozen).
    pub fn refresh(&mut self, rule: &IntegrationRule, rows: &[usize]) {
        let t = &rule.shapes;
        for &g in rows {
            let w = rule.weights[g];
            for e in t.range(g) {
                let k = t.index[e] as usize;
                if let Some(s) =
                    (self.start[k]..self.start[k + 1]).find(|&s| self.entry[s] as usize == e)
                {
                    self.wgrad[s] = test_gradient(rule, self.correction.as_ref(), g, e, w);
                }
            }
        }
    }

    /// Drops the test-gradient correction of the given particles (a crack
    /// changed their shape functions, for which it was not computed) and
    /// refreshes every slot of theirs; nothing without a correction.
    pub fn drop_correction(&mut self, rule: &IntegrationRule, particles: &[u32]) {
        let Some(c) = self.correction.as_mut() else {
            return;
        };
        for &i in particles {
            c.clear(i as usize);
        }
        let c = self.correction.as_ref();
        for &i in particles {
            let i = i as usize;
            for s in self.start[i]..self.start[i + 1] {
                let g = self.point[s] as usize;
                self.wgrad[s] = test_gradient(rule, c, g, self.entry[s] as usize, rule.weights[g]);
            }
        }
    }

    /// [`Transpose::drop_correction`] for every particle with an entry
    /// whose value or gradient in the rule's table differs from `other`
    /// (entry e, N, ∇N): the entries before a crack's row rebuild, or a
    /// checkpoint's table against the scene's as built.
    pub fn drop_correction_where_changed(
        &mut self,
        rule: &IntegrationRule,
        other: impl Iterator<Item = (usize, f64, [f64; 2])>,
    ) {
        if self.correction.is_none() {
            return;
        }
        let t = &rule.shapes;
        let mut changed: Vec<u32> = other
            .filter(|&(e, n, d)| t.n[e] != n || t.grad[e] != d)
            .map(|(e, _, _)| t.index[e])
            .collect();
        changed.sort_unstable();
        changed.dedup();
        self.drop_correction(rule, &changed);
    }

    /// The row-sum lumped L2 projection of a point field onto particle J,
    /// s̄_J = Σ_g ω_g s_g / Σ_g ω_g with ω_g = w_g max(N_J(X_g), 0) over
    /// the points in J's support, for K components at once (`value(g)`);
    /// None when the support holds no weight.
    ///
    /// The weights are the row-sum lumped L2 projection's w_g N_J(X_g)
    /// with the (small) negative lobes of the MLS function cut off, so s̄_J
    /// is a convex combination of the point values: a projected component,
    /// or any convex function of the tensor such as the von Mises stress,
    /// never exceeds its largest value at the points J sees. J's support
    /// respects the crack visibility (a point behind a cut crack has
    /// N_J = 0), so values across an open crack never mix.
    pub fn lumped_average<const K: usize>(
        &self,
        rule: &IntegrationRule,
        j: usize,
        value: impl Fn(usize) -> [f64; K],
    ) -> Option<[f64; K]> {
        self.lumped_average_where(rule, j, |_| true, value)
    }

    /// [`Transpose::lumped_average`] over the points g of j's support with
    /// `keep(g)` (the points on j's own side of a crack that crosses its
    /// support, for band enrichment: the field jumps there and the other
    /// face's points are not j's neighbourhood).
    pub fn lumped_average_where<const K: usize>(
        &self,
        rule: &IntegrationRule,
        j: usize,
        keep: impl Fn(usize) -> bool,
        value: impl Fn(usize) -> [f64; K],
    ) -> Option<[f64; K]> {
        let (mut acc, mut wsum) = ([0.0; K], 0.0);
        for k in self.start[j]..self.start[j + 1] {
            let g = self.point[k] as usize;
            if !keep(g) {
                continue;
            }
            let w = rule.weights[g] * rule.shapes.n[self.entry[k] as usize].max(0.0);
            let v = value(g);
            for c in 0..K {
                acc[c] += w * v[c];
            }
            wsum += w;
        }
        if wsum < f64::MIN_POSITIVE {
            return None;
        }
        Some(acc.map(|a| a / wsum))
    }
}

/// Per-integration-point results of the last force evaluation.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct PointStates {
    /// Material output at each integration point.
    pub out: Vec<PointOutput>,
    /// Deformation gradient at each integration point.
    pub f: Vec<Tensor2>,
}

/// A material failure at an integration point.
#[derive(Debug, Clone)]
pub struct PointFailure {
    /// Integration point index.
    pub point: usize,
    /// Its reference position.
    pub at: [f64; 2],
    /// What went wrong.
    pub error: MaterialError,
}

impl PointFailure {
    /// The failure of integration point `g` of `rule`.
    pub fn new(rule: &IntegrationRule, g: usize, error: MaterialError) -> Self {
        PointFailure {
            point: g,
            at: rule.points[g],
            error,
        }
    }
}

/// Runs `f(g, a_g, b_g, history_new_g)` for every integration point g in
/// parallel: each call writes only its own entries, so the result does not
/// depend on the thread count. `history_new_g` is the point's chunk of
/// `hist_new` (`hl` values), empty when the material has no history.
pub fn for_each_point<A: Send, B: Send>(
    a: &mut [A],
    b: &mut [B],
    hist_new: &mut [f64],
    hl: usize,
    f: impl Fn(usize, &mut A, &mut B, &mut [f64]) -> Result<(), PointFailure> + Sync,
) -> Result<(), PointFailure> {
    if hl == 0 {
        // par_chunks_mut(0) is not allowed: no history, empty chunks.
        a.par_iter_mut()
            .zip(b.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .try_for_each(|(g, (x, y))| f(g, x, y, &mut []))
    } else {
        a.par_iter_mut()
            .zip(b.par_iter_mut())
            .zip(hist_new.par_chunks_mut(hl))
            .enumerate()
            .with_min_len(256)
            .try_for_each(|(g, ((x, y), hn))| f(g, x, y, hn))
    }
}

/// Deformation gradient F = I + Σ u_I ⊗ ∇N_I at row g.
#[inline]
pub fn deformation_gradient(shapes: &ShapeTable, g: usize, u: &[[f64; 2]]) -> Tensor2 {
    let h = shapes.gradient(g, u);
    [1.0 + h[0], h[1], h[2], 1.0 + h[3]]
}

/// The step-function enrichment of the cracked particles
/// ([`crate::fracture::cracks`]): F_g gains Σ_J S_J(X_g) q_J ⊗ ∇N_J(X_g).
#[derive(Debug, Clone, Copy)]
pub struct Enrichment<'a> {
    /// The cracked particles.
    pub set: &'a crate::fracture::CrackSet,
    /// Their enriched unknowns q_J.
    pub q: &'a [[f64; 2]],
    /// Particle positions X_J.
    pub particles: &'a [[f64; 2]],
    /// The integration points whose rows hold a cracked particle (None:
    /// every row is searched): [`Enrichment::add_to`] skips the others,
    /// which it would leave unchanged anyway.
    pub points: Option<&'a [bool]>,
    /// S_J(X_g) per entry e of the rule's shape table whose particle is
    /// cracked ([`EnrichmentCache::sides`]; None: evaluated from the crack
    /// geometry). The values are the same ±1 either way.
    pub sides: Option<&'a [i8]>,
}

/// What the step's enrichment derives from the crack set and keeps between
/// steps: the points whose rows hold a cracked particle (the only ones the
/// enrichment changes), and S_J(X_g) of the cracked particles at the
/// points of their supports, per entry of the rule's shape table. With band
/// enrichment S_J is the side of the crack path ([`polyline_side`]
/// (crate::fracture::cracks::polyline_side)), a search over the path's
/// pieces: evaluated at every step for every enriched entry it was 11% of
/// the low-speed Kalthoff run. The reference points X_g never move (total
/// Lagrangian), so S_J(X_g) changes only when J's crack geometry (path,
/// anchor, normal) does: [`EnrichmentCache::update`] re-evaluates a
/// cracked particle's entries (and marks its points) when its geometry
/// differs from the one they were evaluated with, and the new cracked
/// particles'. Entries of uncracked particles are not read.
#[derive(Debug, Clone, Default)]
pub struct EnrichmentCache {
    /// S per table entry, ±1 (0 where not evaluated); one byte per entry
    /// (52 MB at 4M Gauss points), allocated only in scenes with cracks.
    pub sides: Vec<i8>,
    /// Per integration point: whether its row holds a cracked particle.
    pub points: Vec<bool>,
    /// The geometry each cracked particle's entries were evaluated with.
    seen: Vec<SideKey>,
}

/// What S_J depends on besides X: J's crack path, anchor and normal.
type SideKey = (Vec<[f64; 2]>, [f64; 2], [f64; 2]);

impl EnrichmentCache {
    /// Brings the cache up to date with `set` (see the type's docs).
    pub fn update(
        &mut self,
        rule: &IntegrationRule,
        tr: &Transpose,
        set: &crate::fracture::CrackSet,
        particles: &[[f64; 2]],
    ) {
        let nnz = rule.shapes.index.len();
        if self.sides.len() != nnz || self.points.len() != rule.len() || self.seen.len() > set.len()
        {
            self.sides.clear();
            self.sides.resize(nnz, 0);
            self.points.clear();
            self.points.resize(rule.len(), false);
            self.seen.clear();
        }
        for c in 0..set.len() {
            let same = self.seen.get(c).is_some_and(|(path, anchor, normal)| {
                *path == set.path[c] && *anchor == set.anchor[c] && *normal == set.normal[c]
            });
            if same {
                continue;
            }
            let j = set.particles[c];
            for k in tr.start[j]..tr.start[j + 1] {
                let g = tr.point[k] as usize;
                let s = set.side(c, particles[j], rule.points[g]);
                self.sides[tr.entry[k] as usize] = if s > 0.0 { 1 } else { -1 };
                self.points[g] = true;
            }
            let key = (set.path[c].clone(), set.anchor[c], set.normal[c]);
            if c < self.seen.len() {
                self.seen[c] = key;
            } else {
                self.seen.push(key);
            }
        }
    }
}

impl Enrichment<'_> {
    /// Adds Σ_J S_J(X_g) q_J ⊗ ∇N_J(X_g) over the cracked particles of row g.
    #[inline]
    pub fn add_to(&self, shapes: &ShapeTable, g: usize, xg: [f64; 2], f: &mut Tensor2) {
        if self.points.is_some_and(|p| !p[g]) {
            return;
        }
        for e in shapes.range(g) {
            let j = shapes.index[e] as usize;
            let c = self.set.crack_of[j];
            if c != u32::MAX {
                let c = c as usize;
                let s = match self.sides {
                    Some(sides) => f64::from(sides[e]),
                    None => self.set.side(c, self.particles[j], xg),
                };
                let q = self.q[c];
                let dn = shapes.grad[e];
                f[0] += s * q[0] * dn[0];
                f[1] += s * q[0] * dn[1];
                f[2] += s * q[1] * dn[0];
                f[3] += s * q[1] * dn[1];
            }
        }
    }

    /// The enrichment's part of a field at X = `x` on row `row` of
    /// `shapes`: Σ_J S_J(X) N_J(X) a_J over the cracked particles of the
    /// row, with `a` the enriched unknowns (q for the displacement, q̇ for
    /// the velocity). At a cracked particle's own position S is the side of
    /// the crack it lies on (+1 on the crack itself: a grown crack's
    /// particles, whose step jumps through them).
    pub fn value_at(
        &self,
        shapes: &ShapeTable,
        row: usize,
        x: [f64; 2],
        a: &[[f64; 2]],
    ) -> [f64; 2] {
        let mut out = [0.0; 2];
        for e in shapes.range(row) {
            let j = shapes.index[e] as usize;
            let c = self.set.crack_of[j];
            if c != u32::MAX {
                let c = c as usize;
                let s = self.set.side(c, self.particles[j], x) * shapes.n[e];
                out[0] += s * a[c][0];
                out[1] += s * a[c][1];
            }
        }
        out
    }

    /// f_q,J = Σ_g S_J(X_g) P_g · (w_g ∇N_J(X_g)), in the fixed order of the transpose.
    pub fn gather(
        &self,
        rule: &IntegrationRule,
        tr: &Transpose,
        out: &[PointOutput],
        f_q: &mut [[f64; 2]],
    ) {
        for (c, fq) in f_q.iter_mut().enumerate().take(self.set.len()) {
            *fq = enriched_force(rule, tr, out, self.set, c, self.particles, self.sides);
        }
    }
}

/// f_q,J = Σ_g S_J(X_g) P_g · (w_g ∇N_J(X_g)) for the cracked particle of
/// index `c` in `set`, in the fixed order of the transpose; `sides` the
/// cached S_J(X_g) per table entry ([`EnrichmentCache::sides`]) or None.
pub fn enriched_force(
    rule: &IntegrationRule,
    tr: &Transpose,
    out: &[PointOutput],
    set: &crate::fracture::CrackSet,
    c: usize,
    particles: &[[f64; 2]],
    sides: Option<&[i8]>,
) -> [f64; 2] {
    let j = set.particles[c];
    let mut s2 = [0.0; 2];
    for k in tr.start[j]..tr.start[j + 1] {
        let g = tr.point[k] as usize;
        let s = match sides {
            Some(sides) => f64::from(sides[tr.entry[k] as usize]),
            None => set.side(c, particles[j], rule.points[g]),
        };
        let p = &out[g].p;
        let w = tr.wgrad[k];
        s2[0] += s * (p[0] * w[0] + p[1] * w[1]);
        s2[1] += s * (p[2] * w[0] + p[3] * w[1]);
    }
    s2
}

/// Evaluates P at every integration point and gathers f_int. `temperature`
/// gives T_g at the integration points when the scene has heat (None:
/// the material's own fixed temperature); `enrichment` the cracked
/// particles' step enrichment (None: no crack).
#[allow(clippy::too_many_arguments)]
pub fn internal_force(
    rule: &IntegrationRule,
    tr: &Transpose,
    material: &dyn Material,
    u: &[[f64; 2]],
    dt: f64,
    temperature: Option<&[f64]>,
    enrichment: Option<&Enrichment>,
    hist_old: &[f64],
    hist_new: &mut [f64],
    states: &mut PointStates,
    f_int: &mut [[f64; 2]],
) -> Result<(), PointFailure> {
    let np = rule.len();
    states.out.resize(np, PointOutput::default());
    states.f.resize(np, [1.0, 0.0, 0.0, 1.0]);
    let hl = material.history_len();
    let shapes = &rule.shapes;
    for_each_point(
        &mut states.out,
        &mut states.f,
        hist_new,
        hl,
        |g, out, f, hn| {
            *f = deformation_gradient(shapes, g, u);
            if let Some(en) = enrichment {
                en.add_to(shapes, g, rule.points[g], f);
            }
            let input = PointInput {
                f: *f,
                dt,
                temperature: temperature.map(|t| t[g]),
            };
            *out = material
                .update(&input, &hist_old[g * hl..(g + 1) * hl], hn)
                .map_err(|error| PointFailure::new(rule, g, error))?;
            Ok(())
        },
    )?;
    gather(tr, &states.out, f_int);
    Ok(())
}

/// f_I = Σ_{g ∋ I} P_g · (w_g ∇N_I(X_g)), in the fixed order of the transpose.
pub fn gather(tr: &Transpose, out: &[PointOutput], f_int: &mut [[f64; 2]]) {
    gather_by(tr, |g| &out[g].p, f_int);
}

/// [`gather`] with P_g read by `p_of(g)` (the stable step keeps only P,
/// 32 B per point, instead of the 104-byte [`PointOutput`]).
#[inline(always)]
fn gather_by<'a, P>(tr: &Transpose, p_of: P, f_int: &mut [[f64; 2]])
where
    P: Fn(usize) -> &'a [f64; 4] + Sync,
{
    f_int
        .par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(i, fi)| {
            let mut s = [0.0; 2];
            for k in tr.start[i]..tr.start[i + 1] {
                let p = p_of(tr.point[k] as usize);
                let c = tr.wgrad[k];
                s[0] += p[0] * c[0] + p[1] * c[1];
                s[1] += p[2] * c[0] + p[3] * c[1];
            }
            *fi = s;
        });
}

/// The linearised internal force at the reference state, K x, with the
/// small-strain tangent σ = λ tr(ε) I + 2μ ε, ε = sym(∇x). Used by the
/// power iteration for the stable time step (the neo-Hookean and SVK
/// tangents at F = I are exactly this).
pub fn linear_stiffness_action(
    rule: &IntegrationRule,
    tr: &Transpose,
    lame: (f64, f64),
    x: &[[f64; 2]],
    stress: &mut Vec<[f64; 4]>,
    out: &mut [[f64; 2]],
) {
    let (l, mu) = lame;
    stress.resize(rule.len(), [0.0; 4]);
    stress
        .par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(g, s)| {
            let h = rule.shapes.gradient(g, x);
            let exy = 0.5 * (h[1] + h[2]);
            let tr_e = h[0] + h[3];
            *s = [
                l * tr_e + 2.0 * mu * h[0],
                2.0 * mu * exy,
                2.0 * mu * exy,
                l * tr_e + 2.0 * mu * h[3],
            ];
        });
    let stress = &stress[..];
    gather_by(tr, |g| &stress[g], out);
}
