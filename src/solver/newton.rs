//! Newton–Raphson for the quasi-static problem with exactly imposed
//! essential conditions.
//!
//! # Problem
//!
//! Find the displacement coefficients u and the multipliers μ such that
//! ```text
//! G(u, μ) = ⎡ f_int(u) + Bᵀμ − λ f_ext ⎤ = 0,
//!           ⎣ B u − λ ḡ                ⎦
//! ```
//! for the load factor λ stepped from 0 to 1. B holds the collocated rows of
//! [`crate::physics::constraints`] (one per constrained boundary particle J
//! and direction a: Σ_I N_I(X_J) a·u_I): the same rows as the explicit solver,
//! but in a quasi-static run they constrain the *displacement*, and the
//! prescribed value of a `velocity` condition is read as a displacement [m]
//! at λ = 1 (time profiles are ignored; λ is the only clock). −Bᵀμ is the
//! reaction force of the supports.
//!
//! # Linearisation
//!
//! G is linear in μ and in the constraint rows, so Newton's step on (u, μ)
//! with the Jacobian
//! ```text
//! ⎡ K  Bᵀ ⎤ ⎡ δu    ⎤   ⎡ λ f_ext − f_int(u_k) ⎤
//! ⎣ B  0  ⎦ ⎣ μ_k+1 ⎦ = ⎣ λ ḡ − B u_k          ⎦ ,   u_k+1 = u_k + δu,
//! ```
//! K = ∂f_int/∂u the consistent tangent ([`super::tangent`]), solves for the
//! new multiplier itself (not its increment). After the first iteration of a
//! step B u = λ ḡ holds to round-off, so the essential conditions are exact
//! at every converged state; there is no penalty parameter to tune. With the
//! algorithmic material tangent K is the exact derivative of f_int and the
//! iteration converges quadratically near the solution (the property
//! `tests/newton_convergence.rs` asserts).
//!
//! # Saddle point: Cholesky with Uzawa, LU as the fall-back
//!
//! The matrix [K sBᵀ; sB 0] is symmetric indefinite (m negative eigenvalues
//! for m constraint rows) and K alone is singular on the rigid modes the
//! constraints remove, so Cholesky does not apply to either. The
//! augmented-Lagrangian form has the same solution,
//! ```text
//! [K + αBᵀB  Bᵀ] [x]   [r + αBᵀg]
//! [B         0 ] [λ] = [g       ],
//! ```
//! and K_α = K + αBᵀB is symmetric positive definite whenever K is positive
//! definite on the kernel of B (the usual case: the material tangents are
//! symmetric — Johnson–Cook's algorithmic tangent is, to 2e-16 — and
//! stable). cpm factors K_α by sparse Cholesky (faer, AMD ordering; the
//! symbolic part once per run, a numeric refactorisation per iteration) and
//! solves the saddle system by Uzawa iterations with the true residual
//! (`Augmented::solve`), α = 1e3 × mean |K_ii|: the error contracts by about
//! 1e-3 per iteration, 5–6 iterations reach 1e-14 of the right-hand side.
//! When K_α is not positive definite (softening, loss of stability, an
//! unstable trial state), the factorisation fails and the system falls back
//! for the rest of the run to faer's sparse LU of the saddle matrix itself
//! (partial pivoting, COLAMD ordering, symbolic part computed then and
//! reused), which needs no definiteness. The constraint block of the
//! saddle matrix is scaled, [K sBᵀ; sB 0], by s = the mean |K_ii| of the
//! first assembly, so that pivots of both blocks are of one magnitude (B is
//! dimensionless, K ~ E); μ = s μ̃.
//!
//! # Load stepping and cut-back
//!
//! `load_steps` equal increments of λ. Each increment is attempted with
//! Newton; when it does not converge within `max_iterations`, the residual
//! is not finite or grows by 10⁶, or a material point fails, the attempt is
//! discarded — u, μ restored, history untouched (each evaluation writes
//! `hist_new` from the committed `hist_old`; they swap only on convergence,
//! as in [`crate::time::central_difference`]) — and the increment halved, up
//! to `max_cutbacks` times per nominal step.
//!
//! # Convergence
//!
//! The residual norm r_k = ‖(f_int + Bᵀμ_k − λ f_ext, s (B u_k − λ ḡ))‖₂ is
//! compared with rtol × max(‖λ f_ext‖, ‖Bᵀμ_k‖): the external load for
//! traction-driven problems, the reactions for displacement-driven ones
//! (zero before the first solve of a displacement-driven problem, so at
//! least one iteration is always taken unless r₀ = 0). An iteration also
//! stops, converged, when the displacement increment ‖δu‖ ≤ utol ‖u‖: that
//! is the round-off floor (utol = 1e-12, a few hundred ulps amplified by the
//! conditioning of K), where the residual can no longer fall.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, NumericLu, SymbolicLu};
use faer::sparse::linalg::LuError;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

use super::tangent::Tangent;
use crate::discretization::IntegrationRule;
use crate::material::Material;
use crate::material::{PointInput, PointOutput, Tangent2};
use crate::physics::momentum::Transpose;
use crate::physics::momentum::{deformation_gradient, for_each_point, gather, PointFailure};

/// Newton parameters. Each default says why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonParams {
    /// Equal increments of λ from 0 to 1. Default 10: resolves a load–
    /// displacement curve and keeps each increment within Newton's basin for
    /// moderate plasticity.
    pub load_steps: usize,
    /// Relative residual tolerance. Default 1e-8: equilibrium to 10⁻⁸ of
    /// the force scale, three orders above the round-off floor of f_int
    /// (≈ 10⁻¹¹ of it for 10⁴–10⁵ unknowns), so it is always reachable.
    pub rtol: f64,
    /// Displacement-increment tolerance, relative to ‖u‖ (the round-off
    /// stop). Default 1e-12: ~10⁴ ulps, the error of a solve with cond(K) ~ 10⁴.
    pub utol: f64,
    /// Newton iterations (solves) per attempt. Default 12: quadratic
    /// convergence needs 3–6; 12 leaves room for a poor start in plastic
    /// steps before the cut-back takes over.
    pub max_iterations: usize,
    /// Halvings of the increment per nominal step. Default 8: the smallest
    /// increment is 1/256 of the nominal one.
    pub max_cutbacks: usize,
}

