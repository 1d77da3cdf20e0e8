//! The EFG mass matrix, consistent or row-sum lumped.
//!
//! ```text
//! M_IJ = Σ_g ρ₀ w_g N_I(X_g) N_J(X_g)        (consistent; the same for x and y)
//! m_I  = Σ_J M_IJ = Σ_g ρ₀ w_g N_I(X_g)      (row-sum lumped, by Σ_J N_J = 1)
//! ```
//! The 2N×2N mass is M ⊗ I₂, so only the scalar N×N matrix is stored and
//! factored, and x and y are solved as two right-hand sides.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use rayon::prelude::*;

use crate::discretization::IntegrationRule;
use crate::linalg::cholesky::{FactorError, SparseCholesky};
use crate::physics::momentum::Transpose;

/// A mass matrix with its solver.
#[derive(Debug)]
pub enum Mass {
    /// Diagonal masses m_I.
    Lumped {
        /// m_I [kg per unit thickness].
        m: Vec<f64>,
    },
    /// Consistent mass and its Cholesky factor.
    Consistent {
        /// M (full symmetric CSC).
        matrix: SparseColMat<usize, f64>,
        /// L Lᵀ = M.
        factor: Box<SparseCholesky>,
        /// Column-major scratch of length 2N for solves.
        scratch: Vec<f64>,
    },
}

/// A lumped mass is not positive.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MassError {
    /// A row sum is not positive (a particle with no integration weight).
    #[error(
        "lumped mass of particle {particle} is {mass:.3e} (not positive): its support holds no integration weight; increase discretization.dilation"
    )]
    NonPositiveLumped {
        /// Particle index.
        particle: usize,
        /// Its row-sum mass.
        mass: f64,
    },
    /// Factorisation failed.
    #[error("{0}")]
    Factor(FactorError),
}

/// The row-sum lumped mass of particle i, m_i = Σ_g ρ w_g N_i(X_g).
pub fn lumped_one(rule: &IntegrationRule, tr: &Transpose, rho: f64, i: usize) -> f64 {
    (tr.start[i]..tr.start[i + 1])
        .map(|k| rho * rule.weights[tr.point[k] as usize] * rule.shapes.n[tr.entry[k] as usize])
        .sum()
}

/// Row-sum lumped masses.
pub fn lumped(rule: &IntegrationRule, tr: &Transpose, rho: f64) -> Result<Vec<f64>, MassError> {
    let n = tr.start.len() - 1;
    let m: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| lumped_one(rule, tr, rho, i))
        .collect();
    if let Some((particle, &mass)) = m.iter().enumerate().find(|(_, &x)| x.is_nan() || x <= 0.0) {
        return Err(MassError::NonPositiveLumped { particle, mass });
    }
    Ok(m)
}

/// Assembles the consistent mass matrix M_IJ = Σ_g ρ w_g N_I(X_g) N_J(X_g).
pub fn consistent_matrix(
    rule: &IntegrationRule,
    tr: &Transpose,
    rho: f64,
) -> SparseColMat<usize, f64> {
    let t = &rule.shapes;
    assemble_scalar(rule, tr, |g, ei, ej| {
        rho * rule.weights[g] * t.n[ei] * t.n[ej]
    })
}

/// Assembles a scalar bilinear form A_IJ = Σ_g form(g, e_I, e_J) over the
/// integration points g shared by particles I and J, where e_I, e_J are the
/// entries of I and J in row g of the rule's shape table (so N_I(X_g) =
/// `shapes.n[e_I]`, ∇N_I(X_g) = `shapes.grad[e_I]`). Every pair that shares
/// a point is stored, zeros included, so two forms over one rule have the
/// same pattern. Column by column in parallel (column I gathers over the
/// points in I's support; a dense accumulator per thread with a touched
/// list keeps it O(nnz)); the result does not depend on the thread count.
pub fn assemble_scalar(
    rule: &IntegrationRule,
    tr: &Transpose,
    form: impl Fn(usize, usize, usize) -> f64 + Sync,
) -> SparseColMat<usize, f64> {
    let n = tr.start.len() - 1;
    let t = &rule.shapes;
    let cols: Vec<Vec<(usize, f64)>> = (0..n)
        .into_par_iter()
        .map_init(
            || (vec![0.0f64; n], vec![false; n], Vec::<usize>::new()),
            |(acc, seen, touched), i| {
                for k in tr.start[i]..tr.start[i + 1] {
                    let g = tr.point[k] as usize;
                    let ei = tr.entry[k] as usize;
                    for e in t.range(g) {
                        let j = t.index[e] as usize;
                        if !seen[j] {
                            seen[j] = true;
                            touched.push(j);
                        }
                        acc[j] += form(g, ei, e);
                    }
                }
                touched.sort_unstable();
                let col: Vec<(usize, f64)> = touched.iter().map(|&j| (j, acc[j])).collect();
                for &j in touched.iter() {
                    acc[j] = 0.0;
                    seen[j] = false;
                }
                touched.clear();
                col
            },
        )
        .collect();
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::new();
    let mut vals = Vec::new();
    col_ptr.push(0);
    for c in cols {
        for (j, v) in c {
            row_idx.push(j);
            vals.push(v);
        }
        col_ptr.push(row_idx.len());
    }
    let sym = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
    SparseColMat::new(sym, vals)
}

