//! Essential boundary conditions by collocated Lagrange multipliers on the
//! velocity.
//!
//! EFG shape functions do not interpolate (N_I(X_J) ≠ δ_IJ), so setting the
//! coefficient of a boundary particle does not prescribe its displacement.
//! cpm imposes each condition exactly at the boundary particles X_J it acts on:
//!
//! ```text
//! g_r(v) = Σ_I N_I(X_J) a_r · v_I = ḡ_r(t)      (one row r per particle J and direction a_r)
//! ```
//! In the central-difference step the unconstrained half-step velocity v* is
//! corrected by the M-orthogonal projection onto the constraint set:
//! ```text
//! (B M⁻¹ Bᵀ) λ = B v* − ḡ(t^{n+½}),   v^{n+½} = v* − M⁻¹ Bᵀ λ
//! ```
//! which is the Lagrange-multiplier solution of M a + Bᵀ λ/Δt = f. The reaction
//! force −Bᵀλ/Δt enters the external work, so the energy balance closes. Why this
//! choice and not penalty or Nitsche: a penalty would stiffen the system and
//! shrink the stable time step, Nitsche needs a stabilisation constant per
//! scene; the multiplier is exact at the particles, parameter-free, costs one
//! small factorisation at set-up, and since velocities are constrained the
//! displacement constraint holds without drift (u is the integral of v). It is
//! the collocation form of the transformation method, restricted to the
//! boundary particles (Chen & Wang 2000, mixed transformation).
//!
//! Collocation fails the linear patch test where a constrained line ends
//! at a free edge: Σ_J μ_J N_I(X_J) cannot equal ∫ N_I ds for every
//! particle I whose support reaches the line, so a uniform reaction is not
//! representable (measured 0.7% of the stress at dilation 2, 7% at 3, not
//! falling with h; docs/verification.md). With
//! `discretization.constraints = "integrated"` a row's coefficients are
//! instead c_JI = ∫ ψ_J N_I ds / ∫ ψ_J ds, ψ_J the hat on the line's
//! particles ([`ConstraintRow::weights`]): the multiplier is interpolated
//! along the boundary (Belytschko, Lu & Gu 1994), its space holds the
//! constants, and the patch passes. Everything below is the same for both
//! kinds of row.
//!
//! B M⁻¹ Bᵀ is factored once (dense storage, envelope Cholesky; the number of constrained
//! particles is small, ~4√N). With a consistent mass, M⁻¹Bᵀ is formed column by
//! column at set-up and the correction costs one extra mass solve per step.

use crate::discretization::ShapeTable;
use crate::linalg::cholesky::{DenseCholesky, FactorError};
use crate::physics::mass::Mass;

/// One constraint row: Σ_I N_I(X_J) a · v_I = value × ramp(t).
#[derive(Debug, Clone)]
pub struct ConstraintRow {
    /// The constrained particle J.
    pub particle: usize,
    /// Unit direction a.
    pub dir: [f64; 2],
    /// Full value [m/s].
    pub value: f64,
    /// Time profile of the value.
    pub profile: Profile,
    /// Index of the boundary condition it came from (for messages and reactions).
    pub source: usize,
    /// The row's coefficients c_I when they are not the collocation
    /// N_I(X_J): with `discretization.constraints = "integrated"` the
    /// hat-weighted mean along the boundary line,
    /// c_I = ∫ ψ_J N_I ds / ∫ ψ_J ds (scene.rs, `integrate_rows`).
    pub weights: Option<Vec<(u32, f64)>>,
}

impl ConstraintRow {
    /// The row's coefficients (particle I, c_I): [`ConstraintRow::weights`]
    /// when set, else N_I(X_J) from the particles' own shape rows.
    pub fn entries(&self, nodal: &ShapeTable) -> Vec<(u32, f64)> {
        match &self.weights {
            Some(w) => w.clone(),
            None => nodal
                .range(self.particle)
                .map(|e| (nodal.index[e], nodal.n[e]))
                .collect(),
        }
    }
}

/// Time profile of a prescribed value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// Linear ramp to full value over the time [s], then constant (0: at once).
    Ramp(f64),
    /// Smooth pulse sin²(π t / T) for t < T, zero after; T [s].
    Pulse(f64),
}

