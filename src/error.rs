//! The crate's top-level error: what main.rs turns into a message and an exit code.

use crate::problem::ProblemError;
use crate::run::RunError;
use crate::scene::BuildError;

/// Every failure cpm reports to a user (its message is the inner error's).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The problem file is unreadable, malformed or invalid (exit code 2).
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// The scene could not be built (exit code 2).
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The run failed (exit code 3 for numerical failures, 4 for I/O).
    #[error(transparent)]
    Run(#[from] RunError),
    /// A material-point run failed (2 wrong material, 3 model failure, 4 I/O).
    #[error(transparent)]
    MaterialPoint(#[from] crate::material_point::MaterialPointError),
    /// A study failed (2 bad study file, 3 a run failed, 4 I/O).
    #[error(transparent)]
    Study(#[from] crate::study::StudyError),
    /// `cpm matrices` failed (3 the tangent's set-up, 4 I/O).
    #[error(transparent)]
    Matrices(#[from] crate::matrices::MatricesError),
}

impl Error {
    /// Process exit code: 2 bad input, 3 numerical failure, 4 output/I/O.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Problem(_) | Error::Build(_) => 2,
            Error::Run(RunError::Build(_)) => 2,
            Error::Run(RunError::Numerical(..)) => 3,
            Error::Run(RunError::Newton(..)) => 3,
            Error::Run(RunError::Checkpoint(crate::checkpoint::CheckpointError::Write {
                ..
            })) => 4,
            Error::Run(RunError::Checkpoint(_)) => 2,
            Error::Run(RunError::Locked(_)) => 2,
            Error::Run(RunError::RestartRefused { .. }) => 2,
            Error::Run(RunError::Interrupted { .. }) => 130,
            Error::Run(RunError::OutputExists(_)) => 2,
            Error::Run(RunError::Output(_)) => 4,
            Error::MaterialPoint(e) => match e {
                crate::material_point::MaterialPointError::Material(_) => 3,
                crate::material_point::MaterialPointError::Output(_) => 4,
                _ => 2,
            },
            Error::Study(e) => match e {
                crate::study::StudyError::Input { .. } => 2,
                crate::study::StudyError::Run { .. } => 3,
                crate::study::StudyError::Output(_) => 4,
            },
            Error::Matrices(crate::matrices::MatricesError::Tangent(_)) => 3,
            Error::Matrices(crate::matrices::MatricesError::Output(_)) => 4,
            Error::Matrices(crate::matrices::MatricesError::Build(_)) => 2,
        }
    }
}
