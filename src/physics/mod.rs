//! Weak-form terms, one per file: momentum (internal force), essential
//! boundary conditions (constraints), tractions, heat conduction.

pub mod constraints;
pub mod heat;
pub mod impactor;
pub mod mass;
pub mod momentum;
pub mod traction;