impl Profile {
    /// The factor multiplying the full value at time t.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            Profile::Ramp(t_r) => ramp(t, t_r),
            Profile::Pulse(d) => crate::analytical::sine_squared_pulse(t, 1.0, d),
        }
    }
}

/// Linear ramp: min(t / t_r, 1), 1 when t_r = 0.
#[inline]
pub fn ramp(t: f64, t_r: f64) -> f64 {
    if t_r <= 0.0 {
        1.0
    } else {
        (t / t_r).clamp(0.0, 1.0)
    }
}

/// A set of velocity constraints (collocated or integrated rows) with the
/// factored B M⁻¹ Bᵀ.
#[derive(Debug)]
pub struct Constraints {
    rows: Vec<ConstraintRow>,
    /// For each row: (particle I, c_I) ([`ConstraintRow::entries`]).
    entries: Vec<Vec<(u32, f64)>>,
    schur: Option<DenseCholesky>,
    lambda: Vec<f64>,
    /// Bᵀλ scratch.
    btl: Vec<[f64; 2]>,
    /// The particles any row touches (sorted, unique): Bᵀλ and the
    /// reaction impulse vanish elsewhere, so with a lumped mass the
    /// projection only visits these.
    touched: Vec<u32>,
}

/// Rows dropped because they repeated a direction already constrained at the same particle.
#[derive(Debug, Clone, PartialEq)]
pub struct Redundant {
    /// Particle.
    pub particle: usize,
    /// Boundary condition whose row was dropped.
    pub source: usize,
}

/// Whether the row `c` repeats what the rows already kept at its particle
/// impose (`kept`: their directions and sources). A collocated row does
/// when it is parallel to a kept direction (the first listed condition
/// wins) or would be a third direction (two independent ones fix the
/// particle). An integrated row (with [`ConstraintRow::weights`]) is the
/// hat-weighted mean along its own line, so two lines meeting at a particle
/// impose different conditions there and each keeps its hat (a line's
/// multiplier space then holds the constants on every piece): it repeats
/// only a kept row of the same source in a parallel direction. (On the
/// patch with the roller line split into two collinear segments, dropping
/// the second segment's end hat gave the same field to four digits, so
/// this is the consistent rule rather than a measured fix.)
pub fn is_redundant(kept: &[([f64; 2], usize)], c: &ConstraintRow) -> bool {
    let parallel = |d: &[f64; 2]| (d[0] * c.dir[1] - d[1] * c.dir[0]).abs() < 1e-8;
    if c.weights.is_some() {
        kept.iter().any(|(d, src)| *src == c.source && parallel(d))
    } else {
        kept.len() >= 2 || kept.iter().any(|(d, _)| parallel(d))
    }
}

impl Constraints {
    /// Collects rows, dropping the redundant ones ([`is_redundant`]).
    pub fn new(
        candidates: Vec<ConstraintRow>,
        nodal: &ShapeTable,
        mass: &mut Mass,
    ) -> Result<(Self, Vec<Redundant>), FactorError> {
        let mut rows: Vec<ConstraintRow> = Vec::new();
        let mut dropped = Vec::new();
        let mut per_particle: std::collections::BTreeMap<usize, Vec<([f64; 2], usize)>> =
            Default::default();
        for c in candidates {
            let kept = per_particle.entry(c.particle).or_default();
            if is_redundant(kept, &c) {
                dropped.push(Redundant {
                    particle: c.particle,
                    source: c.source,
                });
                continue;
            }
            kept.push((c.dir, c.source));
            rows.push(c);
        }
        let entries: Vec<Vec<(u32, f64)>> = rows.iter().map(|r| r.entries(nodal)).collect();
        let n = mass.n();
        let nc = rows.len();
        let mut touched: Vec<u32> = entries.iter().flatten().map(|&(i, _)| i).collect();
        touched.sort_unstable();
        touched.dedup();
        let mut c = Constraints {
            rows,
            entries,
            schur: None,
            lambda: vec![0.0; nc],
            btl: vec![[0.0; 2]; n],
            touched,
        };
        if nc > 0 {
            let mut s = match mass {
                Mass::Lumped { m } => c.schur_lumped(m),
                Mass::Consistent { .. } => c.schur_consistent(mass)?,
            };
            // Symmetrise round-off.
            for i in 0..nc {
                for j in 0..i {
                    let a = 0.5 * (s[i * nc + j] + s[j * nc + i]);
                    s[i * nc + j] = a;
                    s[j * nc + i] = a;
                }
            }
            c.schur = Some(DenseCholesky::new(nc, &s, "constraint (B M⁻¹ Bᵀ)")?);
        }
        Ok((c, dropped))
    }

