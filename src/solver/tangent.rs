//! The global consistent tangent K = ∂f_int/∂u of the EFG momentum term.
//!
//! # Derivation
//!
//! With f_int,(I,i) = Σ_g w_g P_ij(F_g) ∂_j N_I(X_g) and
//! F_g,kl = δ_kl + Σ_J u_(J,k) ∂_l N_J(X_g), the chain rule gives
//! ```text
//! K_(I,i),(J,k) = ∂f_int,(I,i)/∂u_(J,k) = Σ_g w_g ∂_j N_I(X_g) A_ijkl(F_g) ∂_l N_J(X_g),
//! A_ijkl = ∂P_ij/∂F_kl    (the algorithmic tangent of the material update, history fixed)
//! ```
//! (Einstein summation on j, l; indices in the row-major [`Tangent2`]
//! layout `A[2i + j][2k + l]`). K is exact — and Newton's method quadratic —
//! exactly when A is the consistent tangent of the very update that produced
//! P: [`crate::material::Material::update_with_tangent`] (analytical for
//! Johnson–Cook and neo-Hookean, central finite differences otherwise).
//! For hyperelastic materials A has the major symmetry A_ijkl = A_klij and K
//! is symmetric; the algorithmic tangent of a return map is symmetric too
//! for associative J2 flow, but not for the rate-dependent JC branch with a
//! one-sided slope, so K is stored in full (both triangles).
//!
//! With the variationally consistent correction (src/discretization/
//! consistency.rs) the test gradient is ∇̃N_I = ∇N_I + Ξ_I p while F keeps
//! the table's ∇N_J, so K_(I,i),(J,k) = Σ_g w_g ∂̃_j N_I A_ijkl ∂_l N_J:
//! the corrected gradient on the row side only, and K is not symmetric.
//!
//! # Storage
//!
//! 2N × 2N compressed sparse columns (faer), dof (I, i) ↦ 2I + i. Particles
//! I and J couple when they share an integration point; that scalar
//! adjacency is built once (an O(nnz) sweep like
//! [`crate::solver::mass::consistent_matrix`]), and the 2 × 2 blocks are laid
//! out so that columns 2J and 2J + 1 share the row list
//! {2I, 2I + 1 : I ~ J} in increasing order. [`Tangent::assemble`] refills
//! the values in place: parallel over particles J, each writing only its own
//! two columns, summing over the integration points in a fixed order, so
//! the result does not depend on the thread count.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use rayon::prelude::*;

use crate::discretization::IntegrationRule;
use crate::material::Tangent2;
use crate::physics::momentum::Transpose;

/// The consistent tangent K with its fixed sparsity pattern.
#[derive(Debug)]
pub struct Tangent {
    /// K (2N × 2N, full CSC, both triangles).
    matrix: SparseColMat<usize, f64>,
    /// Scalar adjacency: for particle J, `adj[adj_start[J]..adj_start[J+1]]`
    /// are the particles I coupled to J, increasing.
    adj_start: Vec<usize>,
    adj: Vec<u32>,
}

impl Tangent {
    /// Builds the pattern from the integration rule (values zero).
    pub fn new(rule: &IntegrationRule, tr: &Transpose) -> Self {
        let n = tr.start.len() - 1;
        let t = &rule.shapes;
        let lists: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map_init(
                || (vec![false; n], Vec::<u32>::new()),
                |(seen, touched), jp| {
                    for k in tr.start[jp]..tr.start[jp + 1] {
                        let g = tr.point[k] as usize;
                        for e in t.range(g) {
                            let i = t.index[e];
                            if !seen[i as usize] {
                                seen[i as usize] = true;
                                touched.push(i);
                            }
                        }
                    }
                    touched.sort_unstable();
                    for &i in touched.iter() {
                        seen[i as usize] = false;
                    }
                    std::mem::take(touched)
                },
            )
            .collect();
        let mut adj_start = Vec::with_capacity(n + 1);
        adj_start.push(0);
        let mut adj = Vec::new();
        for l in &lists {
            adj.extend_from_slice(l);
            adj_start.push(adj.len());
        }
        drop(lists);
        // Columns 2J and 2J+1 each hold rows {2I, 2I+1 : I ∈ adj(J)}.
        let mut col_ptr = Vec::with_capacity(2 * n + 1);
        let mut row_idx = Vec::with_capacity(4 * adj.len());
        col_ptr.push(0);
        for jp in 0..n {
            for _k in 0..2 {
                for &i in &adj[adj_start[jp]..adj_start[jp + 1]] {
                    row_idx.push(2 * i as usize);
                    row_idx.push(2 * i as usize + 1);
                }
                col_ptr.push(row_idx.len());
            }
        }
        let nnz = row_idx.len();
        let sym = SymbolicSparseColMat::new_checked(2 * n, 2 * n, col_ptr, None, row_idx);
        Tangent {
            matrix: SparseColMat::new(sym, vec![0.0; nnz]),
            adj_start,
            adj,
        }
    }