impl Default for NewtonParams {
    fn default() -> Self {
        NewtonParams {
            load_steps: 10,
            rtol: 1e-8,
            utol: 1e-12,
            max_iterations: 12,
            max_cutbacks: 8,
        }
    }
}

/// Why the Newton solver stopped.
#[derive(Debug, Clone, thiserror::Error)]
pub enum NewtonError {
    /// No convergence even after all cut-backs.
    #[error(
        "Newton diverged in load step {step} (λ = {load:.6e}) after {iterations} iterations, residual {residual:.3e}"
    )]
    Diverged {
        /// Nominal load step (1-based).
        step: usize,
        /// Load factor of the last attempt.
        load: f64,
        /// Iterations of the last attempt.
        iterations: usize,
        /// Last residual norm.
        residual: f64,
    },
    /// The saddle-point matrix could not be factored.
    #[error("cannot factor the saddle-point matrix: {0:?}")]
    Factor(LuError),
    /// A material point failed in the last permitted attempt.
    #[error("{} at integration point {} ({:.6e}, {:.6e})", .0.error, .0.point, .0.at[0], .0.at[1])]
    Material(PointFailure),
}

/// One Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IterationRecord {
    /// Nominal load step (1-based).
    pub step: usize,
    /// Attempt within the step (0 = first; > 0 after cut-backs).
    pub attempt: usize,
    /// Load factor λ of the attempt.
    pub load: f64,
    /// Iteration k (solves done before this residual).
    pub iteration: usize,
    /// r_k.
    pub residual: f64,
    /// The force scale the residual is compared with.
    pub scale: f64,
    /// ‖δu_{k−1}‖ (0 at k = 0).
    pub increment: f64,
}

/// One converged (sub-)increment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepRecord {
    /// Nominal load step (1-based).
    pub step: usize,
    /// Load factor reached.
    pub load: f64,
    /// Solves of the converged attempt.
    pub iterations: usize,
    /// Cut-backs spent in this nominal step so far.
    pub cutbacks: usize,
}

/// Solver counters and the per-iteration history.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NewtonStats {
    /// Every iteration of every attempt, in order.
    pub iterations: Vec<IterationRecord>,
    /// Every converged increment.
    pub steps: Vec<StepRecord>,
    /// Symbolic factorisations (1 per solver).
    pub symbolic_factorisations: usize,
    /// Numeric factorisations (one per Newton iteration).
    pub numeric_factorisations: usize,
    /// Rejected attempts.
    pub cutbacks: usize,
}

impl NewtonStats {
    /// The residuals of the last attempt of nominal step `step` (after
    /// cut-backs, the last converged sub-increment).
    pub fn residuals(&self, step: usize) -> Vec<f64> {
        let last = self
            .iterations
            .iter()
            .filter(|r| r.step == step)
            .map(|r| r.attempt)
            .max();
        self.iterations
            .iter()
            .filter(|r| r.step == step && Some(r.attempt) == last)
            .map(|r| r.residual)
            .collect()
    }

    /// CSV text: step,attempt,load,iteration,residual,scale,increment.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("step,attempt,load,iteration,residual,scale,increment\n");
        for r in &self.iterations {
            s.push_str(&format!(
                "{},{},{:.12e},{},{:.6e},{:.6e},{:.6e}\n",
                r.step, r.attempt, r.load, r.iteration, r.residual, r.scale, r.increment
            ));
        }
        s
    }

    /// Writes [`NewtonStats::to_csv`] to a file.
    pub fn write_csv(&self, path: &std::path::Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_csv())
    }
}

/// The saddle-point system [K sBᵀ; sB 0]: solved by sparse Cholesky of
/// the augmented K + αBᵀB with Uzawa iterations while K is symmetric
/// positive definite on the constrained space, by sparse LU otherwise.
pub struct SaddleSystem {
    n_dof: usize,
    /// Constraint rows: (dof, coefficient) with coefficient N_I(X_J) a_i.
    b_rows: Vec<Vec<(usize, f64)>>,
    matrix: SparseColMat<usize, f64>,
    /// Start of the K part of each of the first 2N columns, and its length.
    k_start: Vec<usize>,
    k_len: Vec<usize>,
    scale: f64,
    lu: Option<LuParts>,
    augmented: Option<Augmented>,
    factored: bool,
    /// K is unsymmetric (the variationally consistent correction): the
    /// Cholesky route is then the preconditioner of FGMRES on the saddle
    /// matrix ([`SaddleSystem::set_unsymmetric`]).
    unsymmetric: bool,
    /// Uzawa iterations of the last solve (0 for LU; summed over the
    /// preconditioner applications of FGMRES).
    pub last_uzawa_iterations: usize,
    /// FGMRES iterations of the last solve (0 unless unsymmetric).
    pub last_krylov_iterations: usize,
}

/// faer's LU of the saddle matrix (symbolic part computed on first use).
struct LuParts {
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    factor_buf: MemBuffer,
    solve_buf: MemBuffer,
}

/// K_α = K + α BᵀB on the union pattern, its Cholesky factor and the
/// Uzawa workspaces.
struct Augmented {
    alpha: f64,
    matrix: SparseColMat<usize, f64>,
    /// Position in `matrix` of each stored entry of K (in K's CSC order).
    k_pos: Vec<usize>,
    /// α BᵀB on the pattern of `matrix` (zero where BᵀB has no entry).
    bb: Vec<f64>,
    chol: Option<crate::solver::cholesky::SparseCholesky>,
    x: Vec<f64>,
    lam: Vec<f64>,
    work: Vec<f64>,
    top: Vec<f64>,
    bx: Vec<f64>,
    g: Vec<f64>,
}

impl std::fmt::Debug for SaddleSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "SaddleSystem(2N = {}, m = {}, nnz = {}, {})",
            self.n_dof,
            self.b_rows.len(),
            self.matrix.val().len(),
            if self.augmented.is_some() {
                "Cholesky of K + αBᵀB with Uzawa"
            } else {
                "LU"
            }
        )
    }
}

