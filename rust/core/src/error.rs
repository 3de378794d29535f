//! The one error type of the core. Every variant names the offending argument so that the Python
//! layer can raise a `ValueError` subclass that tells the user what to fix.

use thiserror::Error;

/// An error caused by bad input. Never a panic: every public function validates first.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeomError {
    /// An argument has the wrong shape, size, range or contains non-finite values.
    #[error("invalid argument `{arg}`: {msg}")]
    InvalidArgument { arg: &'static str, msg: String },
    /// A mesh cannot be used (no triangles, out-of-range indices, zero area).
    #[error("degenerate mesh `{arg}`: {msg}")]
    DegenerateMesh { arg: String, msg: String },
}

impl GeomError {
    /// Shorthand for [`GeomError::InvalidArgument`].
    pub fn invalid(arg: &'static str, msg: impl Into<String>) -> Self {
        GeomError::InvalidArgument {
            arg,
            msg: msg.into(),
        }
    }

    /// The name of the argument at fault.
    pub fn argument(&self) -> &str {
        match self {
            GeomError::InvalidArgument { arg, .. } => arg,
            GeomError::DegenerateMesh { arg, .. } => arg,
        }
    }
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, GeomError>;
