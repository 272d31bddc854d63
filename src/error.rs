//! Library stage, failures: one error type for every entry point of the library, each
//! variant saying which exit code the command gives it.

use flexdyn_dsl::{Diagnostic, Diagnostics, LoadError, SourceFile};

/// Why a library call failed. The variant decides the exit code ([`Error::exit_code`]):
/// what the user wrote is wrong (2), or the numerics could not do what was asked (1).
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The model file is invalid: every diagnostic with the source it points into (exit 2).
    #[error("{}", .0.render())]
    Invalid(Box<LoadError>),
    /// The model is invalid for what was asked: located diagnostics (exit 2); see
    /// [`Error::located`] to attach the source they point into.
    #[error("{} model error(s)", .0.len())]
    Model(Diagnostics),
    /// An argument is invalid (`--method lumped:0`, an unknown experiment): exit 2.
    #[error("{0}")]
    Usage(String),
    /// A numerical failure, said plainly (exit 1).
    #[error("{0}")]
    Numeric(String),
    /// An output file or folder that cannot be written: the user's argument (exit 2).
    #[error("{0}")]
    Io(String),
}

impl Error {
    /// The process exit code this failure means: 2 for invalid models, arguments and
    /// unwritable outputs, 1 for numerical failures.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Invalid(_) | Error::Model(_) | Error::Usage(_) | Error::Io(_) => 2,
            Error::Numeric(_) => 1,
        }
    }
}

impl Error {
    /// Attach the model's source to located diagnostics, so that the error renders as
    /// `file:line:col` with the line and a caret.
    pub fn located(self, source: &SourceFile) -> Error {
        match self {
            Error::Model(diagnostics) => Error::Invalid(Box::new(LoadError {
                source: source.clone(),
                diagnostics,
            })),
            other => other,
        }
    }
}

impl From<LoadError> for Error {
    fn from(e: LoadError) -> Self {
        Error::Invalid(Box::new(e))
    }
}

impl From<Diagnostic> for Error {
    fn from(d: Diagnostic) -> Self {
        Error::Model(Diagnostics(vec![d]))
    }
}

impl From<Diagnostics> for Error {
    fn from(d: Diagnostics) -> Self {
        Error::Model(d)
    }
}

impl From<flexdyn_runtime::linear::LinearError> for Error {
    fn from(e: flexdyn_runtime::linear::LinearError) -> Self {
        Error::Numeric(e.to_string())
    }
}

impl From<flexdyn_runtime::model::ModelError> for Error {
    fn from(e: flexdyn_runtime::model::ModelError) -> Self {
        Error::Numeric(e.to_string())
    }
}

impl From<flexdyn_runtime::modal::ModalError> for Error {
    fn from(e: flexdyn_runtime::modal::ModalError) -> Self {
        Error::Numeric(e.to_string())
    }
}

impl From<flexdyn_runtime::sim::SimError> for Error {
    fn from(e: flexdyn_runtime::sim::SimError) -> Self {
        Error::Numeric(format!("simulation failed: {e}"))
    }
}

impl From<flexdyn_runtime::linalg::DecompError> for Error {
    fn from(e: flexdyn_runtime::linalg::DecompError) -> Self {
        Error::Numeric(e.to_string())
    }
}

/// The result of a library call.
pub type Result<T, E = Error> = std::result::Result<T, E>;
