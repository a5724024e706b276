//! The crate's error type.

use std::path::PathBuf;

/// The command that rebuilds a model file, quoted in errors about stale files.
pub const REBUILD_COMMAND: &str = "aeps-cli train --out FILE";

/// Everything that can go wrong in aeps-nn. Messages name the file, line, column or
/// parameter and say what was expected, so that a user can act on them.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A dataset CSV file is malformed.
    #[error("{}:{line}: column `{column}`: {message}", path.display())]
    Csv {
        /// The file (`<memory>` for in-memory text).
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Column name (or `header`/`row` when the whole line is wrong).
        column: String,
        /// What is wrong.
        message: String,
    },
    /// A dataset is unusable as a whole (empty, duplicate knots, non-finite values).
    #[error("invalid dataset: {0}")]
    Dataset(String),
    /// A training configuration parameter is out of range.
    #[error("training config: {field} must be {expected}, got {value}")]
    Config {
        /// Field name, e.g. `batch_size`.
        field: &'static str,
        /// What a valid value looks like.
        expected: &'static str,
        /// The value given.
        value: String,
    },
    /// Training failed (e.g. the loss became non-finite).
    #[error("training failed: {0}")]
    Training(String),
    /// A model file was written by another version of the file format.
    #[error(
        "model file {}: format version {found} is not supported (this build reads version {expected}); rebuild it with `{REBUILD_COMMAND}`",
        path.display()
    )]
    FormatVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// A model file holds another kind of model than the one asked for.
    #[error("model file {}: holds a `{found}` model, expected `{expected}`", path.display())]
    WrongKind {
        /// The file.
        path: PathBuf,
        /// The kind in the file.
        found: String,
        /// The kind asked for.
        expected: String,
    },
    /// A model file was trained on another feature schema.
    #[error(
        "model file {}: trained on feature schema version {found}, but this build computes feature schema version {expected}; rebuild it with `{REBUILD_COMMAND}`",
        path.display()
    )]
    FeatureSchema {
        /// The file.
        path: PathBuf,
        /// The schema version in the file.
        found: u32,
        /// The schema version of this build (`aeps_core::predictor::FEATURE_SCHEMA_VERSION`).
        expected: u32,
    },
    /// A weight tensor in a model file has the wrong shape for its configuration.
    #[error(
        "model file {}: tensor `{tensor}` has shape {found:?}, but the configuration needs {expected:?}",
        path.display()
    )]
    Shape {
        /// The file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// Shape the configuration needs.
        expected: Vec<usize>,
        /// Shape in the file.
        found: Vec<usize>,
    },
    /// A model file is truncated, not valid JSON, or its content fails a check.
    #[error("model file {}: {detail}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// An input was rejected by aeps-core.
    #[error(transparent)]
    Core(#[from] aeps_core::CoreError),
}

impl NnError {
    pub(crate) fn config(
        field: &'static str,
        expected: &'static str,
        value: impl ToString,
    ) -> Self {
        NnError::Config {
            field,
            expected,
            value: value.to_string(),
        }
    }
}
