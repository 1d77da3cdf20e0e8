//! Sparse assembly and factorisations (faer): mass matrices, Cholesky,
//! the consistent tangent and the quasi-static Newton solver (sparse LU).

pub mod newton;
pub mod tangent;

// The factorisations and the mass matrices live below the physics
// (src/linalg/cholesky.rs, src/physics/mass.rs), so that the physics does
// not import the solver; these names keep their old paths.
pub use crate::linalg::cholesky;
pub use crate::physics::mass;
