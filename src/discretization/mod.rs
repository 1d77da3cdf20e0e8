//! Discretisation: weight functions, MLS shape functions, neighbour search and
//! integration rules.

pub mod consistency;
pub mod mls;
pub mod neighbours;
pub mod quadrature;
pub mod weight;

pub use consistency::{
    variational_correction, CorrectionError, CorrectionOrder, GradientCorrection,
};
pub use mls::{
    build_table, shape_row, Basis, MlsError, MlsParams, ShapeTable, Unobstructed, Visibility,
};
pub use neighbours::CellGrid;
pub use quadrature::{gauss_rule, nodal_rule, IntegrationRule, Region};
pub use weight::SupportShape;
