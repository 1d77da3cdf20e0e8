//! # cpm — meshfree thermo-mechanical dynamic fracture
//!
//! Element-free Galerkin (MLS, linear basis, cubic B-spline weight) in 2D
//! plane strain, total Lagrangian, explicit central differences. The layout
//! follows the program of a simulation: set-up → assemble → solve → output.
//! Every `crate::` import points down the ladder of tests/layers.rs
//! (drivers → scene → problem → time → model → solver → physics →
//! fracture → material, discretization → geometry → linalg, output,
//! analytical).
//!
//! | module | what it holds |
//! |---|---|
//! | [`problem`] | the problem-file schema and its validation |
//! | [`geometry`] | body shapes, notches, holes, particle placement, smoothing cells |
//! | [`discretization`] | weights, MLS shape functions, neighbour grid, integration rules |
//! | [`material`] | the `Material` trait, elastic models, Johnson–Cook |
//! | [`fracture`] | loss of stability (acoustic tensor), cohesive law, cracked particles, growth rules |
//! | [`matrices`] | `cpm matrices`: mass, tangent, heat capacity and conductivity in Matrix Market format |
//! | [`material_point`] | `cpm material`: one material point along a strain path |
//! | [`physics`] | weak-form terms: momentum, mass matrices, constraints, tractions, heat, impactor |
//! | [`solver`] | the consistent tangent and the quasi-static Newton solver (re-exports `linalg::cholesky`, `physics::mass`) |
//! | [`linalg`] | sparse and dense Cholesky (faer) |
//! | [`time`] | central differences, the run state (`State`, `Workspace`), crack growth, heat (ARKODE), the stable step |
//! | [`model`], [`scene`] | the discrete model and how a problem builds it |
//! | [`run`] | the driver: time loop, output, failure handling |
//! | [`study`] | `cpm study`: grids of runs, CSV and SVG/PNG charts |
//! | [`output`] | VTK (.vtu/.pvd), CSV, JSON |
//! | [`checkpoint`] | checkpoint files for restarts |
//! | [`analytical`] | closed-form solutions used by verification |
//! | [`verification`] | verification scenes shared by tests and benchmarks |
#![warn(missing_docs)]
// The ARKODE binding (src/time/arkode.rs) is the one module allowed unsafe code.
#![deny(unsafe_code)]

pub mod analytical;
pub mod bench;
pub mod checkpoint;
pub mod discretization;
pub mod error;
pub mod fracture;
pub mod geometry;
pub mod linalg;
pub mod material;
pub mod material_point;
pub mod matrices;
pub mod model;
pub mod output;
pub mod physics;
pub mod problem;
pub mod run;
pub mod scene;
pub mod solver;
pub mod study;
pub mod time;
pub mod verification;

pub use error::Error;
