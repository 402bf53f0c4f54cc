//! The error of reading an input: the file and what is wrong with it.

use std::path::{Path, PathBuf};

/// Result alias.
pub type Result<T, E = InputError> = std::result::Result<T, E>;

/// A file that cannot be read, is malformed, is over a limit or holds an
/// invalid model: the file and what is wrong, and where.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct InputError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong, and where.
    pub message: String,
}

impl InputError {
    /// An error about `path`.
    pub fn new(path: &Path, message: impl Into<String>) -> Self {
        InputError {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// A decoded-size limit given as something other than a positive number of
/// bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{source_name} = {value:?}: expected a positive number of bytes")]
pub struct BadLimit {
    /// Where the value came from (the environment variable).
    pub source_name: String,
    /// The value given.
    pub value: String,
}
