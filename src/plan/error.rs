//! Why a plan failed.

use crate::control::Cancelled;
use crate::request::{FieldError, InvalidRequest};

/// Why a plan failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Values in the request are unusable (each with its JSON pointer).
    #[error(transparent)]
    Invalid(#[from] InvalidRequest),
    /// The request is valid but no path exists (start in rock, corridor cut off, …).
    #[error("{message}")]
    Infeasible {
        /// The field to change, as a JSON pointer.
        pointer: String,
        /// What is wrong.
        message: String,
    },
    /// Cancelled at a checkpoint.
    #[error("cancelled")]
    Cancelled,
}

impl From<Cancelled> for PlanError {
    fn from(_: Cancelled) -> Self {
        Self::Cancelled
    }
}

impl PlanError {
    /// The field errors, for a problem document.
    pub fn field_errors(&self) -> Vec<FieldError> {
        match self {
            Self::Invalid(InvalidRequest(errors)) => errors.clone(),
            Self::Infeasible { pointer, message } => {
                vec![FieldError::new(pointer.clone(), message.clone())]
            }
            Self::Cancelled => Vec::new(),
        }
    }
}