impl SaddleSystem {
    /// Builds the pattern from K's and the constraint rows, sets s from K's
    /// diagonal (K must hold an assembled tangent) and computes the symbolic
    /// LU once.
    pub fn new(k: &Tangent, b_rows: Vec<Vec<(usize, f64)>>) -> Result<Self, LuError> {
        let km = k.matrix();
        let n_dof = km.ncols();
        let m = b_rows.len();
        let kp = km.symbolic().col_ptr();
        let kr = km.symbolic().row_idx();
        let kv = km.val();
        // s = mean |K_ii|.
        let mut diag = 0.0;
        for c in 0..n_dof {
            for q in kp[c]..kp[c + 1] {
                if kr[q] == c {
                    diag += kv[q].abs();
                }
            }
        }
        let scale = if n_dof > 0 && diag > 0.0 {
            diag / n_dof as f64
        } else {
            1.0
        };
        // Bᵀ by dof: the constraint rows touching each dof.
        let mut by_dof: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n_dof];
        for (r, row) in b_rows.iter().enumerate() {
            for &(d, v) in row {
                by_dof[d].push((n_dof + r, v));
            }
        }
        let mut col_ptr = Vec::with_capacity(n_dof + m + 1);
        let mut row_idx =
            Vec::with_capacity(kv.len() + 2 * b_rows.iter().map(Vec::len).sum::<usize>());
        let mut val = Vec::with_capacity(row_idx.capacity());
        let mut k_len = Vec::with_capacity(n_dof);
        let mut k_start = Vec::with_capacity(n_dof);
        col_ptr.push(0);
        for c in 0..n_dof {
            k_start.push(row_idx.len());
            for q in kp[c]..kp[c + 1] {
                row_idx.push(kr[q]);
                val.push(kv[q]);
            }
            k_len.push(kp[c + 1] - kp[c]);
            by_dof[c].sort_unstable_by_key(|e| e.0);
            for &(r, v) in &by_dof[c] {
                row_idx.push(r);
                val.push(scale * v);
            }
            col_ptr.push(row_idx.len());
        }
        for row in &b_rows {
            let mut sorted = row.clone();
            sorted.sort_unstable_by_key(|e| e.0);
            for (d, v) in sorted {
                row_idx.push(d);
                val.push(scale * v);
            }
            col_ptr.push(row_idx.len());
        }
        let size = n_dof + m;
        let sym = SymbolicSparseColMat::new_checked(size, size, col_ptr, None, row_idx);
        let matrix = SparseColMat::new(sym, val);
        let augmented = Some(Augmented::new(km, &b_rows, 1e3 * scale));
        Ok(SaddleSystem {
            n_dof,
            b_rows,
            matrix,
            k_start,
            k_len,
            scale,
            lu: None,
            augmented,
            factored: false,
            unsymmetric: false,
            last_uzawa_iterations: 0,
            last_krylov_iterations: 0,
        })
    }

    /// Uses the LU of the saddle matrix from now on (benchmarks compare the
    /// two routes; a run falls back by itself when K + αBᵀB is not
    /// positive definite).
    pub fn force_lu(&mut self) {
        self.augmented = None;
        self.factored = false;
    }

    /// Marks K as unsymmetric: solves on the Cholesky route then run
    /// FGMRES on the saddle matrix, preconditioned by the Cholesky + Uzawa
    /// solve of K_α (whose factor reads K's lower triangle, a symmetric
    /// approximation of K).
    pub fn set_unsymmetric(&mut self) {
        self.unsymmetric = true;
    }

    /// True while the Cholesky route is in use (false after a fall-back to LU).
    pub fn uses_cholesky(&self) -> bool {
        self.augmented.is_some()
    }

    fn lu_parts(&mut self) -> Result<&mut LuParts, LuError> {
        if self.lu.is_none() {
            let symbolic = factorize_symbolic_lu(self.matrix.symbolic(), Default::default())
                .map_err(LuError::from)?;
            let par = Par::Seq;
            let factor_buf = MemBuffer::try_new(
                symbolic.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
            )
            .map_err(|_| LuError::Generic(faer::sparse::FaerError::OutOfMemory))?;
            let solve_buf = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, par))
                .map_err(|_| LuError::Generic(faer::sparse::FaerError::OutOfMemory))?;
            self.lu = Some(LuParts {
                symbolic,
                numeric: NumericLu::new(),
                factor_buf,
                solve_buf,
            });
        }
        self.lu
            .as_mut()
            .ok_or(LuError::Generic(faer::sparse::FaerError::OutOfMemory))
    }

    /// Size 2N + m.
    pub fn size(&self) -> usize {
        self.matrix.ncols()
    }

    /// Stored entries of the saddle matrix.
    pub fn nnz(&self) -> usize {
        self.matrix.val().len()
    }

    /// The constraint scale s.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The constraint rows (dof, coefficient), unscaled.
    pub fn b_rows(&self) -> &[Vec<(usize, f64)>] {
        &self.b_rows
    }

    /// Copies the values of K into the K block (same order; no allocation).
    pub fn refill(&mut self, k: &Tangent) {
        let km = k.matrix();
        let kp = km.symbolic().col_ptr();
        let kv = km.val();
        let val = self.matrix.val_mut();
        for c in 0..self.n_dof {
            let (start, len) = (self.k_start[c], self.k_len[c]);
            val[start..start + len].copy_from_slice(&kv[kp[c]..kp[c] + len]);
        }
        if let Some(a) = self.augmented.as_mut() {
            a.refill(kv);
        }
        self.factored = false;
    }

    /// Numeric factorisation: Cholesky of K + αBᵀB (its symbolic part on
    /// the first call, reused after), or — when that matrix is not positive
    /// definite (a softening or unstable tangent) — LU of the saddle matrix
    /// from then on.
    pub fn factor(&mut self) -> Result<(), LuError> {
        if let Some(a) = self.augmented.as_mut() {
            if a.factor().is_ok() {
                self.factored = true;
                return Ok(());
            }
            self.augmented = None;
        }
        self.lu_parts()?;
        let parts = self
            .lu
            .as_mut()
            .ok_or(LuError::Generic(faer::sparse::FaerError::OutOfMemory))?;
        parts.symbolic.factorize_numeric_lu(
            &mut parts.numeric,
            self.matrix.as_ref(),
            Par::Seq,
            MemStack::new(&mut parts.factor_buf),
            Default::default(),
        )?;
        self.factored = true;
        Ok(())
    }

    /// Solves in place for a right-hand side of length 2N + m (the last m
    /// entries are the *scaled* constraint rows; see [`SaddleSystem::scale`]).
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        assert!(self.factored, "factor before solving");
        if self.unsymmetric && self.augmented.is_some() {
            self.fgmres(rhs);
            return;
        }
        self.last_krylov_iterations = 0;
        if let Some(a) = self.augmented.as_mut() {
            self.last_uzawa_iterations = a.solve(&self.b_rows, self.scale, rhs);
            return;
        }
        self.last_uzawa_iterations = 0;
        let n = self.size();
        let Some(parts) = self.lu.as_mut() else {
            return;
        };
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        faer::sparse::linalg::lu::LuRef::new_unchecked(&parts.symbolic, &parts.numeric)
            .solve_in_place_with_conj(Conj::No, mat, Par::Seq, MemStack::new(&mut parts.solve_buf));
    }
}

