//! Time integration: explicit central differences, the stable step, and
//! the heat equation (adiabatic heating or ARKODE adaptive IMEX conduction).

pub mod arkode;
pub mod central_difference;
pub mod cracking;
pub mod heat;
pub mod stable_step;
pub mod state;

pub use central_difference::{Energies, Explicit, FailureCause, NumericalFailure};
pub use stable_step::{stable_step, StableStep};
pub use state::{ModelState, State, Workspace};
