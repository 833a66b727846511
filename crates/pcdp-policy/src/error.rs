//! Errors of the policy runtime: every one names the file or the value at fault.

use std::path::PathBuf;

/// What went wrong loading or running a policy.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// A checkpoint is unreadable or does not describe a network this runtime can run.
    #[error("{path}: {problem}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// A sampler, method spec or argument is malformed or out of range.
    #[error("{0}")]
    Invalid(String),
    /// Observations or planner ids that do not fit the model.
    #[error("{0}")]
    Input(String),
}

impl PolicyError {
    pub(crate) fn checkpoint(path: &std::path::Path, problem: impl Into<String>) -> Self {
        Self::Checkpoint {
            path: path.to_path_buf(),
            problem: problem.into(),
        }
    }
}
