//! Cholesky factorisations: sparse (faer, supernodal or simplicial as faer
//! chooses, AMD ordering) with a reusable solve workspace, and a small dense
//! one for constraint systems.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};

/// A factorisation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FactorError {
    /// The matrix is not (numerically) positive definite.
    #[error("the {what} matrix is not positive definite")]
    NotPositiveDefinite {
        /// What was factored ("consistent mass", "constraint system").
        what: String,
    },
    /// faer could not build the structure (out of memory, bad indices).
    #[error("cannot factor the {what} matrix: {detail}")]
    Structure {
        /// What was factored.
        what: String,
        /// faer's message.
        detail: String,
    },
}

/// Sparse symmetric positive definite factorisation L Lᵀ = A with a
/// preallocated solve workspace: `solve_in_place` does not allocate.
pub struct SparseCholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    buf: MemBuffer,
    numeric_buf: MemBuffer,
    n: usize,
    rhs_cols: usize,
    what: String,
}

impl std::fmt::Debug for SparseCholesky {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "SparseCholesky(n = {}, nnz(L) = {})",
            self.n,
            self.values.len()
        )
    }
}

impl SparseCholesky {
    /// Factors a symmetric matrix given in CSC form (only the lower triangle
    /// is read). `rhs_cols` is the number of right-hand sides solved at once.
    pub fn new(
        a: &SparseColMat<usize, f64>,
        rhs_cols: usize,
        what: &str,
    ) -> Result<Self, FactorError> {
        let structure = |e: &dyn std::fmt::Debug| FactorError::Structure {
            what: what.to_string(),
            detail: format!("{e:?}"),
        };
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .map_err(|e| structure(&e))?;
        let values = vec![0.0; symbolic.len_val()];
        let par = Par::Seq;
        let numeric_buf = MemBuffer::try_new(
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|e| structure(&e))?;
        let buf = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(rhs_cols, par))
            .map_err(|e| structure(&e))?;
        let mut c = SparseCholesky {
            n: a.nrows(),
            symbolic,
            values,
            buf,
            numeric_buf,
            rhs_cols,
            what: what.to_string(),
        };
        c.refactor(a)?;
        Ok(c)
    }

    /// Numeric refactorisation of a matrix with the *same* sparsity pattern
    /// as the one this factor was built for (the symbolic analysis and the
    /// workspaces are reused: no allocation).
    pub fn refactor(&mut self, a: &SparseColMat<usize, f64>) -> Result<(), FactorError> {
        self.symbolic
            .factorize_numeric_llt(
                &mut self.values,
                a.as_ref(),
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut self.numeric_buf),
                Default::default(),
            )
            .map(|_| ())
            .map_err(|_| FactorError::NotPositiveDefinite {
                what: self.what.clone(),
            })
    }

    /// Solves A X = B in place for a column-major `rhs` of `rhs_cols` columns.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        debug_assert_eq!(rhs.len(), self.n * self.rhs_cols);
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, self.rhs_cols);
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            mat,
            Par::Seq,
            MemStack::new(&mut self.buf),
        );
    }

    /// Solves A X = B for a column-major `rhs` with `ncols` columns at once
    /// (blocked: much faster than column by column). Allocates its own
    /// workspace: for set-up, not for the time loop.
    pub fn solve_many(&self, rhs: &mut [f64], ncols: usize) -> Result<(), FactorError> {
        let par = Par::Seq;
        let mut buf = MemBuffer::try_new(self.symbolic.solve_in_place_scratch::<f64>(ncols, par))
            .map_err(|e| FactorError::Structure {
            what: "multi-column solve".into(),
            detail: format!("{e:?}"),
        })?;
        let mat = MatMut::from_column_major_slice_mut(rhs, self.n, ncols);
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            mat,
            par,
            MemStack::new(&mut buf),
        );
        Ok(())
    }

    /// Order of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Nonzeros of the factor.
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }
}

/// Builds a CSC matrix from triplets (duplicates summed).
pub fn csc_from_triplets(
    n: usize,
    t: &[Triplet<usize, usize, f64>],
    what: &str,
) -> Result<SparseColMat<usize, f64>, FactorError> {
    SparseColMat::try_new_from_triplets(n, n, t).map_err(|e| FactorError::Structure {
        what: what.to_string(),
        detail: format!("{e:?}"),
    })
}

/// Dense Cholesky of a small SPD matrix, stored row-major lower triangle.
#[derive(Debug, Clone)]
pub struct DenseCholesky {
    n: usize,
    l: Vec<f64>,
    /// The envelope: `first[i]` is the first column of row i of L that
    /// may be nonzero (that of A; Cholesky fills nothing left of it).
    first: Vec<usize>,
    /// Rows k > i with `first[k] ≤ i`, ascending, for each column i (the
    /// envelope by columns: the back substitution's terms l_ki).
    col_ptr: Vec<usize>,
    col_rows: Vec<u32>,
}

