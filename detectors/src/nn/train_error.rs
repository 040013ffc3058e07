//! Errors of the training stack: losses, optimisers, datasets, the trainer and checkpoints.

use std::path::PathBuf;

/// What can go wrong while training, evaluating or checkpointing a network.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Two buffers that must agree in shape do not.
    #[error("{what}: shape {found:?} does not match the expected {expected:?}")]
    ShapeMismatch {
        /// Which buffers disagree, e.g. `"loss: target vs logits"`.
        what: &'static str,
        /// The expected shape.
        expected: Vec<usize>,
        /// The shape found.
        found: Vec<usize>,
    },
    /// A configuration value is out of range.
    #[error("invalid training configuration: `{field}` {reason}")]
    InvalidConfig {
        /// The offending field.
        field: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// A dataset, or one side of its train/validation split, has no samples.
    #[error("empty dataset: {what}")]
    EmptyDataset {
        /// Which set is empty.
        what: String,
    },
    /// A sample index is past the end of a dataset.
    #[error("sample {index} is out of range for a dataset of {len} samples")]
    SampleOutOfRange {
        /// The requested index.
        index: usize,
        /// The dataset length.
        len: usize,
    },
    /// A loss value or a gradient became NaN or infinite; nothing was updated.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where, e.g. `"loss"` or `"gradient of conv2d_3/kernel"`.
        what: String,
    },
    /// Reading or writing a file failed.
    #[error("{op} {path}: {source}")]
    Io {
        /// What was attempted, e.g. `"writing checkpoint"`.
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A checkpoint file is truncated, corrupt or not a checkpoint.
    #[error("corrupt checkpoint {path}: {reason}")]
    CorruptCheckpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A well-formed checkpoint does not fit the network or optimiser it is loaded into.
    #[error("checkpoint {path} does not fit: {reason}")]
    CheckpointMismatch {
        /// The file.
        path: PathBuf,
        /// What disagrees.
        reason: String,
    },
    /// Resuming with a training configuration that would not continue the same run.
    #[error("cannot resume: `{field}` is {checkpoint} in the checkpoint but {config} now")]
    ResumeMismatch {
        /// The configuration field that differs.
        field: &'static str,
        /// Its value in the checkpoint.
        checkpoint: String,
        /// Its value in the new configuration.
        config: String,
    },
}

/// Result of the training stack.
pub type Result<T, E = TrainError> = std::result::Result<T, E>;

/// Checks that two shapes agree.
pub(crate) fn check_shape(what: &'static str, expected: &[usize], found: &[usize]) -> Result<()> {
    if expected == found {
        Ok(())
    } else {
        Err(TrainError::ShapeMismatch { what, expected: expected.to_vec(), found: found.to_vec() })
    }
}