    /// S = B M⁻¹ Bᵀ (row-major nc × nc) with a lumped mass, from the
    /// particles the rows share: S_ij = Σ_I B_iI B_jI / m_I over the
    /// particles I of row i, in row i's order. Rows i and j that share no
    /// particle give an exact zero, so S is formed in O(nc · b) for b rows
    /// per particle instead of one pass over all N particles per row
    /// (which made the set-up O(N^1.5): 42 s of 52 at 1M particles). Each
    /// term is computed as the column-by-column form computed it
    /// (n_iI (a_i · (n_jI a_j)/m_I)) and in the same order, so S is the
    /// same to the bit. Rows are formed in parallel, each by one thread.
    fn schur_lumped(&self, m: &[f64]) -> Vec<f64> {
        use rayon::prelude::*;
        let nc = self.rows.len();
        // For each touched particle (position in `touched`), the rows that
        // contain it with its value N_I(X_J), rows ascending.
        let slot = |i: u32| self.touched.binary_search(&i).expect("a touched particle");
        let mut ptr = vec![0usize; self.touched.len() + 1];
        for e in &self.entries {
            for &(i, _) in e {
                ptr[slot(i) + 1] += 1;
            }
        }
        for t in 0..self.touched.len() {
            ptr[t + 1] += ptr[t];
        }
        let mut fill = ptr.clone();
        let mut by_particle = vec![(0u32, 0.0f64); ptr[self.touched.len()]];
        for (r, e) in self.entries.iter().enumerate() {
            for &(i, nv) in e {
                let t = slot(i);
                by_particle[fill[t]] = (r as u32, nv);
                fill[t] += 1;
            }
        }
        let mut s = vec![0.0; nc * nc];
        s.par_chunks_mut(nc)
            .enumerate()
            .with_min_len(16)
            .for_each(|(r, s_row)| {
                let a = self.rows[r].dir;
                for &(i, n_ri) in &self.entries[r] {
                    let t = slot(i);
                    let mi = m[i as usize];
                    for &(q, n_qi) in &by_particle[ptr[t]..ptr[t + 1]] {
                        let b = self.rows[q as usize].dir;
                        let col = [(0.0 + n_qi * b[0]) / mi, (0.0 + n_qi * b[1]) / mi];
                        s_row[q as usize] += n_ri * (a[0] * col[0] + a[1] * col[1]);
                    }
                }
            });
        s
    }

    /// S = B M⁻¹ Bᵀ with a consistent mass: column j = B M⁻¹ (row j of
    /// B)ᵀ. M = M_s ⊗ I₂, so M⁻¹ acts on the x and y parts of Bᵀ
    /// separately: blocks of 64 rows give 128 scalar right-hand sides per
    /// blocked solve (one buffer for all blocks); the rows of B are
    /// applied to the solved columns in place, in parallel over rows.
    fn schur_consistent(&self, mass: &mut Mass) -> Result<Vec<f64>, FactorError> {
        use rayon::prelude::*;
        let n = mass.n();
        let nc = self.rows.len();
        let mut s = vec![0.0; nc * nc];
        let block = 64;
        let mut rhs = Vec::new();
        for j0 in (0..nc).step_by(block) {
            let j1 = (j0 + block).min(nc);
            let m = j1 - j0;
            rhs.clear();
            rhs.resize(2 * m * n, 0.0);
            for j in j0..j1 {
                let a = self.rows[j].dir;
                for &(i, nv) in &self.entries[j] {
                    rhs[(2 * (j - j0)) * n + i as usize] += nv * a[0];
                    rhs[(2 * (j - j0) + 1) * n + i as usize] += nv * a[1];
                }
            }
            mass.solve_many(&mut rhs, 2 * m).map_err(|e| match e {
                FactorError::Structure { detail, .. } => FactorError::Structure {
                    what: "constraint (B M⁻¹ Bᵀ)".into(),
                    detail,
                },
                other => other,
            })?;
            let rhs = &rhs;
            s.par_chunks_mut(nc).enumerate().for_each(|(r, s_row)| {
                let a = self.rows[r].dir;
                for j in j0..j1 {
                    let (cx, cy) = (&rhs[2 * (j - j0) * n..], &rhs[(2 * (j - j0) + 1) * n..]);
                    s_row[j] = self.entries[r]
                        .iter()
                        .map(|&(i, nv)| nv * (a[0] * cx[i as usize] + a[1] * cy[i as usize]))
                        .sum();
                }
            });
        }
        Ok(s)
    }

