//! The error type of the `irlf` command and its exit codes.

use std::path::PathBuf;

/// Result alias.
pub type Result<T, E = CliError> = std::result::Result<T, E>;

/// What went wrong, with the exit code it maps to.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// A file is malformed or its content is invalid: exit code 2.
    #[error("{path}: {message}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong, and where.
        message: String,
    },
    /// Arguments that do not fit together: exit code 2.
    #[error("{0}")]
    Usage(String),
    /// The model, data or settings were refused by the library: exit code 2.
    #[error(transparent)]
    Model(#[from] mdp_core::MdpError),
    /// As [`CliError::Model`].
    #[error(transparent)]
    Learn(#[from] irl_maxent::IrlError),
    /// As [`CliError::Model`].
    #[error(transparent)]
    Plan(#[from] soft_planner::PlannerError),
    /// As [`CliError::Model`].
    #[error(transparent)]
    Expect(#[from] feature_expect::ExpectError),
    /// A result holds a NaN or an infinity (nothing is written): exit code 2.
    #[error("the result `{quantity}` is not finite (entry {index} is {value}); nothing was written: scale the reward or weights down")]
    NonFinite {
        /// The output array or value.
        quantity: String,
        /// Its first non-finite entry.
        index: usize,
        /// That entry.
        value: f64,
    },
    /// A built-in domain could not be built: exit code 1 (it is not the
    /// user's input).
    #[error("building the domain: {0}")]
    Domain(String),
    /// Writing an output failed: exit code 1 (an unreadable input is
    /// [`CliError::Input`]).
    #[error("i/o error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

impl From<mdp_io::InputError> for CliError {
    fn from(e: mdp_io::InputError) -> Self {
        CliError::Input {
            path: e.path,
            message: e.message,
        }
    }
}

impl From<mdp_io::BadLimit> for CliError {
    fn from(e: mdp_io::BadLimit) -> Self {
        CliError::Usage(e.to_string())
    }
}

impl CliError {
    /// `2` for bad input or usage, `1` for anything else.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Io { .. } | CliError::Domain(_) => 1,
            _ => 2,
        }
    }

    /// A [`CliError::Domain`] from a domain crate's error.
    pub fn domain(e: impl std::fmt::Display) -> Self {
        CliError::Domain(e.to_string())
    }

    /// A [`CliError::Input`] for `path`.
    pub fn input(path: &std::path::Path, message: impl Into<String>) -> Self {
        CliError::Input {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}
