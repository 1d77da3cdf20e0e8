//! Linear algebra below the physics: sparse and dense Cholesky
//! factorisations (faer). Imports nothing of the crate.

pub mod cholesky;