    /// Number of constraint rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True without constraints.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The rows.
    pub fn rows(&self) -> &[ConstraintRow] {
        &self.rows
    }

    #[inline]
    fn apply_row(&self, r: usize, v: &[[f64; 2]]) -> f64 {
        let a = self.rows[r].dir;
        self.entries[r]
            .iter()
            .map(|&(i, n)| n * (a[0] * v[i as usize][0] + a[1] * v[i as usize][1]))
            .sum()
    }

    #[inline]
    fn add_bt_row(&self, r: usize, lam: f64, out: &mut [[f64; 2]]) {
        let a = self.rows[r].dir;
        for &(i, n) in &self.entries[r] {
            out[i as usize][0] += lam * n * a[0];
            out[i as usize][1] += lam * n * a[1];
        }
    }

    /// Constraint residual max_r |g_r(v) − ḡ_r(t)|.
    pub fn residual(&self, v: &[[f64; 2]], t: f64) -> f64 {
        (0..self.rows.len())
            .map(|r| (self.apply_row(r, v) - self.rows[r].value * self.rows[r].profile.at(t)).abs())
            .fold(0.0, f64::max)
    }

    /// Projects `v` onto the constraints at time `t`; writes the impulse
    /// M (v_new − v_old) = −Bᵀλ into `impulse`. No allocation.
    pub fn project(
        &mut self,
        v: &mut [[f64; 2]],
        t: f64,
        mass: &mut Mass,
        impulse: &mut [[f64; 2]],
    ) {
        // The impulse is zero outside the touched particles (it starts zero
        // and only they are ever written).
        for &i in &self.touched {
            impulse[i as usize] = [0.0; 2];
        }
        let Some(schur) = &self.schur else { return };
        for r in 0..self.rows.len() {
            self.lambda[r] = self.apply_row(r, v) - self.rows[r].value * self.rows[r].profile.at(t);
        }
        schur.solve_in_place(&mut self.lambda);
        let mut btl = std::mem::take(&mut self.btl);
        match mass {
            // M⁻¹ Bᵀλ stays on the touched particles: visit only those.
            Mass::Lumped { m } => {
                for &i in &self.touched {
                    btl[i as usize] = [0.0; 2];
                }
                for r in 0..self.rows.len() {
                    self.add_bt_row(r, self.lambda[r], &mut btl);
                }
                for &i in &self.touched {
                    let i = i as usize;
                    let b = btl[i];
                    impulse[i] = [-b[0], -b[1]];
                    v[i][0] -= b[0] / m[i];
                    v[i][1] -= b[1] / m[i];
                }
            }
            Mass::Consistent { .. } => {
                btl.iter_mut().for_each(|x| *x = [0.0; 2]);
                for r in 0..self.rows.len() {
                    self.add_bt_row(r, self.lambda[r], &mut btl);
                }
                for &i in &self.touched {
                    let b = btl[i as usize];
                    impulse[i as usize] = [-b[0], -b[1]];
                }
                mass.solve_in_place(&mut btl);
                for (x, b) in v.iter_mut().zip(btl.iter()) {
                    x[0] -= b[0];
                    x[1] -= b[1];
                }
            }
        }
        self.btl = btl;
    }

    /// The particles the constraint rows touch (sorted): the reaction
    /// impulse of [`Constraints::project`] is zero elsewhere.
    pub fn touched(&self) -> &[u32] {
        &self.touched
    }
}
