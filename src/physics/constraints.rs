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
//! B M⁻¹ Bᵀ is factored once (dense Cholesky; the number of constrained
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

/// A set of collocated velocity constraints with the factored B M⁻¹ Bᵀ.
#[derive(Debug)]
pub struct Constraints {
    rows: Vec<ConstraintRow>,
    /// For each row: (particle I, N_I(X_J)).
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

impl Constraints {
    /// Collects rows, dropping those parallel to a direction already
    /// constrained at the same particle (the first listed condition wins), and
    /// a third direction at a particle (two independent ones fix it).
    pub fn new(
        candidates: Vec<ConstraintRow>,
        nodal: &ShapeTable,
        mass: &mut Mass,
    ) -> Result<(Self, Vec<Redundant>), FactorError> {
        let mut rows: Vec<ConstraintRow> = Vec::new();
        let mut dropped = Vec::new();
        let mut per_particle: std::collections::BTreeMap<usize, Vec<[f64; 2]>> = Default::default();
        for c in candidates {
            let dirs = per_particle.entry(c.particle).or_default();
            let parallel = dirs
                .iter()
                .any(|d| (d[0] * c.dir[1] - d[1] * c.dir[0]).abs() < 1e-8);
            if parallel || dirs.len() >= 2 {
                dropped.push(Redundant {
                    particle: c.particle,
                    source: c.source,
                });
                continue;
            }
            dirs.push(c.dir);
            rows.push(c);
        }
        let entries: Vec<Vec<(u32, f64)>> = rows
            .iter()
            .map(|r| {
                nodal
                    .range(r.particle)
                    .map(|e| (nodal.index[e], nodal.n[e]))
                    .collect()
            })
            .collect();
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
            // S = B M⁻¹ Bᵀ, column j = B M⁻¹ (row j of B)ᵀ. M = M_s ⊗ I₂, so
            // M⁻¹ acts on the x and y parts of Bᵀ separately: blocks of 64
            // rows give 128 scalar right-hand sides per blocked solve.
            let mut s = vec![0.0; nc * nc];
            let block = 64;
            let mut col = vec![[0.0; 2]; n];
            for j0 in (0..nc).step_by(block) {
                let j1 = (j0 + block).min(nc);
                let m = j1 - j0;
                let mut rhs = vec![0.0; 2 * m * n];
                for j in j0..j1 {
                    let a = c.rows[j].dir;
                    for &(i, nv) in &c.entries[j] {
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
                for j in j0..j1 {
                    for (i, x) in col.iter_mut().enumerate() {
                        *x = [rhs[(2 * (j - j0)) * n + i], rhs[(2 * (j - j0) + 1) * n + i]];
                    }
                    for i in 0..nc {
                        s[i * nc + j] = c.apply_row(i, &col);
                    }
                }
            }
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