    /// Number of particles N.
    pub fn particles(&self) -> usize {
        self.adj_start.len() - 1
    }

    /// The matrix (values of the last [`Tangent::assemble`]).
    pub fn matrix(&self) -> &SparseColMat<usize, f64> {
        &self.matrix
    }

    /// Stored entries of K.
    pub fn nnz(&self) -> usize {
        self.matrix.val().len()
    }

    /// Bytes held (pattern and values).
    pub fn bytes(&self) -> usize {
        self.nnz() * 16 + self.adj.len() * 4 + self.adj_start.len() * 16
    }

    /// Refills K from the material tangents A_g at the integration points
    /// (`tangents[g]`, row-major `A[2i + j][2k + l] = ∂P_ij/∂F_kl`), in place.
    pub fn assemble(&mut self, rule: &IntegrationRule, tr: &Transpose, tangents: &[Tangent2]) {
        let n = self.particles();
        assert_eq!(
            tangents.len(),
            rule.len(),
            "one tangent per integration point"
        );
        let t = &rule.shapes;
        let corr = tr.correction.as_ref();
        let adj_start = &self.adj_start;
        let adj = &self.adj;
        // Split the value array into the disjoint (2 columns) block of each particle J.
        let val = self.matrix.val_mut();
        let mut blocks: Vec<&mut [f64]> = Vec::with_capacity(n);
        let mut rest = val;
        for jp in 0..n {
            let len = 4 * (adj_start[jp + 1] - adj_start[jp]);
            let (a, b) = rest.split_at_mut(len);
            blocks.push(a);
            rest = b;
        }
        blocks
            .into_par_iter()
            .enumerate()
            .with_min_len(64)
            .for_each_init(
                || vec![u32::MAX; n],
                |pos, (jp, block)| {
                    let list = &adj[adj_start[jp]..adj_start[jp + 1]];
                    let m = list.len();
                    for (p, &i) in list.iter().enumerate() {
                        pos[i as usize] = p as u32;
                    }
                    block.iter_mut().for_each(|x| *x = 0.0);
                    for q in tr.start[jp]..tr.start[jp + 1] {
                        let g = tr.point[q] as usize;
                        // w_g ∇N_J(X_g), the trial side: the table's
                        // gradient (the transpose's cache holds the
                        // corrected test gradient when there is a
                        // correction).
                        let wg = match corr {
                            None => tr.wgrad[q],
                            Some(_) => {
                                let d = t.grad[tr.entry[q] as usize];
                                let w = rule.weights[g];
                                [w * d[0], w * d[1]]
                            }
                        };
                        let a = &tangents[g];
                        // c[k][i][j] = Σ_l A[2i+j][2k+l] (w ∂_l N_J)
                        let mut c = [[[0.0; 2]; 2]; 2];
                        for (k, ck) in c.iter_mut().enumerate() {
                            for (i, cki) in ck.iter_mut().enumerate() {
                                for (j, ckij) in cki.iter_mut().enumerate() {
                                    let r = &a[2 * i + j];
                                    *ckij = r[2 * k] * wg[0] + r[2 * k + 1] * wg[1];
                                }
                            }
                        }
                        for e in t.range(g) {
                            let p = pos[t.index[e] as usize] as usize;
                            // ∇̃N_I(X_g), the test side.
                            let dn = match corr {
                                None => t.grad[e],
                                Some(c) => {
                                    let d = t.grad[e];
                                    let x = c.at(t.index[e] as usize, rule.points[g]);
                                    [d[0] + x[0], d[1] + x[1]]
                                }
                            };
                            for (k, ck) in c.iter().enumerate() {
                                let col = &mut block[k * 2 * m..(k + 1) * 2 * m];
                                col[2 * p] += ck[0][0] * dn[0] + ck[0][1] * dn[1];
                                col[2 * p + 1] += ck[1][0] * dn[0] + ck[1][1] * dn[1];
                            }
                        }
                    }
                    for &i in list {
                        pos[i as usize] = u32::MAX;
                    }
                },
            );
    }
}