impl SaddleSystem {
    /// y = S x with the saddle matrix S = [K, sBᵀ; sB, 0] (CSC).
    fn saddle_product(&self, x: &[f64], y: &mut [f64]) {
        let (cp, ri, v) = (
            self.matrix.symbolic().col_ptr(),
            self.matrix.symbolic().row_idx(),
            self.matrix.val(),
        );
        y.iter_mut().for_each(|e| *e = 0.0);
        for (j, &xj) in x.iter().enumerate() {
            if xj != 0.0 {
                for e in cp[j]..cp[j + 1] {
                    y[ri[e]] += v[e] * xj;
                }
            }
        }
    }

    /// Solves S z = rhs in place by restarted flexible GMRES (Saad 1993),
    /// right-preconditioned by one Uzawa step on K_α = K + αBᵀB with the
    /// Cholesky factor of its lower triangle (a symmetric approximation of
    /// the unsymmetric K), to 1e-13 of ‖rhs‖: restarts of 40 directions, at
    /// most 10. (Flexible, so a preconditioner that iterates may be put in.)
    /// ```text
    /// z_j = M⁻¹ v_j,  w = S z_j,  Arnoldi on w;  x = Σ_j y_j z_j,  y = argmin ‖β e₁ − H̄ y‖
    /// ```
    fn fgmres(&mut self, rhs: &mut [f64]) {
        const RESTART: usize = 40;
        const RESTARTS: usize = 10;
        let n = self.size();
        let b = rhs.to_vec();
        let bnorm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut x = vec![0.0; n];
        self.last_uzawa_iterations = 0;
        self.last_krylov_iterations = 0;
        if bnorm == 0.0 {
            rhs.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        let tol = 1e-13 * bnorm;
        let mut r = vec![0.0; n];
        let mut w = vec![0.0; n];
        let mut v: Vec<Vec<f64>> = Vec::with_capacity(RESTART + 1);
        let mut z: Vec<Vec<f64>> = Vec::with_capacity(RESTART);
        for _ in 0..RESTARTS {
            // r = b − S x
            self.saddle_product(&x, &mut w);
            for k in 0..n {
                r[k] = b[k] - w[k];
            }
            let beta = r.iter().map(|e| e * e).sum::<f64>().sqrt();
            if beta <= tol {
                break;
            }
            v.clear();
            z.clear();
            v.push(r.iter().map(|e| e / beta).collect());
            let mut h = vec![[0.0f64; RESTART + 1]; RESTART];
            let (mut cs, mut sn) = ([0.0f64; RESTART], [0.0f64; RESTART]);
            let mut g = [0.0f64; RESTART + 1];
            g[0] = beta;
            let mut used = 0;
            for j in 0..RESTART {
                let mut zj = v[j].clone();
                if let Some(a) = self.augmented.as_mut() {
                    // One Uzawa step: z = K_α⁻¹ (r + αBᵀg) and its
                    // multiplier update, a fixed linear map (measured on
                    // the Kirsch plate at a/20: 1 step 5.0 s, 2 steps 6.3,
                    // 4 steps 8.5, up to 50 48.8 s; Newton takes 2
                    // iterations in each).
                    self.last_uzawa_iterations +=
                        a.solve_at_most(&self.b_rows, self.scale, &mut zj, 1);
                }
                self.saddle_product(&zj, &mut w);
                z.push(zj);
                for (i, vi) in v.iter().enumerate() {
                    let hij: f64 = w.iter().zip(vi).map(|(a, b)| a * b).sum();
                    h[j][i] = hij;
                    for (wk, vk) in w.iter_mut().zip(vi) {
                        *wk -= hij * vk;
                    }
                }
                let hn = w.iter().map(|e| e * e).sum::<f64>().sqrt();
                h[j][j + 1] = hn;
                // Apply the earlier rotations, then a new one for (j, j+1).
                for i in 0..j {
                    let (a, c) = (h[j][i], h[j][i + 1]);
                    h[j][i] = cs[i] * a + sn[i] * c;
                    h[j][i + 1] = -sn[i] * a + cs[i] * c;
                }
                let (a, c) = (h[j][j], h[j][j + 1]);
                let d = a.hypot(c);
                cs[j] = if d == 0.0 { 1.0 } else { a / d };
                sn[j] = if d == 0.0 { 0.0 } else { c / d };
                h[j][j] = d;
                h[j][j + 1] = 0.0;
                g[j + 1] = -sn[j] * g[j];
                g[j] *= cs[j];
                used = j + 1;
                self.last_krylov_iterations += 1;
                if g[j + 1].abs() <= tol || hn == 0.0 {
                    break;
                }
                v.push(w.iter().map(|e| e / hn).collect());
            }
            // Back substitution H y = g, x += Σ y_j z_j.
            let mut y = [0.0f64; RESTART];
            for i in (0..used).rev() {
                let mut s = g[i];
                for k in i + 1..used {
                    s -= h[k][i] * y[k];
                }
                y[i] = s / h[i][i];
            }
            for (yj, zj) in y.iter().zip(&z).take(used) {
                for (xk, zk) in x.iter_mut().zip(zj) {
                    *xk += yj * zk;
                }
            }
        }
        rhs.copy_from_slice(&x);
    }
}

impl Augmented {
    /// The pattern of K ∪ BᵀB, the map of K's entries into it, and α BᵀB.
    fn new(k: &SparseColMat<usize, f64>, b_rows: &[Vec<(usize, f64)>], alpha: f64) -> Self {
        let n = k.ncols();
        let (kp, kr) = (k.symbolic().col_ptr(), k.symbolic().row_idx());
        // Columns of BᵀB: for each row, every pair of its dofs.
        let mut bb_cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for row in b_rows {
            for &(i, vi) in row {
                for &(j, vj) in row {
                    bb_cols[j].push((i, alpha * vi * vj));
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(kr.len());
        let mut bb = Vec::with_capacity(kr.len());
        let mut k_pos = vec![0usize; kr.len()];
        col_ptr.push(0);
        for c in 0..n {
            let col = &mut bb_cols[c];
            col.sort_unstable_by_key(|e| e.0);
            // Merge K's rows (sorted) with BᵀB's (sorted, with duplicates).
            let (mut p, mut q) = (kp[c], 0usize);
            while p < kp[c + 1] || q < col.len() {
                let rk = if p < kp[c + 1] { kr[p] } else { usize::MAX };
                let rb = if q < col.len() { col[q].0 } else { usize::MAX };
                let r = rk.min(rb);
                row_idx.push(r);
                let mut v = 0.0;
                while q < col.len() && col[q].0 == r {
                    v += col[q].1;
                    q += 1;
                }
                if rk == r {
                    k_pos[p] = row_idx.len() - 1;
                    p += 1;
                }
                bb.push(v);
            }
            col_ptr.push(row_idx.len());
        }
        let sym = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let matrix = SparseColMat::new(sym, bb.clone());
        let m = b_rows.len();
        Augmented {
            alpha,
            matrix,
            k_pos,
            bb,
            chol: None,
            x: vec![0.0; n],
            lam: vec![0.0; m],
            work: vec![0.0; n],
            top: vec![0.0; n],
            bx: vec![0.0; m],
            g: vec![0.0; m],
        }
    }

    /// K_α ← K + α BᵀB from K's values (in K's CSC order).
    fn refill(&mut self, kv: &[f64]) {
        let val = self.matrix.val_mut();
        val.copy_from_slice(&self.bb);
        for (q, &v) in kv.iter().enumerate() {
            val[self.k_pos[q]] += v;
        }
    }

    fn factor(&mut self) -> Result<(), crate::solver::cholesky::FactorError> {
        match self.chol.as_mut() {
            Some(c) => c.refactor(&self.matrix),
            None => {
                self.chol = Some(crate::solver::cholesky::SparseCholesky::new(
                    &self.matrix,
                    1,
                    "augmented tangent K + αBᵀB",
                )?);
                Ok(())
            }
        }
    }

    /// Solves K x + Bᵀλ = r, B x = g (rhs = [r; s g], returns [x; λ/s]) by
    /// Uzawa iterations on the augmented Lagrangian, each with the true
    /// residual (so the iteration also refines the round-off of the
    /// ill-conditioned K_α solve):
    /// ```text
    /// x_{k+1} = x_k + K_α⁻¹ (r + αBᵀg − Bᵀλ_k − K_α x_k),   λ_{k+1} = λ_k + α (B x_{k+1} − g)
    /// ```
    /// The fixed point satisfies both equations exactly (K_α x = Kx + αBᵀBx
    /// and Bx = g). The error contracts by ≈ ‖K‖/(‖K‖ + α σ) per iteration
    /// (σ the smallest eigenvalue of B K⁻¹ Bᵀ in K's scale); α = 1e3 × mean
    /// |K_ii| gives a few iterations. Stops when the saddle residual falls
    /// below 1e-14 of the right-hand side or stops falling (after three).
    fn solve(&mut self, b_rows: &[Vec<(usize, f64)>], s: f64, rhs: &mut [f64]) -> usize {
        self.solve_at_most(b_rows, s, rhs, 50)
    }

    /// [`Augmented::solve`] with at most `max_iterations` Uzawa iterations
    /// (a few suffice for a preconditioner).
    fn solve_at_most(
        &mut self,
        b_rows: &[Vec<(usize, f64)>],
        s: f64,
        rhs: &mut [f64],
        max_iterations: usize,
    ) -> usize {
        let n = self.x.len();
        let alpha = self.alpha;
        let (r, gs) = rhs.split_at_mut(n);
        for (g, v) in self.g.iter_mut().zip(gs.iter()) {
            *g = v / s;
        }
        let g = std::mem::take(&mut self.g);
        self.x.iter_mut().for_each(|v| *v = 0.0);
        self.lam.iter_mut().for_each(|v| *v = 0.0);
        let rnorm = r.iter().map(|v| v * v).sum::<f64>().sqrt()
            + alpha * g.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut last = f64::INFINITY;
        let mut iterations = 0;
        let Some(chol) = self.chol.as_mut() else {
            return 0;
        };
        for k in 0..max_iterations {
            iterations = k + 1;
            // work = r + αBᵀg − Bᵀλ − K_α x
            {
                let (cp, ri, v) = (
                    self.matrix.symbolic().col_ptr(),
                    self.matrix.symbolic().row_idx(),
                    self.matrix.val(),
                );
                for j in 0..n {
                    let mut acc = 0.0;
                    for e in cp[j]..cp[j + 1] {
                        acc += v[e] * self.x[ri[e]];
                    }
                    self.work[j] = r[j] - acc;
                }
            }
            for (row, (&gr, &lr)) in b_rows.iter().zip(g.iter().zip(&self.lam)) {
                for &(d, v) in row {
                    self.work[d] += v * (alpha * gr - lr);
                }
            }
            // The saddle residual: K x + Bᵀλ − r = −(work) + αBᵀ(Bx − g); B x − g.
            for (bx, row) in self.bx.iter_mut().zip(b_rows) {
                *bx = row.iter().map(|&(d, v)| v * self.x[d]).sum();
            }
            let mut res2 = 0.0;
            {
                let top = &mut self.top;
                top.copy_from_slice(&self.work);
                for (row, (&bx, &gr)) in b_rows.iter().zip(self.bx.iter().zip(&g)) {
                    for &(d, v) in row {
                        top[d] -= alpha * v * (bx - gr);
                    }
                }
                res2 += top.iter().map(|v| v * v).sum::<f64>();
                res2 += (alpha * alpha)
                    * self
                        .bx
                        .iter()
                        .zip(&g)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>();
            }
            let res = res2.sqrt();
            if std::env::var("CPM_DEBUG_UZAWA").is_ok() {
                eprintln!("uzawa k {k} res {res:.3e} rnorm {rnorm:.3e}");
            }
            // Converged, or stagnating at round-off (the first iterates may
            // raise the residual while λ builds up, so only after three).
            if k > 0 && (res <= 1e-14 * rnorm || (k >= 3 && res >= 0.9 * last)) {
                break;
            }
            last = res;
            chol.solve_in_place(&mut self.work);
            for (x, d) in self.x.iter_mut().zip(&self.work) {
                *x += d;
            }
            for (l, (row, &gr)) in self.lam.iter_mut().zip(b_rows.iter().zip(&g)) {
                let bx: f64 = row.iter().map(|&(d, v)| v * self.x[d]).sum();
                *l += alpha * (bx - gr);
            }
        }
        r.copy_from_slice(&self.x);
        for (o, l) in gs.iter_mut().zip(&self.lam) {
            *o = l / s;
        }
        self.g = g;
        iterations
    }
}

/// The system the quasi-static Newton solver solves: the discretisation
/// of r(u) = f_int(u) − λ f_ext with B u = λ ḡ. The solver reads nothing
/// else of the model (src/model.rs implements it for `Model`).
pub trait QuasiStaticSystem {
    /// Number of particles (2 displacement unknowns each).
    fn n(&self) -> usize;
    /// The integration rule (points, weights, shape rows).
    fn rule(&self) -> &IntegrationRule;
    /// The transpose of its shape table (the gather of f_int, the tangent's
    /// pattern).
    fn transpose(&self) -> &Transpose;
    /// The material at the points.
    fn material(&self) -> &dyn Material;
    /// The constraint rows of B as (dof 2I + i, N_I(X_J) a_i), and ḡ (the
    /// full prescribed values, read as displacements at λ = 1).
    #[allow(clippy::type_complexity)]
    fn constraint_rows(&self) -> (Vec<Vec<(usize, f64)>>, Vec<f64>);
    /// f_ext at λ = 1.
    fn external_force(&self) -> Vec<[f64; 2]>;
}

/// The constraint rows of a system ([`QuasiStaticSystem::constraint_rows`]).
#[allow(clippy::type_complexity)]
pub fn constraint_rows<S: QuasiStaticSystem>(system: &S) -> (Vec<Vec<(usize, f64)>>, Vec<f64>) {
    system.constraint_rows()
}

/// f_ext at λ = 1 of a system ([`QuasiStaticSystem::external_force`]).
pub fn external_force<S: QuasiStaticSystem>(system: &S) -> Vec<[f64; 2]> {
    system.external_force()
}

/// The committed state of the quasi-static phase after a converged
/// nominal load step: what the next step reads (a checkpoint of the phase).
/// The tangent, its factorisation and the trial arrays are rebuilt from it
/// by the next iteration; the constraint scale is fixed by the tangent at
/// u = 0, which [`Newton::new`] assembles again.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct NewtonState {
    /// The last converged nominal step (1-based).
    pub step: usize,
    /// Committed load factor λ.
    pub load: f64,
    /// Displacement coefficients u.
    pub u: Vec<[f64; 2]>,
    /// Multipliers μ.
    pub mu: Vec<f64>,
    /// Material outputs at the integration points.
    pub points: Vec<PointOutput>,
    /// Committed history.
    pub history: Vec<f64>,
    /// Counters and history of the iterations so far.
    pub stats: NewtonStats,
    /// True while the saddle system is solved by Cholesky + Uzawa (false
    /// after a fall-back to LU).
    pub cholesky: bool,
}

/// The quasi-static Newton solver and its state, over the system `S` it
/// solves (the model: `Newton<Model>`).
#[derive(Debug)]
pub struct Newton<S: QuasiStaticSystem> {
    /// The system (handed back at the end).
    pub model: S,
    /// Parameters.
    pub params: NewtonParams,
    /// Displacement coefficients u (committed state).
    pub u: Vec<[f64; 2]>,
    /// Multipliers μ (committed state); −Bᵀμ is the reaction.
    pub mu: Vec<f64>,
    /// Committed load factor λ.
    pub load: f64,
    /// Counters and history.
    pub stats: NewtonStats,
    /// Material outputs at the integration points of the committed state.
    pub points: Vec<PointOutput>,
    f_ext: Vec<[f64; 2]>,
    g_bar: Vec<f64>,
    tangent: Tangent,
    system: SaddleSystem,
    tangents: Vec<Tangent2>,
    trial: Vec<PointOutput>,
    hist_old: Vec<f64>,
    hist_new: Vec<f64>,
    f_int: Vec<[f64; 2]>,
    rhs: Vec<f64>,
    reac: Vec<f64>,
    u_trial: Vec<[f64; 2]>,
    mu_trial: Vec<f64>,
}

impl<S: QuasiStaticSystem> Newton<S> {
    /// Solves with the LU of the saddle matrix instead of Cholesky + Uzawa
    /// (for comparisons; see [`SaddleSystem::force_lu`]).
    pub fn force_lu(&mut self) {
        self.system.force_lu();
    }

    /// True while the Cholesky route is in use.
    pub fn uses_cholesky(&self) -> bool {
        self.system.uses_cholesky()
    }

    /// Sets up at λ = 0: history initialised, the tangent at u = 0
    /// assembled (it fixes the constraint scale), the symbolic LU computed.
    pub fn new(model: S, f_ext: Vec<[f64; 2]>, params: NewtonParams) -> Result<Self, NewtonError> {
        let n = model.n();
        let np = model.rule().len();
        let hl = model.material().history_len();
        let mut hist_old = vec![0.0; hl * np];
        if hl > 0 {
            for h in hist_old.chunks_mut(hl) {
                model.material().init_history(h);
            }
        }
        let (b_rows, g_bar) = model.constraint_rows();
        let mut tangents = vec![[[0.0; 4]; 4]; np];
        let mut trial = vec![PointOutput::default(); np];
        let mut hist_new = hist_old.clone();
        let mut f_int = vec![[0.0; 2]; n];
        let u = vec![[0.0; 2]; n];
        evaluate(
            &model,
            &u,
            &hist_old,
            &mut hist_new,
            &mut trial,
            &mut tangents,
            &mut f_int,
        )
        .map_err(NewtonError::Material)?;
        let mut tangent = Tangent::new(model.rule(), model.transpose());
        tangent.assemble(model.rule(), model.transpose(), &tangents);
        let m = b_rows.len();
        let mut system = SaddleSystem::new(&tangent, b_rows).map_err(NewtonError::Factor)?;
        if model.transpose().correction.is_some() {
            // The corrected test gradients make K unsymmetric (Petrov–
            // Galerkin): the Cholesky route of K + αBᵀB becomes the
            // preconditioner of FGMRES (LU if the factor fails, as ever).
            system.set_unsymmetric();
        }
        let stats = NewtonStats {
            symbolic_factorisations: 1,
            ..Default::default()
        };
        Ok(Newton {
            params,
            u_trial: u.clone(),
            u,
            mu: vec![0.0; m],
            mu_trial: vec![0.0; m],
            load: 0.0,
            stats,
            points: trial.clone(),
            f_ext,
            g_bar,
            tangent,
            system,
            tangents,
            trial,
            hist_old,
            hist_new,
            f_int,
            rhs: vec![0.0; 2 * n + m],
            reac: vec![0.0; 2 * n],
            model,
        })
    }

    /// The consistent tangent (values of the last iteration).
    pub fn tangent(&self) -> &Tangent {
        &self.tangent
    }

    /// The saddle-point system.
    pub fn system(&self) -> &SaddleSystem {
        &self.system
    }

    /// Committed history (per integration point, `history_len` values each).
    pub fn history(&self) -> &[f64] {
        &self.hist_old
    }

    /// Reaction forces −Bᵀμ on the particles' coefficients.
    pub fn reaction(&self) -> Vec<[f64; 2]> {
        let mut r = vec![[0.0; 2]; self.model.n()];
        for (row, &m) in self.system.b_rows().iter().zip(&self.mu) {
            for &(d, v) in row {
                r[d / 2][d % 2] -= m * v;
            }
        }
        r
    }

    /// Residual r = ‖(f_int + Bᵀμ − λf, s(Bu − λḡ))‖ and the force scale,
    /// leaving the Newton right-hand side [λf − f_int; s(λḡ − Bu)] in `rhs`.
    fn residual(&mut self, lam: f64) -> (f64, f64) {
        let n = self.model.n();
        let s = self.system.scale();
        // rhs top = λ f − f_int; residual top = Bᵀμ − rhs top.
        for i in 0..n {
            for c in 0..2 {
                self.rhs[2 * i + c] = lam * self.f_ext[i][c] - self.f_int[i][c];
            }
        }
        let reac = &mut self.reac;
        reac.iter_mut().for_each(|x| *x = 0.0);
        for (row, &m) in self.system.b_rows().iter().zip(&self.mu_trial) {
            for &(d, v) in row {
                reac[d] += m * v;
            }
        }
        let mut r2: f64 = reac
            .iter()
            .zip(&self.rhs[..2 * n])
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        for (r, row) in self.system.b_rows().iter().enumerate() {
            let bu: f64 = row
                .iter()
                .map(|&(d, v)| v * self.u_trial[d / 2][d % 2])
                .sum();
            let c = s * (lam * self.g_bar[r] - bu);
            self.rhs[2 * n + r] = c;
            r2 += c * c;
        }
        let fext = lam
            * self
                .f_ext
                .iter()
                .map(|f| f[0] * f[0] + f[1] * f[1])
                .sum::<f64>()
                .sqrt();
        let freac = self.reac.iter().map(|x| x * x).sum::<f64>().sqrt();
        (r2.sqrt(), fext.max(freac))
    }

    /// One attempt at λ = `lam` from the committed state. Ok(iterations) on
    /// convergence, Err((iterations, residual, failure)) otherwise.
    #[allow(clippy::type_complexity)]
    fn attempt(
        &mut self,
        step: usize,
        attempt: usize,
        lam: f64,
    ) -> Result<usize, (usize, f64, Option<PointFailure>, Option<LuError>)> {
        let n = self.model.n();
        self.u_trial.clone_from(&self.u);
        self.mu_trial.clone_from(&self.mu);
        let mut increment = 0.0;
        let mut r0 = f64::NAN;
        for k in 0..=self.params.max_iterations {
            if let Err(p) = evaluate(
                &self.model,
                &self.u_trial,
                &self.hist_old,
                &mut self.hist_new,
                &mut self.trial,
                &mut self.tangents,
                &mut self.f_int,
            ) {
                return Err((k, f64::NAN, Some(p), None));
            }
            let (r, scale) = self.residual(lam);
            self.stats.iterations.push(IterationRecord {
                step,
                attempt,
                load: lam,
                iteration: k,
                residual: r,
                scale,
                increment,
            });
            if k == 0 {
                r0 = r;
            }
            let unorm = self
                .u_trial
                .iter()
                .map(|x| x[0] * x[0] + x[1] * x[1])
                .sum::<f64>()
                .sqrt();
            let converged = r == 0.0
                || r <= self.params.rtol * scale
                || (k > 0 && increment <= self.params.utol * unorm);
            if converged {
                return Ok(k);
            }
            if !r.is_finite() || (k > 0 && r > 1e6 * r0) || k == self.params.max_iterations {
                return Err((k, r, None, None));
            }
            self.tangent
                .assemble(self.model.rule(), self.model.transpose(), &self.tangents);
            self.system.refill(&self.tangent);
            if let Err(e) = self.system.factor() {
                return Err((k, r, None, Some(e)));
            }
            self.stats.numeric_factorisations += 1;
            let mut rhs = std::mem::take(&mut self.rhs);
            self.system.solve_in_place(&mut rhs);
            let s = self.system.scale();
            let mut inc2 = 0.0;
            for i in 0..n {
                for c in 0..2 {
                    let d = rhs[2 * i + c];
                    self.u_trial[i][c] += d;
                    inc2 += d * d;
                }
            }
            for (r, m) in self.mu_trial.iter_mut().enumerate() {
                *m = s * rhs[2 * n + r];
            }
            self.rhs = rhs;
            increment = inc2.sqrt();
            if !increment.is_finite() {
                return Err((k + 1, f64::NAN, None, None));
            }
        }
        unreachable!("the loop returns at k = max_iterations")
    }

    /// Advances the committed state to λ = `target` as nominal step `step`,
    /// halving the increment on failure (up to `max_cutbacks` times).
    pub fn advance_to(&mut self, step: usize, target: f64) -> Result<(), NewtonError> {
        let mut inc = target - self.load;
        let mut cutbacks = 0;
        let mut attempt = 0;
        while self.load < target - 1e-14 * target.abs().max(1.0) {
            let lam = (self.load + inc).min(target);
            match self.attempt(step, attempt, lam) {
                Ok(k) => {
                    std::mem::swap(&mut self.hist_old, &mut self.hist_new);
                    self.u.clone_from(&self.u_trial);
                    self.mu.clone_from(&self.mu_trial);
                    self.points.clone_from(&self.trial);
                    self.load = lam;
                    self.stats.steps.push(StepRecord {
                        step,
                        load: lam,
                        iterations: k,
                        cutbacks,
                    });
                }
                Err((k, r, point, lu)) => {
                    if let Some(e) = lu {
                        return Err(NewtonError::Factor(e));
                    }
                    if cutbacks == self.params.max_cutbacks {
                        return Err(match point {
                            Some(p) => NewtonError::Material(p),
                            None => NewtonError::Diverged {
                                step,
                                load: lam,
                                iterations: k,
                                residual: r,
                            },
                        });
                    }
                    cutbacks += 1;
                    self.stats.cutbacks += 1;
                    inc *= 0.5;
                }
            }
            attempt += 1;
        }
        Ok(())
    }

    /// Runs all `load_steps` to λ = 1, calling `on_step` after each nominal step.
    pub fn solve_with(&mut self, on_step: impl FnMut(&Newton<S>)) -> Result<(), NewtonError> {
        self.solve_from(1, on_step)
    }

    /// Runs the nominal steps `first..=load_steps` (after a restore, the
    /// step after the checkpoint's), calling `on_step` after each.
    pub fn solve_from(
        &mut self,
        first: usize,
        mut on_step: impl FnMut(&Newton<S>),
    ) -> Result<(), NewtonError> {
        let steps = self.params.load_steps.max(1);
        for s in first..=steps {
            self.advance_to(s, s as f64 / steps as f64)?;
            on_step(self);
        }
        Ok(())
    }

    /// The committed state after nominal step `step`.
    pub fn state(&self, step: usize) -> NewtonState {
        NewtonState {
            step,
            load: self.load,
            u: self.u.clone(),
            mu: self.mu.clone(),
            points: self.points.clone(),
            history: self.hist_old.clone(),
            stats: self.stats.clone(),
            cholesky: self.uses_cholesky(),
        }
    }

    /// Puts a checkpoint's committed state into a solver set up for the
    /// same model (sizes checked: the message names what differs).
    pub fn restore(&mut self, st: NewtonState) -> Result<(), String> {
        let checks = [
            ("u", st.u.len(), self.u.len()),
            ("multipliers", st.mu.len(), self.mu.len()),
            ("integration points", st.points.len(), self.points.len()),
            ("history", st.history.len(), self.hist_old.len()),
        ];
        for (what, got, want) in checks {
            if got != want {
                return Err(format!(
                    "{what} has {got} entries, the model {want}: a different discretisation"
                ));
            }
        }
        if !st.cholesky {
            self.force_lu();
        }
        self.load = st.load;
        self.u_trial.clone_from(&st.u);
        self.u = st.u;
        self.mu_trial.clone_from(&st.mu);
        self.mu = st.mu;
        self.trial.clone_from(&st.points);
        self.points = st.points;
        self.hist_new.clone_from(&st.history);
        self.hist_old = st.history;
        self.stats = st.stats;
        Ok(())
    }

    /// Runs all `load_steps` to λ = 1.
    pub fn solve(&mut self) -> Result<&NewtonStats, NewtonError> {
        self.solve_with(|_| {})?;
        Ok(&self.stats)
    }
}

/// Material update with tangent at every integration point from
/// `hist_old` into `hist_new` (quasi-static: Δt = 0, room temperature),
/// then f_int by the deterministic gather of [`crate::physics::momentum`].
fn evaluate<S: QuasiStaticSystem>(
    model: &S,
    u: &[[f64; 2]],
    hist_old: &[f64],
    hist_new: &mut [f64],
    trial: &mut [PointOutput],
    tangents: &mut [Tangent2],
    f_int: &mut [[f64; 2]],
) -> Result<(), PointFailure> {
    let rule = model.rule();
    let shapes = &rule.shapes;
    let material = model.material();
    let hl = material.history_len();
    for_each_point(trial, tangents, hist_new, hl, |g, out, a, hn| {
        let input = PointInput {
            f: deformation_gradient(shapes, g, u),
            dt: 0.0,
            temperature: None,
        };
        (*out, *a) = material
            .update_with_tangent(&input, &hist_old[g * hl..(g + 1) * hl], hn)
            .map_err(|error| PointFailure::new(rule, g, error))?;
        Ok(())
    })?;
    gather(model.transpose(), trial, f_int);
    Ok(())
}