impl Mass {
    /// Builds the lumped or the consistent (factored) mass.
    pub fn new(
        rule: &IntegrationRule,
        tr: &Transpose,
        rho: f64,
        consistent: bool,
    ) -> Result<Self, MassError> {
        if consistent {
            let matrix = consistent_matrix(rule, tr, rho);
            let factor =
                SparseCholesky::new(&matrix, 2, "consistent mass").map_err(MassError::Factor)?;
            let n = matrix.nrows();
            Ok(Mass::Consistent {
                matrix,
                factor: Box::new(factor),
                scratch: vec![0.0; 2 * n],
            })
        } else {
            Ok(Mass::Lumped {
                m: lumped(rule, tr, rho)?,
            })
        }
    }

    /// Number of particles.
    pub fn n(&self) -> usize {
        match self {
            Mass::Lumped { m } => m.len(),
            Mass::Consistent { matrix, .. } => matrix.nrows(),
        }
    }

    /// a ← M⁻¹ a, in place (no allocation).
    pub fn solve_in_place(&mut self, a: &mut [[f64; 2]]) {
        match self {
            Mass::Lumped { m } => a.par_iter_mut().zip(m.par_iter()).for_each(|(x, &mi)| {
                x[0] /= mi;
                x[1] /= mi;
            }),
            Mass::Consistent {
                factor, scratch, ..
            } => {
                let n = a.len();
                for (i, x) in a.iter().enumerate() {
                    scratch[i] = x[0];
                    scratch[n + i] = x[1];
                }
                factor.solve_in_place(scratch);
                for (i, x) in a.iter_mut().enumerate() {
                    *x = [scratch[i], scratch[n + i]];
                }
            }
        }
    }

    /// Solves M X = B for many scalar right-hand sides (column-major, N
    /// rows each) at once: the set-up of the constraint system.
    pub fn solve_many(&mut self, rhs: &mut [f64], ncols: usize) -> Result<(), FactorError> {
        match self {
            Mass::Lumped { m } => {
                let n = m.len();
                for c in 0..ncols {
                    for (x, mi) in rhs[c * n..(c + 1) * n].iter_mut().zip(m.iter()) {
                        *x /= mi;
                    }
                }
                Ok(())
            }
            Mass::Consistent { factor, .. } => factor.solve_many(rhs, ncols),
        }
    }

    /// out ← M v.
    pub fn apply(&self, v: &[[f64; 2]], out: &mut [[f64; 2]]) {
        match self {
            Mass::Lumped { m } => out
                .par_iter_mut()
                .zip(v.par_iter().zip(m.par_iter()))
                .for_each(|(o, (x, &mi))| *o = [mi * x[0], mi * x[1]]),
            Mass::Consistent { matrix, .. } => {
                let cp = matrix.symbolic().col_ptr();
                let ri = matrix.symbolic().row_idx();
                let val = matrix.val();
                // M symmetric: (M v)_I = column I · v.
                out.par_iter_mut()
                    .enumerate()
                    .with_min_len(256)
                    .for_each(|(i, o)| {
                        let mut s = [0.0; 2];
                        for k in cp[i]..cp[i + 1] {
                            let vj = v[ri[k]];
                            s[0] += val[k] * vj[0];
                            s[1] += val[k] * vj[1];
                        }
                        *o = s;
                    });
            }
        }
    }

    /// ½ vᵀ M v (with a scratch for M v).
    pub fn kinetic_energy(&self, v: &[[f64; 2]], scratch: &mut [[f64; 2]]) -> f64 {
        self.apply(v, scratch);
        0.5 * v
            .iter()
            .zip(scratch.iter())
            .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
            .sum::<f64>()
    }

    /// Bytes held (matrix and factor).
    pub fn bytes(&self) -> usize {
        match self {
            Mass::Lumped { m } => m.len() * 8,
            Mass::Consistent { matrix, factor, .. } => {
                matrix.val().len() * 16 + factor.factor_nnz() * 16 + matrix.nrows() * 24
            }
        }
    }

    /// Total mass Σ_IJ M_IJ (= ρ × area for an exact rule).
    pub fn total(&self) -> f64 {
        match self {
            Mass::Lumped { m } => m.iter().sum(),
            Mass::Consistent { matrix, .. } => matrix.val().iter().sum(),
        }
    }
}
