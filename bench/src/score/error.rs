//! The scoring error type.

use std::path::PathBuf;

/// `Result` with a [`ScoreError`].
pub type Result<T, E = ScoreError> = std::result::Result<T, E>;

/// What can go wrong while scoring or reading score files.
#[derive(Debug, thiserror::Error)]
pub enum ScoreError {
    /// A coordinate or score that must be finite is not.
    #[error("{what} is not finite ({value}) in {context}")]
    NonFinite {
        /// Which quantity (e.g. `"ground-truth x_m"`).
        what: &'static str,
        /// The offending value.
        value: f64,
        /// Where: sequence / recording / frame / index.
        context: String,
    },
    /// The same id appears twice in one frame on one side.
    #[error("{side} id {id} appears twice in frame {frame} of sequence '{sequence}'")]
    DuplicateId {
        /// `"ground truth"` or `"hypothesis"`.
        side: &'static str,
        /// The repeated id.
        id: u64,
        /// Frame index (position in the sequence, or the file's frame number on import).
        frame: u64,
        /// Sequence name.
        sequence: String,
    },
    /// A configuration value is out of its domain.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidConfig {
        /// Field name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What the field requires.
        reason: &'static str,
    },
    /// An input value violates its invariant (e.g. a box with `x_min > x_max`).
    #[error("invalid {what} in {context}: {reason}")]
    InvalidInput {
        /// Which quantity.
        what: &'static str,
        /// Where.
        context: String,
        /// What it requires.
        reason: &'static str,
    },
    /// A malformed line in a MOTChallenge-style text file.
    #[error("{source_name}:{line}: column {column}: {message}")]
    Parse {
        /// File name (or `"<input>"`).
        source_name: String,
        /// 1-based line number.
        line: u64,
        /// 1-based column number (0 when the whole line is at fault).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Writing CSV failed.
    #[error("writing CSV: {0}")]
    Csv(#[from] csv::Error),
    /// Serialising a report failed.
    #[error("serialising report: {0}")]
    Json(#[from] serde_json::Error),
}

/// Checks that `value` is finite.
pub(crate) fn finite(
    what: &'static str,
    value: f64,
    context: impl FnOnce() -> String,
) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ScoreError::NonFinite { what, value, context: context() })
    }
}
