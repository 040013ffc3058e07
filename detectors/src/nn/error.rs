//! Errors of the neural-network layers, model construction and weight files.

use std::path::PathBuf;

/// What can go wrong building a network, feeding it, or reading and writing its weights.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    /// A configuration cannot describe a valid network.
    #[error("invalid network configuration: {0}")]
    InvalidConfig(String),
    /// An input or gradient buffer has the wrong shape.
    #[error("shape mismatch in {what}: expected {expected:?}, got {got:?}")]
    Shape {
        /// Which buffer.
        what: String,
        /// Expected `[n, h, w, c]` (or parameter shape).
        expected: Vec<usize>,
        /// Actual shape.
        got: Vec<usize>,
    },
    /// A weight file lacks a tensor the network needs.
    #[error("{path}: missing tensor `{name}`")]
    MissingTensor {
        /// The file.
        path: PathBuf,
        /// Tensor name, e.g. `conv2d_3/kernel`.
        name: String,
    },
    /// A tensor in a weight file has the wrong shape or dtype.
    #[error("{path}: tensor `{name}` is {got}, expected {expected}")]
    BadTensor {
        /// The file.
        path: PathBuf,
        /// Tensor name.
        name: String,
        /// What the network needs (dtype and shape).
        expected: String,
        /// What the file holds.
        got: String,
    },
    /// A weight file is not valid safetensors (truncated, corrupt header, ...).
    #[error("{path}: not a valid safetensors file: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The parser's explanation.
        reason: String,
    },
    /// A tensor holds a NaN or infinite value.
    #[error("{path}: tensor `{name}` holds a non-finite value")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// Tensor name.
        name: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Result alias of the `nn` module.
pub type Result<T> = std::result::Result<T, NnError>;