impl DenseCholesky {
    /// Factors the row-major n×n SPD matrix `a` (its lower triangle is
    /// read).
    ///
    /// *Envelope (profile) Cholesky.* Row i of L is zero left of the
    /// first nonzero column of row i of A (no fill outside the envelope),
    /// so the dot products l_ij = (a_ij − Σ_k l_ik l_jk)/l_jj start at
    /// k = max(first_i, first_j), and rows whose envelope starts after j
    /// are skipped. The terms left out are exact zeros and the kept ones
    /// are summed in the same order as the full dense loop, so the factor
    /// is the dense factor bit for bit (up to the sign of zero entries).
    /// Collocated constraint systems with a lumped mass are banded (rows
    /// couple only particles within two supports), so the cost falls from
    /// n³/3 to about n b² for a band of width b; a full matrix (consistent
    /// mass) costs what the dense loop did. The rows below each pivot are
    /// factored in parallel; each entry's arithmetic is the same on any
    /// number of threads.
    pub fn new(n: usize, a: &[f64], what: &str) -> Result<Self, FactorError> {
        use rayon::prelude::*;
        let first: Vec<usize> = (0..n)
            .map(|i| (0..i).find(|&k| a[i * n + k] != 0.0).unwrap_or(i))
            .collect();
        let mut l = a.to_vec();
        for j in 0..n {
            let fj = first[j];
            let (done, rest) = l.split_at_mut((j + 1) * n);
            let row_j = &mut done[j * n..];
            let mut d = row_j[j];
            for &x in &row_j[fj..j] {
                d -= x * x;
            }
            if d.is_nan() || d <= 0.0 {
                return Err(FactorError::NotPositiveDefinite {
                    what: what.to_string(),
                });
            }
            let d = d.sqrt();
            row_j[j] = d;
            let row_j = &done[j * n..j * n + j];
            rest.par_chunks_mut(n)
                .zip(first[j + 1..].par_iter())
                .with_min_len(64)
                .for_each(|(row_i, &fi)| {
                    if fi > j {
                        return;
                    }
                    let k0 = fi.max(fj);
                    let mut s = row_i[j];
                    for (x, y) in row_i[k0..j].iter().zip(&row_j[k0..j]) {
                        s -= x * y;
                    }
                    row_i[j] = s / d;
                });
        }
        let mut col_ptr = vec![0usize; n + 1];
        for (k, &fk) in first.iter().enumerate() {
            for c in &mut col_ptr[fk + 1..k + 1] {
                *c += 1;
            }
        }
        for i in 0..n {
            col_ptr[i + 1] += col_ptr[i];
        }
        let mut fill = col_ptr.clone();
        let mut col_rows = vec![0u32; col_ptr[n]];
        for (k, &fk) in first.iter().enumerate() {
            for i in fk..k {
                col_rows[fill[i]] = k as u32;
                fill[i] += 1;
            }
        }
        Ok(DenseCholesky {
            n,
            l,
            first,
            col_ptr,
            col_rows,
        })
    }

    /// Solves A x = b in place (within the envelope; the same arithmetic
    /// as the full dense substitutions).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let f = self.first[i];
            let row = &self.l[i * n + f..i * n + i];
            let s = b[i] - row.iter().zip(&b[f..i]).map(|(l, x)| l * x).sum::<f64>();
            b[i] = s / self.l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for &k in &self.col_rows[self.col_ptr[i]..self.col_ptr[i + 1]] {
                let k = k as usize;
                s -= self.l[k * n + i] * b[k];
            }
            b[i] = s / self.l[i * n + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_and_dense_solve_a_laplacian() {
        // 1D Laplacian + identity, n = 50: residual at round-off (1e-12 × ‖b‖).
        let n = 50;
        let mut t = Vec::new();
        let mut dense = vec![0.0; n * n];
        for i in 0..n {
            t.push(Triplet::new(i, i, 3.0));
            dense[i * n + i] = 3.0;
            if i + 1 < n {
                t.push(Triplet::new(i, i + 1, -1.0));
                t.push(Triplet::new(i + 1, i, -1.0));
                dense[i * n + i + 1] = -1.0;
                dense[(i + 1) * n + i] = -1.0;
            }
        }
        let a = csc_from_triplets(n, &t, "test").unwrap();
        let mut s = SparseCholesky::new(&a, 2, "test").unwrap();
        let mut rhs: Vec<f64> = (0..2 * n).map(|i| (i as f64).sin()).collect();
        let b = rhs.clone();
        s.solve_in_place(&mut rhs);
        let d = DenseCholesky::new(n, &dense, "test").unwrap();
        let mut x2 = b[..n].to_vec();
        d.solve_in_place(&mut x2);
        for c in 0..2 {
            for i in 0..n {
                let mut r = 3.0 * rhs[c * n + i];
                if i > 0 {
                    r -= rhs[c * n + i - 1];
                }
                if i + 1 < n {
                    r -= rhs[c * n + i + 1];
                }
                assert!((r - b[c * n + i]).abs() < 1e-12);
            }
        }
        for i in 0..n {
            assert!((x2[i] - rhs[i]).abs() < 1e-12);
        }
    }
}
